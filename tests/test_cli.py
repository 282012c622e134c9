"""The glshade command end to end, on the built-in scene (and the duck where present)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade.cli import main

NAMES = [
    f"{s}_{t}.png" for s in ("gouraud", "phong") for t in ("ambient", "diffuse", "specular", "all")
]


def test_demo_writes_the_eight_images_and_a_grid(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in NAMES:
        img = np.asarray(PILImage.open(tmp_path / name))
        assert img.shape == (512, 512, 3)
        assert name in out
    assert (tmp_path / "grid.png").is_file()
    assert out.count(" ms") == 9
    g = np.asarray(PILImage.open(tmp_path / "gouraud_specular.png")).astype(int)
    p = np.asarray(PILImage.open(tmp_path / "phong_specular.png")).astype(int)
    assert np.abs(g - p).max() > 50  # the coarse sphere's highlights differ visibly
    a = np.asarray(PILImage.open(tmp_path / "phong_all.png")).astype(int)
    parts = sum(
        np.asarray(PILImage.open(tmp_path / f"phong_{t}.png")).astype(int)
        for t in ("ambient", "diffuse", "specular")
    )
    lit = a.min(axis=2) < 250
    assert np.abs(np.minimum(parts, 255) - a)[lit].max() <= 2  # all = sum of terms, in 8 bits


def test_demo_on_the_seed_mat(tmp_path, capsys):
    mat = glshade.data.DUCK_MAT
    assert main(["demo", "--mat", str(mat), "--preset", "seed", "--out", str(tmp_path)]) == 0
    for name in NAMES:
        assert np.asarray(PILImage.open(tmp_path / name)).shape == (1200, 1200, 3)


def test_render_writes_png_and_arrays(tmp_path, capsys):
    png, depth = tmp_path / "r.png", tmp_path / "d.npy"
    code = main(
        [
            "render",
            "demo",
            "-o",
            str(png),
            "--shading",
            "gouraud",
            "--size",
            "40",
            "60",
            "--depth",
            str(depth),
            "--light",
            "0",
            "-5",
            "3",
            "1",
            "0.5",
            "0.5",
            "--attenuation",
            "quadratic",
            "--attenuation-coeffs",
            "1",
            "0",
            "0.01",
        ]
    )
    assert code == 0
    assert np.asarray(PILImage.open(png)).shape == (40, 60, 3)
    d = np.load(depth)
    assert d.shape == (40, 60) and d.max() > 0
    assert "gouraud" in capsys.readouterr().out


def test_render_a_mesh_file(tmp_path):
    import trimesh

    from glshade.demo import torus

    v, f = torus()
    trimesh.Trimesh(v, f, process=False).export(tmp_path / "t.stl")
    assert (
        main(
            [
                "render",
                str(tmp_path / "t.stl"),
                "-o",
                str(tmp_path / "t.png"),
                "--normals",
                "angle",
                "--ks",
                "0.2",
                "0.2",
                "0.2",
                "--size",
                "64",
                "64",
            ]
        )
        == 0
    )
    img = np.asarray(PILImage.open(tmp_path / "t.png"))
    assert (img.min(axis=2) < 250).mean() > 0.1


def test_bad_input_is_a_clear_error_and_writes_nothing(tmp_path, capsys):
    code = main(["render", "demo", "-o", str(tmp_path / "x.png"), "--ncoeff", "-2"])
    assert code == 2
    assert "ncoeff" in capsys.readouterr().err
    assert main(["render", str(tmp_path / "missing.obj"), "-o", str(tmp_path / "y.png")]) == 2
    assert "INPUT" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_shader_prints_the_specialised_glsl(capsys):
    assert (
        main(
            [
                "shader",
                "--shading",
                "gouraud",
                "--lights",
                "3",
                "--terms",
                "diffuse",
                "--stage",
                "vertex",
                "--per-vertex",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "#define NUM_LIGHTS 3" in out and "#define TERM_SPECULAR 0" in out
    assert "#define MATERIAL_PER_VERTEX 1" in out and "fragment shader" not in out


def test_console_script_runs(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "glshade.cli",
            "render",
            "-o",
            str(tmp_path / "c.png"),
            "--size",
            "32",
            "32",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "c.png").is_file()


@pytest.mark.parametrize("argv", [["render", "--shading", "toon"], ["demo", "--preset", "x"]])
def test_argparse_rejects_bad_choices(argv):
    with pytest.raises(SystemExit):
        main(argv)
