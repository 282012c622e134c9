"""Shared fixtures: one EGL Renderer for the session, GL error state checked around
each test that uses it (as moderngl's own tests do), and the seed data from ../shared."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import glshade

REPO = Path(__file__).resolve().parent.parent

try:  # the test extra has hypothesis; CI also runs some tests against the bare wheel
    from hypothesis import Phase, settings
except ImportError:
    pass
else:
    # scripts/mutants.py runs the tests with --hypothesis-profile=mutants: a failing
    # example is enough to kill a mutant, so no time is spent shrinking it
    settings.register_profile("mutants", phases=[Phase.explicit, Phase.reuse, Phase.generate])


def shared_dir() -> Path | None:
    """../shared beside the checkout (or GLSHADE_SHARED); None when absent."""
    env = os.environ.get("GLSHADE_SHARED")
    path = Path(env) if env else REPO.parent / "shared"
    return path if (path / "data" / "hw3.mat").is_file() else None


@pytest.fixture(scope="session")
def shared() -> Path:
    path = shared_dir()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("../shared/data/hw3.mat is missing: CI must have the shared data")
        pytest.skip("../shared with the seed data is not present on this machine")
    return path


@pytest.fixture(scope="session")
def duck(shared: Path) -> glshade.Scene:
    return glshade.load_mat(shared / "data" / "hw3.mat")


@pytest.fixture(scope="session")
def _session_renderer():
    # No skip: a missing EGL is a failure (GLSHADE_BACKEND may choose another backend).
    renderer = glshade.Renderer(backend=os.environ.get("GLSHADE_BACKEND") or "egl")
    yield renderer
    renderer.release()


@pytest.fixture
def renderer(_session_renderer):
    ctx = _session_renderer.ctx
    _session_renderer.make_current()
    assert ctx.error == "GL_NO_ERROR", "a GL error was left by an earlier test"
    yield _session_renderer
    _session_renderer.make_current()
    assert ctx.error == "GL_NO_ERROR", "this test left a GL error behind"
