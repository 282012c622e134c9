"""The back-end registry (glshade.backends): "gl" and "reference" by name, every renderer
made through it, and moderngl loaded only when a GL renderer is made."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import glshade
from glshade import backends
from glshade.cli import main
from glshade.reference import ambiguous_pixels


def test_the_registry_names_both_back_ends():
    assert backends.names() == ("gl", "reference")
    with pytest.raises(ValueError, match="backend: expected one of gl, reference, got 'vulkan'"):
        backends.make_backend("vulkan")


def test_both_back_ends_render_the_same_image(renderer):
    scene = glshade.demo_scene(48, 64)
    cpu = backends.make_backend("reference")
    gl, ref = renderer.render(scene), cpu.render(scene)
    assert (gl.info["backend"], gl.info["platform"]) == ("gl", renderer.platform)
    assert ref.info["backend"] == "reference" and cpu.name == "reference"
    ambiguous = ambiguous_pixels(scene)
    assert not ((gl.mask != ref.mask) & ~ambiguous).any()
    both = gl.mask & ref.mask & ~ambiguous
    assert np.abs(gl.color - ref.color).max(axis=2)[both].max() <= 1e-4
    np.testing.assert_array_equal(cpu.render_uint8(scene), ref.to_uint8())
    assert cpu.limits() == {"max_samples": 1}
    limits = renderer.limits()
    assert limits["max_samples"] == renderer.max_samples and limits["platform"] == renderer.platform


def test_import_glshade_loads_no_moderngl():
    code = (
        "import sys, glshade\n"
        "assert 'moderngl' not in sys.modules, 'moderngl at import'\n"
        "image = glshade.render_reference(glshade.demo_scene(8, 8))\n"
        "assert 'moderngl' not in sys.modules, 'moderngl for the reference'\n"
        "glshade.render(glshade.demo_scene(8, 8))\n"
        "assert 'moderngl' in sys.modules and glshade.Renderer.name == 'gl'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_the_former_backend_argument_still_names_a_platform():
    with pytest.warns(DeprecationWarning, match="platform"):
        r = glshade.Renderer(backend="egl")
    assert r.platform == "egl"
    r.release()


def test_cli_renders_on_the_reference(tmp_path, capsys):
    out = tmp_path / "r.png"
    assert (
        main(["render", "demo", "--size", "24", "32", "--backend", "reference", "-o", str(out)])
        == 0
    )
    assert "(reference)" in capsys.readouterr().out
    assert out.stat().st_size > 0
    with pytest.raises(SystemExit) as exit_info:
        main(["render", "demo", "--backend", "egl", "-o", str(out)])
    assert exit_info.value.code == 2
    assert "'egl' is a platform: use --platform egl" in capsys.readouterr().err
