"""The exercise sequence (glshade.exercise.EXERCISES): each skeleton compiles, holds its
TODOs, and fails the check on exactly its own functions' cases until written."""

from __future__ import annotations

import numpy as np
import pytest

from glshade import check, exercise
from glshade.cli import main
from glshade.testing import check_shader


def _posed_or_curved(name: str) -> bool:
    """Whether a case's scene has an object off the identity pose, or a face whose corner
    normals differ (where an interpolated normal is shorter than 1)."""
    from glshade.prepare import mesh_normals

    scene = check.CASES[name][0]()
    for obj in scene.items:
        corners = mesh_normals(obj.mesh)[obj.mesh.faces]
        if not obj.identity or not np.array_equal(corners, corners[:, :1].repeat(3, 1)):
            return True
    return False


def expected_failures(number: int) -> set[str]:
    """The cases a skeleton fails, from the check's own tables: every case for exercise 1
    (no term is written: black everywhere), the posed ones and those of curved meshes
    for 2 (its placeholders pass the object-space values and the interpolated normal
    through: right at the identity pose and where the normals are flat), the sun's and
    the spots' for 3, the attenuated and the Blinn ones for 4, the shadowed ones for 5."""
    if number == 1:
        return set(check.CASES)
    if number == 2:
        return {name for name in check.CASES if _posed_or_curved(name)}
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
    assert readme == ex.readme + exercise.SPEC_NOTE and f"glshade check {ex.file}" in readme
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
    solution = exercise.solution(number)
    assert solution.startswith(read_shader(ex.file))  # with any borrowed functions after it
    (tmp_path / ex.file).write_text(solution)
    result = check_shader(tmp_path / ex.file, renderer=renderer)
    assert result.passed, result.summary()


def test_an_exercise_not_in_the_sequence_says_why(tmp_path, capsys, monkeypatch):
    with pytest.raises(ValueError, match="^number: exercise 6 is not one of 1, 2, 3, 4, 5$"):
        exercise.init(tmp_path, number=6)
    monkeypatch.setitem(exercise.LEFT, 6, "not written yet")  # a planned one says why
    with pytest.raises(ValueError, match=r"is not one of 1, 2, 3, 4, 5 \(not written yet\)"):
        exercise.init(tmp_path, number=6)
    with pytest.raises(SystemExit) as exit_:  # argparse's choices: the usage error, status 2
        main(["exercise", "init", str(tmp_path), "--number", "6"])
    assert exit_.value.code == 2 and "invalid choice: 6" in capsys.readouterr().err
    assert not (tmp_path / "lighting.glsl").exists()


def test_exercise_2s_functions_go_into_their_own_files():
    """The skeleton of exercise 2 is camera.glsl with lighting.glsl's fragment_normal
    after it: each of its functions is spliced into its own file, camera.glsl's
    clip_position (glshade's, unchanged) is left out, and a changed clip_position is
    refused with the reason."""
    import glshade
    from glshade.model import UserSourceError

    text = exercise.skeleton(2)
    model = glshade.ShadingModel.from_source(text, "camera.glsl")
    assert model.chosen() == ("world_position", "world_normal", "fragment_normal")
    camera, lighting = model.spliced_source("camera.glsl"), model.spliced_source("lighting.glsl")
    assert camera.count("vec4 clip_position(") == 1 and camera.count("return position_object;") == 1
    assert lighting.count("vec3 fragment_normal(") == 1 and "return interpolated;" in lighting
    changed = text.replace("vec4(position_object, 1.0);\n}", "vec4(2.0 * position_object, 1.0);\n}")
    assert changed != text
    line = 1 + text[: text.index("vec4 clip_position(")].count("\n")  # where it is defined
    with pytest.raises(UserSourceError, match=f"camera.glsl:{line}: 'clip_position' is a "):
        glshade.ShadingModel.from_source(changed, "camera.glsl").spliced_source("camera.glsl")


@pytest.mark.parametrize("number", sorted(exercise.EXERCISES))
def test_the_readmes_citations_resolve_in_the_spec_beside_it(tmp_path, number):
    """The folder holds the contract its README cites: spec.md, docs/spec.md's text, and
    each "SPEC section N" of the README is one of its sections."""
    from tests.test_spec import HEADING, SPEC, cited_sections

    exercise.init(tmp_path, number=number)
    spec = (tmp_path / "spec.md").read_text()
    assert spec == SPEC.read_text()
    sections = {int(n) for n, _ in HEADING.findall(spec)}
    readme = (tmp_path / "README.md").read_text()
    numbers = {n for _, n, _ in cited_sections(readme)}
    assert numbers and numbers <= sections, sorted(numbers - sections)
