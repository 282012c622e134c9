"""`glshade batch --engine ray`: the same manifest on Ray actors, one Renderer each,
tested against a local Ray instance; the frames equal those of worker processes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

from glshade.batch import run_batch

from . import test_batch_random
from .helpers import wait_for_done_frames

folder = test_batch_random.folder  # a fixture: the meshes and backgrounds of a dataset


def test_ray_actors_render_what_processes_render(tmp_path):
    def manifest(out):
        jobs = [
            {
                "id": "orbit",
                "scene": "demo",
                "size": [32, 40],
                "cameras": {"orbit": {"views": 40}},
                "output": str(out / "{view:02d}"),
                "formats": ["png", "depth"],
            },
            {"id": "broken", "mesh": str(tmp_path / "missing.obj"), "output": str(out / "b")},
        ]
        path = tmp_path / f"{out.name}.jsonl"
        path.write_text("\n".join(json.dumps(j) for j in jobs) + "\n")
        return path

    ray_out, proc_out = tmp_path / "ray", tmp_path / "proc"
    s = run_batch(manifest(ray_out), workers=2, engine="ray", progress=False)
    assert (s.done, s.failed_frames, s.failed_jobs) == (40, 1, {"broken"})
    run_batch(manifest(proc_out), workers=2, progress=False)
    for k in range(40):
        a = np.asarray(PILImage.open(ray_out / f"{k:02d}.png"))
        b = np.asarray(PILImage.open(proc_out / f"{k:02d}.png"))
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(
            np.load(ray_out / f"{k:02d}.depth.npy"), np.load(proc_out / f"{k:02d}.depth.npy")
        )
    records = (tmp_path / "ray.jsonl.results.jsonl").read_text()
    assert '"status": "failed"' in records and "no such mesh file" in records
    # two actors render at most twice the rate of the fastest frame (it said 75709 fps)
    fastest = min(json.loads(x).get("render_ms", 1e9) for x in records.splitlines())
    assert 0 < s.steady_fps <= 2 * 1e3 / fastest


def test_an_actor_that_cannot_render_fails_its_frames_with_the_reason(tmp_path, monkeypatch):
    monkeypatch.setenv("GLSHADE_EGL_DEVICE", "97")  # no such device: the actor's Renderer fails
    path = tmp_path / "j.jsonl"
    job = {
        "id": "orbit",
        "scene": "demo",
        "size": [16, 16],
        "cameras": {"orbit": {"views": 3}},
        "output": str(tmp_path / "o" / "{view}"),
    }
    more = [dict(job, id=f"more{k}", output=str(tmp_path / f"m{k}" / "{view}")) for k in range(4)]
    path.write_text("".join(json.dumps(j) + "\n" for j in [job, *more]))
    s = run_batch(path, workers=1, engine="ray", platform="egl", retries=1, progress=False)
    # retries + 1 actors died before rendering anything: no actor can render here, so
    # every frame left fails at once, not each chunk after its own retries
    assert (s.done, s.failed_frames, s.exit_status) == (0, 15, 1) and s.workers_died == 2
    records = [
        json.loads(x) for x in (tmp_path / "j.jsonl.results.jsonl").read_text().split("\n") if x
    ]
    failed = [r for r in records if r["status"] == "failed"]
    assert sum(len(r["views"]) for r in failed) == 15
    assert all(r["error"].startswith("GL context: died: ") for r in failed)
    assert "GLContextError" in failed[0]["error"] and "device index 97" in failed[0]["error"]


def test_sigterm_stops_a_ray_run_cleanly(tmp_path):
    import signal
    import subprocess
    import sys

    out = tmp_path / "o"
    job = {
        "id": "long",
        "scene": "demo",
        "size": [128, 128],
        "cameras": {"orbit": {"views": 3000}},
        "output": str(out / "{view:05d}"),
        "formats": ["png", "npy"],
    }
    path = tmp_path / "j.jsonl"
    path.write_text(json.dumps(job) + "\n")
    command = [sys.executable, "-m", "glshade.cli", "batch", str(path), "--workers", "2"]
    p = subprocess.Popen(
        [*command, "--engine", "ray"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    # 20 frames recorded done (the journal is the batch's own event), then the signal
    wait_for_done_frames(path.with_name("j.jsonl.results.jsonl"), 20, p)
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate()
    assert p.returncode == 130, stderr
    names = [q.name for q in out.iterdir()]
    assert 20 <= len(names) < 6000 and not [n for n in names if n.startswith(".")]
    for q in out.glob("*.npy"):
        assert np.load(q).shape == (128, 128, 3)  # every file that exists is whole
    summary = json.loads(path.with_name("j.jsonl.results.jsonl").read_text().split("\n")[-2])
    assert summary["interrupted"] is True


def test_ray_draws_the_randomised_dataset_the_processes_draw(folder):
    """One seed, one dataset: Ray actors and worker processes write the same bytes."""
    copy_of, snapshot = test_batch_random.copy_of, test_batch_random.snapshot
    by_ray, by_processes = copy_of(folder, "ray"), copy_of(folder, "processes")
    assert run_batch(by_ray / "j.jsonl", workers=2, engine="ray", progress=False).exit_status == 0
    assert run_batch(by_processes / "j.jsonl", workers=2, progress=False).exit_status == 0
    assert snapshot(by_ray) == snapshot(by_processes)


def test_a_hung_actor_is_killed_after_the_frame_timeout(tmp_path, monkeypatch):
    # Ray actors had no frame timeout: a stopped (SIGSTOP) or deadlocked actor held its
    # chunk for ever. Now a chunk gets the timeout a frame; past it the actor is killed
    # and its chunk goes to a fresh one
    import os
    import signal
    import threading

    import glshade.batch.run as batch_run

    monkeypatch.setattr(batch_run, "CHUNK", 4)  # a chunk's bound: 5 s a frame of 4
    out = tmp_path / "o"
    job = {"id": "orbit", "scene": "demo", "size": [16, 16],
           "cameras": {"orbit": {"views": 40}}, "output": str(out / "{view:02d}")}  # fmt: skip
    path = tmp_path / "j.jsonl"
    path.write_text(json.dumps(job) + "\n")
    summaries = []

    def run() -> None:
        summaries.append(run_batch(path, workers=2, engine="ray", frame_timeout=5, progress=False))

    thread = threading.Thread(target=run)
    thread.start()

    class Running:  # what wait_for_done_frames polls: the thread, as a process
        returncode = None

        def poll(self):
            return None if thread.is_alive() else 0

    wait_for_done_frames(tmp_path / "j.jsonl.results.jsonl", 4, Running())
    actors = []  # this test's actors only: the machine may run other Ray instances
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            named = Path(f"/proc/{pid}/cmdline").read_bytes().startswith(b"ray::_RayRenderer")
        except OSError:
            continue
        if named and os.getpid() in ancestors(int(pid)):
            actors.append(int(pid))
    assert actors, "no actor process found"
    os.kill(actors[0], signal.SIGSTOP)
    thread.join(180)  # a hang guard, far past the bound (5 s a frame, 4 frames a chunk)
    if thread.is_alive():  # let the run end, then fail
        os.kill(actors[0], signal.SIGKILL)
        thread.join()
        raise AssertionError("the stopped actor held the run past 180 s")
    (summary,) = summaries
    assert (summary.done, summary.failed_frames, summary.exit_status) == (40, 0, 0)
    records = [
        json.loads(x) for x in path.with_name("j.jsonl.results.jsonl").read_text().split("\n") if x
    ]
    hung = [r for r in records if r["status"] == "worker died"]
    assert hung and all(r["reason"] == "hung: no result in 5 s a frame, killed" for r in hung)
    assert len({r["view"] for r in records if r["status"] == "done"}) == 40
    for k in range(40):
        assert PILImage.open(out / f"{k:02d}.png").size == (16, 16)


def ancestors(pid: int) -> list[int]:
    """The process's parent, its parent's parent, and so on (from /proc)."""
    out = []
    while pid > 1:
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            break
        out.append(pid)
    return out
