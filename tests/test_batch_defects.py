"""Issue 27's small defects of `glshade batch`, each held by a test: the steady frame rate
under Ray, the dry run of a BOP job, the results file's name in the docs, the manifest's
keys in one table (with both meanings of ``K``), and ``glshade batch --help``."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from glshade.batch import parse_job
from glshade.batch.manifest import JobSpec, ViewSpec
from glshade.batch.run import dry_run, results_file
from glshade.batch.tally import Progress, Summary, Tally

ROOT = Path(__file__).resolve().parents[1]


def _tally() -> tuple[Tally, Summary]:
    job = parse_job({"id": "d", "scene": "demo", "cameras": {"orbit": {"views": 64}}}, 0)
    summary = Summary(frames=64)
    return Tally([job], summary, lambda record: None, Progress(64, False)), summary


def _clock(monkeypatch) -> list[float]:
    now = [0.0]
    monkeypatch.setattr("glshade.batch.tally.time.perf_counter", lambda: now[0])
    return now


def test_a_ray_chunk_is_timed_from_its_start_not_by_its_arrival(monkeypatch):
    now = _clock(monkeypatch)
    tally, summary = _tally()
    done = [("done", 0, 0, v, [], 0.05) for v in range(64)]
    now[0] = 100.0
    tally.messages(done[:32], 2.0)  # the first chunk: 32 frames in 2 s, arriving at once
    now[0] = 102.0
    tally.messages(done[32:], 2.0)
    # 64 frames from 98 s (the first chunk's start) to 102 s: 16 frames/s (it said 2e7)
    assert summary.steady_fps == pytest.approx(64 / 4.0)


def test_a_lone_delivery_has_no_steady_rate_and_a_process_skips_its_first_frame(monkeypatch):
    now = _clock(monkeypatch)
    tally, summary = _tally()
    for v, t in enumerate([10.0, 11.0, 12.0]):
        now[0] = t
        tally.message(("done", 0, 0, v, [], 0.1))
        if v == 0:
            assert summary.steady_fps != summary.steady_fps  # NaN: one frame, no interval
    assert summary.steady_fps == pytest.approx(1.0)  # 2 frames after the first, in 2 s


def test_dry_run_of_a_bop_job_lists_its_mask_folders(tmp_path, capsys):
    manifest = tmp_path / "j.jsonl"
    job = {"id": "b", "scene": "demo", "layout": "bop", "size": [8, 8], "output": "ds"}
    manifest.write_text(json.dumps(job) + "\n")
    assert dry_run(manifest) == 0
    line = capsys.readouterr().out.splitlines()[0].split("\t")
    scene = tmp_path / "ds" / "000000"
    assert line[:2] == ["b", "0"]
    assert line[2:] == [
        str(scene / "depth" / "000000.png"),
        str(scene / "rgb" / "000000.png"),
        str(scene / "mask" / "000000_*.png"),
        str(scene / "mask_visib" / "000000_*.png"),
    ]


def test_the_docs_name_the_results_file_the_batch_writes():
    name = results_file(Path("jobs.jsonl"), (0, 1), None).name
    shard = results_file(Path("jobs.jsonl"), (1, 4), None).name
    text = (ROOT / "docs" / "batch.md").read_text() + (ROOT / "README.md").read_text()
    assert f"`{name}`" in text
    assert f"`{shard.replace('1-of-4', 'i-of-n')}`" in text
    assert "JOBS.results.jsonl" not in text


def _key_table() -> list[tuple[str, str]]:
    """(first cell, row) of each row of the docs' table of manifest keys."""
    text = (ROOT / "docs" / "batch.md").read_text()
    table = text.split("### The manifest's keys", 1)[1].split("\n\n", 2)[2].split("\n\n")[0]
    return [(r.split("|")[1].strip(), r) for r in table.splitlines() if r.startswith("| ")][1:]


def test_every_key_of_a_job_and_a_view_is_in_the_one_table():
    rows = _key_table()
    job_keys = {
        k for cell, _ in rows if not cell.startswith("view:") for k in re.findall(r"`(\w+)`", cell)
    }
    view_keys = {
        k for cell, _ in rows if cell.startswith("view:") for k in re.findall(r"`(\w+)`", cell)
    }
    assert job_keys == {f.name for f in dataclasses.fields(JobSpec)}
    assert view_keys == {f.name for f in dataclasses.fields(ViewSpec)}
    k_rows = [row for cell, row in rows if "`K`" in cell]
    assert len(k_rows) == 2  # the look-at's target and OpenCV's matrix, each said
    assert "point looked at" in k_rows[0] and "intrinsic matrix" in k_rows[1]


def test_batch_help_describes_the_manifest():
    out = subprocess.run(
        [sys.executable, "-m", "glshade.cli", "batch", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout
    assert "JSON Lines" in out and "[[job]]" in out
    flat = " ".join(out.split())
    for f in dataclasses.fields(JobSpec):
        assert re.search(rf"\b{f.name}\b", flat), f.name
    assert "K is the point looked at" in flat and "K is the 3 x 3 intrinsic matrix" in flat
