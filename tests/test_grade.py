"""Grading a class (glshade.grade, ``glshade grade``): statuses, scores by the rubric, the
instructor's hidden reference, and a checker that no student's GLSL can crash or hang."""

from __future__ import annotations

import csv
import json

import pytest

from glshade import grade
from glshade.cli import main
from glshade.glsl import read_shader as _read
from glshade.mistakes import MISTAKES

LIGHTING = _read("lighting.glsl")
# The loop: the compiler drops the code that never ends, and the program with it.
RUNAWAY = """vec3 ambient_light(vec3 ka, vec3 Ia) {
    vec3 c = vec3(0.0);
    for (int i = 0; i >= 0; i += 0) { c += ka * Ia; }
    return c;
}
"""
# A compile that never returns: 2^25 tokens out of the preprocessor.
BOMB = "#define A0 1.0\n" + "".join(f"#define A{k} A{k - 1}+A{k - 1}\n" for k in range(1, 26))
BOMB += "vec3 ambient_light(vec3 ka, vec3 Ia) {\n    return ka * Ia * (A25) / (A25);\n}\n"
HUGE = """vec3 ambient_light(vec3 ka, vec3 Ia) {
    float big[50000000];
    big[int(Ia.x)] = 1.0;
    return ka * Ia * big[0];
}
"""
SYNTAX = "vec3 ambient_light(vec3 ka, vec3 Ia) {\n    return ka * Ia\n}\n"
LINEAR = LIGHTING.replace("u_attenuation.z * d * d", "u_attenuation.z * d")


def _mistake(name: str) -> str:
    return next(m for m in MISTAKES if m.name == name).glsl()


@pytest.fixture(scope="module")
def small_class(tmp_path_factory):
    folder = tmp_path_factory.mktemp("class")
    (folder / "ann.glsl").write_text(LIGHTING)
    (folder / "bob").mkdir()
    (folder / "bob" / "lighting.glsl").write_text(_mistake("nl_unclamped"))
    (folder / "cat.glsl").write_text(_mistake("ambient_without_ka"))
    (folder / "dan.glsl").write_text(RUNAWAY)
    (folder / "eve.glsl").write_text(SYNTAX)
    (folder / "fay.glsl").write_text("")
    (folder / "gus.glsl").write_text(BOMB)
    (folder / ".hidden.glsl").write_text("")
    return folder


