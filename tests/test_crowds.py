"""Crowds and flat shading's layout: what the GPU is sent changes, no pixel does.

Flat shading draws an indexed layout whose provoking vertices carry their faces' values
(``glshade.gl.renderer.provoking_layout``); it is checked bit for bit against the
per-corner layout (three vertices a face) it replaced. A crowd's frame is prepared for
all objects at once (``prepare_frame``, ``cull_signs``, the screen box's bounding
points): checked bit for bit against the per-object code it replaced. The CPU reference
shades a crowd in parity with the GPU.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

import glshade
from glshade._validate import box_corners
from glshade.demo import textured_by_longitude
from glshade.gl import renderer as gl_renderer
from glshade.prepare import cull_sign, cull_signs, prepare_frame
from glshade.reference.render import ReferenceRenderer
from glshade.scene import make_options
from glshade.testing import assert_parity

from .corpus import corpus

SCENES = corpus()


def per_corner_layout(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The layout flat shading drew before: every corner a row of its own."""
    n = 3 * len(faces)
    return np.arange(n), np.arange(n, dtype=np.uint32).reshape(-1, 3)


@pytest.mark.parametrize("seed", range(5))
def test_each_face_is_drawn_with_its_own_corners_and_provoking_vertex(seed):
    rng = np.random.default_rng(seed)
    n_vertices = int(rng.integers(3, 40))
    faces = rng.integers(0, n_vertices, size=(int(rng.integers(1, 80)), 3))
    rows, index = gl_renderer.provoking_layout(faces)
    corner_vertex = faces.reshape(-1)[rows]  # the mesh vertex of each row
    assert index.dtype == np.uint32 and index.shape == faces.shape
    assert np.array_equal(corner_vertex[index], faces)  # positions and uv: each corner's
    # the provoking (last) vertex of face t is the per-corner layout's corner 3t + 2
    assert np.array_equal(rows[index[:, 2]], 3 * np.arange(len(faces)) + 2)
    distinct_last = len(np.unique(faces[:, 2]))
    assert len(rows) == len(np.unique(faces)) + len(faces) - distinct_last


def test_the_duck_sends_fewer_vertices_than_three_a_face(duck):
    mesh = duck.items[0].mesh
    rows, _ = gl_renderer.provoking_layout(mesh.faces)
    assert len(rows) < 1.25 * len(mesh.faces) < 3 * len(mesh.faces)


def _textured() -> glshade.Scene:
    scene = SCENES["icosphere2"]
    texture = glshade.Texture(np.random.default_rng(1).uniform(0.2, 1.0, (16, 16, 3)))
    material = glshade.Material(kd=texture, ks=0.3)
    mesh = textured_by_longitude(scene.items[0].mesh, material)
    return glshade.Scene(mesh=mesh, camera=scene.camera, lights=scene.lights, Ia=scene.Ia)


@pytest.mark.parametrize("name", [*SCENES, "textured"])
@pytest.mark.parametrize("preset", ["default", "painter"])
def test_flat_shading_indexed_is_the_per_corner_image_bit_for_bit(
    renderer, monkeypatch, name, preset
):
    scene = _textured() if name == "textured" else SCENES[name]
    kwargs = {"shading": "flat"}
    if preset == "painter":
        kwargs["visibility"] = "painter"
    renderer.forget()  # layouts are built per mesh, once: build them anew each way
    indexed = renderer.render(scene, **kwargs)
    renderer.forget()
    monkeypatch.setattr(gl_renderer, "provoking_layout", per_corner_layout)
    per_corner = renderer.render(scene, **kwargs)
    renderer.forget()
    assert indexed.mask.any()
    for field in ("color", "depth", "mask"):
        assert np.array_equal(getattr(indexed, field), getattr(per_corner, field)), field


