"""EGL and OSMesa give the same float image (each in its own process, and together)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import glshade

SCRIPT = """
import sys, numpy as np, glshade
r = glshade.Renderer(platform=sys.argv[1])
scene = glshade.demo_scene(96, 128)
out = [r.render(scene, shading=s).color for s in ("flat", "gouraud", "phong")]
np.save(sys.argv[2], np.stack(out))
print(r.ctx.info["GL_RENDERER"])
"""


def test_egl_and_osmesa_agree_in_separate_processes(tmp_path):
    images = {}
    for backend in ("egl", "osmesa"):
        path = tmp_path / f"{backend}.npy"
        r = subprocess.run(
            [sys.executable, "-c", SCRIPT, backend, str(path)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 0, r.stderr
        images[backend] = np.load(path)
    assert np.abs(images["egl"] - images["osmesa"]).max() <= 1e-6


def test_egl_and_osmesa_agree_in_one_process():
    scene = glshade.demo_scene(64, 64)
    with glshade.Renderer(platform="osmesa") as osmesa:
        assert osmesa.platform == "osmesa"
        egl = glshade.Renderer(platform="egl")
        try:
            for shading in ("gouraud", "phong"):
                a, b = egl.render(scene, shading=shading), osmesa.render(scene, shading=shading)
                assert np.abs(a.color - b.color).max() <= 1e-6
                np.testing.assert_array_equal(a.mask, b.mask)
        finally:
            egl.release()


def test_platform_choice_is_validated(monkeypatch):
    with pytest.raises(ValueError, match="platform"):
        glshade.Renderer(platform="vulkan")
    monkeypatch.setenv("GLSHADE_EGL_DEVICE", "two")
    with pytest.raises(ValueError, match="GLSHADE_EGL_DEVICE"):
        glshade.Renderer(platform="egl")


def test_missing_osmesa_says_what_to_install(monkeypatch):
    monkeypatch.setenv("GLSHADE_OSMESA_LIBRARY", "libOSMesa-not-here.so")
    with pytest.raises(glshade.GLContextError, match="apt-get install libosmesa6"):
        glshade.Renderer(platform="osmesa")


def test_auto_falls_back_to_osmesa_and_names_both_when_neither_works(monkeypatch):
    from glshade.gl import context

    def no_egl(device_index):
        raise context.GLContextError(f"no EGL context. {context.EGL_HELP}")

    monkeypatch.setattr(context, "_create_egl", no_egl)
    with glshade.Renderer(platform="auto") as r:
        assert r.platform == "osmesa"
    monkeypatch.setenv("GLSHADE_OSMESA_LIBRARY", "libOSMesa-not-here.so")
    with pytest.raises(glshade.GLContextError) as err:
        glshade.Renderer(platform="auto")
    assert "libegl1" in str(err.value) and "libosmesa6" in str(err.value)
