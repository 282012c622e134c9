"""`glshade batch`: manifests, formats, failures recorded, resume, shards, clean stops."""

from __future__ import annotations

import json
import os
import re
import select
import signal
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade.batch import expand, job_scene, parse_job, read_manifest, run_batch, view_camera
from glshade.demo import icosphere

from .helpers import wait_for_done_frames


def decode_png16(path: Path) -> np.ndarray:
    """(M, N, 3) uint16 of a 16-bit RGB PNG written by glshade (Sub filter rows)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", b""
    while pos < len(data):
        n = int.from_bytes(data[pos : pos + 4], "big")
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        header = body if kind == b"IHDR" else header
        idat += body if kind == b"IDAT" else b""
        pos += 12 + n
    cols, rows = int.from_bytes(header[:4], "big"), int.from_bytes(header[4:8], "big")
    assert header[8:10] == bytes([16, 2])
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(rows, 1 + cols * 6)
    assert np.all(raw[:, 0] == 1)
    line = raw[:, 1:].reshape(rows, cols, 6).astype(np.int64)
    line = np.cumsum(line, axis=1) % 256  # undo Sub, byte lane by byte lane
    return line.astype(np.uint8).reshape(rows, cols * 6).view(">u2").reshape(rows, cols, 3)


def write_jobs(path: Path, jobs: list) -> Path:
    path.write_text("\n".join(j if isinstance(j, str) else json.dumps(j) for j in jobs) + "\n")
    return path


@pytest.fixture
def mesh_file(tmp_path):
    import trimesh

    v, f = icosphere(2)
    trimesh.Trimesh(v, f, process=False).export(tmp_path / "ball.ply")
    return tmp_path / "ball.ply"


def test_a_batch_renders_every_format_and_records_failures(tmp_path, mesh_file):
    out = tmp_path / "out"
    manifest = write_jobs(
        tmp_path / "jobs.jsonl",
        [
            {
                "id": "ball",
                "mesh": str(mesh_file),
                "size": [40, 48],
                "cameras": {"orbit": {"views": 5}},
                "lights": [{"position": [2, -3, 2]}],
                "shading": "gouraud",
                "output": str(out / "{id}" / "{view:03d}"),
                "formats": ["png", "png16", "npy", "depth", "mask"],
            },
            {
                "id": "demo",
                "scene": "demo",
                "size": [32, 32],
                "output": str(out / "demo"),
                "material": {"ks": [0.1, 0.1, 0.1]},
            },
            {"id": "missing", "mesh": str(tmp_path / "nope.obj"), "output": str(out / "m")},
            {
                "id": "negative",
                "scene": "demo",
                "material": {"ncoeff": -1},
                "output": str(out / "n"),
            },
            "{not json",
            {"id": "typo", "scene": "demo", "shadng": "phong"},
        ],
    )
    s = run_batch(manifest, workers=2, progress=False)
    assert (s.done, s.failed_frames) == (6, 2)
    assert s.failed_jobs == {"missing", "negative", "line5", "typo"}
    records = [
        json.loads(x) for x in (tmp_path / "jobs.jsonl.results.jsonl").read_text().split("\n") if x
    ]
    failed = {r["id"]: r["error"] for r in records if r.get("status") == "failed"}
    assert "no such mesh file" in failed["missing"] and "ncoeff" in failed["negative"]
    assert "shadng" in failed["typo"] and "line 5" in failed["line5"]
    assert records[-1]["status"] == "summary" and records[-1]["done"] == 6
    # the files hold what a direct render gives
    job = parse_job(json.loads(manifest.read_text().split("\n")[0]), 0)
    scene = job_scene(job.source, {})
    image = glshade.Renderer().render(
        scene.replace(camera=view_camera(scene, job.views[2])), job.options
    )
    base = out / "ball" / "002"
    np.testing.assert_array_equal(np.asarray(PILImage.open(f"{base}.png")), image.to_uint8())
    np.testing.assert_array_equal(np.load(f"{base}.npy"), image.color)
    np.testing.assert_array_equal(np.load(f"{base}.depth.npy"), image.depth)
    np.testing.assert_array_equal(np.asarray(PILImage.open(f"{base}.mask.png")) > 0, image.mask)
    want16 = np.rint(np.clip(image.color, 0, 1) * 65535).astype(np.uint16)
    np.testing.assert_array_equal(decode_png16(Path(f"{base}.16.png")), want16)
    assert (out / "demo.png").is_file()
    assert not list(out.rglob(".*"))  # no temporary file left


def test_toml_manifests_and_camera_sets(tmp_path):
    (tmp_path / "jobs.toml").write_text(f"""
[[job]]
id = "looks"
scene = "demo"
size = [24, 32]
output = "{tmp_path}/looks/{{view}}"
cameras = [{{C = [0, -5, 1], K = [0, 0, 0]}}, {{C = [5, 0, 1], K = [0, 0, 0], f = 40.0}}]

