"""Fault injection against a live `glshade batch`: one row per fault.

Each case runs the command line as a user would (small frames of the built-in scene),
injects its fault, and counts: the frames expected, the frames on disk that decode, the
frames the journal records as done and as failed, the exit status; "nothing lost" is
yes when every expected frame is on disk and recorded done or recorded failed with a
reason, the exit status agrees with the records, and nothing was truncated. Cases that
mount a small tmpfs (disk full, read-only output) need root; elsewhere they say so.

    python scripts/fault_injection.py [--only NAME ...] [--views 300]

tests/test_batch_faults.py runs the core cases in CI.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

SIZE = [48, 48]


@dataclass
class Row:
    fault: str
    expected: int
    on_disk: int
    done: int
    failed: int
    status: int | str
    lost: bool
    note: str = ""


def batch(*args: Any, env: dict[str, str] | None = None) -> subprocess.Popen[str]:
    """`glshade batch ARGS` in a new process (its own session, so a signal reaches it
    alone)."""
    return subprocess.Popen(
        [sys.executable, "-m", "glshade.cli", "batch", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=None if env is None else {**os.environ, **env},
        start_new_session=True,
    )


def finish(p: subprocess.Popen[str], timeout: float = 300) -> tuple[int, str, str]:
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


def orbit_job(folder: Path, views: int, **extra: Any) -> dict[str, Any]:
    job = {
        "id": "orbit",
        "scene": "demo",
        "size": SIZE,
        "cameras": {"orbit": {"views": views}},
        "output": str(folder / "out" / "{view:05d}"),
    }
    job.update(extra)
    return job


def write_manifest(folder: Path, jobs: list[Any], name: str = "jobs.jsonl") -> Path:
    path = folder / name
    path.write_text("".join((j if isinstance(j, str) else json.dumps(j)) + "\n" for j in jobs))
    return path


def journal(path: Path) -> tuple[list[dict[str, Any]], int]:
    """(records, lines that are not JSON)."""
    records, bad = [], 0
    if path.exists():
        for line in path.read_bytes().splitlines():
            try:
                records.append(json.loads(line))
            except ValueError:  # UnicodeDecodeError included: a bad byte is a bad line
                bad += 1
    return records, bad


def decodes(path: Path) -> bool:
    from PIL import Image

    try:
        with Image.open(path) as im:
            im.load()
        return True
    except Exception:
        return False


def count(folder: Path, manifest: Path, expected: int) -> tuple[int, int, int, int]:
    """(frames on disk that decode, distinct frames recorded done, frames recorded
    failed, journal lines that are not JSON)."""
    on_disk = sum(decodes(p) for p in (folder / "out").glob("[!.]*.png"))
    records, bad = journal(Path(f"{manifest}.results.jsonl"))
    done = {
        (r["id"], r["view"])
        for r in records
        if r.get("status") == "done" and isinstance(r.get("id"), str)  # not ["demo"]
    }
    failed = sum(len(r.get("views", [0])) for r in records if r.get("status") == "failed")
    return on_disk, len(done), failed, bad


def wait_for(manifest: Path, n: int, p: subprocess.Popen[str], guard: float = 600) -> None:
    """Until the batch's journal records ``n`` frames done (the event the batch writes once
    a frame's outputs are whole), however long the machine takes; a batch that exits
    first, or a hang past ``guard`` seconds, ends the wait with nothing asserted about
    the time (it used to give up after 120 s and go on with fewer frames)."""
    t0 = time.monotonic()
    while p.poll() is None and time.monotonic() - t0 < guard:
        records, _ = journal(Path(f"{manifest}.results.jsonl"))
        if sum(r.get("status") == "done" for r in records) >= n:
            return
        time.sleep(0.05)


def workers_of(pid: int) -> list[int]:
    """The worker processes of a batch (its spawned children)."""
    try:
        kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []
    out = []
    for k in kids:
        try:
            if b"spawn_main" in Path(f"/proc/{k}/cmdline").read_bytes():
                out.append(int(k))
        except OSError:
            pass
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(") ")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


def complete(name: str, folder: Path, manifest: Path, views: int, rc: int, note: str = "") -> Row:
    on_disk, done, failed, bad = count(folder, manifest, views)
    lost = not (rc == 0 and on_disk == done == views and failed == 0 and bad == 0)
    return Row(name, views, on_disk, done, failed, rc, lost, note)


# -- the cases ---------------------------------------------------------------------------


def case_worker_sigkill(folder: Path, views: int) -> Row:
    """kill -9 one worker mid-run: its frames are rendered again by a fresh worker."""
    manifest = write_manifest(folder, [orbit_job(folder, views)])
    p = batch(manifest, "--workers", 2)
    wait_for(manifest, views // 10, p)
    victims = workers_of(p.pid)
    if victims:
        os.kill(victims[0], signal.SIGKILL)
    rc, out, err = finish(p)
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    deaths = [r for r in records if r.get("status") == "worker died"]
    note = f"{len(deaths)} death(s) recorded: {deaths[0]['reason'] if deaths else '-'}"
    stray = [q.name for q in (folder / "out").iterdir() if q.name.startswith(".")]
    row = complete("worker SIGKILL", folder, manifest, views, rc, f"{note}; {len(stray)} stray")
    row.lost = row.lost or not deaths or bool(stray)
    return row


def case_worker_hung(folder: Path, views: int) -> Row:
    """SIGSTOP one worker mid-run (a hang: alive, silent): after --frame-timeout the
    supervisor kills it and a fresh worker renders its frames."""
    manifest = write_manifest(folder, [orbit_job(folder, views)])
    p = batch(manifest, "--workers", 2, "--frame-timeout", 3)
    wait_for(manifest, views // 10, p)
    victims = workers_of(p.pid)
    if victims:
        os.kill(victims[0], signal.SIGSTOP)
    try:
        rc, out, err = finish(p, timeout=120)
    except subprocess.TimeoutExpired:  # the hang was not detected
        os.killpg(p.pid, signal.SIGKILL)
        rc, out, err = finish(p)
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    hung = [r for r in records if r.get("status") == "worker died" and "hung" in r["reason"]]
    note = f"{len(hung)} hung worker(s) killed: {hung[0]['reason'] if hung else '-'}"
    stray = [q.name for q in (folder / "out").iterdir() if q.name.startswith(".")]
    row = complete(
        "worker hung (SIGSTOP)", folder, manifest, views, rc, f"{note}; {len(stray)} stray"
    )
    row.lost = row.lost or not hung or bool(stray)
    return row


def case_batch_sigkill(folder: Path, views: int) -> Row:
    """kill -9 the batch: its workers go with it; --resume renders the rest."""
    manifest = write_manifest(folder, [orbit_job(folder, views)])
    p = batch(manifest, "--workers", 2)
    wait_for(manifest, views // 10, p)
    victims = workers_of(p.pid)
    os.kill(p.pid, signal.SIGKILL)
    finish(p)
    deadline = time.time() + 10
    while time.time() < deadline and any(alive(w) for w in victims):
        time.sleep(0.05)
    orphans = sum(alive(w) for w in victims)
    rc, _, _ = finish(batch(manifest, "--workers", 2, "--resume"))
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    runs = sum(r.get("status") == "run" for r in records)
    row = complete(
        "batch SIGKILL, --resume",
        folder,
        manifest,
        views,
        rc,
        f"{len(victims)} workers, {orphans} outlived the batch; {runs} runs in the journal",
    )
    row.lost = row.lost or orphans > 0 or not victims or runs != 2
    return row


def case_concurrent(folder: Path, views: int) -> Row:
    """Two batches of one manifest at once: the second refuses, the journal stays whole."""
    manifest = write_manifest(folder, [orbit_job(folder, views)])
    a = batch(manifest, "--workers", 1)
    results = Path(f"{manifest}.results.jsonl")
    deadline = time.time() + 60
    while time.time() < deadline and not (results.exists() and results.stat().st_size):
        time.sleep(0.02)  # the first batch holds the journal
    b = batch(manifest, "--workers", 1)
    (ra, _, _), (rb, _, eb) = finish(a), finish(b)
    statuses = sorted((ra, rb))
    row = complete("two batches at once", folder, manifest, views, 0 if ra == 0 else ra)
    row.status = f"{ra}, {rb}"
    row.note = eb.strip().splitlines()[-1][:90] if eb.strip() else ""
    row.lost = row.lost or statuses != [0, 2] or "another batch" not in eb
    return row


def case_bad_meshes(folder: Path, views: int) -> Row:
    """A garbage-bytes .obj, an empty .obj, a point-only PLY: each job fails with a reason."""
    (folder / "garbage.obj").write_bytes(os.urandom(4096))
    (folder / "empty.obj").write_text("")
    (folder / "points.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
    )
    names = ["garbage.obj", "empty.obj", "points.ply"]
    jobs = [{"id": n, "mesh": n, "size": SIZE, "output": str(folder / "out" / n)} for n in names]
    manifest = write_manifest(folder, jobs)
    rc, _, _ = finish(batch(manifest, "--workers", 1))
    on_disk, done, failed, bad = count(folder, manifest, 3)
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    reasons = {r["id"]: r["error"] for r in records if r.get("status") == "failed"}
    lost = not (rc == 1 and done == 0 and on_disk == 0 and set(reasons) == set(names))
    return Row("bad meshes", 3, on_disk, done, failed, rc, lost, "; ".join(reasons.values())[:90])


def case_duplicate_outputs(folder: Path, views: int) -> Row:
    """Two jobs writing one path: an error before anything renders."""
    jobs = [orbit_job(folder, 3, id="a"), orbit_job(folder, 3, id="b")]
    manifest = write_manifest(folder, jobs)
    rc, _, err = finish(batch(manifest, "--workers", 1))
    on_disk, done, failed, _ = count(folder, manifest, 6)
    lost = not (rc == 2 and on_disk == 0 and "would both write" in err)
    return Row("duplicate outputs", 0, on_disk, done, failed, rc, lost, err.strip()[-90:])


def case_huge_job(folder: Path, views: int) -> Row:
    """views: 1e9, --shard taking 100: flat memory, a quick start."""
    shards = 10_000_000
    manifest = write_manifest(folder, [orbit_job(folder, int(1e9))])
    code = f"""
