"""Shared fixtures: one EGL Renderer for the session, GL error state checked around
each test that uses it (as moderngl's own tests do), and the seed data the repository ships
(``glshade/data/hw3.mat``, the reference renders in ``tests/data/reference/``)."""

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


DATA = REPO / "tests" / "data"  # the seed's reference renders, with their licence


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    """The seed's reference renders: seed-duck/ (JPEG) and seed-duck-exact/ (16-bit PNG)."""
    return DATA / "reference"


@pytest.fixture(scope="session")
def duck() -> glshade.Scene:
    return glshade.data.duck()


@pytest.fixture(scope="session")
def _session_renderer():
    # No skip: a missing EGL is a failure (GLSHADE_PLATFORM may choose another platform).
    renderer = glshade.Renderer(platform=os.environ.get("GLSHADE_PLATFORM") or "egl")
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
