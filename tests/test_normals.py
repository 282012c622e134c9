"""Vertex normals (SPEC section 3)."""

from __future__ import annotations

import numpy as np
import pytest

from glshade.demo import icosphere
from glshade.normals import corner_angles, face_normals, vertex_normals


@pytest.mark.parametrize("weighting", ["area", "angle", "uniform"])
def test_sphere_normals_point_outward(weighting):
    v, f = icosphere(3)
    n = vertex_normals(v, f, weighting)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    assert np.min(np.einsum("ij,ij->i", n, v)) > 0.99


def test_face_normal_length_is_twice_the_area():
    v = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0]], dtype=float)
    np.testing.assert_allclose(face_normals(v, np.array([[0, 1, 2]])), [[0, 0, 6.0]])


def test_weightings_differ_as_defined():
    # vertex 0 shared by a big face in z=0 and a small face in x=0
    v = np.array([[0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, 1], [0, -1, 0]], dtype=float)
    f = np.array([[0, 1, 2], [0, 3, 4]])
    area = vertex_normals(v, f, "area")[0]
    uniform = vertex_normals(v, f, "uniform")[0]
    np.testing.assert_allclose(area, np.array([1.0, 0, 16.0]) / np.hypot(1, 16))
    np.testing.assert_allclose(uniform, np.array([1.0, 0, 1.0]) / np.sqrt(2))
    np.testing.assert_allclose(corner_angles(v, f)[0], np.pi / 2 * np.ones(3) * [1, 0.5, 0.5])
    np.testing.assert_allclose(vertex_normals(v, f, "angle")[0], uniform)  # both right angles


def test_zero_area_faces_add_nothing():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], dtype=float)
    f = np.array([[0, 1, 2], [0, 1, 3], [1, 1, 2]])  # collinear, repeated index
    for w in ("area", "angle", "uniform"):
        n = vertex_normals(v, f, w)
        np.testing.assert_allclose(n[:3], [[0, 0, 1.0]] * 3, atol=1e-15)
        np.testing.assert_array_equal(n[3], 0.0)  # only degenerate faces: no orientation


def test_cancelling_faces_give_the_zero_vector():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    f = np.array([[0, 1, 2], [1, 0, 2]])  # the same face, both windings
    for w in ("area", "angle", "uniform"):
        n = vertex_normals(v, f, w)
        assert np.all(np.isfinite(n))
        np.testing.assert_array_equal(n, 0.0)


def test_unused_vertices_and_empty_meshes():
    assert vertex_normals(np.zeros((4, 3)), np.zeros((0, 3), int)).shape == (4, 3)
    v, f = icosphere(0)
    n = vertex_normals(np.concatenate([v, [[5.0, 5, 5]]]), f)
    np.testing.assert_array_equal(n[-1], 0.0)


def test_bad_weighting_is_named():
    with pytest.raises(ValueError, match="weighting"):
        vertex_normals(np.zeros((3, 3)), np.array([[0, 1, 2]]), "cotangent")


def test_uniform_and_angle_weightings_by_hand():
    """At the origin: face A (z = 0, normal +z, corner angle 90 degrees) and face B
    (x = 0, normal +x, corner angle 45 degrees). Uniform: (1, 0, 1)/sqrt(2); angle,
    +z and +x weighted 90:45: (1, 0, 2)/sqrt(5)."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 1]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    uniform = vertex_normals(v, f, weighting="uniform")[0]
    angle = vertex_normals(v, f, weighting="angle")[0]
    np.testing.assert_allclose(uniform, np.array([1.0, 0, 1]) / np.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(angle, np.array([1.0, 0, 2]) / np.sqrt(5), atol=1e-12)
