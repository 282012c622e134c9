"""Cameras in other conventions (SPEC section 11): OpenCV / BOP K, R, t against
cv2.projectPoints, and OpenGL / pyrender camera-to-world poses against pyrender's image."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import glshade
from glshade import camera as cam
from glshade.demo import icosphere

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def opencv_camera(rng: np.random.Generator):
    K = np.array([[612.3, 0.0, 318.7], [0.0, 598.1, 241.2], [0.0, 0.0, 1.0]])
    R = random_rotation(rng)
    t = np.array([0.1, -0.2, 4.0])
    return K, R, t


def test_from_opencv_projects_every_point_where_cv2_does():
    rng = np.random.default_rng(7)
    for _ in range(5):
        K, R, t = opencv_camera(rng)
        camera = glshade.Camera.from_opencv(K, R, t, 480, 640)
        X = rng.normal(size=(500, 3))  # around the origin, in front of the camera (z ~ 4)
        uv, _ = cv2.projectPoints(X, cv2.Rodrigues(R)[0], t, K, None)
        uv = uv.reshape(-1, 2)
        col_row = cam.project(cam.world_to_camera(X, camera), camera)
        # OpenCV's first pixel centre is at 0, glshade's at 0.5
        assert np.abs(col_row - 0.5 - uv).max() < 1e-6


def test_opencv_round_trip():
    rng = np.random.default_rng(3)
    K, R, t = opencv_camera(rng)
    camera = glshade.Camera.from_opencv(K, R, t, 480, 640)
    K2, R2, t2 = camera.opencv()
    assert np.allclose(K2, K, atol=1e-12)
    assert np.allclose(R2, R, atol=1e-12)
    assert np.allclose(t2, t, atol=1e-12)


def test_a_rendered_vertex_lands_on_the_pixel_opencv_names(renderer):
    # a tiny triangle around a model point: the pixel cv2 puts the point in is covered
    rng = np.random.default_rng(11)
    K, R, t = opencv_camera(rng)
    camera = glshade.Camera.from_opencv(K, R, t, 480, 640)
    point = np.array([0.3, -0.2, 0.1])
    uv, _ = cv2.projectPoints(point[None], cv2.Rodrigues(R)[0], t, K, None)
    u, v = uv.reshape(2)
    # a triangle in the plane facing the camera, 3 pixels across at depth ~4
    x, y, z = camera.rotation
    d = 3.0 * 4.0 / K[0, 0]
    tri = np.array([point - d * x - d * y, point + d * x - d * y, point + d * y])
    scene = glshade.Scene(glshade.Mesh(tri, [[0, 1, 2]]), camera)
    image = renderer.render(scene)
    assert image.mask[int(round(v)), int(round(u))]
    rows, cols = np.nonzero(image.mask)
    assert abs(rows.mean() - v) < 1.5 and abs(cols.mean() - u) < 1.5


def test_bad_opencv_arguments_are_named():
    K, R, t = opencv_camera(np.random.default_rng(0))
    skew = K.copy()
    skew[0, 1] = 0.5
    with pytest.raises(ValueError, match="K: expected"):
        glshade.Camera.from_opencv(skew, R, t, 480, 640)
    with pytest.raises(ValueError, match="R: expected a rotation"):
        glshade.Camera.from_opencv(K, R * 2, t, 480, 640)
    with pytest.raises(ValueError, match="t: "):
        glshade.Camera.from_opencv(K, R, [1, 2], 480, 640)
    with pytest.raises(ValueError, match="camera_to_world: the rotation"):
        glshade.Camera.from_gl_pose(np.diag([1.0, 1.0, 2.0, 1.0]), 100, 100, 50, 50, 100, 100)


def test_from_gl_pose_matches_pyrender(renderer):
    """The same mesh under two posed nodes, seen through a camera given as pyrender's
    camera-to-world pose and IntrinsicsCamera: the masks agree off the silhouette and
    depth within 1e-4 relative."""
    import pyrender
    import trimesh
    from pyrender_peer import PyrenderPeer

    from .test_pyrender import silhouette

    rows, cols = 150, 200
    fx, fy, cx, cy = 180.0, 175.0, 97.3, 78.6
    look = glshade.Camera.look_at([1.0, -4.0, 2.5], [0, 0, 0], [0, 0, 1], 1, 1, 1, rows, cols)
    camera_to_world = look.gl_pose()  # build a GL pose, then read it back through pyrender
    camera = glshade.Camera.from_gl_pose(camera_to_world, fx, fy, cx, cy, rows, cols)
    v, f = icosphere(3)
    poses = [np.eye(4), np.eye(4)]
    poses[0][:3, 3] = [-0.8, 0.0, 0.0]
    poses[1][:3, :3] = cv2.Rodrigues(np.array([0.3, 0.2, 0.1]))[0]
    poses[1][:3, 3] = [0.9, 0.3, 0.2]
    mesh = glshade.Mesh(v * [1.0, 0.6, 0.8], f)
    scene = glshade.Scene(objects=[glshade.Object(mesh, p) for p in poses], camera=camera)
    near, far = cam.near_far(camera, scene.bounds)
    ps = pyrender.Scene()
    for p in poses:
        tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        ps.add(pyrender.Mesh.from_trimesh(tm), pose=p)
    ps.add(pyrender.IntrinsicsCamera(fx, fy, cx, cy, znear=near, zfar=far), pose=camera_to_world)
    peer = PyrenderPeer(multisample=False)
    try:
        _, depth = peer.render(ps, rows, cols)
    finally:
        peer.release()
    renderer.make_current()
    ours = renderer.render(scene)
    theirs = depth > 0
    border = silhouette(ours.mask) | silhouette(theirs)
    assert theirs.sum() > 3000
    assert not ((ours.mask != theirs) & ~border).any()
    both = ours.mask & theirs & ~border
    assert (np.abs(ours.depth[both] - depth[both]) / depth[both]).max() <= 1e-4