import re, sys, time
from pathlib import Path
t0 = time.perf_counter()
from glshade.batch import run, run_batch
jobs, _ = run.load_jobs(Path(sys.argv[1]))
next(run._chunks(jobs, (0, {shards}), run.Summary()))
ready = time.perf_counter() - t0
s = run_batch(sys.argv[1], workers=2, shard=(0, {shards}), progress=False)
peak = re.search(r"VmHWM:\\s+(\\d+)", Path("/proc/self/status").read_text())
print(s.done, s.failed_frames, int(peak.group(1)) / 1024, ready, s.first_done - t0)
"""
    p = subprocess.run(
        [sys.executable, "-c", code, str(manifest)], capture_output=True, text=True, timeout=300
    )
    try:
        _, failed_n, rss, ready, first = p.stdout.split()
    except ValueError:
        return Row("views: 1e9, shard of 100", 100, 0, 0, 0, p.returncode, True, p.stderr[-90:])
    records, bad = journal(Path(f"{manifest}.0-of-{shards}.results.jsonl"))
    done = len({r["view"] for r in records if r.get("status") == "done"})
    on_disk = sum(decodes(q) for q in (folder / "out").glob("[!.]*.png"))
    rss_mb, ready_s = float(rss), float(ready)
    lost = not (done == on_disk == 100 and bad == 0 and rss_mb < 200 and ready_s < 5)
    return Row(
        "views: 1e9, shard of 100",
        100,
        on_disk,
        done,
        int(failed_n),
        p.returncode,
        lost,
        f"batch process peak {rss_mb:.0f} MB resident; ready to render after {ready_s:.2f} s, "
        f"first frame after {float(first):.2f} s",
    )


def case_bad_manifest_keeps_journal(folder: Path, views: int) -> Row:
    """Bad TOML, a missing manifest: exit 2, the previous journal left as it was."""
    manifest = write_manifest(folder, [orbit_job(folder, 2)])
    finish(batch(manifest, "--workers", 1))
    results = Path(f"{manifest}.results.jsonl")
    before = results.read_bytes()
    bad_toml = folder / "jobs.toml"
    bad_toml.write_text("[[job]\nid = 1\n")
    (folder / "jobs.toml.results.jsonl").write_bytes(before)
    r1, _, e1 = finish(batch(bad_toml))
    r2, _, e2 = finish(batch(folder / "nope.jsonl", "--results", results))
    kept = results.read_bytes() == before == (folder / "jobs.toml.results.jsonl").read_bytes()
    lost = not (r1 == r2 == 2 and kept)
    return Row("bad TOML, missing manifest", 0, 0, 0, 0, f"{r1}, {r2}", lost, "journal kept")


def case_strict_keys(folder: Path, views: int) -> Row:
    """Unknown nested keys, wrong nested types, booleans for numbers: each job fails with
    its path named."""
    cases = {
        "orbit.upp": ({"cameras": {"orbit": {"views": 2, "upp": [0, 0, 1]}}}, "cameras.orbit.upp"),
        "material.color": ({"material": {"color": [1, 0, 0]}}, "material.color"),
        "camera up": ({"camera": {"C": [0, -5, 1], "K": [0, 0, 0], "up": [0, 0, 1]}}, "'u'"),
        "elevation": ({"cameras": {"orbit": {"views": 2, "elevation": "high"}}}, "elevation"),
        "formats 5": ({"formats": 5}, "formats"),
        "material red": ({"material": "red"}, "material"),
        "views true": ({"cameras": {"orbit": {"views": True}}}, "cameras.orbit.views"),
        "png_level true": ({"png_level": True}, "png_level"),
    }
    jobs = [
        {"id": k, "scene": "demo", "size": SIZE, "output": str(folder / "out" / k), **v}
        for k, (v, _) in cases.items()
    ]
    manifest = write_manifest(folder, jobs)
    rc, _, _ = finish(batch(manifest, "--workers", 1))
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    errors = {r["id"]: r["error"] for r in records if r.get("status") == "failed"}
    named = sum(want in errors.get(k, "") for k, (_, want) in cases.items())
    on_disk = sum(decodes(q) for q in (folder / "out").glob("[!.]*.png"))
    lost = not (rc == 1 and named == len(cases) and on_disk == 0)
    return Row(
        "strict keys and types",
        0,
        on_disk,
        0,
        len(errors),
        rc,
        lost,
        f"{named}/{len(cases)} name their path; {errors.get('orbit.up', '')[:60]}",
    )


def case_no_gl_context(folder: Path, views: int) -> Row:
    """A GL context that cannot be created fails the frames, with the platform's reason."""
    manifest = write_manifest(folder, [orbit_job(folder, 4)])
    env = {"GLSHADE_PLATFORM": "egl", "GLSHADE_EGL_DEVICE": "97"}
    rc, _, _ = finish(batch(manifest, "--workers", 1, "--retries", 0, env=env))
    on_disk, done, failed, _ = count(folder, manifest, 4)
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    reasons = [r["error"] for r in records if r.get("status") == "failed"]
    summary = records[-1] if records else {}
    lost = not (rc == 1 and failed == 4 and summary.get("failed_jobs") == ["orbit"])
    return Row("no GL context", 4, on_disk, done, failed, rc, lost, (reasons or ["-"])[0][:90])