def _crowd(n: int, seed: int = 0, orthographic: bool = False) -> glshade.Scene:
    """n posed objects 1e5 apart, some sharing a mesh: rigid, mirrored, scaled and
    identity poses, the camera among them."""
    from glshade.demo import icosphere, torus

    rng = np.random.default_rng(seed)
    meshes = [glshade.Mesh(*icosphere(1)), glshade.Mesh(*torus(n_major=12, n_minor=6))]
    objects = []
    for k in range(n):
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        q = q * np.sign(np.diag(r))
        q = q if np.linalg.det(q) > 0 else -q
        scaled = k % 4 == 3
        pose = np.eye(4)
        pose[:3, :3] = q * rng.uniform(0.5, 2.0, 3) if scaled else q
        if k % 8 == 7:
            pose[:3, 0] *= -1.0  # mirrored
        pose[:3, 3] = rng.uniform(-1e5, 1e5, 3)
        if k % 5 == 0:
            pose = np.eye(4)
        mesh = meshes[k % 2] if k % 3 else glshade.Mesh(*icosphere(1))
        objects.append(glshade.Object(mesh, pose, allow_scale=scaled or k % 8 == 7))
    at, to = objects[1].pose[:3, 3], objects[2].pose[:3, 3]
    if orthographic:
        camera = glshade.Camera.orthographic(at + 10.0, to, [0, 0, 1], 2e5, 2e5, 64, 64)
    else:
        camera = glshade.Camera.look_at(at + 10.0, to, [0, 0, 1], 1.0, 1, 1, 64, 64)
    lights = [glshade.PointLight(at + 50.0), glshade.PointLight(to - 50.0)]
    return glshade.Scene(objects=objects, camera=camera, lights=lights)


def _clip_one_by_one(camera, origin, near, far, reversed_z):
    """camera.clip_from_world as it was, for one origin (its code, verbatim)."""
    from glshade.camera import parallel_projection

    M, N = camera.rows, camera.cols
    cx, cy = camera.cx, camera.cy
    view = np.eye(4)
    view[:3, :3] = camera.rotation
    view[:3, 3] = -camera.rotation @ (camera.position - origin)
    if camera.projection == "orthographic":
        left, right = -cx / camera.fx, (N - cx) / camera.fx
        bottom, top = (cy - M) / camera.fy, cy / camera.fy
        return parallel_projection(left, right, bottom, top, near, far, reversed_z) @ view
    proj = np.array(
        [
            [2.0 * camera.fx / N, 0.0, 2.0 * cx / N - 1.0, 0.0],
            [0.0, 2.0 * camera.fy / M, 1.0 - 2.0 * cy / M, 0.0],
            [0.0, 0.0, -near / (far - near), far * near / (far - near)]
            if reversed_z
            else [0.0, 0.0, (far + near) / (far - near), -2.0 * far * near / (far - near)],
            [0.0, 0.0, 1.0, 0.0],
        ]
    )
    return proj @ view


def _items_one_by_one(scene, reversed_z):
    """DrawItem's matrices and vectors as prepare_frame built them, one object at a time,
    before a crowd's arithmetic went into one pass (its code, verbatim)."""
    from glshade import camera as cam
    from glshade.prepare import origin_and_scale

    boxes = []
    for o in scene.items:
        if np.array_equal(o.pose, np.eye(4)):
            boxes.append(o.mesh.bounds)
            continue
        world = box_corners(o.mesh.bounds) @ o.pose[:3, :3].T + o.pose[:3, 3]
        boxes.append(np.stack([world.min(axis=0), world.max(axis=0)]))
    bounds = np.stack([np.min([b[0] for b in boxes], 0), np.max([b[1] for b in boxes], 0)])
    near, far = cam.near_far(scene.camera, bounds)
    out = []
    for obj in scene.items:
        mesh_origin, diagonal = origin_and_scale(obj.mesh)
        linear = obj.pose[:3, :3]
        identity = np.array_equal(obj.pose, np.eye(4))
        origin = obj.pose[:3, 3] + (mesh_origin if identity else linear @ mesh_origin)
        world_from_local = np.eye(4)
        world_from_local[:3, :3] = linear
        clip = _clip_one_by_one(scene.camera, origin, near, far, reversed_z)
        size = diagonal * abs(float(np.linalg.det(linear))) ** (1 / 3)
        out.append(
            {
                "origin": mesh_origin,
                "centre": origin,
                "world_from_local": world_from_local,
                "normal_from_local": obj.normal_matrix,
                "clip_from_local": clip @ world_from_local,
                "camera_position": scene.camera.position - origin,
                "light_position": scene.S - origin,
                "spot_position": scene.spot_S - origin,
                "eps_distance": 1e-6 * size,
            }
        )
    return (near, far), out


