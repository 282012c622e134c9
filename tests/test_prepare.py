"""What both renderers share (glshade.prepare): the painter's order as a property, the
per-corner attribute layouts, and the clip matrix's pixel mapping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import glshade
from glshade import camera as cam
from glshade import prepare
from glshade.demo import icosphere

CAMERA = glshade.Camera.look_at([0.0, -6.0, 2.0], [0, 0, 0], [0, 0, 1], 1.0, 1.0, 1.0, 32, 40)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_faces=st.integers(1, 40),
    quantise=st.booleans(),
)
def test_painter_order_sorts_by_mean_vertex_depth_farthest_first(seed, n_faces, quantise):
    rng = np.random.default_rng(seed)
    v = rng.uniform(-2, 2, (3 * n_faces, 3))
    if quantise:  # coarse coordinates: many equal mean depths, where the order is stable
        v = np.round(v)
    f = rng.permutation(3 * n_faces).reshape(n_faces, 3)
    obj, order = prepare.painter_order(glshade.Scene(mesh=glshade.Mesh(v, f), camera=CAMERA))
    assert np.all(obj == 0)  # one object
    assert sorted(order.tolist()) == list(range(n_faces))  # a permutation of the faces
    zc = cam.world_to_camera(v, CAMERA)[:, 2]
    mean = zc[f].mean(axis=1)[order]
    assert np.all(np.diff(mean) <= 0)  # farthest first
    ties = np.diff(mean) == 0
    assert np.all(np.diff(order)[ties] > 0)  # equal depths keep the mesh's order


def test_painter_order_is_the_mean_not_the_nearest_or_farthest_corner():
    """Face 0 reaches farther than face 1 (max depth 10 against 5) but its mean is nearer
    (4 against 5); by the mean, face 1 is drawn first. The min depth orders them the
    other way too (1 against 5)."""
    camera = glshade.Camera.look_at([0, 0, 0], [0, 0, 1], [0, 1, 0], 1.0, 1.0, 1.0, 8, 8)
    v = np.array([[0, 0, 1.0], [1, 0, 1.0], [0, 1, 10.0], [0, 0, 5.0], [1, 0, 5.0], [0, 1, 5.0]])
    mesh = glshade.Mesh(v, [[0, 1, 2], [3, 4, 5]])
    zc = cam.world_to_camera(v, camera)[:, 2]
    np.testing.assert_allclose(zc, v[:, 2])
    assert prepare.painter_order(glshade.Scene(mesh=mesh, camera=camera))[1].tolist() == [1, 0]


def test_painter_order_decides_what_both_renderers_show(renderer):
    """Two overlapping triangles that the mean-depth painter's order, the max-depth one and
    a depth buffer resolve differently: a slanted red one (depths 3, 3, 6.9: mean 4.3,
    max 6.9) over a blue one at depth 4.5. By the mean, blue is farther and drawn first,
    so red shows wherever they overlap; by the max, blue would; a depth buffer shows each
    where it is nearer."""
    camera = glshade.Camera.look_at([0, 0, 0], [0, 0, 1], [0, 1, 0], 1.0, 1.0, 1.0, 32, 32)
    red = np.array([[-2.0, -2.0, 3.0], [2.0, -2.0, 3.0], [0.0, 2.0, 6.9]])
    blue = np.array([[-2.0, -2.0, 4.5], [2.0, -2.0, 4.5], [0.0, 2.0, 4.5]])
    ka = np.array([[1.0, 0, 0]] * 3 + [[0, 0, 1.0]] * 3)
    v = np.concatenate([red, blue])
    for faces in ([[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]):  # either mesh order
        scene = glshade.Scene(mesh=glshade.Mesh(v, faces, glshade.Material(ka)), camera=camera)
        for render in (renderer.render, glshade.render_reference):

            def alone(face, render=render, scene=scene):
                one = scene.replace(mesh=glshade.Mesh(v, [face], glshade.Material(ka)))
                return render(one, terms="ambient").mask

            overlap = alone([0, 1, 2]) & alone([3, 4, 5])
            assert overlap.sum() > 50
            painter = render(scene, terms="ambient", visibility="painter")
            red_on_top = np.tile([1.0, 0.0, 0.0], (overlap.sum(), 1))
            np.testing.assert_allclose(painter.color[overlap], red_on_top, atol=1e-6)
            depth = render(scene, terms="ambient", visibility="depth").color[overlap]
            assert np.any(depth[:, 0] > 0.5) and np.any(depth[:, 2] > 0.5)  # each in part


def test_corner_attributes_smooth_uses_vertex_normals_flat_uses_face_normals():
    v, f = icosphere(1)
    c = 0.5 + 0.25 * v
    mesh = glshade.Mesh(v, f, glshade.Material(0.5 * c, 0.75 * c, c, 4.0))
    normals = prepare.mesh_normals(mesh)
    smooth = prepare.corner_attributes(mesh, normals, flat=False)
    np.testing.assert_array_equal(smooth["normal"], normals[f.reshape(-1)])
    np.testing.assert_array_equal(smooth["ka"], 0.5 * c[f.reshape(-1)])
    flat = prepare.corner_attributes(mesh, normals, flat=True)
    face_n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    face_n /= np.linalg.norm(face_n, axis=1, keepdims=True)
    np.testing.assert_allclose(flat["normal"], np.repeat(face_n, 3, axis=0), atol=1e-12)
    np.testing.assert_allclose(flat["ks"], np.repeat(c[f].mean(axis=1), 3, axis=0))
    centroid = np.repeat(v[f].mean(axis=1), 3, axis=0)
    for attrs in (smooth, flat):
        np.testing.assert_allclose(attrs["centroid"], centroid)
        np.testing.assert_array_equal(attrs["position"], v[f.reshape(-1)])


@pytest.mark.parametrize(
    ("options", "kind"),
    [
        (dict(shading="flat"), "flat"),
        (dict(shading="flat", lighting_point="centroid"), "flat"),
        (dict(shading="phong"), "indexed"),
        (dict(shading="gouraud", lighting_point="centroid"), "centroid"),
        (dict(preset="seed-approx"), "centroid"),
    ],
)
def test_layout_kind(options, kind):
    assert prepare.layout_kind(glshade.RenderOptions(**options)) == kind


def test_vertex_attributes_are_relative_to_the_origin():
    v, f = icosphere(0)
    mesh = glshade.Mesh(v + 100.0, f)
    origin, scale = prepare.origin_and_scale(mesh)
    np.testing.assert_allclose(origin, 100.0, atol=1e-12)
    assert scale == pytest.approx(np.linalg.norm(np.ptp(v, axis=0)))
    normals = prepare.mesh_normals(mesh)
    indexed = prepare.vertex_attributes(mesh, normals, "indexed", origin)
    np.testing.assert_allclose(indexed["position"], v, atol=1e-12)
    np.testing.assert_array_equal(indexed["normal"], normals)
    corner = prepare.vertex_attributes(mesh, normals, "centroid", origin)
    np.testing.assert_allclose(corner["position"], v[f.reshape(-1)], atol=1e-12)
    np.testing.assert_allclose(corner["centroid"], np.repeat(v[f].mean(1), 3, 0), atol=1e-12)


def test_clip_matrix_maps_points_to_their_pixels():
    """Through the clip matrix and GL's viewport transform (y up, flipped at readback),
    a world point lands on the pixel camera.project gives it."""
    scene = glshade.demo_scene(30, 50)
    origin = prepare.origin_and_scale(scene.mesh)[0]
    P = scene.mesh.vertices[::7]
    near, far = cam.near_far(scene.camera, scene.mesh.bounds)
    for reversed_z in (False, True):
        clip = cam.clip_from_world(scene.camera, origin, near, far, 0.0, reversed_z)
        h = np.concatenate([P - origin, np.ones((len(P), 1))], axis=1) @ clip.T
        ndc = h[:, :3] / h[:, 3:]
        col = (ndc[:, 0] + 1) / 2 * 50
        row = 30 - (ndc[:, 1] + 1) / 2 * 30
        want = cam.project(cam.world_to_camera(P, scene.camera), scene.camera)
        np.testing.assert_allclose(np.stack([col, row], 1), want, atol=1e-9)
        np.testing.assert_allclose(h[:, 3], cam.world_to_camera(P, scene.camera)[:, 2])
        assert np.all(ndc[:, 2] >= (0 if reversed_z else -1) - 1e-9) and np.all(ndc[:, 2] <= 1)


def test_preparation_names_no_glsl_identifier():
    # the frame is the contract, in its own terms: only glshade.gl names uniforms,
    # attributes and defines (glshade.gl.binding, glshade.gl.program)
    import ast
    import re
    from pathlib import Path

    import glshade.prepare

    source = Path(glshade.prepare.__file__).read_text()
    glsl = re.compile(r"^(u|in|v)_[a-z]|^[A-Z_]+_(LIGHTS|RESCALED)$|^#define|\.(vert|frag|glsl)$")
    strings = [
        n.value for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Constant)
        and isinstance(n.value, str) and not n.value.startswith(("\n", " "))  # docstrings
    ]  # fmt: skip
    assert strings and not [s for s in strings if glsl.search(s)]
    assert "NORMALS_RESCALED" not in source and "transpose" not in source.lower()


def test_the_face_columns_kept_for_vertex_normals_are_the_latest_meshs_only():
    """closed_orientation keeps its face-normal columns for the mesh's vertex normals;
    a mesh whose normals are never made must not hold them (24 bytes a face) for its
    life, so only the latest mesh's are kept."""
    v, f = icosphere(2)
    meshes = [glshade.Mesh(v * (1 + k), f) for k in range(3)]
    for mesh in meshes:
        assert prepare.closed_orientation(mesh) == 1
    assert list(prepare._FACE_COLUMNS.keys()) == [meshes[-1]]
    np.testing.assert_array_equal(  # and they are the ones the normals would be made from
        prepare.mesh_normals(meshes[-1]), glshade.vertex_normals(meshes[-1].vertices, f)
    )
    assert len(prepare._FACE_COLUMNS) == 0  # taken out by the normals