def case_signal(sig: signal.Signals) -> Callable[[Path, int], Row]:
    def run(folder: Path, views: int) -> Row:
        manifest = write_manifest(folder, [orbit_job(folder, views)])
        p = batch(manifest, "--workers", 2)
        wait_for(manifest, views // 10, p)
        os.kill(p.pid, sig)
        rc, _, _ = finish(p)
        on_disk, done, _, bad = count(folder, manifest, views)
        stray = [q for q in (folder / "out").iterdir() if q.name.startswith(".")]
        first_ok = rc == 130 and on_disk == done and not stray and bad == 0
        rc2, _, _ = finish(batch(manifest, "--workers", 2, "--resume"))
        row = complete(f"{sig.name}, --resume", folder, manifest, views, rc2)
        row.status = f"{rc}, {rc2}"
        row.note = f"after {sig.name}: {on_disk} on disk, {done} recorded, no partial file"
        row.lost = row.lost or not first_ok
        return row

    return run


def case_sigterm_stopped_worker(folder: Path, views: int) -> Row:
    """SIGSTOP one worker, then SIGTERM the batch: the workers get the grace period
    (engines.STOP_GRACE, 10 s) to leave, then are killed, so the batch stops within the
    grace plus 5 s, not the 600 s frame timeout; --resume renders the rest."""
    from glshade.batch.engines import STOP_GRACE

    manifest = write_manifest(folder, [orbit_job(folder, views)])
    p = batch(manifest, "--workers", 2)
    wait_for(manifest, views // 10, p)
    victims = workers_of(p.pid)
    if victims:
        os.kill(victims[0], signal.SIGSTOP)
    t0 = time.monotonic()
    os.kill(p.pid, signal.SIGTERM)
    try:
        rc, _, _ = finish(p, timeout=STOP_GRACE + 5)
        took = time.monotonic() - t0
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        rc, _, _ = finish(p)
        took = float("inf")
    for w in victims:  # a stopped worker that outlived the batch: let it go
        if alive(w):
            os.kill(w, signal.SIGKILL)
    on_disk, done, _, bad = count(folder, manifest, views)
    stray = [q for q in (folder / "out").iterdir() if q.name.startswith(".")]
    # the stopped worker may have renamed a frame into place and not yet said so: on disk,
    # not recorded, and recorded by the resume as found on disk
    first_ok = rc == 130 and 0 <= on_disk - done <= len(victims) and not stray and bad == 0
    rc2, _, _ = finish(batch(manifest, "--workers", 2, "--resume"))
    row = complete("SIGTERM, a worker stopped", folder, manifest, views, rc2)
    row.status = f"{rc}, {rc2}"
    row.note = (
        f"stopped in {took:.1f} s (grace {STOP_GRACE:g} s); {on_disk} on disk, {done} recorded"
    )
    row.lost = row.lost or not first_ok or took > STOP_GRACE + 5
    return row


def mount_tmpfs(path: Path, size: str, ro: bool = False) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if ro else "")
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True
    )
    return r.returncode == 0


