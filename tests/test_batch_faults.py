"""The core cases of scripts/fault_injection.py, against a live `glshade batch`: each
must lose nothing (every frame on disk and recorded, or recorded failed with a reason;
the exit status agreeing)."""

from __future__ import annotations

import importlib.util
import sys

import pytest

from .conftest import REPO

_spec = importlib.util.spec_from_file_location(
    "fault_injection", REPO / "scripts" / "fault_injection.py"
)
assert _spec is not None and _spec.loader is not None
faults = importlib.util.module_from_spec(_spec)
sys.modules["fault_injection"] = faults  # dataclasses look their module up there
_spec.loader.exec_module(faults)


@pytest.mark.parametrize(
    "case",
    [
        "worker_sigkill",
        "worker_hung",
        "batch_sigkill",
        "concurrent",
        "bad_meshes",
        "duplicate_outputs",
        "huge_job",
        "strict_keys",
        "bad_manifest",
        "no_gl_context",
        "sigterm",
        "sigterm_stopped_worker",
        "two_manifests",
        "manifest_edited",
        "torn_outputs",
        "bad_journal_bytes",
        "outputs_outside",
        "stale_temporaries",
        "tracker_stopped",
    ],
)
def test_nothing_lost(case):
    row = faults.run_case(case, views=400)  # enough to be killed mid-run
    assert not row.lost, row
