"""Issue 27's datasets from `glshade batch`: anti-aliased colour with the geometry of the
pixel centres (masks, depth, object ids, normals) in every layout, and the extra outputs
written on request. Every file is read back with Pillow and NumPy, not glshade."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from glshade.batch import parse_job, run_batch
from glshade.batch.worker import frame_scene, load_job
from glshade.demo import icosphere

VIEWS = 3
SIZE = [40, 48]


def read(path: Path) -> np.ndarray:
    return np.asarray(PILImage.open(path))


@pytest.fixture
def balls(tmp_path):
    """Two touching balls: objects of a job, and the manifest's folder."""
    import trimesh

    v, f = icosphere(2)
    trimesh.Trimesh(v * 0.7, f, process=False).export(tmp_path / "ball.ply")
    eye = np.eye(3).tolist()
    return [
        {"mesh": "ball.ply", "pose": {"R": eye, "t": [-0.6, 0, 0]}, "obj_id": 5, "name": "a"},
        {"mesh": "ball.ply", "pose": {"R": eye, "t": [0.7, 0.2, 0.3]}, "obj_id": 9, "name": "b"},
    ]


def run(tmp_path: Path, job: dict) -> tuple[Path, list]:
    """Run one job with one worker; its manifest, and each view's scene as it rendered."""
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text(json.dumps(job) + "\n")
    summary = run_batch(manifest, workers=1, progress=False)
    assert summary.done == VIEWS and summary.exit_status == 0
    parsed = parse_job(job, 0, manifest=manifest)
    loaded = load_job(parsed.source, {})
    scenes = [
        frame_scene(loaded.scene, parsed.source, parsed.views[v], loaded) for v in range(VIEWS)
    ]
    return manifest, scenes


def assert_anti_aliased(rgb: np.ndarray, one_sample: np.ndarray, msaa: np.ndarray) -> None:
    """The colour is MSAA's, bit for bit, and differs from one sample on silhouettes."""
    np.testing.assert_array_equal(rgb, msaa)
    assert (rgb != one_sample).any(axis=2).sum() >= 10


def test_a_bop_scene_under_msaa_has_anti_aliased_rgb_and_exact_geometry(tmp_path, balls, renderer):
    job = {
        "id": "aa",
        "objects": balls,
        "cameras": {"orbit": {"views": VIEWS, "elevation": 25}},
        "size": SIZE,
        "samples": 4,
        "layout": "bop",
        "formats": ["object_id", "normals"],
        "bop": {"depth_scale": 1.0, "mm_per_unit": 100.0},
        "output": "ds",
    }
    _, scenes = run(tmp_path, job)
    root = tmp_path / "ds" / "000000"
    for v, scene in enumerate(scenes):
        one = renderer.render(scene, outputs=("object_id", "normals"))
        msaa = renderer.render_uint8(scene, samples=4)
        assert_anti_aliased(read(root / "rgb" / f"{v:06d}.png"), one.to_uint8(), msaa)
        depth = read(root / "depth" / f"{v:06d}.png").astype(np.float64)
        assert np.array_equal(depth > 0, one.mask)  # of the pixel centres, not blended
        assert np.abs(depth - one.depth * 100.0).max() <= 0.5 + 1e-3
        ids = read(root / "object_id" / f"{v:06d}.png")
        assert ids.dtype == np.uint16
        np.testing.assert_array_equal(ids, np.where(one.object_id < 0, 65535, one.object_id))
        np.testing.assert_array_equal(np.load(root / "normals" / f"{v:06d}.npy"), one.normals)
        for k in range(2):
            for kind in ("mask", "mask_visib"):
                mask = read(root / kind / f"{v:06d}_{k:06d}.png")
                assert set(np.unique(mask)) <= {0, 255}  # strictly binary
            visib = read(root / "mask_visib" / f"{v:06d}_{k:06d}.png") > 0
            np.testing.assert_array_equal(visib, one.object_id == k)


def test_files_under_msaa_have_anti_aliased_colour_and_exact_geometry(tmp_path, balls, renderer):
    job = {
        "id": "f",
        "objects": balls,
        "cameras": {"orbit": {"views": VIEWS, "elevation": 25}},
        "size": SIZE,
        "samples": 4,
        "output": "out/{view:02d}",
        "formats": ["png", "depth", "mask", "object_id", "normals"],
    }
    _, scenes = run(tmp_path, job)
    for v, scene in enumerate(scenes):
        base = tmp_path / "out" / f"{v:02d}"
        one = renderer.render(scene, outputs=("object_id", "normals"))
        msaa = renderer.render(scene, samples=4).to_uint8()  # a float target's, rounded
        assert_anti_aliased(read(Path(f"{base}.png")), one.to_uint8(), msaa)
        np.testing.assert_array_equal(np.load(f"{base}.depth.npy"), one.depth)
        np.testing.assert_array_equal(read(Path(f"{base}.mask.png")) > 0, one.mask)
        ids = read(Path(f"{base}.object_id.png"))
        assert ids.dtype == np.uint16 and set(np.unique(ids)) == {0, 1, 65535}
        np.testing.assert_array_equal(ids.astype(np.int32) - 65536 * (ids == 65535), one.object_id)
        normals = np.load(f"{base}.normals.npy")
        assert normals.dtype == np.float32 and normals.shape == (*SIZE, 3)
        np.testing.assert_array_equal(normals, one.normals)


def test_one_sample_files_are_what_they_were(tmp_path, balls, renderer):
    """Without the new keys a job renders as before: one pass, its Image as it is."""
    job = {
        "id": "p",
        "objects": balls,
        "cameras": {"orbit": {"views": VIEWS}},
        "size": SIZE,
        "output": "out/{view:02d}",
        "formats": ["png", "depth"],
    }
    _, scenes = run(tmp_path, job)
    for v, scene in enumerate(scenes):
        image = renderer.render(scene)
        np.testing.assert_array_equal(read(tmp_path / "out" / f"{v:02d}.png"), image.to_uint8())
        np.testing.assert_array_equal(np.load(tmp_path / "out" / f"{v:02d}.depth.npy"), image.depth)
