"""Issue 27's datasets from `glshade batch`: anti-aliased colour with the geometry of the
pixel centres (masks, depth, object ids, normals) in every layout, and the extra outputs
written on request. Every file is read back with Pillow and NumPy, not glshade."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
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


def read_ply(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, normals, faces) of a binary little-endian PLY of x y z nx ny nz floats
    and uchar-counted int faces, read by its header alone (not glshade's writer)."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert header[:2] == ["ply", "format binary_little_endian 1.0"]
    counts = {w[1]: int(w[2]) for w in (x.split() for x in header) if w[0] == "element"}
    props = [x.split()[-1] for x in header if x.startswith("property float")]
    assert props == ["x", "y", "z", "nx", "ny", "nz"]
    assert "property list uchar int vertex_indices" in header
    nv, nf = counts["vertex"], counts["face"]
    v = np.frombuffer(data, "<f4", nv * 6, end).reshape(nv, 6)
    f = np.frombuffer(data, [("n", "u1"), ("i", "<i4", (3,))], nf, end + nv * 24)
    assert np.all(f["n"] == 3) and len(data) == end + nv * 24 + nf * 13
    return v[:, :3].astype(float), v[:, 3:].astype(float), f["i"].astype(int)


def test_a_bop_dataset_has_its_camera_models_and_models_info(tmp_path, balls):
    import trimesh

    half_turn = [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    balls[0]["symmetries"] = {"continuous": [{"axis": [0, 0, 1]}], "discrete": [half_turn]}
    common = {"size": SIZE, "layout": "bop", "output": "ds/train_pbr"}
    cameras = {"orbit": {"views": VIEWS, "elevation": 25}}
    jobs = [
        {"id": "s1", "objects": balls, "cameras": cameras, **common},
        {"id": "s2", "objects": balls[1:], "cameras": cameras, "bop": {"scene_id": 2}, **common},
    ]
    for job in jobs:
        job["bop"] = {"mm_per_unit": 50.0, "depth_scale": 0.5, **job.get("bop", {})}
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text("".join(json.dumps(j) + "\n" for j in jobs))
    assert run_batch(manifest, workers=1, progress=False).exit_status == 0
    dataset = tmp_path / "ds"
    camera = json.loads((dataset / "camera.json").read_text())
    scene_camera = json.loads((dataset / "train_pbr" / "000000" / "scene_camera.json").read_text())
    K = np.array(scene_camera["0"]["cam_K"]).reshape(3, 3)
    assert camera == {
        "cx": K[0, 2], "cy": K[1, 2], "depth_scale": 0.5, "fx": K[0, 0], "fy": K[1, 1],
        "height": SIZE[0], "width": SIZE[1],
    }  # fmt: skip
    ball = trimesh.load(tmp_path / "ball.ply", process=False)
    info = json.loads((dataset / "models" / "models_info.json").read_text())
    assert sorted(info) == ["5", "9"]  # the two jobs' ids, merged
    for obj_id in (5, 9):
        v, n, f = read_ply(dataset / "models" / f"obj_{obj_id:06d}.ply")
        np.testing.assert_allclose(v, ball.vertices * 50.0, rtol=1e-6, atol=1e-4)  # mm
        np.testing.assert_array_equal(f, ball.faces)
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
        entry = info[str(obj_id)]
        d = np.sqrt(((v[:, None] - v[None]) ** 2).sum(-1)).max()
        assert entry["diameter"] == pytest.approx(d, rel=1e-6)
        for k, axis in enumerate("xyz"):
            assert entry[f"min_{axis}"] == pytest.approx(v[:, k].min(), abs=1e-4)
            assert entry[f"size_{axis}"] == pytest.approx(np.ptp(v[:, k]), abs=1e-4)
    assert info["5"]["symmetries_continuous"] == [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]
    assert info["5"]["symmetries_discrete"] == [[x for row in half_turn for x in row]]
    assert "symmetries_continuous" not in info["9"] and "symmetries_discrete" not in info["9"]
    files = sorted(p for p in dataset.rglob("*") if p.is_file() and "train_pbr" not in p.parts)
    before = {p: p.read_bytes() for p in files}
    assert run_batch(manifest, workers=1, resume=True, progress=False).exit_status == 0
    assert {p: p.read_bytes() for p in files} == before  # a resume writes them again, alike
    assert not [p for p in (dataset / "models").iterdir() if p.name.startswith(".")]


def test_symmetries_are_checked_and_only_for_bop():
    objects = [{"mesh": "m.ply", "symmetries": {"discrete": [np.diag([2, 1, 1, 1]).tolist()]}}]
    with pytest.raises(ValueError, match=r"^objects\[0\]\.symmetries\.discrete\[0\]: not rigid"):
        parse_job({"objects": objects, "layout": "bop"}, 0)
    axis = [{"mesh": "m.ply", "symmetries": {"continuous": [{"axis": [0, 0, 0]}]}}]
    with pytest.raises(ValueError, match=r"continuous\[0\]\.axis: must be a nonzero"):
        parse_job({"objects": axis, "layout": "bop"}, 0)
    with pytest.raises(ValueError, match=r'^objects\[0\]\.symmetries: only with "layout": "bop"'):
        parse_job({"objects": [{"mesh": "m.ply", "symmetries": {}}]}, 0)


def test_coco_annotations_decode_to_the_object_ids_with_pycocotools(tmp_path, balls):
    from pycocotools.coco import COCO

    orbit = {"orbit": {"views": VIEWS, "elevation": 25}}
    common = {"objects": balls, "cameras": orbit, "size": SIZE, "samples": 4}
    jobs = [
        {"id": "c", **common, "layout": "coco", "formats": ["object_id"], "output": "coco"},
        {"id": "b", **common, "layout": "bop", "bop": {"coco": True}, "output": "bop/train"},
    ]
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text("".join(json.dumps(j) + "\n" for j in jobs))
    assert run_batch(manifest, workers=1, progress=False).exit_status == 0
    for path, ids_of in (
        (tmp_path / "coco" / "annotations.json", lambda im: tmp_path / "coco" / im["file_name"]),
        (tmp_path / "bop" / "train" / "000000" / "scene_gt_coco.json", None),
    ):
        api = COCO(str(path))
        assert {c["id"]: c["name"] for c in api.loadCats(api.getCatIds())} == {5: "a", 9: "b"}
        assert sorted(api.getImgIds()) == list(range(VIEWS))
        for im in api.loadImgs(api.getImgIds()):
            assert (im["height"], im["width"]) == tuple(SIZE)
            rgb = read(path.parent / im["file_name"])  # the image the record names
            assert rgb.shape == (*SIZE, 3)
            anns = api.loadAnns(api.getAnnIds(imgIds=[im["id"]]))
            assert [a["category_id"] for a in anns] == [5, 9]
            for k, a in enumerate(anns):
                if ids_of is None:  # BOP: the visible mask of object k
                    visible = read(path.parent / "mask_visib" / f"{im['id']:06d}_{k:06d}.png") > 0
                else:
                    name = str(ids_of(im)).replace(".png", ".object_id.png")
                    visible = read(Path(name)) == k
                decoded = api.annToMask(a).astype(bool)
                np.testing.assert_array_equal(decoded, visible)
                rows, cols = np.nonzero(visible)
                x, y = cols.min(), rows.min()
                assert a["bbox"] == [x, y, cols.max() - x + 1, rows.max() - y + 1]
                assert a["area"] == visible.sum() and a["iscrowd"] == 0
    coco = json.loads((tmp_path / "coco" / "annotations.json").read_text())
    assert [a["id"] for a in coco["annotations"]] == list(range(1, 2 * VIEWS + 1))


def _bench_datasets():
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts" / "bench_datasets.py"
    spec = importlib.util.spec_from_file_location("bench_datasets", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_docs_example_is_the_benchmarks_job(tmp_path):
    text = (Path(__file__).resolve().parents[1] / "docs" / "batch.md").read_text()
    block = text.split("### A dataset from end to end", 1)[1].split("```json\n", 1)[1]
    documented = json.loads(block.split("```", 1)[0])
    assert documented == _bench_datasets().job(tmp_path, 50, [480, 640], 4, True)


def test_the_end_to_end_dataset_reads_back_by_bop_and_pycocotools(tmp_path, renderer):
    """The docs' job, small (6 views, 96 x 128): four objects placed at random, random
    lights and materials, image backgrounds, MSAA; BOP and COCO read back."""
    from pycocotools.coco import COCO

    views, size = 6, [96, 128]
    manifest = _bench_datasets().build(tmp_path, views, size, 4, True)
    assert run_batch(manifest, workers=2, progress=False).exit_status == 0
    root = tmp_path / "dataset" / "train_pbr" / "000000"
    records = {}
    for line in (root / "cameras.jsonl").read_text().splitlines():
        record = json.loads(line)
        records[record["view"]] = record
    raw = json.loads(manifest.read_text())
    parsed = parse_job(raw, 0, manifest=manifest)
    loaded = load_job(parsed.source, {})
    gts = json.loads((root / "scene_gt.json").read_text())
    api = COCO(str(root / "scene_gt_coco.json"))
    blended = 0
    for v in range(views):
        view = {**parsed.views[v], **records[v]["draw"]}
        scene = frame_scene(loaded.scene, parsed.source, view, loaded)
        one = renderer.render(scene, outputs=("object_id",))
        anns = {a["category_id"]: a for a in api.loadAnns(api.getAnnIds(imgIds=[v]))}
        for k, (gt, obj) in enumerate(zip(gts[str(v)], scene.items, strict=True)):
            name = f"{v:06d}_{k:06d}.png"
            mask, visib = read(root / "mask" / name), read(root / "mask_visib" / name)
            assert set(np.unique(mask)) <= {0, 255} and set(np.unique(visib)) <= {0, 255}
            alone = renderer.render(scene.replace(objects=[obj])).mask  # each object alone
            np.testing.assert_array_equal(mask > 0, alone)
            np.testing.assert_array_equal(visib > 0, one.object_id == k)
            K, R, t = scene.camera.opencv()
            np.testing.assert_allclose(
                np.reshape(gt["cam_R_m2c"], (3, 3)), R @ obj.pose[:3, :3], atol=1e-12
            )
            np.testing.assert_allclose(gt["cam_t_m2c"], (R @ obj.pose[:3, 3] + t) * 1000, atol=1e-9)
            if visib.any():
                decoded = api.annToMask(anns[gt["obj_id"]]).astype(bool)
                np.testing.assert_array_equal(decoded, visib > 0)
        rgb = read(root / "rgb" / f"{v:06d}.png").astype(int)
        edge = one.mask != np.roll(one.mask, 1, axis=1)
        sharp = np.where(one.mask[..., None], one.to_uint8(), 0).astype(int)
        blended += int((np.abs(rgb - sharp).max(axis=2)[edge & one.mask] > 2).sum())
    assert blended > 20  # silhouettes anti-aliased: neither the object's colour nor the image's


def test_the_bop_frame_benchmarks_stages_name_functions_that_exist():
    """bench_datasets.py --bop-frame wraps each stage's function where its caller looks it
    up: a function renamed or moved would stop the script (it once did), so each must be
    there."""
    from glshade import bop, image
    from glshade.batch import worker

    owners = {"renderer": glshade.Renderer, "bop": bop, "image": image, "worker": worker}
    for owner, name, _ in _bench_datasets().STAGES:
        assert callable(getattr(owners[owner], name, None)), f"{owner}.{name}"
