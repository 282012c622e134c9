"""`glshade batch`: manifests, formats, failures recorded, resume, shards, clean stops."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade.batch import expand, load_scene, parse_job, read_manifest, run_batch, view_camera
from glshade.demo import icosphere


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
    scene = load_scene(job.source, {})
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
    assert {p.name for p in (tmp_path / "looks").iterdir()} == {"0.png", "1.png"}
    job = parse_job(jobs[1], 1)
    cam = view_camera(load_scene(job.source, {}), job.views[0])
    assert (cam.fx, cam.cx, cam.rows, cam.cols) == (30.0, 16.0, 24, 32)


def test_the_same_source_is_one_mesh_object(tmp_path, mesh_file):
    cache: dict = {}
    job = parse_job({"mesh": str(mesh_file)}, 0)
    a, b = load_scene(job.source, cache), load_scene(dict(job.source, size=[10, 10]), cache)
    assert a.mesh is b.mesh  # so each worker uploads it once for all its views and jobs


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


def test_sigterm_stops_cleanly(tmp_path):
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
    deadline = time.time() + 120
    while time.time() < deadline and len(list(out.glob("*.npy"))) < 20:
        time.sleep(0.1)
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 130, stderr
    assert "interrupted" in stdout
    names = [q.name for q in out.iterdir()]
    assert 20 <= len(names) < 8000 and not [n for n in names if n.startswith(".")]
    for q in out.glob("*.npy"):
        assert np.load(q).shape == (256, 256, 3)  # every file that exists is whole
    summary = json.loads((tmp_path / "j.jsonl.results.jsonl").read_text().split("\n")[-2])
    assert summary["interrupted"] is True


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