@pytest.fixture(scope="module")
def graded(small_class, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    # 60 s: a failing student's diagnosis took 9 s alone and once passed 30 s in a full
    # run on two loaded cores; the time limit is what gus's bomb may meet, not the others
    status = main(
        ["grade", str(small_class), "--json", str(out / "g.json"), "--csv", str(out / "g.csv")]
        + ["--timeout", "60", "--memory", "2048", "--report", str(out / "reports")]
    )
    return status, out


def test_a_small_class_ends_with_the_right_statuses(graded):
    status, out = graded
    assert status == 1  # some students did not grade: a script can tell
    rows = {r["student"]: r for r in json.loads((out / "g.json").read_text())}
    assert {k: r["status"] for k, r in rows.items()} == {
        "ann.glsl": "graded",
        "bob": "graded",
        "cat.glsl": "graded",
        "dan.glsl": "crash",
        "eve.glsl": "compile_error",
        "fay.glsl": "compile_error",
        "gus.glsl": rows["gus.glsl"]["status"],
    }
    assert rows["gus.glsl"]["status"] in ("timeout", "crash")  # which limit it meets first
    assert rows["ann.glsl"]["score"] == 100 and rows["ann.glsl"]["mistakes"] == []
    assert 0 < rows["bob"]["score"] < 100 and rows["bob"]["mistakes"] == ["nl_unclamped"]
    assert 0 < rows["cat.glsl"]["score"] < 100
    assert rows["cat.glsl"]["mistakes"] == ["ambient_without_ka"]
    for name in ("dan.glsl", "eve.glsl", "fay.glsl", "gus.glsl"):
        assert rows[name]["score"] == 0 and rows[name]["message"]
    assert "runaway loop" in rows["dan.glsl"]["message"]
    assert "eve.glsl:3" in rows["eve.glsl"]["message"]  # the line of the missing ';'
    assert "defines none" in rows["fay.glsl"]["message"]
    page = (out / "reports" / "bob" / "index.html").read_text()  # each student's report
    assert "nl_unclamped" in page and (out / "reports" / "ann.glsl" / "index.html").is_file()


def test_a_student_past_a_limit_costs_only_that_student(tmp_path):
    (tmp_path / "a_bomb.glsl").write_text(BOMB)
    (tmp_path / "b_fine.glsl").write_text(LIGHTING)
    # the time limit is what the bomb meets, so it is far past what the fine student takes
    # on a loaded machine (timeout=5 was past it here with six engineers on two cores)
    first, second = grade.grade_folder(tmp_path, workers=1, timeout=60, memory=2048)
    assert first.status in ("timeout", "crash") and first.score == 0 and first.message
    assert (second.status, second.score) == ("graded", 100)  # a new worker took over


def test_the_csv_holds_the_same_rows(graded):
    _, out = graded
    rows = list(csv.DictReader((out / "g.csv").open()))
    assert [r["student"] for r in rows] == [
        r["student"] for r in json.loads((out / "g.json").read_text())
    ]
    bob = next(r for r in rows if r["student"] == "bob")
    assert bob["status"] == "graded" and bob["mistakes"] == "nl_unclamped"


def test_all_graded_exits_0_and_bad_input_2(tmp_path, capsys):
    (tmp_path / "ok.glsl").write_text(LIGHTING)
    assert main(["grade", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "ok.glsl" in out and "1 graded" in out and "100.0" in out
    assert main(["grade", str(tmp_path / "missing")]) == 2
    (tmp_path / "r.toml").write_text("[terms]\nambient = -1\n")
    assert main(["grade", str(tmp_path), "--rubric", str(tmp_path / "r.toml")]) == 2
    assert "ambient" in capsys.readouterr().err


def _score(renderer, text, tmp_path, **job):
    path = tmp_path / "s.glsl"
    path.write_text(text)
    return grade._grade(grade.Job("s", str(path), **job), renderer)


def test_the_default_rubric_is_meaningful(renderer, tmp_path):
    """Forgetting ka loses the ambient term's share (not every case); attenuation by d
    loses the attenuation group's share of the lit terms (not 3 cases in 60)."""
    assert _score(renderer, LIGHTING, tmp_path).score == 100
    assert _score(renderer, _mistake("ambient_without_ka"), tmp_path).score == 80
    linear = _score(renderer, LINEAR, tmp_path)
    assert linear.failed and all(k.split("/")[0] in ("attenuation", "spot_sphere")
                                 for k in linear.failed)  # fmt: skip
    assert 75 < linear.score < 90


def test_a_rubric_file_changes_the_weights(renderer, tmp_path):
    (tmp_path / "r.toml").write_text("[terms]\nambient = 0\ndiffuse = 1\nspecular = 1\n")
    rubric = grade.Rubric.load(tmp_path / "r.toml")
    assert rubric.lights == grade.Rubric.load().lights  # the other tables the default's
    assert _score(renderer, _mistake("ambient_without_ka"), tmp_path, rubric=rubric).score == 100
    (tmp_path / "r.json").write_text(json.dumps({"cases": {"spot_sphere": "plain"}}))
    assert grade.Rubric.load(tmp_path / "r.json").cases["spot_sphere"] == "plain"
    for bad in ("[terms]\nshine = 1\n", "[cases]\nsun = 'nowhere'\n", "[lights]\npoint = 0\n"
                "sun = 0\nspot = 0\n", "[terms"):  # fmt: skip
        (tmp_path / "bad.toml").write_text(bad)
        with pytest.raises(ValueError, match="rubric"):
            grade.Rubric.load(tmp_path / "bad.toml")


def test_a_hidden_reference_is_not_glshades_own_output(renderer, tmp_path):
    """The instructor's model (here: Blinn's halfway vector) is what the class must match:
    a copy of glshade's lighting.glsl (glshade shader's output) is not the key."""
    teacher = tmp_path / "teacher.py"
    teacher.write_text(
        "from glshade.mistakes import MISTAKES\n"
        "specular_light = [m for m in MISTAKES if m.name == 'halfway_vector'][0]"
        ".numpy['specular_light']\n"
    )
    ref = {"reference": str(teacher)}
    copied = _score(renderer, LIGHTING, tmp_path, **ref)
    assert copied.status == "graded" and copied.score < 100
    assert _score(renderer, _mistake("halfway_vector"), tmp_path, **ref).score == 100
    with pytest.raises(ValueError, match="reference"):
        grade.load_reference(tmp_path / "s.glsl")


@pytest.mark.parametrize(
    ("text", "limits", "said"),
    [
        (RUNAWAY, [], ("crashed: the compiled program lost its outputs",)),
        (BOMB, ["--timeout", "0.5"], ("timed out: past the time limit of 0.5 s",)),
        (HUGE, ["--timeout", "20", "--memory", "2048"], ("crashed", "timed out")),
    ],
    ids=["runaway_loop", "endless_compile", "huge_array"],
)
def test_no_shader_crashes_or_hangs_the_check(tmp_path, capsys, text, limits, said):
    path = tmp_path / "s.glsl"
    path.write_text(text)
    assert main(["check", str(path), *limits]) == 1
    captured = capsys.readouterr()
    assert any(f"the check {s}" in captured.out for s in said), captured.out
    assert captured.out.rstrip().endswith("FAIL")
    assert "Traceback" not in captured.out + captured.err


@pytest.mark.parametrize("command", ["check", "grade"])
def test_the_limits_are_options_with_their_defaults(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # unwrapped
    assert "SPEC" not in text and "`" not in text
    assert f"(default: {grade.TIMEOUT})" in text and f"(default: {grade.MEMORY})" in text
    with pytest.raises(SystemExit) as exit_:
        main([command, "nowhere", "--timeout", "0"])
    assert exit_.value.code == 2 and "expected a number > 0" in capsys.readouterr().err


def test_a_score_by_hand_weighted_per_term_and_averaged_per_group():
    """Two point-light cases of one group, Gouraud only, ambient (weight 1) and diffuse
    (weight 2): ambient passes in one case of two (the group's mean: 0.5), diffuse in
    none (0). The score is (1 x 0.5 + 2 x 0) / 3 = 16.67, shown to one decimal: 16.7
    (unweighted it would be 25.0, the group's best case 33.3, whole points 17.0)."""
    import dataclasses

    from glshade.check import LIGHT_TYPES
    from glshade.grade import Rubric

    default = Rubric.load()
    a, b = [c for c, g in default.cases.items() if g == "hard" and LIGHT_TYPES[c] == "point"][:2]
    rubric = dataclasses.replace(
        default,
        terms={"ambient": 1, "diffuse": 2, "specular": 0},
        shadings={"flat": 0, "gouraud": 1, "phong": 0},
        lights={"point": 1, "sun": 0, "spot": 0},
    )
    cells = {
        (a, "gouraud", "ambient"): True,
        (b, "gouraud", "ambient"): False,
        (a, "gouraud", "diffuse"): False,
        (b, "gouraud", "diffuse"): False,
    }
    assert rubric.score(cells) == 16.7
    assert rubric.score({**cells, (b, "gouraud", "ambient"): True}) == 33.3  # (1 + 0) / 3
