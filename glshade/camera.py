"""Camera frame, intrinsics and projection matrices (SPEC section 2), all float64.

Everything the GPU sees is built here relative to a scene origin near the geometry, so a
mesh at 1e6 renders as it does at 0: the float32 uniforms only ever hold small numbers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .scene import Camera

EPS = 1e-12


def look_at_rotation(C: np.ndarray, K: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose rows are the camera's x (right), y (up), z (view) in world space.

    z = (K - C)/|K - C|, y = (u - (u.z) z)/|...|, x = z × y (SPEC section 2).
    """
    z = K - C
    nz = np.linalg.norm(z)
    if nz <= EPS * max(1.0, float(np.linalg.norm(C))):
        raise ValueError("K: the target must differ from the camera centre C")
    z = z / nz
    nu = np.linalg.norm(u)
    if nu <= EPS:
        raise ValueError("u: the up vector must be non-zero")
    y = u / nu - np.dot(u / nu, z) * z
    ny = np.linalg.norm(y)
    if ny <= 1e-9:
        raise ValueError("u: the up vector must not be parallel to the viewing direction")
    y = y / ny
    x = np.cross(z, y)
    return np.stack([x, y, z])


def sensor_intrinsics(f: float, H: float, W: float, M: int, N: int) -> tuple[float, ...]:
    """fx = f N/W, fy = f M/H, cx = N/2, cy = M/2 (pixels, top-left origin)."""
    return f * N / W, f * M / H, N / 2.0, M / 2.0


def world_to_camera(P: np.ndarray, camera: Camera) -> np.ndarray:
    """(..., 3) world points -> (..., 3) camera coordinates (xc right, yc up, zc forward)."""
    return (np.asarray(P, dtype=np.float64) - camera.position) @ camera.rotation.T


def project(P_camera: np.ndarray, camera: Camera, shift: float = 0.0) -> np.ndarray:
    """(..., 3) camera coordinates with zc > 0 -> (..., 2) continuous (col, row) pixels."""
    xc, yc, zc = P_camera[..., 0], P_camera[..., 1], P_camera[..., 2]
    col = (camera.cx - shift) + camera.fx * xc / zc
    row = (camera.cy - shift) - camera.fy * yc / zc
    return np.stack([col, row], axis=-1)


def near_far(camera: Camera, bounds: np.ndarray) -> tuple[float, float]:
    """Near and far planes (camera-space z) enclosing the box ``bounds`` (2, 3).

    Explicit camera.near/far win. Otherwise the box's corners give the depth range, padded
    by 1%; when the camera is inside the box the near plane is far/1e5.
    """
    lo, hi = bounds
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    z = world_to_camera(corners, camera)[:, 2]
    extent = float(np.linalg.norm(hi - lo))
    far = camera.far if camera.far is not None else max(float(z.max()) * 1.01, extent, 1e-6)
    if camera.near is not None:
        near = camera.near
    else:
        near = float(z.min()) * 0.99
        near = max(near, far * 1e-5)
    if far <= near:
        far = near * 2.0
    return near, far


def clip_from_world(
    camera: Camera,
    origin: np.ndarray,
    near: float,
    far: float,
    shift: float = 0.0,
    reversed_z: bool = False,
) -> np.ndarray:
    """(4, 4) float64 matrix taking [P - origin, 1] to GL clip coordinates.

    Clip x, y reproduce SPEC section 2's pixel mapping (GL window y points up, the one
    flip happens at readback); clip w = zc. z maps [near, far] to NDC [-1, 1], or with
    reversed_z (for glClipControl's zero-to-one depth and a float depth buffer) to [1, 0]:
    the float's precision then follows the depth, and distant surfaces 1e-3 apart do
    not z-fight.
    """
    M, N = camera.rows, camera.cols
    cx, cy = camera.cx - shift, camera.cy - shift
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
    view = np.eye(4)
    view[:3, :3] = camera.rotation
    view[:3, 3] = -camera.rotation @ (camera.position - origin)  # camera-relative, float64
    return proj @ view


def orbit(
    target: np.ndarray,
    radius: float,
    n_views: int,
    elevation_deg: float = 20.0,
) -> np.ndarray:
    """(n_views, 3) camera centres on a circle about the world z axis through ``target``."""
    az = np.linspace(0.0, 2.0 * np.pi, n_views, endpoint=False)
    el = np.radians(elevation_deg)
    d = np.stack(
        [np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.full_like(az, np.sin(el))], 1
    )
    return np.asarray(target) + radius * d
