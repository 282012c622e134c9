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


@pytest.fixture(scope="session")
def job_validator():
    """A jsonschema validator of one manifest job, from what ``glshade batch --schema``
    prints (its draft 2020-12 schema checked first)."""
    import jsonschema

    from glshade.batch.manifest import manifest_schema

    found = manifest_schema()
    jsonschema.Draft202012Validator.check_schema(found)
    return jsonschema.Draft202012Validator(found)


@pytest.fixture(autouse=True)
def _batch_jobs_meet_the_schema(request, monkeypatch):
    """In the batch tests, every job the manifest parser reads is one the JSON Schema of
    ``glshade batch --schema`` accepts too: the schema is never stricter than the parser
    (tests/test_batch_schema.py holds the other way, on a table of bad jobs). A job the
    schema refuses is parsed again after the test: the parser must refuse it as well."""
    if not request.module.__name__.rpartition(".")[2].startswith("test_batch"):
        yield
        return
    from glshade.batch import schema
    from glshade.batch.manifest import JobSpec, parse_job

    validator = request.getfixturevalue("job_validator")
    read = schema.read
    refused: list[tuple[dict, list[str]]] = []

    def read_and_validate(cls, value, path):
        if cls is JobSpec and path == "":
            errors = [e.message for e in validator.iter_errors(value)]
            if errors:
                refused.append((dict(value), errors))
        return read(cls, value, path)

    monkeypatch.setattr(schema, "read", read_and_validate)
    yield
    monkeypatch.undo()
    for job, errors in refused:
        try:
            parse_job(job, 0)
        except ValueError:
            continue  # refused by both
        pytest.fail(f"the parser reads a job the schema refuses: {job}: {errors}")


@pytest.fixture
def split_always(monkeypatch):
    """The error budget's split in every frame, as before its cost model chose where it
    pays (glshade.gl.renderer.SPLIT_ALWAYS in the cost tables every Renderer reads,
    the session's and the CLI's): for the tests of the split itself."""
    from glshade.gl.renderer import COSTS, SPLIT_ALWAYS

    for table in COSTS.values():
        for name, value in SPLIT_ALWAYS.items():
            monkeypatch.setitem(table, name, value)