def umount(path: Path) -> None:
    subprocess.run(["umount", str(path)], capture_output=True)


def case_disk_full(folder: Path, views: int) -> Row:
    """Outputs on a full disk: frames fail with ENOSPC, recorded, nothing partial; then
    --resume with room finishes them."""
    disk = folder / "out"
    if not mount_tmpfs(disk, "256k"):
        return Row("outputs: disk full", views, 0, 0, 0, "-", False, "not run: cannot mount")
    try:
        manifest = write_manifest(folder, [orbit_job(folder, views, formats=["png", "npy"])])
        rc, _, _ = finish(batch(manifest, "--workers", 2))
        npy_ok = all(_npy_whole(q) for q in disk.glob("*.npy"))
        stray = [q for q in disk.iterdir() if q.name.startswith(".")]
        on_disk, done, failed, bad = count(folder, manifest, views)
    finally:
        umount(disk)
    lost = not (rc == 1 and done + failed == views and npy_ok and not stray and bad == 0)
    return Row("outputs: disk full", views, on_disk, done, failed, rc, lost, "ENOSPC recorded")


def _npy_whole(path: Path) -> bool:
    import numpy as np

    try:
        return np.load(path).shape == (*SIZE, 3)
    except Exception:
        return False


def case_read_only(folder: Path, views: int) -> Row:
    disk = folder / "out"
    if not mount_tmpfs(disk, "1m", ro=True):
        return Row("outputs: read-only", views, 0, 0, 0, "-", False, "not run: cannot mount")
    try:
        manifest = write_manifest(folder, [orbit_job(folder, 20)])
        rc, _, _ = finish(batch(manifest, "--workers", 1))
        on_disk, done, failed, bad = count(folder, manifest, 20)
    finally:
        umount(disk)
    lost = not (rc == 1 and failed == 20 and done == 0 and bad == 0)
    return Row("outputs: read-only", 20, on_disk, done, failed, rc, lost, "EROFS recorded")


