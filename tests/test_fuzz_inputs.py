"""scripts/fuzz_inputs.py: a seeded slice of the loaders' mutation fuzzer, and the
fuzzer's own judgement (what is a clear error, what is a read outside the folder)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))

import fuzz_inputs  # noqa: E402

import glshade.compose  # noqa: E402
from glshade.loaders import LoadError  # noqa: E402


def test_a_seeded_slice_of_every_format_ends_in_a_result_or_a_clear_error():
    # 6 cases of each of the 11 formats in one worker: about 10 s on two shared cores
    tally = fuzz_inputs.fuzz(list(fuzz_inputs.FORMATS), cases=6, seed=0, timeout=30, jobs=1)
    assert set(tally) == set(fuzz_inputs.FORMATS)
    for fmt, counts in tally.items():
        assert sum(counts.values()) == 6, fmt
        findings = {k: v for k, v in counts.items() if k not in ("ok", "clear")}
        assert not findings, (fmt, findings)
    outcomes = set().union(*tally.values())
    assert outcomes == {"ok", "clear"}  # the mutations both break files and leave some whole


def test_cases_are_reproducible_from_their_seed():
    assets = fuzz_inputs.seed_assets()
    data = assets["obj"][0]["model.obj"]
    one = fuzz_inputs.mutate(data, fuzz_inputs.case_rng(0, "obj", 17))
    assert one == fuzz_inputs.mutate(data, fuzz_inputs.case_rng(0, "obj", 17))
    assert one != fuzz_inputs.mutate(data, fuzz_inputs.case_rng(0, "obj", 18))


@pytest.fixture
def case_root(tmp_path):
    (tmp_path / fuzz_inputs.BAIT).write_bytes(b"bait")
    root = tmp_path / "w0"
    root.mkdir()
    sys.addaudithook(fuzz_inputs._audit)  # logs only while a case runs
    return root


def judged(monkeypatch, case_root, load) -> dict:
    monkeypatch.setattr(glshade.compose, "load_scene", load)
    assets = {"obj": ({"model.obj": b"v 0 0 0\n"}, "model.obj", "model.obj")}
    return fuzz_inputs.run_case(assets, case_root, 0, "obj", 0)


def test_a_read_outside_the_case_folder_is_a_finding(monkeypatch, case_root):
    def peek(path):
        (Path(path).parent.parent.parent / fuzz_inputs.BAIT).read_bytes()
        raise LoadError("refused after reading")

    result = judged(monkeypatch, case_root, peek)
    assert result["outcome"] == "outside" and result["detail"].endswith(fuzz_inputs.BAIT)


def test_only_glshade_errors_raised_by_glshade_are_clear(monkeypatch, case_root):
    def key_error(path):
        raise KeyError("accessors")

    def numpy_error(path):
        import numpy as np

        np.zeros(3).reshape(2, 2)

    def glshade_error(path):
        raise LoadError("model.obj: not a mesh")

    assert judged(monkeypatch, case_root, key_error)["outcome"] == "uncaught"
    numpy_result = judged(monkeypatch, case_root, numpy_error)
    assert numpy_result["outcome"] == "uncaught" and "ValueError" in numpy_result["detail"]
    assert judged(monkeypatch, case_root, glshade_error) == {
        "outcome": "clear",
        "detail": "LoadError: model.obj: not a mesh",
    }
    assert not list(case_root.iterdir())  # each case's folder is removed