@pytest.mark.parametrize("orthographic", [False, True])
@pytest.mark.parametrize("reversed_z", [False, True])
def test_a_crowds_frame_is_each_objects_own_arithmetic_bit_for_bit(orthographic, reversed_z):
    scene = _crowd(40, orthographic=orthographic)
    frame = prepare_frame(scene, make_options(None), reversed_z)
    planes, expected = _items_one_by_one(scene, reversed_z)
    assert (frame.near, frame.far) == planes
    assert len(frame.items) == len(expected) == 40
    assert len({id(item.mesh) for item in frame.items}) < 40  # some share a mesh
    for item, want in zip(frame.items, expected, strict=True):
        for name, value in want.items():
            assert np.array_equal(getattr(item, name), value), name


def test_a_crowds_culls_are_each_objects_own():
    scene = _crowd(30)
    for cull in ("auto", "back", "none"):
        options = make_options(None, cull=cull)
        signs = cull_signs(list(scene.items), scene.camera.position, options)
        one_by_one = [cull_sign(o, scene.camera.position, options) for o in scene.items]
        assert signs.tolist() == one_by_one
    auto = cull_signs(list(scene.items), scene.camera.position, make_options(None))
    assert set(auto.tolist()) >= {-1, 1}  # mirrored poses cull front faces


def _bench_scene(n: int, size: int, distinct: bool = False) -> glshade.Scene:
    """The benchmark's crowd (scripts/bench_objects.py): n tori of 400 triangles in a grid
    filling the image, each its own pose and material, one shared mesh or each its own."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[1] / "scripts"))
    from bench_objects import scenes

    return scenes(n, size, 400, distinct)[0]


def _grid(n: int, size: int = 96) -> glshade.Scene:
    """The benchmark's crowd of one shared mesh."""
    return _bench_scene(n, size)


@pytest.mark.parametrize("preset", ["default", "painter"])
def test_the_reference_shades_a_crowd_as_the_gpu_does(renderer, preset):
    scene = _grid(64)
    options = {"outputs": ("object_id",)}
    if preset == "painter":
        options["visibility"] = "painter"
    assert_parity(scene, renderer=renderer, **options)
    image = ReferenceRenderer().render(scene, **options)
    assert len(np.unique(image.object_id)) > 40  # most objects are seen


def _old_box(scene, frame, clip):
    """screen_box's arithmetic before it took the extreme points only (its code)."""
    rows, cols = scene.camera.rows, scene.camera.cols
    w = clip[:, 3]
    if not frame.orthographic and not np.all(w > 0.5 * frame.near):
        return 0, 0, cols, rows
    x = (clip[:, 0] / w + 1.0) * (cols / 2.0)
    y = (clip[:, 1] / w + 1.0) * (rows / 2.0)
    x0 = int(np.clip(np.floor(x.min()) - 2, 0, cols))
    x1 = int(np.clip(np.ceil(x.max()) + 2, 0, cols))
    y0 = int(np.clip(np.floor(y.min()) - 2, 0, rows))
    y1 = int(np.clip(np.ceil(y.max()) + 2, 0, rows))
    if x1 <= x0 or y1 <= y0:
        return 0, 0, 0, 0
    return x0, y0, x1 - x0, y1 - y0


def _box_scene(kind: str) -> glshade.Scene:
    """Meshes of different sizes, some shared (padded); one mesh each, all the same size;
    one mesh for all (broadcast)."""
    return _crowd(30) if kind == "mixed" else _bench_scene(12, 64, kind == "distinct")


@pytest.mark.parametrize("kind", ["mixed", "distinct", "shared"])
@pytest.mark.parametrize("batch", [True, False])
def test_a_crowds_bounding_points_are_each_objects_own_product(monkeypatch, batch, kind):
    from glshade import prepare

    if not batch:  # per mesh, as past BOX_BATCH_POINTS
        monkeypatch.setattr(prepare, "BOX_BATCH_POINTS", 0)
    scene = _box_scene(kind)
    frame = prepare_frame(scene, make_options(None))
    one_by_one = []
    for item in frame.items:  # the per-object product, as screen_box computed it before
        points = prepare.hull_points(item.mesh) - item.origin
        one_by_one.append(points @ item.clip_from_local[:, :3].T + item.clip_from_local[:, 3])
    clips = prepare._bounding_clips(frame)
    expected = np.concatenate(one_by_one)
    # the same points, batched ones padded by repeats of a mesh's first: the same set
    assert set(map(tuple, clips.tolist())) == set(map(tuple, expected.tolist()))
    box = prepare.screen_box(scene, frame)
    assert box[2] > 0 and box == _old_box(scene, frame, expected)


