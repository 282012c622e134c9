"""Randomisation as data (issue 27, item 2): per-view lights, materials and backgrounds;
image backgrounds; the ``randomize`` block's draws (placement on a plane without
interpenetration, lights, materials, background images), the same on 1 or 2 workers and
on resume, recorded in cameras.jsonl so a frame renders again from its record alone."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from glshade.batch import parse_job, run_batch
from glshade.batch.worker import frame_background, frame_scene, job_draw, load_job
from glshade.demo import icosphere

SIZE = [36, 44]
EYE = np.eye(3).tolist()


def read(path: Path) -> np.ndarray:
    return np.asarray(PILImage.open(path))


@pytest.fixture
def folder(tmp_path):
    """Two balls of radii 0.3 and 0.5 (PLY), two background images, in one folder."""
    import trimesh

    v, f = icosphere(2)
    for name, r in (("small.ply", 0.3), ("big.ply", 0.5)):
        trimesh.Trimesh(v * r, f, process=False).export(tmp_path / name)
    (tmp_path / "bg").mkdir()
    rng = np.random.default_rng(0)
    for name, shape in (("a.png", (30, 50, 3)), ("b.jpg", (60, 40, 3))):
        pixels = rng.integers(0, 256, shape, dtype=np.uint8)
        PILImage.fromarray(pixels).save(tmp_path / "bg" / name)
    return tmp_path


MATERIAL = {"kd": [0.5, 0.5, 0.5], "ks": [0.4, 0.4, 0.4], "ncoeff": 10}


def objects() -> list[dict]:
    pose = {"R": EYE, "t": [0, 0, 0]}
    return [
        {"mesh": "small.ply", "pose": pose, "obj_id": 1, "material": MATERIAL},
        {"mesh": "big.ply", "pose": pose, "obj_id": 2, "material": MATERIAL},
        {"mesh": "small.ply", "pose": pose, "obj_id": 3, "material": MATERIAL},
    ]


CAMERA = {"C": [0, -4, 3], "K": [0, 0, 0], "u": [0, 0, 1]}
RANDOMIZE = {
    "seed": 11,
    "placement": {"centre": [0, 0, 0], "normal": [0, 0, 1], "extent": [1.0, 0.8], "gap": 0.01},
    "lights": {
        "count": [1, 3],
        "types": ["point", "spot", "directional"],
        "distance": [3, 5],
        "elevation": [30, 70],
        "colour": [[0.6, 0.7, 0.8], [1, 1, 1]],
        "intensity": [0.5, 1.2],
    },
    "materials": {"kd": 0.3, "ks": 0.2, "ncoeff": 0.5},
    "backgrounds": "bg",
}


def scene_of(manifest: Path, job: dict, view: int):
    parsed = parse_job(job, 0, manifest=manifest)
    loaded = load_job(parsed.source, {})
    cache: dict = {}
    drawn = job_draw(parsed, view, loaded, cache)
    v = {**parsed.views[view], **drawn}
    scene = frame_scene(loaded.scene, parsed.source, v, loaded)
    return parsed, scene, drawn, frame_background(parsed, v, scene, cache)


def test_a_views_own_lights_materials_and_background_are_the_jobs_keys_per_view(folder, renderer):
    manifest = folder / "j.jsonl"
    lights = [{"type": "directional", "direction": [0, 1, -1], "intensity": [0.9, 0.8, 0.7]}]
    material = {"kd": [0.9, 0.1, 0.1], "ncoeff": 4}
    per_view = {"objects": objects()[:2], "size": SIZE, "cameras": [
        CAMERA, dict(CAMERA, lights=lights, materials=[material, None], background=[0, 0, 1]),
    ]}  # fmt: skip
    whole = {
        "objects": [dict(objects()[0], material=material), objects()[1]],
        "size": SIZE,
        "camera": CAMERA,
        "lights": lights,
        "background": [0, 0, 1],
    }
    _, by_view, _, _ = scene_of(manifest, per_view, 1)
    _, by_job, _, _ = scene_of(manifest, whole, 0)
    _, plain, _, _ = scene_of(manifest, per_view, 0)
    a, b = renderer.render(by_view), renderer.render(by_job)
    np.testing.assert_array_equal(a.color, b.color)
    assert not np.array_equal(a.color, renderer.render(plain).color)  # view 0 keeps the job's
    spot = {"type": "spot", "position": [0, 0, 1], "direction": [0, 0, -1]}
    spot.update(inner=40, outer=20)  # inner past outer: the light refuses it
    for bad, message in (
        (
            dict(CAMERA, materials=[material]),
            r"cameras\[0\]\.materials: one material \(or null\) per",
        ),
        (dict(CAMERA, lights=[spot]), r"cameras\[0\]\.lights\[0\]\."),
        (dict(CAMERA, background="sky.gif"), r"cameras\[0\]\.background: a colour or a PNG"),
    ):
        with pytest.raises(ValueError, match=message):
            parse_job(dict(per_view, cameras=[bad]), 0, manifest=manifest)


@pytest.mark.parametrize("samples", [1, 4])
def test_an_image_background_is_behind_the_objects(folder, renderer, samples):
    manifest = folder / "j.jsonl"
    near = {"C": [0, -1.6, 1.2], "K": [0, 0, 0], "u": [0, 0, 1]}
    job = {"objects": objects()[1:2], "size": SIZE, "camera": near, "samples": samples}
    _, scene, _, background = scene_of(manifest, dict(job, background="bg/b.jpg"), 0)
    with PILImage.open(folder / "bg" / "b.jpg") as im:  # 40 x 60: scaled to cover 44 x 36
        scaled = np.asarray(im.convert("RGB").resize((44, 66), PILImage.Resampling.BILINEAR))
    expected = scaled[15:51] / 255.0  # the middle rows, cropped
    np.testing.assert_allclose(background, expected, atol=1e-6)
    parsed = parse_job(dict(job, background="bg/b.jpg"), 0, manifest=manifest)
    from glshade.batch.worker import render_frame

    rgb = render_frame(renderer, parsed, scene, [1], background)
    one = renderer.render(scene)
    plain = renderer.render(scene, samples=samples).to_uint8()
    assert rgb.dtype == np.uint8
    empty = ~one.mask & (plain == 255).all(axis=2)  # the white background's pixels
    np.testing.assert_array_equal(rgb[empty], np.rint(expected[empty] * 255))
    m = one.mask
    core = m & np.roll(m, 1, 0) & np.roll(m, -1, 0) & np.roll(m, 1, 1) & np.roll(m, -1, 1)
    np.testing.assert_array_equal(rgb[core], plain[core])  # the objects' colour, as it was
    assert core.sum() > 100 and empty.sum() > 200


def test_placement_rests_objects_on_the_plane_without_interpenetration(folder):
    manifest = folder / "j.jsonl"
    job = {"objects": objects(), "size": SIZE, "cameras": [CAMERA] * 12, "randomize": RANDOMIZE}
    radii = [0.3, 0.5, 0.3]
    seen = set()
    for view in range(12):
        _, scene, drawn, _ = scene_of(manifest, job, view)
        centres = []
        for obj in scene.items:
            world = obj.mesh.vertices @ obj.pose[:3, :3].T + obj.pose[:3, 3]
            assert world[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # resting on z = 0
            centre = world.mean(axis=0)  # an icosphere's vertices: centred on the ball's
            assert abs(centre[0]) <= 1.0 + 1e-9 and abs(centre[1]) <= 0.8 + 1e-9
            centres.append(centre)
        for i in range(3):
            for j in range(i):
                gap = np.linalg.norm(centres[i] - centres[j]) - radii[i] - radii[j]
                assert gap >= 0.01 - 1e-6  # the balls never meet
        seen.add(json.dumps(drawn["poses"]))
        for light in drawn["lights"]:
            assert light["type"] in ("point", "spot", "directional")
            if light["type"] != "directional":
                assert 3 - 1e-9 <= np.linalg.norm(light["position"]) <= 5 + 1e-9
                elevation = np.degrees(
                    np.arcsin(light["position"][2] / np.linalg.norm(light["position"]))
                )
                assert 30 - 1e-6 <= elevation <= 70 + 1e-6
            rgb = np.array(light["intensity"])
            assert np.all(rgb >= np.array([0.6, 0.7, 0.8]) * 0.5 - 1e-9) and np.all(
                rgb <= 1.2 + 1e-9
            )
        assert 1 <= len(drawn["lights"]) <= 3
        for m in drawn["materials"]:
            assert np.all(np.abs(np.array(m["kd"]) / 0.5 - 1) <= 0.3 + 1e-9)
            assert np.all(np.abs(np.array(m["ks"]) / 0.4 - 1) <= 0.2 + 1e-9)
            assert abs(m["ncoeff"] / 10 - 1) <= 0.5 + 1e-9
        assert drawn["background"] in {str(folder / "bg" / "a.png"), str(folder / "bg" / "b.jpg")}
    assert len(seen) == 12  # each view its own placement
    tight = dict(RANDOMIZE, placement={"extent": [0.1, 0.1], "tries": 5})
    with pytest.raises(ValueError, match=r"objects\[1\] found no free place in 5 draws"):
        scene_of(manifest, dict(job, randomize=tight), 0)


def opencv_views(n: int) -> list[dict]:
    """n OpenCV cameras about the plane (a record's K, R, t make the same camera)."""
    import glshade

    views = []
    for k in range(n):
        a = 2 * np.pi * k / n
        c = glshade.Camera.look_at(
            [4 * np.cos(a), 4 * np.sin(a), 3], [0, 0, 0], [0, 0, 1], 50, 36, 44, *SIZE
        )
        K, R, t = c.opencv()
        views.append({"K": K.tolist(), "R": R.tolist(), "t": t.tolist()})
    return views


VIEWS = 34  # two chunks (32 and 2): both workers render


def dataset_jobs() -> list[dict]:
    common = {"objects": objects(), "size": SIZE, "randomize": RANDOMIZE, "samples": 2}
    return [
        {"id": "files", **common, "cameras": opencv_views(VIEWS), "output": "out/{view:03d}",
         "formats": ["png", "depth", "object_id"]},
        {"id": "bop", **common, "cameras": {"orbit": {"views": VIEWS, "elevation": 35}},
         "layout": "bop", "output": "ds/train", "bop": {"mm_per_unit": 100}},
    ]  # fmt: skip


def copy_of(folder: Path, name: str) -> Path:
    import shutil

    target = folder / name
    target.mkdir()
    for item in ("small.ply", "big.ply", "bg"):
        (shutil.copytree if item == "bg" else shutil.copy)(folder / item, target / item)
    (target / "j.jsonl").write_text("".join(json.dumps(j) + "\n" for j in dataset_jobs()))
    return target


def snapshot(root: Path) -> dict[str, bytes]:
    """Every output's bytes; the journals left out, JSON Lines files as sorted lines
    (workers append in their own order) with the folder's own path taken out."""
    out = {}
    for p in sorted(root.rglob("*")):
        if not p.is_file() or p.name.endswith("results.jsonl") or p.name == "j.jsonl":
            continue
        data = p.read_bytes().replace(str(root).encode(), b"ROOT")
        if p.suffix == ".jsonl":
            lines = {json.dumps(json.loads(x), sort_keys=True) for x in data.decode().splitlines()}
            data = "\n".join(sorted(lines)).encode()
        out[str(p.relative_to(root))] = data
    return out


def test_one_seed_one_dataset_on_1_or_2_workers_and_on_a_resume_after_sigint(folder):
    one, two, stopped = (copy_of(folder, name) for name in ("one", "two", "stopped"))
    assert run_batch(one / "j.jsonl", workers=1, progress=False).exit_status == 0
    assert run_batch(two / "j.jsonl", workers=2, progress=False).exit_status == 0
    command = [
        sys.executable,
        "-m",
        "glshade.cli",
        "batch",
        str(stopped / "j.jsonl"),
        "--workers",
        "2",
    ]
    p = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((stopped / "out").glob("*.png"))) < 4:
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert len(list((stopped / "out").glob("*.object_id.png"))) < VIEWS  # it stopped midway
    resumed = subprocess.run([*command, "--resume"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    a, b, c = snapshot(one), snapshot(two), snapshot(stopped)
    # files: png, depth, object_id a view; bop: rgb, depth and 3 + 3 masks a view, the
    # scene's 3 JSON files and records; the dataset's camera.json, 3 models, models_info;
    # the 4 inputs
    assert len(a) == 3 * VIEWS + 1 + 8 * VIEWS + 5 + 5 + 4
    assert a == b
    for name in a:  # the resume rendered again what the stop left; cameras.jsonl has both
        if not name.endswith("cameras.jsonl"):
            assert c[name] == a[name], name
    assert c.keys() == a.keys()


def test_a_frame_renders_again_from_its_record_alone(folder, renderer):
    from glshade.batch.worker import render_chunk

    root = copy_of(folder, "once")
    assert run_batch(root / "j.jsonl", workers=1, progress=False).exit_status == 0
    records = [json.loads(x) for x in (root / "out" / "cameras.jsonl").read_text().splitlines()]
    job = dataset_jobs()[0]
    for record in records[:: VIEWS // 4]:
        draw = record["draw"]
        assert set(draw) == {"poses", "lights", "materials", "background"}
        view = {"K": record["K"], "R": record["R"], "t": record["t"], **draw}
        again = {k: v for k, v in job.items() if k not in ("randomize", "cameras", "id")}
        again.update(cameras=[view], output="again/{view:03d}")
        parsed = parse_job(again, 0, manifest=root / "j.jsonl")
        ((status, _, image, _, _),) = render_chunk(renderer, {}, parsed, [0])
        assert status == "done"
        k = record["view"]
        np.testing.assert_array_equal(image.to_uint8(), read(root / "out" / f"{k:03d}.png"))
        ids = read(root / "out" / f"{k:03d}.object_id.png")
        np.testing.assert_array_equal(image.object_id.astype(np.uint16), ids)