def case_journal_full(folder: Path, views: int) -> Row:
    """The journal on a full disk: the batch stops with a clear message, the file holds
    whole lines only."""
    disk = folder / "journal"
    mounted = mount_tmpfs(disk, "8k")
    results = disk / "results.jsonl" if mounted else Path("/dev/full")
    try:
        manifest = write_manifest(folder, [orbit_job(folder, views)])
        p = batch(manifest, "--workers", 2, "--results", results)
        rc, _, err = finish(p)
        records, bad = journal(results) if mounted else ([], 0)
        whole = not mounted or results.read_text().endswith("\n")
    finally:
        if mounted:
            umount(disk)
    on_disk = sum(decodes(q) for q in (folder / "out").glob("[!.]*.png"))
    clear = "cannot write" in err and "Traceback" not in err
    lost = not (rc == 1 and clear and bad == 0 and whole and on_disk < views)
    return Row("journal: disk full", views, on_disk, len(records), 0, rc, lost, err.strip()[-90:])


def case_resume_appends(folder: Path, views: int) -> Row:
    """--resume appends: one file lists every frame of the batch."""
    manifest = write_manifest(folder, [orbit_job(folder, 12)])
    finish(batch(manifest, "--workers", 1))
    for k in (3, 7):
        (folder / "out" / f"{k:05d}.png").unlink()
    rc, _, _ = finish(batch(manifest, "--workers", 1, "--resume"))
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    runs = sum(r.get("status") == "run" for r in records)
    row = complete("--resume appends", folder, manifest, 12, rc, f"{runs} runs in one journal")
    row.lost = row.lost or runs != 2
    return row