def test_a_frames_stacked_rows_are_its_items_fields():
    scene = _crowd(40, orthographic=True)
    frame = prepare_frame(scene, make_options(None))
    stacked = frame.stacked
    names = [f.name for f in dataclasses.fields(stacked) if f.name != "mesh_of"]
    for k, item in enumerate(frame.items):
        for name in names:
            assert np.array_equal(getattr(stacked, name)[k], getattr(item, name)), name
    meshes = [id(item.mesh) for item in frame.items]
    for j, k in itertools.combinations(range(len(meshes)), 2):
        assert (stacked.mesh_of[j] == stacked.mesh_of[k]) == (meshes[j] == meshes[k])


def test_a_frames_items_are_what_drawitems_constructor_makes():
    from glshade.prepare import DrawItem

    assert not hasattr(DrawItem, "__post_init__")  # _draw_items relies on it
    frame = prepare_frame(_crowd(40, orthographic=True), make_options(None))
    names = [f.name for f in dataclasses.fields(DrawItem)]
    for item in frame.items:
        made = DrawItem(**{name: getattr(item, name) for name in names})
        assert vars(made).keys() == vars(item).keys()
        assert all(getattr(made, name) is getattr(item, name) for name in names)
        assert type(item.eps_distance) is float and type(item.cull) is int
        with pytest.raises(dataclasses.FrozenInstanceError):
            item.cull = 0
    assert dataclasses.replace(frame.items[0], cull=0).cull == 0


def test_a_crowds_kept_facts_serve_only_the_same_objects(monkeypatch):
    from glshade import prepare

    scene = _crowd(40)
    objects = list(scene.items)
    first = prepare._crowd(objects)
    assert prepare._crowd(list(scene.items)) is first  # the same objects: kept
    # another crowd of the same length and first object: the key matches, not the objects
    other = [objects[0], *_crowd(39, seed=1).items]
    assert prepare._crowd(other) is not first
    moved = scene.replace(objects=other, camera=scene.camera)
    kept = prepare_frame(moved, make_options(None))
    monkeypatch.setattr(prepare, "CROWD_CACHE_FROM", 10**9)  # every crowd made afresh
    fresh = prepare_frame(moved, make_options(None))
    for a, b in zip(kept.items, fresh.items, strict=True):
        for name in ("clip_from_local", "world_from_local", "centre", "eps_distance"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not kept.items[0].world_from_local.flags.writeable  # kept arrays are read-only
    monkeypatch.undo()
    for seed in range(prepare.CROWDS_KEPT):  # as many other crowds push it out
        prepare._crowd(list(_crowd(40, seed=seed + 2).items))
    assert len(prepare._CROWDS) == prepare.CROWDS_KEPT
    assert prepare._crowd(objects) is not first


def test_a_meshes_kept_facts_go_with_it():
    import gc
    import weakref

    from glshade import prepare
    from glshade.demo import icosphere

    mesh = glshade.Mesh(*icosphere(1))
    held = len(prepare._MESH_ORIGIN._held)
    origin = prepare._MESH_ORIGIN(mesh)
    assert prepare._MESH_ORIGIN(mesh) is origin  # once per mesh
    assert len(prepare._MESH_ORIGIN._held) == held + 1
    gone = weakref.ref(mesh)
    del mesh
    gc.collect()
    assert gone() is None and len(prepare._MESH_ORIGIN._held) == held


def test_normal_matrices_are_each_objects_own():
    from glshade.scene import normal_matrices

    rng = np.random.default_rng(3)
    linear = rng.normal(size=(50, 3, 3))
    scaled = rng.random(50) < 0.7
    stacked = normal_matrices(linear, scaled)
    for k in range(50):
        a = linear[k]  # Object.normal_matrix's arithmetic before, verbatim
        want = np.linalg.inv(a).T * abs(float(np.linalg.det(a))) ** (1 / 3) if scaled[k] else a
        assert np.array_equal(stacked[k], want)
