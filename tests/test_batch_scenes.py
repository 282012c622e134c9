"""`glshade batch` scenes: one scene path (glshade.load_scene, make_scene) with the
default light per view, light types, posed objects, OpenCV and GL cameras, orbit
options, and every frame's camera in cameras.jsonl."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade.batch import job_scene, parse_job, run_batch, view_camera
from glshade.batch.worker import frame_scene, load_job
from glshade.demo import icosphere, write_textured_glb


def write_jobs(path: Path, jobs: list) -> Path:
    path.write_text("\n".join(json.dumps(j) for j in jobs) + "\n")
    return path


def png(path: Path) -> np.ndarray:
    return np.asarray(PILImage.open(path))


@pytest.fixture
def ball(tmp_path):
    import trimesh

    v, f = icosphere(2)
    trimesh.Trimesh(v, f, process=False).export(tmp_path / "ball.ply")
    return tmp_path / "ball.ply"


def cameras_lines(path: Path) -> dict:
    """The last line of each (id, view) of a cameras.jsonl."""
    out = {}
    for line in path.read_text().splitlines():
        rec = json.loads(line)
        out[(rec["id"], rec["view"])] = rec
    return out


# -- 1. one scene path, the default light ------------------------------------------


def test_a_mesh_without_lights_gets_the_default_light_of_each_view(tmp_path, ball, renderer):
    glb = tmp_path / "three.glb"
    write_textured_glb(glb, 3)
    manifest = write_jobs(
        tmp_path / "jobs.jsonl",
        [
            {
                "id": "ball",
                "mesh": "ball.ply",
                "size": [32, 40],
                "output": "out/ball/{view}",
                "cameras": {"orbit": {"views": 2}},
            },
            {
                "id": "glb",
                "mesh": "three.glb",
                "size": [32, 40],
                "output": "out/glb",
                "formats": ["png", "mask"],
            },
        ],
    )
    s = run_batch(manifest, workers=1, progress=False)
    assert s.done == 3 and not s.failed_jobs
    jobs = [
        parse_job(json.loads(x), k, manifest=manifest)
        for k, x in enumerate(manifest.read_text().splitlines())
    ]
    for view in (0, 1):
        job = jobs[0]
        base = job_scene(job.source, {})
        scene = frame_scene(base, job.source, job.views[view])
        camera = view_camera(base, job.views[view])
        # the CLI's way: glshade.load_scene's objects through make_scene with the camera
        cli = glshade.make_scene(glshade.load_scene(ball).items, camera=camera)
        assert np.allclose(scene.lights[0].position, cli.lights[0].position)
        want = renderer.render(cli, job.options).to_uint8()
        got = png(tmp_path / "out" / "ball" / f"{view}.png")
        np.testing.assert_array_equal(got, want)
        assert got.std() > 5  # lit, not a flat silhouette
    lights = [frame_scene(base, jobs[0].source, jobs[0].views[v]).lights[0] for v in (0, 1)]
    assert not np.allclose(lights[0].position, lights[1].position)  # it follows the camera
    # a glTF of three posed nodes renders whole: three objects, each one in the mask
    scene = job_scene(jobs[1].source, {})
    assert len(scene.items) == 3
    image = renderer.render(scene, outputs=("object_id",))
    assert set(np.unique(image.object_id)) == {-1, 0, 1, 2}
    np.testing.assert_array_equal(png(tmp_path / "out" / "glb.mask.png") > 0, image.mask)
    np.testing.assert_array_equal(png(tmp_path / "out" / "glb.png"), image.to_uint8())


def test_a_material_override_keeps_the_mesh_and_its_normals(tmp_path):
    obj = tmp_path / "quad.obj"
    lines = ["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "vn 0 0.6 0.8"]
    obj.write_text("\n".join(lines + ["f 1//1 2//1 3//1", "f 1//1 3//1 4//1"]) + "\n")
    job = parse_job({"mesh": str(obj), "material": {"kd": [1, 0, 0], "ncoeff": 3}}, 0)
    scene = job_scene(job.source, {})
    mesh = scene.items[0].mesh
    assert mesh.normals is not None and np.allclose(mesh.normals, [0, 0.6, 0.8])
    material = scene.items[0].material
    assert material is not None
    assert np.allclose(material.kd, [1, 0, 0]) and material.ncoeff == 3
    assert np.allclose(material.ka, glshade.load_scene(obj).items[0].material.ka)


# -- 2. light types -----------------------------------------------------------------


def test_light_types_in_the_manifest(tmp_path, renderer):
    lights = [
        {"type": "directional", "direction": [0, 1, -1], "intensity": [0.5, 0.5, 0.5]},
        {"type": "spot", "position": [0, -4, 1], "direction": [0, 1, 0], "inner": 10, "outer": 20},
        {"position": [3, -3, 3]},
    ]
    manifest = write_jobs(
        tmp_path / "jobs.jsonl",
        [{"id": "lit", "scene": "demo", "size": [30, 30], "lights": lights, "output": "lit"}],
    )
    s = run_batch(manifest, workers=1, progress=False)
    assert s.done == 1 and not s.failed_jobs
    job = parse_job({"scene": "demo", "size": [30, 30], "lights": lights}, 0)
    scene = frame_scene(job_scene(job.source, {}), job.source, job.views[0])
    assert [type(x) for x in scene.lights] == [
        glshade.DirectionalLight,
        glshade.SpotLight,
        glshade.PointLight,
    ]
    assert (scene.lights[1].inner, scene.lights[1].outer) == (10.0, 20.0)
    np.testing.assert_array_equal(png(tmp_path / "lit.png"), renderer.render(scene).to_uint8())


@pytest.mark.parametrize(
    ("light", "message"),
    [
        (
            {"type": "spot", "position": [0, 0, 1], "direction": [0, 0, -1], "outer": 5},
            r"^lights\[0\]\.inner: missing",
        ),
        ({"type": "directional", "direction": [0, 0, 0]}, r"^lights\[0\]\.direction: must be"),
        (
            {"position": [0, 0, 1], "direction": [0, 0, 1]},
            r"^lights\[0\]\.direction: not a key of a point light",
        ),
        ({"type": "sun", "direction": [0, 0, 1]}, r"^lights\[0\]\.type: choose from point"),
        (
            {
                "type": "spot",
                "position": [0, 0, 1],
                "direction": [0, 0, -1],
                "inner": 30,
                "outer": 20,
            },
            r"^lights\[0\]\.inner: cone half-angle",
        ),
        (
            {"type": "directional", "direction": [0, 0, 1], "colour": [1, 1, 1]},
            r"^lights\[0\]\.colour: unknown key",
        ),
    ],
)
def test_bad_lights_name_their_path(light, message):
    with pytest.raises(ValueError, match=message):
        parse_job({"scene": "demo", "lights": [light]}, 0)


# -- 3. confinement ----------------------------------------------------------------


def test_untrusted_assets_through_the_batch(tmp_path, ball):
    from glshade.cli import main

    from .test_untrusted import SENTINEL, bomb_png, no_sentinel_in, write_obj

    root, secret = tmp_path / "jobs", tmp_path / "secret"
    for folder in (root / "evil", root / "bombs", secret):
        folder.mkdir(parents=True)
    (secret / "secret.png").write_bytes(glshade.image.encode_png(np.zeros((4, 4, 3), np.uint8)))
    import trimesh

    v, f = icosphere(1)
    text = trimesh.exchange.obj.export_obj(trimesh.Trimesh(v, f, process=False))
    (secret / "ball.obj").write_bytes(text.encode() + b"\n# " + SENTINEL + b"\n")
    (root / "link.obj").symlink_to(secret / "ball.obj")
    (root / "ball.ply").write_bytes(ball.read_bytes())
    write_obj(root / "evil", "quad.mtl", "../../secret/secret.png")  # its MTL looks out
    bomb_png(root / "bombs" / "bomb.png", 12_000)
    write_obj(root / "bombs", "quad.mtl", "bomb.png")
    header = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nelement face 2147483648\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    (root / "huge.ply").write_bytes(header.encode() + bytes(1024 - len(header)))
    names = {
        "good": "ball.ply",
        "outside": "../secret/ball.obj",
        "absolute": str(secret / "ball.obj"),
        "link": "link.obj",
        "mtl": "evil/quad.obj",
        "bomb": "bombs/quad.obj",
        "huge": "huge.ply",
    }
    jobs = [{"id": k, "mesh": v, "size": [16, 16], "output": f"out/{k}"} for k, v in names.items()]
    manifest = write_jobs(root / "jobs.jsonl", jobs)
    assert main(["batch", str(manifest), "--workers", "1", "--no-progress"]) == 1
    records = [json.loads(x) for x in (root / "jobs.jsonl.results.jsonl").read_text().splitlines()]
    failed = {r["id"]: r["error"] for r in records if r.get("status") == "failed"}
    done = {r["id"] for r in records if r.get("status") == "done"}
    assert done == {"good"} and set(failed) == set(names) - {"good"}
    resolved = str((secret / "ball.obj").resolve())
    for k in ("outside", "absolute", "link"):  # the manifest, the reference, the path
        assert failed[k].startswith(f"mesh: jobs.jsonl: refers to {names[k]!r}"), failed[k]
        assert f"resolves to {resolved}, outside" in failed[k]
    assert "quad.mtl: refers to '../../secret/secret.png'" in failed["mtl"]
    assert str((secret / "secret.png").resolve()) in failed["mtl"]
    assert "bomb.png: 12000 x 12000 pixels" in failed["bomb"]
    assert "max_texture_pixels" in failed["bomb"]
    assert "element face': 2,147,483,648 exceeds the limit max_faces" in failed["huge"]
    assert (root / "out" / "good.png").is_file()
    no_sentinel_in(root / "out")
    # --allow-path lets the manifest and its assets read from another folder
    rc = main(
        [
            "batch",
            str(manifest),
            "--workers",
            "1",
            "--no-progress",
            "--resume",
            "--allow-path",
            str(secret),
        ]
    )
    assert rc == 1
    records = [json.loads(x) for x in (root / "jobs.jsonl.results.jsonl").read_text().splitlines()]
    run = records[-1]["run"]
    done = {r["id"] for r in records if r.get("status") == "done" and r["run"] == run}
    assert done == {"outside", "absolute", "link", "mtl"}


# -- 4. objects, cameras, cameras.jsonl ---------------------------------------------


def test_posed_objects_opencv_and_gl_cameras_and_their_records(tmp_path, ball, renderer):
    turn = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    shift = np.eye(4)
    shift[:3, 3] = [-1.5, 0.0, 0.0]
    look = glshade.Camera.look_at([1, -8, 3], [0, 0, 0], [0, 0, 1], 1.0, 0.8, 1.0, 32, 40)
    K, R, t = look.opencv()
    gl = glshade.Camera.look_at([-2, -7, 1], [0, 0.5, 0], [0, 0, 1], 1.0, 0.8, 1.0, 32, 40)
    job = {
        "id": "set",
        "objects": [
            {"mesh": "ball.ply", "pose": shift.tolist(), "obj_id": 7, "name": "left"},
            {
                "mesh": "ball.ply",
                "pose": {"R": turn, "t": [1.5, 0, 0]},
                "material": {"kd": [1, 0, 0]},
            },
            {"mesh": "ball.ply", "pose": {"position": [0, 1.5, 0.5], "look_at": [0, 3, 0.5]}},
        ],
        "cameras": [
            {"K": K.tolist(), "R": R.tolist(), "t": t.tolist()},
            {
                "gl_pose": gl.gl_pose().tolist(),
                "intrinsics": {"fx": gl.fx, "fy": gl.fy, "cx": gl.cx, "cy": gl.cy},
            },
            {  # this view's own pose of the second object; the others keep theirs
                "K": K.tolist(),
                "R": R.tolist(),
                "t": t.tolist(),
                "poses": [None, {"R": np.eye(3).tolist(), "t": [1.5, 0, 1.2]}, None],
            },
        ],
        "size": [32, 40],
        "output": "out/{view}",
        "formats": ["png", "mask"],
    }
    manifest = write_jobs(tmp_path / "jobs.jsonl", [job])
    s = run_batch(manifest, workers=1, progress=False)
    assert s.done == 3 and not s.failed_jobs
    parsed = parse_job(job, 0, manifest=manifest)
    loaded = load_job(parsed.source, {})
    base, ids = loaded.scene, loaded.ids
    assert ids == [7, 2, 3] and [o.name for o in base.items] == ["left", "ball", "ball"]
    assert np.allclose(base.items[2].pose[:3, 2], [0, 1, 0])  # +z towards look_at
    assert np.allclose(base.items[1].material.kd, [1, 0, 0])
    cams = [view_camera(base, parsed.views[v]) for v in (0, 1)]
    for got, want in zip(cams[0].opencv(), (K, R, t), strict=True):
        assert np.allclose(got, want, atol=1e-12)
    assert np.allclose(cams[1].gl_pose(), gl.gl_pose(), atol=1e-12)
    lines = cameras_lines(tmp_path / "out" / "cameras.jsonl")
    assert sorted(lines) == [("set", 0), ("set", 1), ("set", 2)]
    for v in (0, 1, 2):
        rec = lines[("set", v)]
        mask = png(tmp_path / "out" / f"{v}.mask.png") > 0
        scene = frame_scene(base, parsed.source, parsed.views[v], loaded)
        np.testing.assert_array_equal(mask, renderer.render(scene).mask)
        assert rec["size"] == [32, 40] and [o["obj_id"] for o in rec["objects"]] == [7, 2, 3]
        Kr, Rr, tr = (np.array(rec[k]) for k in ("K", "R", "t"))
        for o, obj in zip(rec["objects"], scene.items, strict=True):
            # each object's pose in the camera: its centre projects inside its mask
            R_m2c, t_m2c = np.array(o["R"]), np.array(o["t"])
            assert np.allclose(R_m2c, Rr @ obj.pose[:3, :3])
            x = Kr @ (R_m2c @ np.zeros(3) + t_m2c)
            col, row = np.rint(x[:2] / x[2]).astype(int)
            assert mask[row, col]
    rec = lines[("set", 0)]
    assert np.allclose(rec["K"], K) and np.allclose(rec["R"], R) and np.allclose(rec["t"], t)
    assert np.allclose(rec["objects"][0]["t"], R @ [-1.5, 0, 0] + t)
    moved = lines[("set", 2)]["objects"]
    assert np.allclose(moved[1]["t"], R @ [1.5, 0, 1.2] + t)  # the view's own pose
    assert np.allclose(moved[0]["t"], R @ [-1.5, 0, 0] + t)
    assert not np.array_equal(
        png(tmp_path / "out" / "0.mask.png"), png(tmp_path / "out" / "2.mask.png")
    )


def orbit(**options):
    return parse_job({"scene": "demo", "output": "o/{view}", "cameras": {"orbit": options}}, 0)


def test_orbit_options():
    a, b = (
        orbit(views=50, random=3, azimuth=[0, 90], elevation=[10, 30]),
        orbit(views=50, random=3, azimuth=[0, 90], elevation=[10, 30]),
    )
    dirs = np.array([a.views[k]["direction"] for k in range(50)])
    assert np.array_equal(dirs, [b.views[k]["direction"] for k in range(50)])  # seeded
    other = orbit(views=50, random=4, azimuth=[0, 90], elevation=[10, 30])
    assert not np.allclose(dirs, [other.views[k]["direction"] for k in range(50)])
    el = np.degrees(np.arcsin(dirs[:, 2]))
    az = np.degrees(np.arctan2(dirs[:, 1], dirs[:, 0]))
    assert el.min() >= 10 - 1e-9 and el.max() <= 30 + 1e-9 and np.ptp(el) > 10
    assert az.min() >= -1e-9 and az.max() <= 90 + 1e-9 and np.ptp(az) > 45
    for random in (None, 5):  # area-uniform over the hemisphere: sin(elevation) uniform
        h = orbit(views=2000, hemisphere=True, random=random)
        z = np.array([h.views[k]["direction"][2] for k in range(2000)])
        assert z.min() >= 0 and abs(z.mean() - 0.5) < 0.02 and abs((z < 0.25).mean() - 0.25) < 0.03
    grid = orbit(views=4, elevation=20)  # the default grid: four azimuths, one elevation
    d = np.array([grid.views[k]["direction"] for k in range(4)])
    assert np.allclose(d[:, 2], np.sin(np.radians(20)))
    assert np.allclose(np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 360, [0, 90, 180, 270])
    up = orbit(views=3, up=[0, 1, 0], elevation=40)
    scene = job_scene(up.source, {})
    for k in range(3):
        d = np.array(up.views[k]["direction"])
        assert np.isclose(d @ [0, 1, 0], np.sin(np.radians(40)))
        camera = view_camera(scene, up.views[k])
        assert camera.rotation[1] @ [0, 1, 0] > 0.5  # the image's up is the orbit's up
    for bad, message in (
        ({"elevation": [30, 10]}, r"cameras\.orbit\.elevation: degrees"),
        ({"azimuth": [90, 0]}, r"cameras\.orbit\.azimuth"),
        ({"up": [0, 0, 0]}, r"cameras\.orbit\.up: must be a nonzero"),
        ({"random": 1.5}, r"cameras\.orbit\.random: expected an integer"),
    ):
        with pytest.raises(ValueError, match=message):
            orbit(views=2, **bad)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        (
            "camera",
            {"K": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "R": np.eye(3).tolist()},
            r"^camera\.t: missing",
        ),
        (
            "camera",
            {"K": [0, 0, 0], "R": np.eye(3).tolist(), "t": [0, 0, 1]},
            r"^camera\.K: expected OpenCV's 3 x 3",
        ),
        (
            "camera",
            {"C": [0, -5, 0], "K": np.eye(3).tolist(), "R": np.eye(3).tolist(), "t": [0, 0, 1]},
            r"^camera\.C: not a key of an OpenCV camera",
        ),
        ("camera", {"gl_pose": np.eye(4).tolist()}, r"^camera\.intrinsics: missing"),
        (
            "objects",
            [{"mesh": "a.ply", "pose": {"R": np.eye(3).tolist()}}],
            r"^objects\[0\]\.pose\.t: missing",
        ),
        (
            "objects",
            [{"mesh": "a.ply", "pose": (2 * np.eye(4)).tolist()}],
            r"^objects\[0\]\.pose: the last row",
        ),
        (
            "objects",
            [{"mesh": "a.ply", "pose": np.diag([2.0, 1, 1, 1]).tolist()}],
            r"^objects\[0\]\.pose: not rigid",
        ),
        ("objects", [{"mesh": "a.ply", "mat": "b.mat"}], r"^objects\[0\]\.mesh: give exactly"),
        (
            "objects",
            [{"mesh": "a.ply", "pose": {"position": [0, 0, 0], "look_at": [0, 0, 0]}}],
            r"^objects\[0\]\.pose\.look_at: must differ",
        ),
        ("objects", [], r"^objects: an empty list"),
        (
            "camera",
            {"C": [0, -5, 0], "K": [0, 0, 0], "poses": [None]},
            r"^camera\.poses: one pose \(or null\) per object; 0 objects",
        ),
    ],
)
def test_bad_objects_and_cameras_name_their_path(key, value, message):
    raw = {key: value} if key == "objects" else {"scene": "demo", key: value}
    with pytest.raises(ValueError, match=message):
        parse_job(raw, 0)


def test_an_entrys_pose_moves_the_files_own_pose(tmp_path):
    """An objects entry's pose is world_from_file: it applies after the pose the file
    gives its node (entry @ node). The node turns 90 degrees about z and the entry moves
    along x, so the other order would move the object along y instead."""
    from .test_loaders import BASE, write_gltf

    path = write_gltf(
        tmp_path / "g",
        BASE,
        nodes=[{"name": "a", "mesh": 0, "rotation": [0, 0, 0.7071068, 0.7071068]}],
    )
    move = np.eye(4)
    move[:3, 3] = [5.0, 0.0, 0.0]
    job = {"id": "p", "objects": [{"mesh": str(path), "pose": move.tolist()}], "size": [8, 8]}
    parsed = parse_job(job, 0, manifest=write_jobs(tmp_path / "j.jsonl", [job]))
    pose = load_job(parsed.source, {}).scene.items[0].pose
    expected = np.eye(4)
    expected[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    expected[:3, 3] = [5.0, 0.0, 0.0]
    np.testing.assert_allclose(pose, expected, atol=1e-6)