[[job]]
id = "intr"
scene = "demo"
size = [24, 32]
output = "{tmp_path}/intr"
camera = {{C = [0, -5, 1], K = [0, 0, 0], intrinsics = {{fx = 30, fy = 30, cx = 16, cy = 12}}}}
""")
    jobs = read_manifest(tmp_path / "jobs.toml")
    assert [j["id"] for j in jobs] == ["looks", "intr"]
    s = run_batch(tmp_path / "jobs.toml", workers=1, progress=False)
    assert s.done == 3 and not s.failed_jobs
    assert {p.name for p in (tmp_path / "looks").iterdir()} == {"0.png", "1.png", "cameras.jsonl"}
    job = parse_job(jobs[1], 1)
    cam = view_camera(job_scene(job.source, {}), job.views[0])
    assert (cam.fx, cam.cx, cam.rows, cam.cols) == (30.0, 16.0, 24, 32)


def test_the_same_source_is_one_mesh_object(tmp_path, mesh_file):
    cache: dict = {}
    job = parse_job({"mesh": str(mesh_file)}, 0)
    a, b = job_scene(job.source, cache), job_scene(dict(job.source, size=[10, 10]), cache)
    assert a.items[0].mesh is b.items[0].mesh  # one upload for all its views and jobs


def test_a_cached_scene_takes_each_jobs_size(tmp_path, mesh_file):
    # the worker's cache holds the scene of the first job that named the file: a later
    # job gets the camera that loading afresh gives it, at its own size or the default
    cache: dict = {}
    sized = parse_job({"mesh": str(mesh_file), "size": [64, 48]}, 0).source
    plain = parse_job({"mesh": str(mesh_file)}, 1).source
    for order in ((sized, plain, sized), (plain, sized, plain)):
        cache.clear()
        for source in order:
            cam, fresh = job_scene(source, cache).camera, job_scene(source, {}).camera
            assert (cam.rows, cam.cols) == ((64, 48) if "size" in source else (512, 512))
            assert (cam.fx, cam.fy, cam.cx, cam.cy) == (fresh.fx, fresh.fy, fresh.cx, fresh.cy)
            assert np.array_equal(cam.position, fresh.position)


def test_the_demo_is_framed_at_a_jobs_size_not_stretched():
    scene = job_scene(parse_job({"scene": "demo", "size": [20, 40]}, 0).source, {})
    cam, want = scene.camera, glshade.demo_scene(20, 40).camera
    assert (cam.rows, cam.cols, cam.fx, cam.cy) == (20, 40, want.fx, want.cy)
    assert cam.fx == cam.fy  # square pixels


def test_resume_skips_finished_frames(tmp_path):
    manifest = write_jobs(
        tmp_path / "j.jsonl",
        [
            {
                "id": "o",
                "scene": "demo",
                "size": [16, 16],
                "cameras": {"orbit": {"views": 6}},
                "output": str(tmp_path / "o" / "{view}"),
            }
        ],
    )
    run_batch(manifest, workers=1, progress=False)
    (tmp_path / "o" / "3.png").unlink()
    s = run_batch(manifest, workers=1, resume=True, progress=False)
    assert (s.skipped, s.done) == (5, 1)


def test_shards_partition_the_frames(tmp_path):
    jobs = [
        parse_job(
            {
                "id": f"j{k}",
                "scene": "demo",
                "cameras": {"orbit": {"views": 7 + k}},
                "output": "o/{id}/{view}",
            },
            k,
        )
        for k in range(3)
    ]
    everything = expand(jobs)
    parts = [expand(jobs, (i, 4)) for i in range(4)]
    assert sum(parts, []) == everything  # disjoint, complete, in order
    assert parts == [expand(jobs, (i, 4)) for i in range(4)]  # deterministic
    with pytest.raises(ValueError, match="shard"):
        run_batch(tmp_path / "x.jsonl", shard=(4, 4))


def test_shards_run_as_separate_processes(tmp_path):
    manifest = write_jobs(
        tmp_path / "j.jsonl",
        [
            {
                "id": "o",
                "scene": "demo",
                "size": [16, 16],
                "cameras": {"orbit": {"views": 9}},
                "output": str(tmp_path / "o" / "{view}"),
            }
        ],
    )
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "glshade.cli",
                "batch",
                str(manifest),
                "--shard",
                f"{i}/3",
                "--workers",
                "1",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(3)
    ]
    for p in procs:
        out, err = p.communicate(timeout=180)
        assert p.returncode == 0, err
        assert "3 frames rendered" in out
    assert sorted(int(p.stem) for p in (tmp_path / "o").glob("*.png")) == list(range(9))
    for i in range(3):
        assert (tmp_path / f"j.jsonl.{i}-of-3.results.jsonl").is_file()


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_stops_cleanly_and_no_worker_died(tmp_path, signum):
    """SIGINT (Ctrl-C) or SIGTERM: whole files, exit 130, and the workers that left as
    asked are not journalled as dead (Ctrl-C said "worker died", "exit status 0")."""
    out = tmp_path / "o"
    manifest = write_jobs(
        tmp_path / "j.jsonl",
        [
            {
                "id": "long",
                "scene": "demo",
                "size": [256, 256],
                "cameras": {"orbit": {"views": 4000}},
                "output": str(out / "{view:05d}"),
                "formats": ["png", "npy"],
            }
        ],
    )
    p = subprocess.Popen(
        [sys.executable, "-m", "glshade.cli", "batch", str(manifest), "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # 20 frames recorded done (the journal is the batch's own event), then the signal
    wait_for_done_frames(tmp_path / "j.jsonl.results.jsonl", 20, p)
    p.send_signal(signum)
    stdout, stderr = p.communicate()
    assert p.returncode == 130, stderr
    assert "interrupted" in stdout and "0 worker(s) died" in stdout
    names = [q.name for q in out.iterdir()]
    assert 20 <= len(names) < 8000 and not [n for n in names if n.startswith(".")]
    for q in out.glob("*.npy"):
        assert np.load(q).shape == (256, 256, 3)  # every file that exists is whole
    records = [
        json.loads(x) for x in (tmp_path / "j.jsonl.results.jsonl").read_text().split("\n")[:-1]
    ]
    summary = records[-1]
    assert summary["interrupted"] is True and summary["workers_died"] == 0
    assert not [r for r in records if r["status"] == "worker died"]


def test_cli_exit_status_and_bad_manifest(tmp_path, capsys):
    from glshade.cli import main

    ok = write_jobs(
        tmp_path / "ok.jsonl", [{"scene": "demo", "size": [8, 8], "output": str(tmp_path / "a")}]
    )
    assert main(["batch", str(ok), "--workers", "1"]) == 0
    bad = write_jobs(tmp_path / "bad.jsonl", [{"scene": "demo", "formats": ["tiff"]}])
    assert main(["batch", str(bad), "--workers", "1"]) == 1
    assert main(["batch", str(tmp_path / "none.jsonl")]) == 2
    assert "JOBS" in capsys.readouterr().err
    assert os.path.exists(tmp_path / "a.png")


def test_npy_and_depth_are_not_written_with_a_direct_np_save(tmp_path, monkeypatch):
    """An npy or depth write interrupted mid-way leaves no file, whole or partial."""
    from glshade.batch import write_outputs

    job = parse_job(
        {
            "scene": "demo",
            "size": [8, 8],
            "output": str(tmp_path / "f"),
            "formats": ["npy", "depth"],
        },
        0,
    )
    image = glshade.Renderer().render(job_scene(job.source, {}), job.options)
    real_save = np.save

    def half_then_interrupt(path, array, *args, **kwargs):
        real_save(path, array)
        with open(path, "r+b") as fh:  # cut the file as a kill mid-write would
            fh.truncate(40)
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "save", half_then_interrupt)
    for fmt in ("npy", "depth"):
        one = parse_job(
            {"scene": "demo", "size": [8, 8], "output": str(tmp_path / fmt), "formats": [fmt]}, 0
        )
        with pytest.raises(KeyboardInterrupt):
            write_outputs(one, 0, image)
    assert list(tmp_path.iterdir()) == []  # neither the target nor a temporary file
    monkeypatch.setattr(np, "save", real_save)
    write_outputs(job, 0, image)
    np.testing.assert_array_equal(np.load(tmp_path / "f.depth.npy"), image.depth)


def demo_manifest(tmp_path, views=6, name="j.jsonl"):
    return write_jobs(
        tmp_path / name,
        [
            {
                "id": "o",
                "scene": "demo",
                "size": [16, 16],
                "cameras": {"orbit": {"views": views}},
                "output": "o/{view}",  # relative: beside the manifest
            }
        ],
    )


def test_the_journal_is_appended_and_locked(tmp_path):
    from glshade.batch import Journal, JournalLocked, read_journal

    manifest = demo_manifest(tmp_path)
    run_batch(manifest, workers=1, progress=False)
    assert len(list((tmp_path / "o").glob("*.png"))) == 6
    (tmp_path / "o" / "2.png").unlink()
    run_batch(manifest, workers=1, resume=True, progress=False)
    records, bad = read_journal(tmp_path / "j.jsonl.results.jsonl")
    assert bad == 0
    kinds = [r["status"] for r in records]
    assert kinds.count("run") == 2 and kinds.count("summary") == 2 and kinds[0] == "run"
    assert sorted(r["view"] for r in records if r["status"] == "done") == [0, 1, 2, 2, 3, 4, 5]
    assert len({r["run"] for r in records}) == 2
    run = records[0]
    assert {"started", "argv", "args", "host", "glshade"} <= set(run)
    with Journal(tmp_path / "j.jsonl.results.jsonl"):  # another batch holds it
        with pytest.raises(JournalLocked, match="another batch"):
            run_batch(manifest, workers=1, progress=False)
        from glshade.cli import main

        assert main(["batch", str(manifest), "--workers", "1"]) == 2


def test_a_journal_that_cannot_be_written_stops_the_batch(tmp_path, capsys):
    from glshade.batch import JournalError
    from glshade.cli import main

    manifest = demo_manifest(tmp_path, views=200)
    with pytest.raises(JournalError, match="cannot write"):
        run_batch(manifest, workers=1, results_path="/dev/full", progress=False)
    assert main(["batch", str(manifest), "--workers", "1", "--results", "/dev/full"]) == 1
    err = capsys.readouterr().err
    assert "cannot write (No space left on device)" in err and "Traceback" not in err
    assert len(list((tmp_path / "o").glob("*.png"))) < 200


def test_status_and_dry_run(tmp_path, capsys):
    from glshade.cli import main

    manifest = demo_manifest(tmp_path)
    assert main(["batch", str(manifest), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert f"o\t5\t{tmp_path / 'o' / '5.png'}" in out and "dry run: 6 frames" in out
    assert not (tmp_path / "o").exists() and not (tmp_path / "j.jsonl.results.jsonl").exists()
    assert main(["batch", str(manifest), "--status"]) == 1
    assert "0 done, 0 failed, 6 missing" in capsys.readouterr().out
    assert main(["batch", str(manifest), "--workers", "1"]) == 0
    (tmp_path / "o" / "4.png").unlink()
    with open(tmp_path / "j.jsonl.results.jsonl", "a") as fh:
        fh.write(json.dumps({"id": "o", "views": [4], "status": "failed", "error": "boom"}) + "\n")
    capsys.readouterr()
    assert main(["batch", str(manifest), "--status"]) == 1
    out = capsys.readouterr().out
    assert "5 done, 1 failed, 0 missing" in out and "o view 4: boom" in out
    assert main(["batch", str(manifest), "--resume", "--workers", "1"]) == 0
    assert main(["batch", str(manifest), "--status"]) == 0
    with pytest.raises(ValueError, match="frame_timeout: must be >= 0 seconds, got -1"):
        run_batch(manifest, workers=1, frame_timeout=-1, progress=False)
    from glshade.batch import dry_run, status

    for call in (dry_run, status):  # a bad shard from Python too, not a silent 0 frames
        with pytest.raises(ValueError, match="shard: expected i/n with 0 <= i < n, got 3/2"):
            call(manifest, shard=(3, 2))


def test_status_is_lazy_over_views(tmp_path, monkeypatch):
    # --status over 10^9 views printed nothing in 60 s: it read every frame's files
    # before its first line; now what is known up front comes first, then each frame
    import glshade.batch.run as batch_run

    manifest = demo_manifest(tmp_path, views=10**9)
    reads: list[int] = []
    real_frame_done = batch_run.frame_done

    def frame_done(job, view, verify=False):
        reads.append(view)
        assert len(reads) <= 100, "100 frames read and no line printed yet"
        return real_frame_done(job, view, verify)

    class Enough(Exception):
        pass

    class Lines:  # a stdout that ends the report after its first frame's line
        def __init__(self) -> None:
            self.text = ""
            self.reads_at: list[int] = []

        def write(self, text: str) -> None:
            self.text += text
            if text == "\n":
                self.reads_at.append(len(reads))
                if self.text.count("\n") == 3:
                    raise Enough

        def flush(self) -> None:
            pass

    monkeypatch.setattr(batch_run, "frame_done", frame_done)
    out = Lines()
    with pytest.raises(Enough):
        batch_run.status(manifest, out=out)
    first, journal, frame = out.text.splitlines()
    assert first == "j.jsonl shard 0/1: 1000000000 frames; 0 job(s) not valid"
    assert journal.startswith("journal ") and frame == "  missing: o view 0"
    assert out.reads_at == [0, 0, 1]  # the first two lines before any frame was read


def test_exit_statuses_agree_with_the_records(tmp_path):
    from glshade.cli import main

    ok = demo_manifest(tmp_path, views=2, name="ok.jsonl")
    assert main(["batch", str(ok), "--workers", "1"]) == 0
    bad = write_jobs(tmp_path / "bad.jsonl", [{"scene": "demo", "png_level": True}])
    assert main(["batch", str(bad), "--workers", "1"]) == 1
    summary = json.loads((tmp_path / "bad.jsonl.results.jsonl").read_text().splitlines()[-1])
    assert summary["exit_status"] == 1 and summary["failed_jobs"] == ["job0"]
    assert main(["batch", str(tmp_path / "none.jsonl")]) == 2
    assert main(["batch", str(ok), "--shard", "2/2"]) == 2
    (tmp_path / "bad.toml").write_text("[[job]\n")
    before = (tmp_path / "bad.jsonl.results.jsonl").read_bytes()
    assert (
        main(
            [
                "batch",
                str(tmp_path / "bad.toml"),
                "--results",
                str(tmp_path / "bad.jsonl.results.jsonl"),
            ]
        )
        == 2
    )
    assert (tmp_path / "bad.jsonl.results.jsonl").read_bytes() == before  # not truncated


def test_the_progress_line_fits_the_terminal(monkeypatch, capsys):
    import os as _os

    from glshade.batch.tally import Progress, Summary

    for cols in (20, 80, 200):
        monkeypatch.setattr(
            "shutil.get_terminal_size", lambda *a, c=cols: _os.terminal_size((c, 24))
        )
        Progress(10**9, True).update(Summary(done=12345, failed_frames=3), force=True)
        line = capsys.readouterr().err
        assert line.startswith("\r") and "\n" not in line and len(line) - 1 == cols - 1


def test_a_worker_dies_with_the_batch(tmp_path):
    """PR_SET_PDEATHSIG: a process that called die_with_parent is killed with its parent,
    even while busy (not waiting on its pipe)."""
    child = (
        "import os, time; from glshade.batch.worker import die_with_parent; "
        "die_with_parent(os.getppid()); print('ready', flush=True); time.sleep(120)"
    )
    parent = (
        "import subprocess, sys, time; "
        f"c = subprocess.Popen([sys.executable, '-c', {child!r}], stdout=subprocess.PIPE); "
        "c.stdout.readline(); print(c.pid, flush=True); time.sleep(120)"
    )
    p = subprocess.Popen([sys.executable, "-c", parent], stdout=subprocess.PIPE, text=True)
    pid = int(p.stdout.readline())
    exited = os.pidfd_open(pid)  # readable once the child has exited: the event itself
    try:
        p.kill()
        p.wait()
        # the wait's bound is a hang guard only: the child's own sleep is 120 s, so only
        # the parent's death can end it before then, however slow the machine
        readable, _, _ = select.select([exited], [], [], 110)
        assert readable, "the worker outlived its parent"
    finally:
        os.close(exited)
    stat = Path(f"/proc/{pid}/stat")
    assert not stat.exists() or stat.read_text().rsplit(") ", 1)[1][0] in "ZX"


def test_the_summary_says_why_frames_failed(tmp_path, capsys):
    from glshade.cli import main

    good = {"id": "good", "scene": "demo", "size": [8, 8], "output": str(tmp_path / "g")}
    typo = {"id": "typo", "scene": "demo", "shadng": "flat", "output": str(tmp_path / "t")}
    gone = {"id": "gone", "mesh": str(tmp_path / "gone.obj"), "output": str(tmp_path / "m")}
    manifest = write_jobs(tmp_path / "j.jsonl", [good, typo, gone])
    assert main(["batch", str(manifest), "--workers", "1"]) == 1
    out = capsys.readouterr().out
    assert "1 frames rendered" in out and "1 frames failed, 2 job(s) with a failure" in out
    assert "nan" not in out  # one frame: no rate after start-up to print
    assert "failed: job typo (line 2): shadng: unknown key; did you mean 'shading'?" in out
    assert re.search(r"failed: job gone view\(s\) 0: .*no such mesh file", out)
    assert f"(every failure: glshade batch {manifest} --status)" in out


# -- the journal read back as untrusted text -------------------------------------------------


def test_a_journals_bad_lines_are_skipped_with_a_warning_naming_them(tmp_path, capsys):
    from glshade.batch import JournalWarning, read_journal
    from glshade.cli import main

    manifest = demo_manifest(tmp_path)
    assert main(["batch", str(manifest), "--workers", "1"]) == 0
    journal = tmp_path / "j.jsonl.results.jsonl"
    whole = journal.read_bytes()
    (tmp_path / "o" / "4.png").unlink()
    bad = [
        b'{"id": "o", "view": 4, "status": "failed", "error": "\xff"}',  # invalid UTF-8
        json.dumps({"id": ["demo"], "view": 4, "status": "done"}).encode(),  # was TypeError
        json.dumps({"id": "o", "views": 4, "status": "failed"}).encode(),
        json.dumps({"id": "o", "view": [4], "status": "done"}).encode(),
        b"[1, 2]",
        json.dumps({"id": "o", "view": True, "status": "done"}).encode(),  # a bool, not 1
    ]
    journal.write_bytes(whole + b"\n".join(bad) + b"\n")
    n = whole.count(b"\n")
    with pytest.warns(JournalWarning, match=rf"j.jsonl.results.jsonl: 6 line\(s\) skipped.*"
                      rf"line {n + 1}, {n + 2}, {n + 3}, {n + 4}, {n + 5}"):  # fmt: skip
        records, skipped = read_journal(journal)
    assert skipped == 6 and len(records) == n
    capsys.readouterr()
    assert main(["batch", str(manifest), "--status"]) == 1  # was exit 2, naming no file
    said = capsys.readouterr()
    assert "5 done, 0 failed, 1 missing" in said.out and "6 unreadable line(s)" in said.out
    assert f"glshade batch: warning: results file {journal}: 6 line(s) skipped" in said.err
    assert main(["batch", str(manifest), "--resume", "--workers", "1"]) == 0  # was TypeError
    assert (tmp_path / "o" / "4.png").is_file()


@pytest.mark.parametrize("tail", [b'{"id": "o", "view": 3, "sta', b'{"id": "o", "view": 3}'])
def test_a_torn_last_line_is_cut_before_appending(tmp_path, tail):
    from glshade.batch import Journal, JournalWarning, read_journal

    journal = tmp_path / "r.jsonl"
    journal.write_bytes(b'{"id": "o", "view": 0, "status": "done"}\n' + tail)  # a crash mid-line
    whole = tail.endswith(b"}")
    if whole:  # a whole record that lost only its newline keeps it
        with Journal(journal) as j:
            j.write({"id": "o", "view": 1, "status": "done"})
    else:
        with pytest.warns(JournalWarning, match=r"r.jsonl: line 2 was cut short .*removed"):
            with Journal(journal) as j:
                j.write({"id": "o", "view": 1, "status": "done"})
    records, bad = read_journal(journal)  # no record was glued onto the torn line
    assert bad == 0
    assert [r["view"] for r in records] == ([0, 3, 1] if whole else [0, 1])


def test_two_batches_cannot_write_one_output_folder(tmp_path):
    # two manifests writing one folder at once overwrote each other's frames while both
    # journals said done: a run holds its output folders for its manifest (its shards
    # share them) for the whole run
    import fcntl

    from glshade.batch import OutputsLocked, output_folders
    from glshade.cli import main

    job = {"scene": "demo", "size": [16, 16], "output": "out/{view}", "id": "a",
           "cameras": {"orbit": {"views": 2}}}  # fmt: skip
    first = write_jobs(tmp_path / "first.jsonl", [job])
    second = write_jobs(tmp_path / "second.jsonl", [job])
    jobs = [parse_job(job, 0, manifest=first)]
    assert output_folders(jobs) == [tmp_path / "out"]  # the deepest folder of all views
    assert run_batch(first, workers=1, progress=False).done == 2
    assert not list((tmp_path / "out").glob(".*"))  # no file of the lock's in the outputs
    folder = os.open(tmp_path / "out", os.O_RDONLY)  # as a run of first.jsonl holds it
    try:
        fcntl.flock(folder, fcntl.LOCK_SH)
        with pytest.raises(OutputsLocked, match=r"out is being written by another batch"):
            run_batch(second, workers=1, progress=False)
        assert main(["batch", str(second), "--workers", "1"]) == 2
        # the same manifest's other shards (or a resume) share the folder
        assert run_batch(first, workers=1, progress=False, resume=True).skipped == 2
    finally:
        os.close(folder)
    assert run_batch(second, workers=1, progress=False).done == 2  # released: it may now


def test_resume_and_status_render_again_what_is_torn_or_empty(tmp_path, capsys):
    # a kill or a power loss mid-write leaves zero-byte and torn files: they were "done"
    # for --resume and --status because they existed
    from glshade.batch import output_whole, status

    job = {"id": "t", "scene": "demo", "size": [16, 16], "output": "out/{view}",
           "cameras": {"orbit": {"views": 4}}, "formats": ["png", "depth"]}  # fmt: skip
    manifest = write_jobs(tmp_path / "jobs.jsonl", [job])
    assert run_batch(manifest, workers=1, progress=False).done == 4
    out = tmp_path / "out"
    whole = {p: p.read_bytes() for p in out.iterdir() if p.suffix in (".png", ".npy")}
    assert len(whole) == 8 and all(output_whole(p) for p in whole)
    (out / "0.png").write_bytes(whole[out / "0.png"][:-5])  # torn: no whole IEND
    (out / "1.depth.npy").write_bytes(whole[out / "1.depth.npy"][:-4])  # torn array
    (out / "2.png").write_bytes(b"")  # zero bytes
    assert not any(output_whole(out / n) for n in ("0.png", "1.depth.npy", "2.png"))
    assert status(manifest) == 1  # three frames not done
    assert "1 done" in capsys.readouterr().out
    summary = run_batch(manifest, workers=1, progress=False, resume=True)
    assert (summary.skipped, summary.done) == (1, 3)
    assert {p: p.read_bytes() for p in whole} == whole  # rendered again, the same


def test_verify_decodes_every_output_and_renders_again_what_does_not(tmp_path, capsys):
    # --resume and --status look at a file's size and ends: a PNG with a byte flipped
    # inside, or an NPY a pickle could hide in, stayed done; --verify decodes them
    from glshade.batch import output_decodes, output_whole, status
    from glshade.cli import main

    job = {"id": "v", "scene": "demo", "size": [16, 16], "output": "out/{view}",
           "cameras": {"orbit": {"views": 4}}, "formats": ["png", "depth"]}  # fmt: skip
    manifest = write_jobs(tmp_path / "jobs.jsonl", [job])
    assert run_batch(manifest, workers=1, progress=False).done == 4
    out = tmp_path / "out"
    whole = {p: p.read_bytes() for p in out.iterdir() if p.suffix in (".png", ".npy")}
    png = bytearray(whole[out / "0.png"])
    png[len(png) // 2] ^= 0xFF  # inside the image data: signature and IEND intact
    (out / "0.png").write_bytes(png)
    np.save(out / "1.depth.npy", np.zeros((16, 8)))  # as many bytes as the depth's
    npy = (out / "1.depth.npy").read_bytes().replace(b"'<f8'", b"'|O' ")  # objects
    (out / "1.depth.npy").write_bytes(npy)
    for name in ("0.png", "1.depth.npy"):
        assert output_whole(out / name) and not output_decodes(out / name)
    data, probe = whole[out / "2.png"], tmp_path / "probe.png"
    for at in range(8, len(data)):  # any one byte flipped after the signature is seen
        probe.write_bytes(data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1 :])
        assert not output_decodes(probe), f"byte {at} of {len(data)} flipped, not seen"
    assert all(output_decodes(p) for p in whole if p.name not in ("0.png", "1.depth.npy"))
    assert status(manifest) == 0  # by size and ends, done
    capsys.readouterr()
    assert main(["batch", str(manifest), "--status", "--verify"]) == 1
    assert "2 done, 0 failed, 2 missing" in capsys.readouterr().out
    assert main(["batch", str(manifest), "--verify"]) == 2  # only with --resume or --status
    assert "--verify: only with --resume or --status" in capsys.readouterr().err
    summary = run_batch(manifest, workers=1, progress=False, resume=True, verify=True)
    assert (summary.skipped, summary.done) == (2, 2)
    assert {p: p.read_bytes() for p in whole} == whole  # rendered again, the same
    with pytest.raises(ValueError, match="verify: only with resume"):
        run_batch(manifest, workers=1, progress=False, verify=True)


def test_a_job_edited_before_a_resume_is_rendered_again(tmp_path, capsys):
    # a manifest edited between a killed run and --resume (size 48 to 64) kept its stale
    # frames, and --status said done: each frame's record carries its job's digest
    from glshade.batch import status

    job = {"id": "e", "scene": "demo", "size": [48, 48], "output": "out/{view}",
           "cameras": {"orbit": {"views": 3}}}  # fmt: skip
    manifest = write_jobs(tmp_path / "jobs.jsonl", [job])
    assert run_batch(manifest, workers=1, progress=False).done == 3
    assert run_batch(manifest, workers=1, progress=False, resume=True).skipped == 3
    write_jobs(manifest, [{**job, "size": [64, 64]}])  # edited
    assert status(manifest) == 1
    assert "3 changed since rendered" in capsys.readouterr().out
    summary = run_batch(manifest, workers=1, progress=False, resume=True)
    assert (summary.skipped, summary.done) == (0, 3)
    assert PILImage.open(tmp_path / "out" / "0.png").size == (64, 64)
    assert status(manifest) == 0
    assert run_batch(manifest, workers=1, progress=False, resume=True).skipped == 3


def test_a_run_removes_the_temporaries_killed_runs_left(tmp_path):
    # temporary files left by kills were never removed; only atomic_write's own names
    # go, only in folders no other run holds
    import fcntl

    job = {"id": "s", "scene": "demo", "size": [16, 16], "output": "out/{view}/rgb",
           "cameras": {"orbit": {"views": 3}}}  # fmt: skip
    manifest = write_jobs(tmp_path / "jobs.jsonl", [job])
    out = tmp_path / "out"
    stale = [out / ".rgb.png.k2_9zq0a.png", out / "1" / ".rgb.png.ab12cd34.png"]
    stale.append(out / "2" / ".cameras.jsonl.zz00zz00.jsonl")
    kept = [out / ".rgb.png", out / ".rgb.png.ab12cd34.npy", out / "1" / "notes.txt"]
    kept.append(out / "held" / ".x.png.ab12cd34.png")  # another run's folder: live
    for path in stale + kept:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x")
    (out / ".y.png.ab12cd34.png").symlink_to(tmp_path / "jobs.jsonl")  # not a regular file
    other = os.open(out / "held", os.O_RDONLY)
    fcntl.flock(other, fcntl.LOCK_SH)
    try:
        assert run_batch(manifest, workers=1, progress=False).done == 3
    finally:
        os.close(other)
    assert not any(p.exists() for p in stale)
    assert all(p.exists() for p in kept) and (out / ".y.png.ab12cd34.png").is_symlink()
    stale[0].write_bytes(b"x")  # while a shard of the manifest holds the folder: kept
    shard = os.open(out, os.O_RDONLY)
    fcntl.flock(shard, fcntl.LOCK_SH)
    try:
        assert run_batch(manifest, workers=1, progress=False, resume=True).skipped == 3
    finally:
        os.close(shard)
    assert stale[0].exists()


def test_an_unrecorded_frame_of_an_edited_job_is_changed_not_done(tmp_path, capsys):
    # a run killed between writing a frame and recording it, then the manifest edited:
    # the frame's file carries no digest, and --resume kept it as "found on disk"
    from glshade.batch import status

    job = {"id": "e", "scene": "demo", "size": [48, 48], "output": "out/{view}",
           "cameras": {"orbit": {"views": 3}}}  # fmt: skip
    manifest = write_jobs(tmp_path / "jobs.jsonl", [job])
    assert run_batch(manifest, workers=1, progress=False).done == 3
    results = tmp_path / "jobs.jsonl.results.jsonl"
    kept = [x for x in results.read_text().splitlines() if '"view": 0' in x or "view" not in x]
    results.write_text("\n".join(kept) + "\n")  # views 1 and 2 never recorded
    (tmp_path / "out" / "2.png").unlink()  # view 2 never written
    write_jobs(manifest, [{**job, "size": [64, 64]}])  # edited
    capsys.readouterr()
    assert status(manifest) == 1
    said = capsys.readouterr().out
    assert "0 done, 0 failed, 1 missing, 2 changed since rendered" in said, said
    summary = run_batch(manifest, workers=1, progress=False, resume=True)
    assert (summary.skipped, summary.done) == (0, 3)
    assert {PILImage.open(tmp_path / "out" / f"{v}.png").size for v in range(3)} == {(64, 64)}


def test_a_claim_made_while_a_run_waits_is_seen(tmp_path):
    # a run that finds the folder held waits for a shared lock, then reads the owner
    # again: a stale owner naming its own manifest (left by an earlier run) cannot let it
    # in beside another manifest's run that holds the folder and has not yet named itself
    import fcntl
    import threading

    from glshade.batch import OutputsLocked, locked_outputs

    job = {"scene": "demo", "size": [16, 16], "output": "out/{view}", "id": "a",
           "cameras": {"orbit": {"views": 2}}}  # fmt: skip
    mine = write_jobs(tmp_path / "mine.jsonl", [job])
    theirs = write_jobs(tmp_path / "theirs.jsonl", [job])
    jobs = [parse_job(job, 0, manifest=mine)]
    folder = tmp_path / "out"
    folder.mkdir()
    os.setxattr(folder, "user.glshade.batch", os.fsencode(mine.resolve()))  # stale: mine
    holder = os.open(folder, os.O_RDONLY)
    fcntl.flock(holder, fcntl.LOCK_EX)  # their run has the folder, not yet named itself
    outcome: list[str] = []

    def run() -> None:
        try:
            with locked_outputs(jobs, mine):
                outcome.append("held")
        except OutputsLocked:
            outcome.append("refused")

    thread = threading.Thread(target=run)
    thread.start()
    thread.join(0.5)
    assert thread.is_alive() and not outcome  # it waits: it did not take the stale word
    os.setxattr(folder, "user.glshade.batch", os.fsencode(theirs.resolve()))
    fcntl.flock(holder, fcntl.LOCK_SH)  # their run, named, goes on sharing it
    thread.join(10)
    os.close(holder)
    assert outcome == ["refused"]


def test_an_npy_is_whole_at_its_exact_size_only(tmp_path):
    """An NPY is whole when its header's shape and dtype account for every byte: one
    byte short is torn, one byte over is not the array its header says either."""
    from glshade.batch import output_whole

    path = tmp_path / "a.npy"
    np.save(path, np.arange(12, dtype=np.float32).reshape(3, 4))
    data = path.read_bytes()
    assert output_whole(path)
    for changed in (data[:-1], data + b"\0"):
        path.write_bytes(changed)
        assert not output_whole(path), len(changed) - len(data)


def test_which_records_say_a_frame_is_done_and_changed(tmp_path):
    """done_records keeps only the frames recorded "done" (a failed record of the same
    frame does not make it done); changed_since is true only for a digest of another
    version of the job: a record from before digests were kept (None) is not changed,
    and neither is a frame never recorded, unless another frame of its job was recorded
    under another digest (a run killed before recording it may have written the old
    version's file: a manifest edited after such a kill kept those frames)."""
    from glshade.batch.run import changed_since, done_records, edited_jobs

    job = parse_job({"id": "j", "scene": "demo", "output": str(tmp_path / "{view}")}, 0)
    records = [
        {"id": "j", "view": 0, "status": "done", "job": job.digest},
        {"id": "j", "view": 1, "status": "done", "job": None},
        {"id": "j", "view": 2, "status": "done", "job": "another version"},
        {"id": "j", "view": 3, "status": "failed", "job": job.digest},
    ]
    known = done_records(records)
    assert known == {("j", 0): job.digest, ("j", 1): None, ("j", 2): "another version"}
    assert [changed_since(known, job, v) for v in range(4)] == [False, False, True, False]
    edited = edited_jobs(known, [job])
    assert edited == {"j"}
    assert [changed_since(known, job, v, edited) for v in range(4)] == [False, False, True, True]
    assert edited_jobs(done_records(records[:2]), [job]) == set()


def test_an_interrupted_run_exits_130_whatever_else_happened():
    """130 (128 + SIGINT) for a stopped run, failures or not; 1 for failed or missing
    frames; 0 when every frame is done or skipped."""
    from glshade.batch.tally import Summary

    assert Summary(frames=3, done=1, skipped=2).exit_status == 0
    assert Summary(frames=3, done=2, skipped=0).exit_status == 1  # one missing
    assert Summary(frames=3, done=2, failed_frames=1).exit_status == 1
    assert Summary(frames=3, done=1, interrupted=True).exit_status == 130
    assert Summary(frames=3, done=2, failed_frames=1, interrupted=True).exit_status == 130
