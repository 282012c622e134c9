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
    ones for 4."""
    if number == 1:
        return set(check.CASES)
    if number == 3:
        return {name for name in check.CASES if check.light_type(name) in ("sun", "spot")}
    assert number == 4
    return {name for name, (_, opts) in check.CASES.items() if opts.get("attenuation")}


@pytest.mark.parametrize("number", sorted(exercise.EXERCISES))
def test_each_skeleton_fails_on_its_own_functions_only(renderer, tmp_path, number):
    ex = exercise.EXERCISES[number]
    assert main(["exercise", "init", str(tmp_path), "--number", str(number)]) == 0
    readme = (tmp_path / "README.md").read_text()
    assert readme == ex.readme and "glshade check lighting.glsl" in readme
    text = (tmp_path / "lighting.glsl").read_text()
    assert text == exercise.skeleton(number) and text.count("// TODO: ") == len(ex.todo)
    result = check_shader(tmp_path / "lighting.glsl", renderer=renderer)
    assert result.error is None  # the skeleton compiles
    assert set(result.todo) == set(ex.todo)
    failed = {r.case for r in result.results if not r.passed}
    assert failed == expected_failures(number), result.summary()


def test_an_exercise_not_in_the_sequence_says_why(tmp_path, capsys):
    for number in (2, 5):
        with pytest.raises(ValueError, match=f"^number: exercise {number} is not one of 1, 3, 4 "):
            exercise.init(tmp_path, number=number)
    with pytest.raises(SystemExit) as exit_:  # argparse's choices: the usage error, status 2
        main(["exercise", "init", str(tmp_path), "--number", "2"])
    assert exit_.value.code == 2 and "invalid choice: 2" in capsys.readouterr().err
    assert not (tmp_path / "lighting.glsl").exists()