def kill_mid_run(manifest: Path, views: int) -> None:
    """A batch of the manifest, killed (-9) once a tenth of its frames are recorded."""
    p = batch(manifest, "--workers", 2)
    wait_for(manifest, views // 10, p)
    os.kill(p.pid, signal.SIGKILL)
    finish(p)


def frames_of(folder: Path) -> dict[str, bytes]:
    return {q.name: q.read_bytes() for q in (folder / "out").glob("[!.]*.png")}


def case_two_manifests(folder: Path, views: int) -> Row:
    """Two manifests writing one output folder at once: the second is refused before it
    renders (the folder is held for the first manifest), and the first's frames are its
    own (before: 259 of 300 became the other's and both journals said done)."""
    first = write_manifest(folder, [orbit_job(folder, views)])
    other = orbit_job(folder, views, size=[32, 32])  # other frames, under the same names
    second = write_manifest(folder, [other], name="other.jsonl")
    a = batch(first, "--workers", 1)
    wait_for(first, 1, a)
    rb, _, eb = finish(batch(second, "--workers", 1))
    ra, _, _ = finish(a)
    row = complete("two manifests, one folder", folder, first, views, ra)
    from PIL import Image

    sizes = {Image.open(q).size for q in (folder / "out").glob("[!.]*.png")}
    refused = "being written by another batch" in eb
    row.status = f"{ra}, {rb}"
    row.note = f"second refused: {'yes' if refused else 'no'}; frame sizes {sorted(sizes)}"
    row.lost = row.lost or rb != 2 or not refused or sizes != {tuple(SIZE)}
    return row


def case_manifest_edited(folder: Path, views: int) -> Row:
    """The manifest edited (size 48 to 64) between a killed run and --resume: the frames
    rendered for the old entry are rendered again, none stays 48 x 48."""
    from PIL import Image

    manifest = write_manifest(folder, [orbit_job(folder, views)])
    kill_mid_run(manifest, views)
    stale = len(frames_of(folder))
    write_manifest(folder, [orbit_job(folder, views, size=[64, 64])])
    rc, _, _ = finish(batch(manifest, "--workers", 2, "--resume"))
    rs, said, _ = finish(batch(manifest, "--status"))
    sizes = {Image.open(q).size for q in (folder / "out").glob("[!.]*.png")}
    row = complete("manifest edited, --resume", folder, manifest, views, rc)
    row.status = f"{rc}, status {rs}"
    row.note = f"{stale} frames of 48 x 48 before the resume; after: sizes {sorted(sizes)}"
    row.lost = row.lost or rs != 0 or sizes != {(64, 64)}
    return row


def case_torn_outputs(folder: Path, views: int) -> Row:
    """Outputs torn, emptied or corrupted inside (a kill or a power loss mid-write, a bad
    sector) before a --resume --verify: each such frame is rendered again, the same."""
    manifest = write_manifest(folder, [orbit_job(folder, views)])
    finish(batch(manifest, "--workers", 2))
    whole = frames_of(folder)
    names = sorted(whole)
    torn, empty, flipped = names[0:3], names[3:5], names[5:7]
    for name in torn:
        (folder / "out" / name).write_bytes(whole[name][: len(whole[name]) // 2])
    for name in empty:
        (folder / "out" / name).write_bytes(b"")
    for name in flipped:  # inside the image data: signature and IEND intact
        data = bytearray(whole[name])
        data[len(data) // 2] ^= 0xFF
        (folder / "out" / name).write_bytes(data)
    rc, out, _ = finish(batch(manifest, "--workers", 2, "--resume", "--verify"))
    same = frames_of(folder) == whole
    row = complete("torn outputs, --resume --verify", folder, manifest, views, rc)
    row.note = (
        f"{len(torn)} torn, {len(empty)} empty, {len(flipped)} with a byte flipped: "
        f"rendered again, {'identical' if same else 'DIFFERENT'}"
    )
    row.lost = row.lost or not same
    return row


def case_bad_journal_bytes(folder: Path, views: int) -> Row:
    """A bad byte (invalid UTF-8), a record of the wrong shape and a torn line in the
    results file of a killed run: --resume warns naming the file and lines, and goes on."""
    manifest = write_manifest(folder, [orbit_job(folder, views)])
    kill_mid_run(manifest, views)
    results = Path(f"{manifest}.results.jsonl")
    with open(results, "ab") as fh:
        fh.write(b'{"status": "done", "id": "orbit", "view": 9\xff}\n')
        fh.write(b'{"status": "done", "id": ["demo"], "view": 1}\n{"status": "do')
    rc, _, err = finish(batch(manifest, "--workers", 2, "--resume"))
    warned = results.name in err and "line" in err
    on_disk, done, failed, bad = count(folder, manifest, views)
    # the bad byte's line stays in the file (the history is not rewritten), skipped
    lost = not (rc == 0 and on_disk == done == views and failed == 0 and warned)
    note = f"warned naming the file and lines: {'yes' if warned else 'no'}; "
    note += f"{bad} unreadable line kept, skipped"
    return Row("bad bytes in the results file", views, on_disk, done, failed, rc, lost, note)


def case_outputs_outside(folder: Path, views: int) -> Row:
    """Outputs aimed outside the manifest's folder (an absolute path, ``..``, an id of
    ``../../x``): those jobs are not valid and write nothing; the others render."""
    outside = folder.parent / f"{folder.name}-outside"
    jobs = [
        orbit_job(folder, views),
        orbit_job(folder, 2, id="absolute", output=str(outside / "{view}")),
        orbit_job(folder, 2, id="dots", output="../" + outside.name + "/{view}"),
        orbit_job(folder, 2, id="../../x", output="{id}/{view}"),
    ]
    manifest = write_manifest(folder, jobs)
    rc, _, _ = finish(batch(manifest, "--workers", 2))
    records, _ = journal(Path(f"{manifest}.results.jsonl"))
    refused = {r["id"] for r in records if r.get("status") == "failed" and "outside" in r["error"]}
    escaped = outside.exists() or (folder.parent.parent / "x").exists()
    on_disk, done, _, bad = count(folder, manifest, views)
    lost = not (rc == 1 and on_disk == done == views and len(refused) == 3 and not escaped)
    note = f"{len(refused)} of 3 jobs refused as outside; "
    note += f"written outside: {'yes' if escaped else 'no'}"
    return Row("outputs aimed outside", views, on_disk, done, len(refused), rc, lost, note)


def case_stale_temporaries(folder: Path, views: int) -> Row:
    """The temporary files of a killed run (and some planted) are removed when the next
    run starts; files of other names stay."""
    manifest = write_manifest(folder, [orbit_job(folder, views)])
    kill_mid_run(manifest, views)
    planted = [folder / "out" / f".{k:05d}.png.dead{k:04d}.png" for k in range(5)]
    for q in planted:
        q.write_bytes(b"partial")
    keep = folder / "out" / ".notes.txt"
    keep.write_text("mine")
    rc, _, _ = finish(batch(manifest, "--workers", 2, "--resume"))
    stray = [q.name for q in (folder / "out").iterdir() if q.name.startswith(".") and q != keep]
    row = complete("temporaries of a killed run", folder, manifest, views, rc)
    row.note = f"{len(planted)} planted; {len(stray)} temporaries left; other files kept"
    row.lost = row.lost or bool(stray) or not keep.exists()
    return row


def case_tracker_stopped(folder: Path, views: int) -> Row:
    """multiprocessing's resource tracker stopped (SIGSTOP) as the batch starts: it holds
    the batch's stderr, so a caller reading that waited for ever after the summary. The
    batch now stops the tracker it started, killing it after engines.TRACKER_GRACE, and
    its caller sees it exit within that bound after the work."""
    from glshade.batch.engines import TRACKER_GRACE

    manifest = write_manifest(folder, [orbit_job(folder, views)])
    p = batch(manifest, "--workers", 2)
    tracker, t0 = None, time.monotonic()
    while tracker is None and p.poll() is None and time.monotonic() - t0 < 600:
        try:
            kids = Path(f"/proc/{p.pid}/task/{p.pid}/children").read_text().split()
        except OSError:
            kids = []
        for k in kids:
            try:
                if b"resource_tracker" in Path(f"/proc/{k}/cmdline").read_bytes():
                    tracker = int(k)
            except OSError:
                pass
        time.sleep(0.01)
    if tracker is not None:
        os.kill(tracker, signal.SIGSTOP)
    wait_for(manifest, views, p)  # the work done (or the batch gone): the bound starts
    t1 = time.monotonic()
    try:
        rc, _, _ = finish(p, timeout=TRACKER_GRACE + 30)
        took = time.monotonic() - t1
    except subprocess.TimeoutExpired:  # its stderr still held open
        os.killpg(p.pid, signal.SIGKILL)
        rc, _, _ = finish(p)
        took = float("inf")
    outlived = tracker is not None and alive(tracker)
    if outlived:
        os.kill(tracker, signal.SIGKILL)
    row = complete("resource tracker stopped", folder, manifest, views, rc)
    row.note = (
        f"tracker {'found' if tracker else 'NOT found'}; the caller saw the exit "
        f"{took:.1f} s after the last frame (grace {TRACKER_GRACE:g} s); "
        f"tracker outlived the batch: {'yes' if outlived else 'no'}"
    )
    row.lost = row.lost or tracker is None or outlived or took > TRACKER_GRACE + 30
    return row


CASES: dict[str, Callable[[Path, int], Row]] = {
    "worker_sigkill": case_worker_sigkill,
    "worker_hung": case_worker_hung,
    "batch_sigkill": case_batch_sigkill,
    "concurrent": case_concurrent,
    "bad_meshes": case_bad_meshes,
    "huge_job": case_huge_job,
    "bad_manifest": case_bad_manifest_keeps_journal,
    "duplicate_outputs": case_duplicate_outputs,
    "strict_keys": case_strict_keys,
    "no_gl_context": case_no_gl_context,
    "journal_full": case_journal_full,
    "resume_appends": case_resume_appends,
    "sigint": case_signal(signal.SIGINT),
    "sigterm": case_signal(signal.SIGTERM),
    "sigterm_stopped_worker": case_sigterm_stopped_worker,
    "two_manifests": case_two_manifests,
    "manifest_edited": case_manifest_edited,
    "torn_outputs": case_torn_outputs,
    "bad_journal_bytes": case_bad_journal_bytes,
    "outputs_outside": case_outputs_outside,
    "stale_temporaries": case_stale_temporaries,
    "tracker_stopped": case_tracker_stopped,
    "disk_full": case_disk_full,
    "read_only": case_read_only,
}


def run_case(name: str, views: int = 300) -> Row:
    with tempfile.TemporaryDirectory() as tmp:
        return CASES[name](Path(tmp), views)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", nargs="+", choices=list(CASES))
    parser.add_argument("--views", type=int, default=300, help="frames of the live batches")
    args = parser.parse_args()
    print(
        "| fault | expected | on disk, decoding | recorded done | recorded failed "
        "| exit status | nothing lost | note |"
    )
    print("|---|---|---|---|---|---|---|---|")
    lost = 0
    for name in args.only or CASES:
        r = run_case(name, args.views)
        lost += r.lost
        print(
            f"| {r.fault} | {r.expected} | {r.on_disk} | {r.done} | {r.failed} | {r.status} "
            f"| {'no' if r.lost else 'yes'} | {r.note} |",
            flush=True,
        )
    sys.exit(1 if lost else 0)


if __name__ == "__main__":
    main()
