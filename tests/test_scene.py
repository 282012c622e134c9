"""Validation: bad input gets a ValueError naming the argument (SPEC section 5)."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade.scene import Camera, Mesh, RenderOptions, Scene, parse_terms

TRI = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)


def cam(**kw):
    args = dict(C=[0, 0, 5], K=[0, 0, 0], u=[0, 1, 0], f=1, H=1, W=1, M=8, N=8)
    args.update(kw)
    return glshade.Camera.look_at(**args)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(vertices=[[0, 0, np.nan]] * 3), "vertices"),
        (dict(vertices=[[0, 0, np.inf]] * 3), "vertices"),
        (dict(vertices=np.zeros((3, 2))), "vertices"),
        (dict(faces=[[0, 1, 3]]), "faces"),
        (dict(faces=[[0, -1, 2]]), "faces"),
        (dict(faces=[[0, 1]]), "faces"),
        (dict(faces=[[0.5, 1, 2]]), "faces"),
        (dict(material=glshade.Material(ka=np.ones((4, 3)))), "ka"),
    ],
)
def test_mesh_errors_name_the_argument(kwargs, name):
    args = dict(vertices=TRI, faces=[[0, 1, 2]])
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        glshade.Mesh(**args)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(ncoeff=-1), "ncoeff"),
        (dict(ncoeff=np.nan), "ncoeff"),
        (dict(kd=[0.1, np.nan, 0.2]), "kd"),
        (dict(ks=[[1, 2]]), "ks"),
    ],
)
def test_material_errors_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        glshade.Material(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(C=[0, 0, 0]), "K"),
        (dict(u=[0, 0, 1]), "u"),
        (dict(f=0), "f"),
        (dict(M=0), "M"),
        (dict(N=2.5), "N"),
        (dict(C=[0, np.inf, 1]), "C"),
    ],
)
def test_camera_errors_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        cam(**kwargs)


def test_light_and_scene_errors():
    with pytest.raises(ValueError, match="^position: "):
        glshade.PointLight([0, np.nan, 0])
    with pytest.raises(ValueError, match="^intensity: "):
        glshade.PointLight([0, 0, 0], [1, 1])
    with pytest.raises(ValueError, match="^intensity: expected numbers, got 'red'"):
        glshade.DirectionalLight([0, 0, -1], "red")
    with pytest.raises(ValueError, match="^kd: expected numbers"):
        glshade.Material(kd="blue")
    mesh = glshade.Mesh(TRI, [[0, 1, 2]])
    with pytest.raises(ValueError, match="lights"):
        glshade.Scene(mesh=mesh, camera=cam(), lights=[(0, 0, 1)])
    with pytest.raises(ValueError, match="Ia"):
        glshade.Scene(mesh=mesh, camera=cam(), Ia=[1, 1])


def test_options():
    assert parse_terms("all") == {"ambient", "diffuse", "specular"}
    assert parse_terms("diffuse+specular") == {"diffuse", "specular"}
    with pytest.raises(ValueError, match="terms"):
        RenderOptions(terms="glow")
    with pytest.raises(ValueError, match="shading"):
        RenderOptions(shading="toon")
    with pytest.raises(ValueError, match="attenuation_coeffs"):
        RenderOptions(attenuation="quadratic")
    seed = RenderOptions(preset="seed")
    assert (seed.interpolation, seed.visibility, seed.lighting_point) == (
        "screen",
        "painter",
        "centroid",
    )
    approx = RenderOptions(preset="seed-approx")
    assert (approx.interpolation, approx.visibility, approx.lighting_point) == (
        "screen",
        "painter",
        "centroid",
    )
    assert RenderOptions(preset="seed-approx", visibility="depth").visibility == "depth"
    assert approx.pixel_shift == seed.pixel_shift == 1.0
    # the seed's program has one way to do each of these: another is refused, by name
    for bad in (
        dict(visibility="depth"),
        dict(interpolation="perspective"),
        dict(lighting_point="surface"),
        dict(shading="flat"),
        dict(samples=4),
        dict(max_error=0.01),
        dict(attenuation="inverse_square"),
        dict(reflection="blinn"),
        dict(outputs=("object_id",)),
        dict(cull="back"),
        dict(depth_prepass="on"),
    ):
        name = next(iter(bad))
        with pytest.raises(ValueError, match=rf"^{name}: preset 'seed' is the seed's program"):
            RenderOptions(preset="seed", **bad)
    assert RenderOptions(attenuation="inverse_square").quadratic == (0.0, 0.0, 1.0)


def test_a_misspelt_option_is_named():
    from glshade.scene import make_options

    with pytest.raises(ValueError, match=r"^shadin: not a render option; did you mean 'shading'\?"):
        make_options(None, shadin="flat")
    with pytest.raises(ValueError, match=r"^glow: not a render option; options: shading, "):
        make_options(RenderOptions(), glow=1)
    with pytest.raises(ValueError, match="max_eror: .*'max_error'"):
        glshade.render(glshade.demo_scene(8, 8), max_eror=0.1)


def test_arrays_are_copied_read_only():
    v = TRI.copy()
    mesh = glshade.Mesh(v, [[0, 1, 2]])
    v[0, 0] = 99.0
    assert mesh.vertices[0, 0] == 0.0
    with pytest.raises(ValueError):
        mesh.vertices[0, 0] = 1.0


def test_input_dtypes_and_layouts_are_accepted():
    v = np.asfortranarray(np.array(TRI, dtype=np.float16))
    f = np.array([[0, 1, 2, 0]], dtype=np.uint16)[:, :3]
    mesh = glshade.Mesh(v, f, glshade.Material(ka=np.float32(0.5)))
    assert mesh.vertices.dtype == np.float64 and mesh.faces.dtype == np.int64
    np.testing.assert_array_equal(mesh.material.ka, [0.5, 0.5, 0.5])


def test_updating_options_with_another_preset_takes_its_choices():
    from glshade.scene import make_options

    seed = RenderOptions(preset="seed", shading="gouraud")
    back = make_options(seed, preset="standard")
    assert (back.interpolation, back.visibility, back.lighting_point) == (
        "perspective",
        "depth",
        "surface",
    )
    assert back.shading == "gouraud"
    mixed = make_options(seed, preset="standard", visibility="painter")
    assert mixed.visibility == "painter"


def test_welding_merges_coincident_vertices_and_keeps_seams_that_mean_something():
    from glshade.demo import icosphere

    v, f = icosphere(2)
    split = glshade.Mesh(v[f].reshape(-1, 3), np.arange(3 * len(f)).reshape(-1, 3))
    welded = split.welded()  # every corner its own vertex: welded, the icosphere again
    assert len(welded.vertices) == len(v) and welded.normals is None
    shared = glshade.Mesh(v, f)
    for mesh in (welded, shared):  # the same triangles over the same vertices
        corners = {tuple(map(tuple, np.round(mesh.vertices[t], 12))) for t in mesh.faces}
        assert len(corners) == len(f)
    scene = glshade.demo_scene(48, 48)
    a = glshade.render_reference(scene.replace(mesh=welded))
    b = glshade.render_reference(scene.replace(mesh=shared))
    assert np.array_equal(a.mask, b.mask) and np.abs(a.color - b.color).max() < 1e-9
    # a texture seam and a per-vertex material seam stay split
    quad = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]]
    faces = [[0, 1, 2], [3, 4, 5]]
    uv = [[0, 0], [1, 0], [1, 1], [0.5, 0], [1, 1], [0, 1]]
    assert len(glshade.Mesh(quad, faces, uv=uv).welded().vertices) == 5
    kd = np.array([[1, 0, 0]] * 3 + [[0, 1, 0]] * 3, dtype=float)
    welded = glshade.Mesh(quad, faces, glshade.Material(kd=kd)).welded()
    assert len(welded.vertices) == 6 and welded.material.kd.shape == (6, 3)
    assert len(glshade.Mesh(quad, faces).welded().vertices) == 4


def test_scene_defaults_and_the_composers_are_two_named_choices():
    """A bare Scene lights ambient as ka (Ia = 1) on black; make_scene and load_scene
    compose 0.3 on white. Both are named, and each docstring says why they differ."""
    from glshade.compose import AMBIENT, BACKGROUND
    from glshade.scene import SCENE_BC, SCENE_IA

    mesh = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    camera = Camera.look_at((0, 0, 3), (0, 0, 0), (0, 1, 0), 1.0, 1.0, 1.0, 8, 8)
    bare = Scene(mesh, camera)
    np.testing.assert_array_equal(bare.Ia, SCENE_IA)
    np.testing.assert_array_equal(bare.bC, SCENE_BC)
    composed = glshade.make_scene(mesh, size=(8, 8))
    np.testing.assert_array_equal(composed.Ia, AMBIENT)
    np.testing.assert_array_equal(composed.bC, BACKGROUND)
    assert "make_scene" in (Scene.__doc__ or "") and "differ on purpose" in (Scene.__doc__ or "")
    assert "a bare ``Scene`` defaults to 1 on black" in (glshade.make_scene.__doc__ or "")


def test_scene_types_say_what_is_optional():
    """camera may be left out of the call (mesh or objects come first) but is required:
    the constructor says Optional and raises; the attribute is always a Camera."""
    import inspect
    import typing

    import glshade.scene as scene_module

    parameters = inspect.signature(Scene).parameters
    assert parameters["camera"].annotation == "Camera | None"
    hints = typing.get_type_hints(Scene, vars(scene_module))
    assert hints["camera"] is Camera and hints["objects"] == tuple[scene_module.Object, ...]
    # an Object is given an optional material and holds one (the mesh's own by default)
    assert inspect.signature(scene_module.Object).parameters["material"].annotation == (
        "Material | None"
    )
    object_hints = typing.get_type_hints(scene_module.Object, vars(scene_module))
    assert object_hints["material"] is scene_module.Material
    mesh = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    with pytest.raises(ValueError, match="^camera: expected a glshade.Camera"):
        Scene(mesh)
    camera = Camera.look_at((0, 0, 3), (0, 0, 0), (0, 1, 0), 1.0, 1.0, 1.0, 8, 8)
    scene = Scene(mesh, camera, glshade.PointLight((0, 0, 2)))
    assert isinstance(scene.lights, tuple) and isinstance(scene.objects, tuple)
    moved = scene.replace(Ia=0.5)  # replace still constructs
    assert moved.camera is camera and moved.Ia[0] == 0.5


def test_short_text_reprs_for_a_notebook():
    scene = glshade.demo_scene(64, 80)
    text = repr(scene)
    assert text.startswith("<glshade.Scene: 1 object, ") and "64 x 80 camera" in text
    assert "1 point light" in text and "array" not in text and len(text) < 200
    mesh = repr(scene.items[0].mesh)
    assert mesh.startswith("<glshade.Mesh: ") and "vertices" in mesh and "array" not in mesh
    image = repr(glshade.render_reference(scene, outputs="object_id"))
    assert image.startswith("<glshade.Image: 64 x 80, ") and "with object_id" in image
    assert "array" not in image and len(image) < 200


def test_a_pose_moves_column_vectors_rotation_then_translation():
    """Object.world_vertices is pose @ [x, 1] for each vertex, written out by hand for a
    rotation that is not its own transpose (90 degrees about z) and a translation, so
    that R and R^T, and translating before or after rotating, all give other points."""
    pose = np.eye(4)
    pose[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # x -> y, y -> -x
    pose[:3, 3] = [10.0, 20.0, 30.0]
    v = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]])
    obj = glshade.Object(Mesh(v, [[0, 1, 2]]), pose)
    expected = [[10.0, 21.0, 30.0], [8.0, 20.0, 30.0], [10.0, 20.0, 33.0]]
    np.testing.assert_array_equal(obj.world_vertices(), expected)
