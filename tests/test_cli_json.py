"""--json on render, parity, doctor and check: one JSON object on stdout and nothing else,
its keys as the usage page lists them, errors as JSON too (glshade.cli.emit)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from glshade import check
from glshade.cli import build_parser, main, to_json
from glshade.compare import Comparison
from glshade.glsl import shader_dir
from glshade.mistakes import MISTAKES

JSON_COMMANDS = ("render", "parity", "doctor", "check")


def one_object(stdout: str) -> dict:
    """stdout is one line holding one JSON object (strict: no NaN or Infinity)."""
    assert stdout.endswith("\n") and stdout.count("\n") == 1, stdout
    found = json.loads(stdout, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))
    assert isinstance(found, dict)
    return found


def glshade_cmd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "glshade", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_four_commands_take_json_and_the_others_do_not():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    takes = {
        name
        for name, parser in sub.choices.items()  # type: ignore[union-attr]
        if any("--json" in a.option_strings and a.nargs == 0 for a in parser._actions)
    }
    assert takes == set(JSON_COMMANDS)  # grade's --json FILE writes a file: another thing


def test_render_json(tmp_path, capsys):
    out, depth = tmp_path / "r.png", tmp_path / "d.npy"
    status = main(["render", "--json", "-o", str(out), "--size", "24", "40", "--depth", str(depth)])
    found = one_object(capsys.readouterr().out)
    assert status == found["status"] == 0 and found["command"] == "render"
    assert found["output"] == str(out) and out.exists()
    assert found["arrays"] == {"depth": str(depth)}
    saved = np.load(depth)
    assert (found["width"], found["height"]) == (40, 24) == saved.shape[::-1]
    assert found["covered"] == int((saved > 0).sum()) > 0
    assert found["shading"] == "phong" and found["terms"] == ["ambient", "diffuse", "specular"]
    assert found["backend"] == "gl" and found["split"] is None and found["milliseconds"] > 0


def test_render_json_with_a_budget_reports_its_split(tmp_path, capsys, split_always):
    main(["render", "--json", "-o", str(tmp_path / "r.png"), "--size", "24", "24"])
    plain = one_object(capsys.readouterr().out)
    argv = ["render", "--json", "-o", str(tmp_path / "r.png"), "--size", "24", "24"]
    assert main([*argv, "--max-error", "0.004"]) == 0
    split = one_object(capsys.readouterr().out)["split"]
    assert plain["split"] is None and split["triangles_phong"] + split["triangles_gouraud"] > 0


@pytest.mark.parametrize(
    ("argv", "status", "kind", "says"),
    [
        (["-o", "x.txt"], 2, "input", "--out: glshade render writes a PNG"),
        (["-o", "/proc/r.png"], 1, "output", "/proc/r.png"),
        (["--platform", "osmesa", "-o", "{tmp}/r.png"], None, None, None),
    ],
    ids=["bad-input", "unwritable", "another-platform"],
)
def test_render_json_errors_are_json_too(tmp_path, capsys, argv, status, kind, says):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    got = main(["render", "--json", "--size", "8", "8", *argv])
    captured = capsys.readouterr()
    found = one_object(captured.out)
    assert found["status"] == got
    if status is None:  # not an error: the control case
        assert got == 0 and "error" not in found and captured.err == ""
        return
    assert got == status and set(found) == {"command", "status", "error"}
    assert found["error"]["kind"] == kind and says in found["error"]["message"]
    assert says in captured.err  # and said on stderr as without --json


def test_a_failed_context_is_json_with_the_doctors_hint(tmp_path):
    env = dict(os.environ, GLSHADE_OSMESA_LIBRARY="/nonexistent/libOSMesa.so")
    argv = [sys.executable, "-m", "glshade", "render", "--json", "--platform", "osmesa"]
    r = subprocess.run(
        [*argv, "-o", str(tmp_path / "x.png")], capture_output=True, text=True, env=env
    )
    found = one_object(r.stdout)
    assert r.returncode == found["status"] == 1 and found["error"]["kind"] == "context"
    assert "apt-get install libosmesa6" in found["error"]["message"]
    assert "glshade doctor" in found["error"]["hint"] and "Traceback" not in r.stderr


def test_parity_json_holds_the_comparison(tmp_path, capsys):
    assert main(["parity", "--json", "-o", str(tmp_path / "p.png"), "--size", "32", "32"]) == 0
    found = one_object(capsys.readouterr().out)
    comparison = found["comparison"]
    assert set(comparison) == {f.name for f in dataclasses.fields(Comparison)}
    assert comparison["covered"] > 0 and comparison["max_abs"] <= comparison["tol"]
    assert found["heatmap"] == str(tmp_path / "p.png") and (tmp_path / "p.png").exists()
    assert found["gpu_milliseconds"] > 0 and found["cpu_milliseconds"] > 0


def test_doctor_json_agrees_with_its_text():
    r = glshade_cmd("doctor", "--json")
    found = one_object(r.stdout)
    assert r.returncode == found["status"] == 0
    text = glshade_cmd("doctor").stdout
    assert text.rstrip().endswith(f"{found['working']} working context(s)")
    devices = found["egl"]["devices"]
    assert devices and devices[0]["working"] and devices[0]["index"] == 0
    assert devices[0]["renderer"] in text and found["osmesa"]["working"] is True
    assert devices[0]["test_render_covered"] > 0 and devices[0]["max_size"] >= 1024


def test_check_json_passing_failing_and_missing(tmp_path):
    r = glshade_cmd("check", "--json", str(shader_dir() / "lighting.glsl"))
    found = one_object(r.stdout)
    assert r.returncode == found["status"] == 0 and found["passed"] is True
    assert found["outcome"] == "done" and found["mistake"] is None
    assert len(found["cases"]) == 3 * len(check.CASES)  # flat, Gouraud and Phong
    assert all(case["passed"] for case in found["cases"])
    assert {"point", "sun", "spot"} == set(found["light_types"])

    mistake = next(m for m in MISTAKES if m.edits)
    student = tmp_path / "student.glsl"
    student.write_text(mistake.glsl())
    r = glshade_cmd("check", "--json", str(student))
    found = one_object(r.stdout)
    assert r.returncode == found["status"] == 1 and found["passed"] is False
    assert found["mistake"]["name"] == mistake.name
    assert sum(not case["passed"] for case in found["cases"]) > 0

    r = glshade_cmd("check", "--json", str(tmp_path / "absent.glsl"))
    found = one_object(r.stdout)
    assert r.returncode == found["status"] == 2 and found["error"]["kind"] == "input"


def test_to_json_gives_strict_json():
    value = {
        "inf": math.inf,
        "nan": float("nan"),
        "terms": frozenset({"specular", "ambient"}),
        "n": np.int64(3),
        "x": np.float32(0.5),
        "pair": (1, 2),
    }
    plain = to_json(value)
    assert plain == {
        "inf": "inf",
        "nan": "nan",
        "terms": ["ambient", "specular"],
        "n": 3,
        "x": 0.5,
        "pair": [1, 2],
    }
    assert type(plain["n"]) is int and json.loads(json.dumps(plain, allow_nan=False)) == plain
