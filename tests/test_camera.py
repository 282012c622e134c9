"""Camera frame and pixel conventions (SPEC section 2)."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade import camera as cam


def test_look_at_frame_is_orthonormal_with_x_right():
    R = cam.look_at_rotation(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.1, 0, 1.0]))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(R[2], [1, 0, 0])  # z: viewing direction
    np.testing.assert_allclose(R[1], [0, 0, 1], atol=1e-15)  # y: up, made orthogonal to z
    np.testing.assert_allclose(R[0], [0, -1, 0], atol=1e-15)  # x = z cross y: right


def test_projection_follows_the_spec():
    c = glshade.Camera.look_at([0, 0, 10], [0, 0, 0], [0, 1, 0], 2.0, 1.0, 1.5, 100, 150)
    assert (c.fx, c.fy, c.cx, c.cy) == (200.0, 200.0, 75.0, 50.0)
    P = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.0]])
    pc = cam.world_to_camera(P, c)
    # looking down -z with y up: x = z cross y is world +x, to the right of the image
    np.testing.assert_allclose(pc[1], [1.0, 0.5, 10.0])
    np.testing.assert_allclose(cam.project(pc, c), [[75.0, 50.0], [75 + 20.0, 50 - 10.0]])


def test_image_is_not_mirrored_and_row_zero_is_the_top(renderer):
    # a small triangle right of and above the target, in camera terms
    c = glshade.Camera.look_at([0, 0, 10], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 64, 64)
    right, up = c.rotation[0], c.rotation[1]
    centre = 2.0 * right + 2.0 * up
    tri = centre + 0.5 * np.array([[-1, -1, 0], [1, -1, 0], [0, 1, 0]]) @ np.stack(
        [right, up, [0, 0, 1]]
    )
    scene = glshade.Scene(mesh=glshade.Mesh(tri, [[0, 1, 2]]), camera=c, Ia=(1, 1, 1))
    image = renderer.render(scene, terms="ambient")
    rows, cols = np.nonzero(image.mask)
    assert len(rows) > 0
    assert cols.min() > 32 and rows.max() < 32  # right half, top half
    # the covered pixels' centres average to the projected triangle's centroid: measured
    # 0.20 px off in x and 0.21 px in y (36 pixels, deterministic): a half-pixel shift either
    # way leaves at least 0.29 px
    want = cam.project(cam.world_to_camera(tri, c), c).mean(axis=0)
    np.testing.assert_allclose([cols.mean() + 0.5, rows.mean() + 0.5], want, atol=0.25)


def test_depth_is_camera_space_z(renderer):
    c = glshade.Camera.look_at([0, 0, 10], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 32, 32)
    quad = np.array([[-5, -5, 1.5], [5, -5, 1.5], [5, 5, 1.5], [-5, 5, 1.5]], dtype=float)
    mesh = glshade.Mesh(quad, [[0, 1, 2], [0, 2, 3]])
    image = renderer.render(glshade.Scene(mesh=mesh, camera=c), terms="ambient")
    assert image.mask.all()
    np.testing.assert_allclose(image.depth, 8.5, rtol=1e-6)
    assert image.color.dtype == np.float32 and image.color.shape == (32, 32, 3)


POSES = {  # the constructors that take a pose as C, K and u (camera._look_at_pose)
    "look_at": lambda C, K, u: glshade.Camera.look_at(C, K, u, 1.0, 1.0, 1.0, 8, 8),
    "orthographic": lambda C, K, u: glshade.Camera.orthographic(C, K, u, 1.0, 1.0, 8, 8),
    "from_intrinsics": lambda C, K, u: glshade.Camera.from_intrinsics(8, 8, 4, 4, 8, 8, C, K, u),
}


@pytest.mark.parametrize("make", list(POSES))
def test_a_bad_pose_names_its_argument(make):
    """Each constructor refuses C, K or u under that argument's name, and builds the same
    rotation from a good pose."""
    C, K, u = (0.0, -5.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    for bad, message in (
        ((C[:2], K, u), "^C: expected shape"),
        ((C, K[:2], u), "^K: expected shape"),
        ((C, C, u), "^K: the target must differ"),
        ((C, K, (0, 0, 0)), "^u: the up vector must be non-zero"),
        ((C, K, (0.0, 5.0, -1.0)), "^u: the up vector must not be parallel"),
        ((C, K, "up"), "^u: expected numbers"),
    ):
        with pytest.raises(ValueError, match=message):
            POSES[make](*bad)
    rotation = cam.look_at_rotation(np.array(C), np.array(K), np.array(u))
    np.testing.assert_array_equal(POSES[make](C, K, u).rotation, rotation)
