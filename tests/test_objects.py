"""Posed objects (SPEC section 8) and the outputs beyond colour (SPEC section 10), on
both renderers: a posed object is the mesh moved by hand, parity on scenes of several
interpenetrating objects, object_id and normals, buffers kept across poses, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade.compose import framing_camera, make_scene
from glshade.demo import icosphere, torus
from glshade.reference import ambiguous_pixels, render_reference
from glshade.testing import assert_parity

SHADINGS = ("flat", "gouraud", "phong")


def rotation(axis, degrees: float) -> np.ndarray:
    """(3, 3) rotation about ``axis`` (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.radians(degrees)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def pose(axis, degrees: float, t) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation(axis, degrees)
    m[:3, 3] = t
    return m


def posed_objects(n: int = 4) -> list[glshade.Object]:
    """``n`` posed objects, two of them interpenetrating, each with its own material
    (one per-vertex), in object coordinates away from the origin."""
    v_t, f_t = torus(n_major=32, n_minor=16)
    v_s, f_s = icosphere(2)
    hue = (0.5 + 0.5 * v_s[:, 2:3]) * [1.0, 0.8, 0.6]
    per_vertex = glshade.Material(ka=0.3 * hue, kd=0.6 * hue, ks=(0.5, 0.5, 0.5), ncoeff=30)
    shapes = [
        (glshade.Mesh(v_t + [3.0, 0.0, 0.0], f_t), glshade.Material(kd=(0.8, 0.3, 0.2))),
        (glshade.Mesh(v_s * 0.8, f_s), per_vertex),
        (glshade.Mesh(v_s * 0.6 + [0.0, 5.0, 1.0], f_s), glshade.Material(ncoeff=200)),
        (glshade.Mesh(v_t * 0.7, f_t), glshade.Material(kd=(0.2, 0.7, 0.3), ks=0.2)),
        (glshade.Mesh(v_s * 0.5, f_s), glshade.Material(kd=(0.2, 0.3, 0.9))),
    ]
    poses = [
        pose([0, 0, 1], 30, [-3.0, 0.0, 0.0]),  # moves the torus back to the origin
        pose([1, 1, 0], 50, [0.4, 0.2, 0.3]),  # sphere through the torus
        pose([0, 1, 0], -20, [1.5, -5.0, 0.0]),
        pose([1, 0, 0], 90, [-1.8, 0.5, 0.4]),
        pose([0, 0, 1], 0, [1.6, 1.2, -0.6]),
    ]
    return [
        glshade.Object(mesh, p, material, name=f"object{i}")
        for i, ((mesh, material), p) in enumerate(zip(shapes[:n], poses[:n], strict=True))
    ]


def posed_scene(n: int = 4, rows: int = 120, cols: int = 160, inside: bool = False):
    objects = posed_objects(n)
    scene = make_scene(objects, size=(rows, cols), Ia=(0.3, 0.3, 0.3))
    if inside:  # the camera inside the scene's bounds, looking across it
        camera = glshade.Camera.look_at(
            [0.0, -1.6, 0.6], [0.0, 0.0, 0.0], [0, 0, 1], 1.0, 1.2, 1.6, rows, cols
        )
        scene = scene.replace(camera=camera)
    return scene


def by_hand(obj: glshade.Object) -> glshade.Mesh:
    """The object's mesh moved into world space in NumPy, normals rotated."""
    R, t = obj.pose[:3, :3], obj.pose[:3, 3]
    mesh = obj.mesh
    normals = glshade.vertex_normals(mesh.vertices, mesh.faces) @ R.T
    return glshade.Mesh(mesh.vertices @ R.T + t, mesh.faces, obj.material, normals=normals)


@pytest.mark.parametrize("shading", SHADINGS)
def test_a_posed_object_renders_as_the_mesh_moved_by_hand(renderer, shading):
    obj = posed_objects(2)[1]
    moved = glshade.Mesh(obj.mesh.vertices, obj.mesh.faces)
    camera = framing_camera(by_hand(obj), 96, 128)
    lights = [glshade.PointLight([2.0, -3.0, 4.0])]
    posed = glshade.Scene(objects=[obj], camera=camera, lights=lights, Ia=(0.3,) * 3)
    hand = glshade.Scene(mesh=by_hand(obj), camera=camera, lights=lights, Ia=(0.3,) * 3)
    assert moved.bounds[0][0] != hand.mesh.bounds[0][0]  # the pose does move it
    for render in (renderer.render, render_reference):
        a, b = render(posed, shading=shading), render(hand, shading=shading)
        ambiguous = ambiguous_pixels(hand, shading=shading)
        assert a.mask.sum() > 1000
        assert not ((a.mask != b.mask) & ~ambiguous).any()
        both = a.mask & b.mask & ~ambiguous
        assert np.abs(a.color - b.color)[both].max() < 2e-5
        assert np.abs(a.depth - b.depth)[both].max() < 1e-5 * a.depth[both].max()


@pytest.mark.parametrize(
    "scale", [(3.0, 1.0, 0.3), (1e6, 1e6, 1e6), (1e-5, 1e-5, 1e-5), (0.5, 2.0, 1.0)]
)
@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_a_scaled_pose_renders_as_the_mesh_scaled_by_hand(renderer, scale, shading):
    """Positions by the pose, normals by the inverse transpose renormalised per vertex
    (SPEC section 8), at any scale: the same image as the mesh scaled in NumPy."""
    v, f = icosphere(3)
    pose = np.diag([*scale, 1.0])
    pose[:3, :3] = pose[:3, :3] @ rotation([1, 2, 3], 40)
    pose[:3, 3] = np.array(scale) * 2.0
    obj = glshade.Object(glshade.Mesh(v, f), pose, glshade.Material(ncoeff=40), allow_scale=True)
    A = pose[:3, :3]
    n = glshade.vertex_normals(v, f) @ np.linalg.inv(A)  # rows: n @ A^-1 = (A^-T n)^T
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    moved = glshade.Mesh(v @ A.T + pose[:3, 3], f, obj.material, normals=n)
    camera = framing_camera(moved, 80, 100)
    lights = glshade.default_lights(camera, moved)
    posed = glshade.Scene(objects=[obj], camera=camera, lights=lights, Ia=(0.2,) * 3)
    hand = glshade.Scene(mesh=moved, camera=camera, lights=lights, Ia=(0.2,) * 3)
    for render in (renderer.render, render_reference):
        a, b = render(posed, shading=shading), render(hand, shading=shading)
        ambiguous = ambiguous_pixels(hand)
        assert a.mask.sum() > 400
        both = a.mask & b.mask & ~ambiguous
        assert np.abs(a.color - b.color)[both].max() < 1e-4
    cpu = render_reference(posed, shading=shading)
    gl = renderer.render(posed, shading=shading)
    both = gl.mask & cpu.mask & ~ambiguous_pixels(posed)
    assert np.abs(gl.color - cpu.color)[both].max() < 1e-4


def test_objects_sharing_a_mesh_keep_their_own_faces(renderer, split_always):
    # one Mesh under two poses: each object's index buffers (painter's order, the error
    # budget's split) are its own
    v, f = torus(n_major=24, n_minor=12)
    mesh = glshade.Mesh(v, f)
    objects = [
        glshade.Object(mesh, pose([1, 0, 0], 70, [-1.2, 0, 0])),
        glshade.Object(
            mesh, pose([0, 1, 0], 40, [1.2, 0.3, 0.2]), glshade.Material(kd=(0.9, 0.2, 0.2))
        ),
    ]
    scene = make_scene(objects, size=(64, 96))
    for options in ({"visibility": "painter"}, {"max_error": 1 / 255}, {"preset": "seed-approx"}):
        gl = renderer.render(scene, outputs=("object_id",), **options)
        split = gl.info.get("split", {}).get("phong_faces")
        cpu = render_reference(scene, outputs=("object_id",), split=split, **options)
        ambiguous = ambiguous_pixels(
            scene, **{k: v for k, v in options.items() if k != "max_error"}
        )
        both = gl.mask & cpu.mask & ~ambiguous
        assert np.abs(gl.color - cpu.color)[both].max() < 1e-4, options
        assert not ((gl.object_id != cpu.object_id) & ~ambiguous).any()


def test_far_apart_objects_keep_their_precision(renderer):
    # each object is lit relative to its own centre: 1e5 apart, the near one renders as
    # it does alone
    v, f = icosphere(3)
    near = glshade.Object(glshade.Mesh(v, f), material=glshade.Material(ncoeff=200))
    far = glshade.Object(glshade.Mesh(v, f), pose([0, 0, 1], 0, [1e5, 0.0, 0.0]))
    camera = glshade.Camera.look_at([0.0, -4.0, 1.0], [0, 0, 0], [0, 0, 1], 1, 1, 1, 64, 64)
    lights = [glshade.PointLight([2.0, -3.0, 3.0])]
    both_scene = glshade.Scene(objects=[near, far], camera=camera, lights=lights)
    alone = glshade.Scene(objects=[near], camera=camera, lights=lights)
    for shading in ("gouraud", "phong"):
        a = renderer.render(both_scene, shading=shading)
        b = renderer.render(alone, shading=shading)
        cpu = render_reference(both_scene, shading=shading)
        m = a.mask & b.mask
        assert m.sum() > 500
        assert np.abs(a.color - b.color)[m].max() < 1e-5
        assert np.abs(a.color - cpu.color)[m & cpu.mask].max() < 1e-4


CASES = [
    (n, shading, preset, inside)
    for n, inside in ((2, False), (4, False), (5, True))
    for shading in SHADINGS
    for preset in ("standard", "seed-approx")
]


@pytest.mark.parametrize(("n", "shading", "preset", "inside"), CASES)
def test_parity_on_posed_objects(renderer, n, shading, preset, inside):
    scene = posed_scene(n, inside=inside)
    options = dict(shading=shading, preset=preset, outputs=("object_id", "normals"))
    assert_parity(scene, renderer=renderer, **options)
    gl = renderer.render(scene, **options)
    cpu = render_reference(scene, **options)
    ambiguous = ambiguous_pixels(scene, **options)
    assert set(np.unique(gl.object_id)) == set(range(-1, n)), "every object is seen"
    assert np.array_equal(gl.object_id >= 0, gl.mask)
    assert not ((gl.object_id != cpu.object_id) & ~ambiguous).any()
    both = gl.mask & cpu.mask & ~ambiguous
    assert np.abs(gl.normals - cpu.normals)[both].max() <= 1e-4
    assert not gl.normals[~gl.mask].any() and not cpu.normals[~cpu.mask].any()


def test_painter_sorts_all_objects_triangles_together(renderer):
    # two interleaved objects: drawn object by object, the later one would cover the
    # earlier everywhere; the painter's order over both gives each its nearer half
    v, f = icosphere(1)
    near_half = glshade.Object(glshade.Mesh(v, f), pose([0, 0, 1], 0, [0.0, -0.5, 0.0]))
    far_half = glshade.Object(glshade.Mesh(v, f), pose([0, 0, 1], 0, [0.0, 0.5, 0.0]))
    scene = make_scene([near_half, far_half], size=(64, 64))
    image = renderer.render(scene, preset="seed-approx", outputs=("object_id",))
    seen = np.unique(image.object_id)
    assert set(seen) == {-1, 0, 1}
    cpu = render_reference(scene, preset="seed-approx", outputs=("object_id",))
    amb = ambiguous_pixels(scene, preset="seed-approx")
    assert not ((image.object_id != cpu.object_id) & ~amb).any()


def test_object_id_is_never_a_blend_under_msaa(renderer):
    scene = posed_scene(4)
    one = renderer.render(scene, outputs=("object_id", "normals"))
    four = renderer.render(scene, samples=4, outputs=("object_id", "normals"))
    assert np.array_equal(four.object_id, one.object_id)  # the pixel centre's object
    assert np.array_equal(four.normals, one.normals)
    plain = renderer.render(scene, samples=4)
    assert np.array_equal(four.color, plain.color)  # the extras leave colour alone


def test_outputs_are_computed_only_when_asked(renderer):
    scene = posed_scene(2)
    image = renderer.render(scene)
    assert image.object_id is None and image.normals is None
    only = renderer.render(scene, outputs="normals")
    assert only.object_id is None and only.normals.shape == (120, 160, 3)
    assert np.array_equal(only.color, image.color)
    # the normals alone are those asked beside the object ids: unit where covered, zero
    # on the background (SPEC section 10)
    both = renderer.render(scene, outputs=("object_id", "normals"))
    assert np.array_equal(only.normals, both.normals)
    lengths = np.linalg.norm(only.normals[image.mask], axis=1)
    np.testing.assert_allclose(lengths, 1.0, atol=1e-5)
    assert not only.normals[~image.mask].any()
    with pytest.raises(ValueError, match="outputs"):
        renderer.render(scene, outputs=("depth_of_field",))
    with pytest.raises(ValueError, match="outputs"):
        renderer.render_uint8(scene, outputs=("object_id",))


def test_out_frames_carry_the_extras(renderer):
    scene = posed_scene(3)
    first = renderer.render(scene, outputs=("object_id",))
    again = renderer.render(scene.replace(camera=scene.camera), out=first, outputs=("object_id",))
    assert again is first and first.object_id is not None


def test_moving_objects_uploads_nothing(renderer):
    objects = posed_objects(3)
    scene = make_scene(objects, size=(64, 80))
    renderer.render(scene)
    buffers = dict(renderer._meshes)
    held = renderer.live_objects()["mesh objects"]
    for k in range(5):
        moved = [
            glshade.Object(o.mesh, pose([0, 0, 1], 10 * k, [0.1 * k, 0, 0]) @ o.pose, o.material)
            for o in objects
        ]
        renderer.render(scene.replace(objects=moved))
    assert renderer.live_objects()["mesh objects"] == held
    for key, b in buffers.items():
        assert renderer._meshes[key] is b


def test_a_scene_of_one_mesh_is_one_object_at_the_identity():
    v, f = icosphere(1)
    mesh = glshade.Mesh(v, f)
    scene = make_scene(mesh, size=(32, 32))
    assert scene.mesh is mesh and len(scene.objects) == 1
    assert scene.objects[0].identity and scene.objects[0].mesh is mesh
    objects = scene.replace(objects=[glshade.Object(mesh)])
    assert objects.mesh is None
    a = render_reference(scene)
    b = render_reference(objects)
    assert np.array_equal(a.color, b.color) and np.array_equal(a.depth, b.depth)


def test_an_empty_object_list_renders_the_background(renderer):
    camera = glshade.Camera.look_at([0, -3, 0], [0, 0, 0], [0, 0, 1], 1, 1, 1, 16, 20)
    scene = glshade.Scene(objects=[], camera=camera, bC=(0.2, 0.4, 0.6))
    for image in (renderer.render(scene, outputs=("object_id",)), render_reference(scene)):
        assert not image.mask.any()
        assert np.allclose(image.color, (0.2, 0.4, 0.6))
    assert (renderer.render(scene, outputs=("object_id",)).object_id == -1).all()


def test_bad_poses_and_objects_are_named():
    v, f = icosphere(0)
    mesh = glshade.Mesh(v, f)
    scaled = np.diag([2.0, 2.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="pose of object 'mug': not rigid"):
        glshade.Object(mesh, scaled, name="mug")
    # the inverse transpose, scaled to keep normals' lengths near one
    assert np.allclose(glshade.Object(mesh, scaled, allow_scale=True).normal_matrix, np.eye(3))
    tiny = np.diag([1e-5, 1e-5, 1e-5, 1.0])  # any uniform scale is invertible
    assert glshade.Object(mesh, tiny, allow_scale=True).identity is False
    with pytest.raises(ValueError, match="allow_scale: expected True or False"):
        glshade.Object(mesh, allow_scale="no")
    with pytest.raises(ValueError, match="pose of object 'mug': singular"):
        glshade.Object(mesh, np.diag([1.0, 0.0, 1.0, 1.0]), name="mug", allow_scale=True)
    with pytest.raises(ValueError, match="pose: contains NaN"):
        glshade.Object(mesh, np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="pose: the last row"):
        glshade.Object(mesh, np.ones((4, 4)))
    with pytest.raises(ValueError, match="pose: not rigid"):
        glshade.Object(mesh, np.diag([1.0, 1.0, -1.0, 1.0]))  # a mirror
    with pytest.raises(ValueError, match=r"pose: expected shape \(4, 4\)"):
        glshade.Object(mesh, np.eye(3))
    with pytest.raises(ValueError, match=r"ka of object 'cup': per-vertex array has 2 rows"):
        glshade.Object(mesh, material=glshade.Material(ka=np.ones((2, 3))), name="cup")
    camera = glshade.Camera.look_at([0, -3, 0], [0, 0, 0], [0, 0, 1], 1, 1, 1, 8, 8)
    with pytest.raises(ValueError, match=r"objects\[1\]: expected a glshade.Object, got Mesh"):
        glshade.Scene(objects=[glshade.Object(mesh), mesh], camera=camera)
    with pytest.raises(ValueError, match="mesh: give either mesh or objects"):
        glshade.Scene(mesh=mesh, objects=[], camera=camera)
    with pytest.raises(ValueError, match="camera: expected a glshade.Camera"):
        glshade.Scene(objects=[])


def test_the_default_light_is_the_same_everywhere(tmp_path):
    from glshade import cli

    v, f = icosphere(2)
    path = tmp_path / "ball.ply"
    import trimesh

    trimesh.Trimesh(v, f, process=False).export(path)
    args = cli.build_parser().parse_args(["render", str(path), "-o", str(tmp_path / "a.png")])
    from_cli = cli._scene(cli._load(str(path), args), args)
    from_api = make_scene(glshade.load_mesh(path))
    assert len(from_cli.lights) == len(from_api.lights) == 1
    assert np.array_equal(from_cli.lights[0].position, from_api.lights[0].position)
    assert np.array_equal(from_cli.camera.position, from_api.camera.position)


def test_framing_a_y_up_world():
    # a y-up mesh framed with up="y": seen from +z, its +y at the top of the image
    v, f = icosphere(2)
    tall = glshade.Mesh(v * [0.3, 1.0, 0.3], f)  # a spindle along y
    scene = make_scene(tall, size=(64, 64), up="y")
    cam = scene.camera
    assert cam.position[2] > 0 and abs(cam.position[0]) < 1e-9
    from glshade.camera import project, world_to_camera

    top, bottom = project(world_to_camera(np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]), cam), cam)
    assert top[1] < bottom[1]  # row grows downwards: +y is up in the image
    mask = glshade.render_reference(scene).mask
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    assert rows[-1] - rows[0] > 2 * (cols[-1] - cols[0])  # standing, not lying
    z_up = make_scene(tall, size=(64, 64)).camera  # the default views from -y
    assert z_up.position[1] < 0 and scene.lights  # the default light follows the camera
    with pytest.raises(ValueError, match="up: expected 'z' or 'y', got 'x'"):
        make_scene(tall, up="x")


def test_the_default_light_is_where_its_doc_says():
    v, f = icosphere(1)
    scene = make_scene(glshade.Mesh(v, f), size=(32, 32))
    cam, (light,) = scene.camera, scene.lights
    from glshade.camera import world_to_camera

    r = np.linalg.norm(cam.position)  # the mesh is centred at the origin
    xc, yc, zc = world_to_camera(np.asarray(light.position)[None], cam)[0]
    np.testing.assert_allclose([xc, yc, zc], [-0.5 * r, 0.6 * r, 0.0], atol=1e-9)
    assert abs(np.linalg.norm(light.position) - np.sqrt(1 + 0.61) * r) < 1e-9
