"""The exercise sequence (glshade.exercise.EXERCISES): each skeleton compiles, holds its
TODOs, and fails the check on exactly its own functions' cases until written."""

from __future__ import annotations

import pytest

from glshade import check, exercise
from glshade.cli import main
from glshade.testing import check_shader


def expected_failures(number: int) -> set[str]:
    """The cases a skeleton fails, from the check's own tables: every case for exercise 1
    (no term is written: black everywhere), the sun's and the spots' for 3, the attenuated
    and the Blinn ones for 4, the shadowed ones for 5."""
    if number == 1:
        return set(check.CASES)
    if number == 3:
        return {name for name in check.CASES if check.light_type(name) in ("sun", "spot")}
    options = {name: opts for name, (_, opts) in check.CASES.items()}
    if number == 4:
        return {n for n, o in options.items() if o.get("attenuation") or o.get("reflection")}
    assert number == 5
    return {n for n, o in options.items() if o.get("shadows", "off") != "off"}


@pytest.mark.parametrize("number", sorted(exercise.EXERCISES))
def test_each_skeleton_fails_on_its_own_functions_only(renderer, tmp_path, number):
    ex = exercise.EXERCISES[number]
    assert main(["exercise", "init", str(tmp_path), "--number", str(number)]) == 0
    readme = (tmp_path / "README.md").read_text()
    assert readme == ex.readme and f"glshade check {ex.file}" in readme
    text = (tmp_path / ex.file).read_text()
    assert text == exercise.skeleton(number) and text.count("// TODO: ") == len(ex.functions)
    result = check_shader(tmp_path / ex.file, renderer=renderer)
    assert result.error is None  # the skeleton compiles
    assert set(result.todo) == set(ex.functions)
    failed = {r.case for r in result.results if not r.passed}
    assert failed == expected_failures(number), result.summary()


@pytest.mark.parametrize("number", sorted(exercise.EXERCISES))
def test_each_solution_passes(renderer, tmp_path, number):
    """glshade's own file, in the exercise's file name, passes every case: the skeleton's
    TODOs are all the exercise asks for."""
    from glshade.glsl import read_shader

    ex = exercise.EXERCISES[number]
    (tmp_path / ex.file).write_text(read_shader(ex.file))
    result = check_shader(tmp_path / ex.file, renderer=renderer)
    assert result.passed, result.summary()


def test_an_exercise_not_in_the_sequence_says_why(tmp_path, capsys):
    with pytest.raises(ValueError, match="^number: exercise 2 is not one of 1, 3, 4, 5 "):
        exercise.init(tmp_path, number=2)
    with pytest.raises(SystemExit) as exit_:  # argparse's choices: the usage error, status 2
        main(["exercise", "init", str(tmp_path), "--number", "2"])
    assert exit_.value.code == 2 and "invalid choice: 2" in capsys.readouterr().err
    assert not (tmp_path / "lighting.glsl").exists()
