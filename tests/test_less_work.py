"""Less work than the bare draw, the same image: back-face culling only where it is exact,
the depth pre-pass, and the covered box alone cleared and read back (bit for bit the full
readback)."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade import prepare
from glshade.compose import default_lights, framing_camera
from glshade.demo import icosphere
from glshade.gl import renderer as gl_renderer
from glshade.prepare import closed_orientation, cull_sign, winding_number
from glshade.reference.render import ambiguous_pixels
from glshade.testing import assert_parity

from .corpus import corpus

SCENES = corpus()


def sphere_scene(faces=None, rows=40, cols=48, **camera_kw) -> glshade.Scene:
    v, f = icosphere(3)
    mesh = glshade.Mesh(v, f if faces is None else faces(f), glshade.Material(ks=0.3))
    camera = framing_camera(mesh, rows, cols, **camera_kw)
    return glshade.Scene(mesh=mesh, camera=camera, lights=default_lights(camera, mesh))


def inside_scene(faces=None) -> glshade.Scene:
    """A camera at the centre of a closed sphere, looking at its inside."""
    v, f = icosphere(3)
    mesh = glshade.Mesh(v, f if faces is None else faces(f))
    camera = glshade.Camera.look_at([0.0, 0.1, 0.0], [1.0, 0.3, 0.2], [0, 0, 1], 1.0, 1, 1, 40, 48)
    return glshade.Scene(mesh=mesh, camera=camera, lights=[glshade.PointLight([0.0, 0.0, 0.2])])


# the edge keys sorted packed with their faces (every mesh here) and by an argsort (the
# path of meshes whose key and face index do not fit in an int64)
SORTS = pytest.mark.parametrize(
    "sort_bits", [prepare.PACKED_SORT_BITS, 0], ids=["packed", "argsort"]
)


@SORTS
def test_closedness_and_orientation_are_decided_per_mesh(sort_bits, monkeypatch):
    monkeypatch.setattr(prepare, "PACKED_SORT_BITS", sort_bits)
    v, f = icosphere(2)
    assert closed_orientation(glshade.Mesh(v, f)) == 1
    assert closed_orientation(glshade.Mesh(v, f[:, ::-1])) == -1
    assert closed_orientation(glshade.Mesh(v, f[1:])) == 0  # a hole
    flipped = f.copy()
    flipped[::2] = flipped[::2, ::-1]
    assert closed_orientation(glshade.Mesh(v, flipped)) == 0  # inconsistent winding
    # two closed parts, one inside out: not one orientation
    both = np.concatenate([f, f[:, ::-1] + len(v)])
    assert closed_orientation(glshade.Mesh(np.concatenate([v, v + 3.0]), both)) == 0
    assert closed_orientation(glshade.Mesh(np.concatenate([v, v + 3.0]), both[: len(f)])) == 1
    mesh = glshade.Mesh(v, f)
    assert winding_number(mesh, [0.1, 0.0, 0.2]) == pytest.approx(1.0)
    assert winding_number(mesh, [0.0, 1.5, 0.0]) == pytest.approx(0.0, abs=1e-9)


@SORTS
def test_the_parts_are_joined_by_edges_whatever_the_faces_order(sort_bits, monkeypatch):
    # many parts, faces and vertices shuffled: the union-find's rounds, not the order, find
    # them; a part touching another only at a vertex is a part of its own
    monkeypatch.setattr(prepare, "PACKED_SORT_BITS", sort_bits)
    rng = np.random.default_rng(5)
    v, f = icosphere(1)
    shifts = rng.normal(size=(40, 1, 3)) * 10.0
    vertices = (v[None] + shifts).reshape(-1, 3)
    faces = (f[None] + len(v) * np.arange(40)[:, None, None]).reshape(-1, 3)
    relabel = rng.permutation(len(vertices))
    shuffled = np.argsort(relabel)[faces][rng.permutation(len(faces))]
    assert closed_orientation(glshade.Mesh(vertices[relabel], shuffled)) == 1
    one_flipped = faces.copy()
    one_flipped[-len(f) :] = one_flipped[-len(f) :, ::-1]  # the last sphere inside out
    order = rng.permutation(len(faces))
    assert closed_orientation(glshade.Mesh(vertices, one_flipped[order])) == 0
    # two spheres sharing vertex 0, the second the first reflected through it (a point
    # reflection turns the winding inside out): two parts, of opposite signs unless the
    # second's faces are reversed too
    mirror = np.arange(len(v)) + len(v)
    mirror[0] = 0
    points = np.concatenate([v, 2.0 * v[0] - v])
    inside_out = np.concatenate([f, mirror[f]])
    assert closed_orientation(glshade.Mesh(points, inside_out)) == 0
    assert closed_orientation(glshade.Mesh(points, np.concatenate([f, mirror[f][:, ::-1]]))) == 1


def test_the_seed_duck_is_closed_and_culled(renderer, duck):
    assert closed_orientation(duck.mesh) == 1
    small = duck.replace(camera=duck.camera.with_resolution(300, 300))
    assert renderer.render(small).info["culled"] == 1
    assert renderer.render(small, preset="seed-approx").info["culled"] == 0  # painter: never


def test_a_camera_inside_a_closed_mesh_renders_its_inside(renderer):
    scene = inside_scene()
    assert cull_sign(scene.items[0], scene.camera.position, glshade.RenderOptions()) == 0
    image = renderer.render(scene)
    assert image.info["culled"] == 0 and image.mask.all()
    assert_parity(scene, renderer=renderer)
    # what culling would have done: nothing left to see
    assert not renderer.render(scene, cull="back").mask.any()


@pytest.mark.parametrize(
    "faces",
    [
        lambda f: f[np.abs(np.arange(len(f)) - len(f) // 2) > 40],  # open: a hole
        lambda f: np.where((np.arange(len(f)) % 3 == 0)[:, None], f[:, ::-1], f),  # mixed
    ],
    ids=["open", "inconsistent"],
)
def test_an_open_or_inconsistently_wound_mesh_is_never_culled(renderer, faces):
    for scene in (sphere_scene(faces), inside_scene(faces)):
        assert cull_sign(scene.items[0], scene.camera.position, glshade.RenderOptions()) == 0
        auto = renderer.render(scene)
        none = renderer.render(scene, cull="none")
        back = renderer.render(scene, cull="back")
        assert auto.info["culled"] == 0
        assert np.array_equal(auto.color, none.color) and np.array_equal(auto.mask, none.mask)
        assert not np.array_equal(back.color, none.color)  # culling would change the image
        assert_parity(scene, renderer=renderer)


@pytest.mark.parametrize("mirror", [False, True])
def test_culling_a_closed_mesh_from_outside_changes_no_pixel(renderer, mirror):
    v, f = icosphere(3)
    mesh = glshade.Mesh(v, f, glshade.Material(ks=0.3))
    pose = np.diag([-1.0, 1.0, 1.0, 1.0]) if mirror else np.eye(4)  # det < 0 mirrors
    obj = glshade.Object(mesh, pose=pose, allow_scale=mirror)
    camera = framing_camera(mesh, 60, 72, direction=np.array([0.4, -1.0, 0.3]))
    scene = glshade.Scene(objects=[obj], camera=camera, lights=default_lights(camera, mesh))
    assert cull_sign(obj, camera.position, glshade.RenderOptions()) == (-1 if mirror else 1)
    culled, none = renderer.render(scene), renderer.render(scene, cull="none")
    assert culled.info["culled"] == 1 and none.info["culled"] == 0
    steady = ~ambiguous_pixels(scene)
    assert np.array_equal(culled.mask, none.mask)
    assert np.abs(culled.color - none.color)[steady].max() == 0.0
    # the wrong side culled: the sphere's far half shows, lit from behind
    wrong = renderer.render(scene, cull="back") if mirror else None
    if wrong is not None:
        assert np.array_equal(wrong.color, culled.color)  # 'back' mirrors with the pose
    assert_parity(scene, renderer=renderer)


@pytest.mark.parametrize("name", list(SCENES))
def test_parity_with_culling_and_the_prepass_on(renderer, name):
    scene = SCENES[name]
    for shading in ("flat", "gouraud", "phong"):
        c = assert_parity(scene, renderer=renderer, shading=shading, depth_prepass="on")
        assert c.coverage_mismatch == 0
        on = renderer.render(scene, shading=shading, depth_prepass="on")
        off = renderer.render(scene, shading=shading, depth_prepass="off")
        assert on.info["depth_prepass"] and not off.info["depth_prepass"]
        # ties go to the earlier triangle either way: the shading pass draws in reverse
        assert np.array_equal(on.color, off.color) and np.array_equal(on.depth, off.depth)


def layers(n: int, size: int = 64) -> glshade.Scene:
    """``n`` squares filling the image, listed far to near: every layer is overdrawn."""
    v, f = [], []
    for k in reversed(range(n)):
        b = len(v)
        v += [[-1.2, -1.2, -0.1 * k], [1.2, -1.2, -0.1 * k], [1.2, 1.2, -0.1 * k]]
        v += [[-1.2, 1.2, -0.1 * k]]
        f += [[b, b + 1, b + 2], [b, b + 2, b + 3]]
    camera = glshade.Camera.look_at([0, 0, 3], [0, 0, 0], [0, 1, 0], 1.0, 0.5, 0.5, size, size)
    mesh = glshade.Mesh(np.array(v, float), np.array(f))
    return glshade.Scene(mesh=mesh, camera=camera, lights=[glshade.PointLight([0, 0.5, 2])])


def test_the_cost_model_takes_the_prepass_where_overdraw_is_high(renderer, duck):
    deep = layers(12)
    first = renderer.render(deep)
    assert not first.info["depth_prepass"]  # nothing measured yet
    second = renderer.render(deep)
    assert second.info["depth_prepass"]  # 12 layers: 11 of 12 fragments overdrawn
    assert np.array_equal(first.color, second.color)
    small = duck.replace(camera=duck.camera.with_resolution(300, 300))
    for _ in range(2):  # culled, the duck's fragments barely outnumber its box
        assert not renderer.render(small).info["depth_prepass"]
    single = layers(1)
    for _ in range(2):
        assert not renderer.render(single).info["depth_prepass"]


def full_readback(monkeypatch):
    """Make the renderer clear and read the whole image, as before the box."""
    monkeypatch.setattr(
        gl_renderer, "screen_box", lambda scene, frame: (0, 0, scene.camera.cols, scene.camera.rows)
    )


def moved(scene: glshade.Scene, shift) -> glshade.Scene:
    obj = scene.items[0]
    pose = np.eye(4)
    pose[:3, 3] = shift
    return scene.replace(objects=[glshade.Object(obj.mesh, pose=pose)])


@pytest.mark.parametrize("samples", [1, 4])
def test_the_box_readback_is_the_full_readback_bit_for_bit(renderer, monkeypatch, samples):
    base = sphere_scene(rows=50, cols=70)
    scenes = [base, moved(base, [0.9, 0.0, 0.4]), moved(base, [-0.5, 0.3, 0.0])]
    scenes.append(moved(base, [40.0, 0.0, 0.0]))  # out of view: an empty box
    scenes.append(base.replace(bC=(0.25, 0.5, 0.7)))  # a background 8 bits cannot hold
    outputs = ("object_id", "normals")
    kw = dict(outputs=outputs, samples=samples)

    def frames():
        fresh = [renderer.render(s, **kw) for s in scenes]
        held = renderer.render(scenes[0], **kw)
        series = []  # out= frames one after the other: each refills only the last box
        for s in scenes + scenes[::-1]:
            image = renderer.render(s, out=held, **kw)
            series.append([image.color.copy(), image.depth.copy(), image.mask.copy()])
            series[-1] += [image.object_id.copy(), image.normals.copy()]  # reused too
        eight = [[renderer.render_uint8(s, samples=samples)] for s in scenes]
        u_held = renderer.render_uint8(scenes[0], samples=samples)
        eight += [[renderer.render_uint8(s, out=u_held, samples=samples).copy()] for s in scenes]
        return fresh, series, eight

    boxed = frames()
    boxes = [i.info["box"] for i in boxed[0]]
    assert boxes[0][2] * boxes[0][3] < 0.6 * 50 * 70 and boxes[3][2] == 0
    full_readback(monkeypatch)
    full = frames()
    assert full[0][0].info["box"] == (0, 0, 50, 70)
    for a, b in zip(boxed[0], full[0], strict=True):
        for name in ("color", "mask", "depth", "object_id", "normals"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for group in (1, 2):
        for arrays, want in zip(boxed[group], full[group], strict=True):
            for x, y in zip(arrays, want, strict=True):
                assert np.array_equal(x, y)
    assert boxed[0][0].mask.any() and not boxed[0][3].mask.any()
    empty = ~boxed[0][4].mask  # the 8-bit background is the float one, rounded
    assert np.array_equal(boxed[2][4][0][empty], boxed[0][4].to_uint8()[empty])


def test_the_box_falls_back_to_the_whole_image_through_the_near_plane(renderer):
    scene = SCENES["near_plane"]
    image = renderer.render(scene)
    assert image.info["box"] == (0, 0, scene.camera.rows, scene.camera.cols)


def test_the_prepass_gives_ties_to_the_earlier_triangle(renderer):
    # two objects on the same plane, the same vertices: every depth ties, the first wins
    v, f = icosphere(2)
    mesh = glshade.Mesh(v, f)
    red, blue = glshade.Material(kd=(0.8, 0.1, 0.1)), glshade.Material(kd=(0.1, 0.1, 0.8))
    camera = framing_camera(mesh, 40, 48)
    objects = [glshade.Object(mesh, material=red), glshade.Object(mesh, material=blue)]
    scene = glshade.Scene(objects=objects, camera=camera, lights=default_lights(camera, mesh))
    for cull in ("auto", "none"):
        off = renderer.render(scene, depth_prepass="off", cull=cull, outputs="object_id")
        on = renderer.render(scene, depth_prepass="on", cull=cull, outputs="object_id")
        assert set(np.unique(off.object_id)) == {-1, 0}
        assert np.array_equal(on.object_id, off.object_id)
        assert np.array_equal(on.color, off.color)


def test_the_prepass_with_the_error_budget_split(renderer, duck, split_always):
    small = duck.replace(camera=duck.camera.with_resolution(200, 200))
    off = renderer.render(small, max_error=1 / 255, depth_prepass="off")
    on = renderer.render(small, max_error=1 / 255, depth_prepass="on")
    assert 0 < on.info["split"]["triangles_phong"] < len(duck.mesh.faces)
    assert on.info["depth_prepass"] and on.info["culled"] == 1
    assert np.array_equal(on.color, off.color) and np.array_equal(on.depth, off.depth)


def test_closed_orientation_grows_linearly_with_the_mesh():
    # a graph computation (a vectorised union-find over the faces joined by an edge), not
    # a label propagation of one pass per hop across the mesh, whose passes grow with the
    # mesh's diameter: 4x the faces took about 8x the time that way. Now it is one sort of
    # the 3T corner edges and at most 2 log2 T rounds, so its time follows numpy's sort of
    # 3T keys. Each size's time is divided by that sort's on this machine (best of five,
    # interleaved, CPU time): the memory hierarchy's cost at 1M faces, which alone made
    # the raw ratio 3.8x to 5.3x over tori of 250k and 1M faces, divides out. Measured:
    # 0.85 to 1.08; the label propagation would give about 1.8 (8x against the sort's 4.4x)
    import time

    from glshade.demo import torus

    def per_sort(n_major: int, n_minor: int) -> float:
        v, f = torus(n_major=n_major, n_minor=n_minor)
        keys = np.random.default_rng(0).integers(0, 2**62, 3 * len(f))
        ours = sort = np.inf
        for _ in range(5):
            mesh = glshade.Mesh(v, f)  # a fresh mesh: the result is cached per mesh
            t = time.process_time()
            assert closed_orientation(mesh) == 1
            ours = min(ours, time.process_time() - t)
            t = time.process_time()
            np.sort(keys)
            sort = min(sort, time.process_time() - t)
        return ours / sort

    small, large = per_sort(500, 250), per_sort(1000, 500)
    assert large <= 1.5 * small, (small, large)


def test_a_big_meshs_bounding_points_hold_it_and_change_no_pixel(renderer, monkeypatch):
    v, f = icosphere(6)  # 40,962 vertices: past HULL_FROM
    assert len(v) >= prepare.HULL_FROM
    mesh = glshade.Mesh(v * [1.0, 0.6, 0.3], f)
    points = prepare.hull_points(mesh)
    assert len(points) < len(v) / 4
    # conservative: every vertex inside the points' box in every direction tried
    rng = np.random.default_rng(1)
    for d in rng.normal(size=(64, 3)):
        assert (mesh.vertices @ d).max() <= (points @ d).max() + 1e-12
    camera = glshade.Camera.look_at([0.4, -2.5, 0.9], [0, 0, 0], [0, 0, 1], 1.0, 1, 1, 96, 128)
    scene = glshade.Scene(mesh=mesh, camera=camera, lights=[glshade.PointLight([1, -2, 2])])
    image = renderer.render(scene)
    monkeypatch.setattr(prepare, "hull_points", lambda m: m.vertices)  # every vertex
    exact = renderer.render(scene)
    for name in ("color", "depth", "mask"):
        np.testing.assert_array_equal(getattr(image, name), getattr(exact, name))


def test_a_culled_frame_imports_no_scipy():
    # scipy.sparse's import alone took 0.2 to 0.45 s of a big mesh's first frame; the
    # closed-orientation test that culling reads is NumPy's alone
    import subprocess
    import sys

    code = (
        "import sys, glshade\n"
        "from glshade.data import duck\n"
        "s = duck()\n"
        "s = s.replace(camera=s.camera.with_resolution(48, 64))\n"
        "glshade.render_reference(s)\n"  # prepare_frame's culling decision on the CPU too
        "culled = glshade.render(s).info['culled']\n"
        "print(culled, sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split("\n")[0] == "1 []", done.stdout + done.stderr
