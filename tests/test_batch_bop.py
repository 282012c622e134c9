"""`"layout": "bop"`: a BOP scene written by `glshade batch` with two workers, read back
by the format's own definitions; its JSON files merged from per-frame records, and a
resumed run merges with what is there."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

import glshade
from glshade.batch import parse_job
from glshade.batch.worker import frame_scene, load_job
from glshade.cli import main
from glshade.demo import icosphere

from .test_bop import dilate

VIEWS = 40  # more than one chunk of 32, so both workers render frames of the scene
MM = 100.0  # mm per scene unit


def read(path: Path) -> np.ndarray:
    return np.asarray(PILImage.open(path))


def test_a_bop_scene_written_by_two_workers_reads_back(tmp_path, renderer):
    import trimesh

    v, f = icosphere(2)
    trimesh.Trimesh(v * 0.7, f, process=False).export(tmp_path / "ball.ply")
    job = {
        "id": "bop",
        "objects": [
            {"mesh": "ball.ply", "pose": {"R": np.eye(3).tolist(), "t": [-1, 0, 0]}, "obj_id": 5},
            {"mesh": "ball.ply", "pose": {"R": np.eye(3).tolist(), "t": [1, 0.3, 0]}, "obj_id": 9},
        ],
        "cameras": {"orbit": {"views": VIEWS, "elevation": [10, 40], "random": 1}},
        "size": [24, 32],
        "layout": "bop",
        "bop": {"depth_scale": 0.1, "mm_per_unit": MM, "scene_id": 3},
        "output": "data/train",
    }
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text(json.dumps(job) + "\n")
    assert main(["batch", str(manifest), "--workers", "2", "--no-progress"]) == 0
    records = [json.loads(x) for x in Path(f"{manifest}.results.jsonl").read_text().splitlines()]
    assert records[0]["args"]["workers"] == 2 and records[-1]["done"] == VIEWS
    root = tmp_path / "data" / "train" / "000003"
    cameras = json.loads((root / "scene_camera.json").read_text())
    gts = json.loads((root / "scene_gt.json").read_text())
    infos = json.loads((root / "scene_gt_info.json").read_text())
    assert sorted(map(int, cameras)) == sorted(map(int, gts)) == list(range(VIEWS))
    assert len((root / "cameras.jsonl").read_text().splitlines()) == VIEWS
    parsed = parse_job(job, 0, manifest=manifest)
    base = load_job(parsed.source, {}).scene
    for im_id in (0, 17, VIEWS - 1):
        key = str(im_id)
        K = np.array(cameras[key]["cam_K"]).reshape(3, 3)
        assert [g["obj_id"] for g in gts[key]] == [5, 9]
        scene = frame_scene(base, parsed.source, parsed.views[im_id])
        image = renderer.render(scene)
        depth = read(root / "depth" / f"{im_id:06d}.png").astype(np.float64)
        scale = cameras[key]["depth_scale"]
        assert scale == 0.1
        assert np.abs(depth * scale - image.depth * MM).max() <= scale / 2 + 1e-3
        assert np.array_equal(depth > 0, image.mask)
        np.testing.assert_array_equal(read(root / "rgb" / f"{im_id:06d}.png"), image.to_uint8())
        for gt_id, (gt, obj) in enumerate(zip(gts[key], scene.items, strict=True)):
            name = f"{im_id:06d}_{gt_id:06d}.png"
            mask = read(root / "mask" / name) > 0
            visib = read(root / "mask_visib" / name) > 0
            R, t = np.array(gt["cam_R_m2c"]).reshape(3, 3), np.array(gt["cam_t_m2c"])
            x = (obj.mesh.vertices * MM) @ R.T + t
            uv = x[:, :2] / x[:, 2:] @ K[:2, :2].T + K[:2, 2]
            rows, cols = np.rint(uv[:, 1]).astype(int), np.rint(uv[:, 0]).astype(int)
            inside = (rows >= 0) & (rows < 24) & (cols >= 0) & (cols < 32)
            assert inside.mean() > 0.9
            assert dilate(mask)[rows[inside], cols[inside]].all()  # model points in the mask
            info = infos[key][gt_id]
            assert info["px_count_all"] == mask.sum() > 0
            assert info["px_count_visib"] == visib.sum() and not (visib & ~mask).any()
    assert not list(root.rglob(".*.png*"))  # no temporary file left
    # a resumed run renders what is missing and merges with what is there
    (root / "rgb" / f"{7:06d}.png").unlink()
    before = json.loads((root / "scene_gt.json").read_text())
    assert main(["batch", str(manifest), "--workers", "2", "--no-progress", "--resume"]) == 0
    records = [json.loads(x) for x in Path(f"{manifest}.results.jsonl").read_text().splitlines()]
    assert records[-1]["done"] == 1 and records[-1]["skipped"] == VIEWS - 1
    assert json.loads((root / "scene_gt.json").read_text()) == before
    assert (root / "rgb" / f"{7:06d}.png").is_file()
    assert glshade.bop.read_scene_json(root)["scene_camera.json"].keys() == cameras.keys()


def test_bop_layout_keys_are_checked():
    import pytest

    base = {"scene": "demo", "layout": "bop"}
    for raw, message in (
        (dict(base, formats=["png"]), r"^formats: the bop layout writes"),
        (dict(base, formats=["object_id", "depth"]), r"^formats: .* got 'depth'"),
        (dict(base, output="x/{view}"), r"^output: the bop layout's output"),
        ({"scene": "demo", "bop": {"scene_id": 1}}, r'^bop: only with "layout": "bop"'),
        (dict(base, bop={"depth_scale": 0}), r"^bop\.depth_scale: .* must be > 0"),
        (dict(base, bop={"scene": 1}), r"^bop\.scene: unknown key; did you mean 'scene_id'"),
    ):
        with pytest.raises(ValueError, match=message):
            parse_job(raw, 0)
    job = parse_job(dict(base, bop={"scene_id": 12}, output="ds/{id}"), 0)
    assert job.outputs(4) == ["ds/job0/000012/depth/000004.png", "ds/job0/000012/rgb/000004.png"]


def test_a_killed_bop_frame_leaves_no_temporary_file(tmp_path):
    from glshade.batch.engines import remove_frame_temporaries

    job = parse_job({"scene": "demo", "layout": "bop", "output": str(tmp_path)}, 0)
    root = Path(job.root)
    left = [
        root / "rgb" / ".000004.png.abc.png",
        root / "depth" / ".000004.png.abc.png",
        root / "mask" / ".000004_000001.png.x1.png",
        root / "mask_visib" / ".000004_000000.png.x2.png",
    ]
    kept = [root / "mask" / ".000014_000001.png.x3.png", root / "mask" / "000004_000001.png"]
    for path in left + kept:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"")
    remove_frame_temporaries(job, 4)
    assert not any(p.exists() for p in left) and all(p.exists() for p in kept)
