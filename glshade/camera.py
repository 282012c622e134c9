"""Camera frame, intrinsics and projection matrices (SPEC section 2), all float64.

Everything the GPU sees is built here relative to a scene origin near the geometry, so a
mesh at 1e6 renders as it does at 0: the float32 uniforms only ever hold small numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import as_float_array, as_positive_int, as_scalar, box_corners, is_rotation

EPS = 1e-12

PROJECTIONS = ("perspective", "orthographic")  # SPEC sections 2 and 15


def look_at_rotation(C: np.ndarray, K: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose rows are the camera's x (right), y (up), z (view) in world space.

    z = (K - C)/|K - C|, y = (u - (u.z) z)/|...|, x = z × y (SPEC section 2).

    Parameters
    ----------
    C, K, u : (3,) float
        Camera centre, target point and up vector, world space.

    Returns
    -------
    numpy.ndarray
        (3, 3), det -1 (x = z × y).

    Raises
    ------
    ValueError
        Naming ``K`` (equal to C) or ``u`` (zero, or parallel to the view).

    Examples
    --------
    >>> look_at_rotation(np.array([0.0, -5, 0]), np.zeros(3), np.array([0.0, 0, 1]))
    array([[1., 0., 0.],
           [0., 0., 1.],
           [0., 1., 0.]])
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


def _look_at_pose(C: Any, K: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
    """The centre C as (3,) float64 and ``look_at_rotation``'s rotation toward K with up u:
    the pose that ``Camera.look_at``, ``Camera.orthographic`` and
    ``Camera.from_intrinsics`` take from C, K and u, each checked under its own name."""
    c = as_float_array(C, "C", (3,))
    return c, look_at_rotation(c, as_float_array(K, "K", (3,)), as_float_array(u, "u", (3,)))


def sensor_intrinsics(f: float, H: float, W: float, M: int, N: int) -> tuple[float, ...]:
    """fx = f N/W, fy = f M/H, cx = N/2, cy = M/2 (pixels, top-left origin).

    Parameters
    ----------
    f, H, W : float
        Focal length and sensor height and width, one unit.
    M, N : int
        Image rows and columns.

    Returns
    -------
    (float, float, float, float)
        fx, fy, cx, cy in pixels.

    Examples
    --------
    >>> sensor_intrinsics(1.0, 1.0, 1.0, 100, 200)
    (200.0, 100.0, 100.0, 50.0)
    """
    return f * N / W, f * M / H, N / 2.0, M / 2.0


def world_to_camera(P: np.ndarray, camera: Camera) -> np.ndarray:
    """(..., 3) world points -> (..., 3) camera coordinates (xc right, yc up, zc forward).

    Parameters
    ----------
    P : (..., 3) float
        Points, world space.
    camera : Camera

    Returns
    -------
    numpy.ndarray
        (..., 3) float64, camera space.

    Examples
    --------
    >>> cam = Camera.look_at((0, -5, 0), (0, 0, 0), (0, 0, 1), 1.0, 1.0, 1.0, 100, 100)
    >>> world_to_camera([0.0, 0.0, 1.0], cam)
    array([0., 1., 5.])
    """
    return (np.asarray(P, dtype=np.float64) - camera.position) @ camera.rotation.T


def project(P_camera: np.ndarray, camera: Camera, shift: float = 0.0) -> np.ndarray:
    """(..., 3) camera coordinates with zc > 0 -> (..., 2) continuous (col, row) pixels.

    Pixel (row i, col j)'s centre is at (j + 0.5, i + 0.5); rows grow downwards.

    Parameters
    ----------
    P_camera : (..., 3) float
        Camera space, zc > 0.
    camera : Camera
    shift : float
        Pixels the image moves up and left (the seed preset's 1).

    Returns
    -------
    numpy.ndarray
        (..., 2) (col, row).

    Examples
    --------
    >>> cam = Camera.look_at((0, -5, 0), (0, 0, 0), (0, 0, 1), 1.0, 1.0, 1.0, 100, 100)
    >>> project(np.array([0.0, 1.0, 5.0]), cam)
    array([50., 30.])
    """
    xc, yc, zc = P_camera[..., 0], P_camera[..., 1], P_camera[..., 2]
    if camera.projection == "orthographic":  # SPEC section 15: fx, fy in pixels per unit
        x, y = xc, yc
    else:
        x, y = xc / zc, yc / zc
        if camera.dist is not None:  # SPEC section 16, in OpenCV's y-down normalised frame
            x, y_down = distort(x, -y, camera.dist)
            y = -y_down
    col = (camera.cx - shift) + camera.fx * x
    row = (camera.cy - shift) - camera.fy * y
    return np.stack([col, row], axis=-1)


def distort(x: np.ndarray, y: np.ndarray, dist: Any) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's lens distortion of normalised image coordinates (SPEC section 16).

    x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2), y' likewise, with
    OpenCV's y pointing down, as ``cv2.projectPoints`` applies it.

    Parameters
    ----------
    x, y : numpy.ndarray
        Normalised coordinates X/Z and Y/Z, OpenCV's camera frame (y down).
    dist : (5,) float
        k1, k2, p1, p2, k3.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        x', y', float64.

    Examples
    --------
    >>> distort(np.array([0.5]), np.array([0.0]), (0.1, 0.0, 0.0, 0.0, 0.0))
    (array([0.5125]), array([0.]))
    """
    k1, k2, p1, p2, k3 = (float(c) for c in dist)
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return xd, yd


UNDISTORT_ITERATIONS = 100  # the fixed-point inverse's most steps (it stops when it has converged)


def undistort(
    xd: np.ndarray, yd: np.ndarray, dist: Any, tol: float = 1e-12
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inverse of ``distort``, iterated as ``cv2.undistortPoints`` iterates it.

    x = (x' - tangential(x, y)) / radial(x, y), from x = x', until no point moves by more
    than ``tol`` or UNDISTORT_ITERATIONS steps; a point counts as converged when its
    distortion lands within 1e-9 of (x', y') (SPEC section 16).

    Parameters
    ----------
    xd, yd : numpy.ndarray
        Distorted normalised coordinates, OpenCV's frame (y down).
    dist : (5,) float
        k1, k2, p1, p2, k3.
    tol : float
        The step below which the iteration stops.

    Returns
    -------
    x, y : numpy.ndarray
        Undistorted normalised coordinates, float64.
    converged : numpy.ndarray
        bool: where distort(x, y) is within 1e-9 of (xd, yd) (a strong distortion has no
        inverse far from the centre).

    Examples
    --------
    >>> x, y, ok = undistort(np.array([0.5125]), np.array([0.0]), (0.1, 0, 0, 0, 0))
    >>> round(float(x[0]), 9), bool(ok[0])
    (0.5, True)
    """
    k1, k2, p1, p2, k3 = (float(c) for c in dist)
    xd, yd = np.asarray(xd, dtype=np.float64), np.asarray(yd, dtype=np.float64)
    x, y = xd.copy(), yd.copy()
    with np.errstate(all="ignore"):  # a diverging point is caught by the residual below
        for _ in range(UNDISTORT_ITERATIONS):
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
            dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
            nx, ny = (xd - dx) / radial, (yd - dy) / radial
            step = np.hypot(nx - x, ny - y)
            x, y = nx, ny
            if not np.any(step[np.isfinite(step)] > tol):  # diverged points don't count
                break
        ex, ey = distort(x, y, dist)
        converged = np.isfinite(x) & np.isfinite(y) & (np.hypot(ex - xd, ey - yd) <= 1e-9)
    return x, y, converged


def near_far(camera: Camera, bounds: np.ndarray) -> tuple[float, float]:
    """Near and far planes (camera-space z) enclosing the box ``bounds`` (2, 3).

    Explicit camera.near/far win. Otherwise the box's corners give the depth range, padded
    by 1%; when the camera is inside the box the near plane is far/1e5.

    Parameters
    ----------
    camera : Camera
    bounds : (2, 3) float
        World-space box [min, max].

    Returns
    -------
    (float, float)
        near < far.
    """
    lo, hi = bounds
    z = world_to_camera(box_corners(bounds), camera)[:, 2]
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
    """(4, 4) float64 matrix taking [P - origin, 1] to GL clip coordinates; (n, 4, 4),
    one per origin, for (n, 3) origins (each the matrix its origin alone gives).

    Clip x, y reproduce SPEC section 2's pixel mapping (GL window y points up, the one
    flip happens at readback); clip w = zc. z maps [near, far] to NDC [-1, 1], or with
    reversed_z (for glClipControl's zero-to-one depth and a float depth buffer) to [1, 0]:
    the float's precision then follows the depth, and distant surfaces 1e-3 apart do
    not z-fight.

    Parameters
    ----------
    camera : Camera
    origin : (3,) or (n, 3) float
        The origin the GPU's positions are relative to, world space.
    near, far : float
        Clip planes, camera-space z (``near_far``).
    shift : float
        Pixels the image moves up and left (the seed preset's 1).
    reversed_z : bool
        Map depth to [1, 0] instead of [-1, 1].

    Returns
    -------
    numpy.ndarray
        (4, 4) or (n, 4, 4) float64.
    """
    M, N = camera.rows, camera.cols
    cx, cy = camera.cx - shift, camera.cy - shift
    offset = camera.position - np.asarray(origin, dtype=np.float64)
    view = np.zeros(offset.shape[:-1] + (4, 4))
    view[..., :3, :3] = camera.rotation
    view[..., 3, 3] = 1.0
    # camera-relative, float64: one (3, 3) @ (3, 1) product per origin
    view[..., :3, 3] = ((-camera.rotation) @ offset[..., None])[..., 0]
    if camera.projection == "orthographic":
        # SPEC section 15: the same pixel mapping, with a parallel projection. The view's
        # edges in camera x, y are where columns 0 and N, rows M and 0 fall; GL's eye space
        # looks down -z, so the camera's z (forward) is flipped to meet glOrtho's.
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


def parallel_projection(
    left: float,
    right: float,
    bottom: float,
    top: float,
    near: float,
    far: float,
    reversed_z: bool = False,
) -> np.ndarray:
    """(4, 4) float64: SPEC section 2's camera coordinates (z forward) to GL clip
    coordinates by a parallel projection: ``orthographic_clip_matrix`` after flipping z
    to GL's eye space, depth [near, far] to NDC [-1, 1], or with ``reversed_z`` to
    [1, 0] as ``clip_from_world`` maps a perspective camera's. The orthographic camera
    and a sun's shadow map (glshade.shadows) both project through it.

    Parameters
    ----------
    left, right, bottom, top : float
        The view's edges in camera x and y.
    near, far : float
        Depths of the clip planes along the viewing direction.
    reversed_z : bool
        Map depth to [1, 0] instead of [-1, 1].

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> parallel_projection(-2, 2, -1, 1, 1, 3) @ np.array([2.0, -1.0, 3.0, 1.0])
    array([ 1., -1.,  1.,  1.])
    """
    ortho = orthographic_clip_matrix(left, right, bottom, top, near, far)
    if reversed_z:  # NDC z from [-1, 1] to [1, 0], as the perspective branch maps it
        ortho[2] = 0.5 * (ortho[3] - ortho[2])  # w = 1: z' = (1 - z) / 2
    return ortho @ np.diag([1.0, 1.0, -1.0, 1.0])


def orthographic_clip_matrix(
    left: float, right: float, bottom: float, top: float, near: float, far: float
) -> np.ndarray:
    """(4, 4) float64 parallel projection in GL's convention (glOrtho's matrix).

    GL's eye space looks down its -z: eye points with x in [left, right], y in [bottom,
    top] and -z in [near, far] map to NDC [-1, 1]^3, near to -1; clip w is 1, so every
    attribute interpolates affinely in screen space (SPEC section 15).

    Parameters
    ----------
    left, right, bottom, top : float
        The view's edges in eye-space x and y, left != right, bottom != top.
    near, far : float
        Distances to the clip planes along the viewing direction, near != far (either may
        be negative: nothing is divided by depth).

    Returns
    -------
    numpy.ndarray
        (4, 4) float64.

    Raises
    ------
    ValueError
        Naming ``right``, ``top`` or ``far`` when the interval it closes is empty, or an
        argument that is NaN or Inf.

    Examples
    --------
    >>> m = orthographic_clip_matrix(-2, 2, -1, 1, 1, 3)
    >>> m @ [2.0, 1.0, -1.0, 1.0]
    array([ 1.,  1., -1.,  1.])
    """
    lt, r = as_scalar(left, "left"), as_scalar(right, "right")
    b, t = as_scalar(bottom, "bottom"), as_scalar(top, "top")
    n, f = as_scalar(near, "near"), as_scalar(far, "far")
    for name, lo, hi in (("right", lt, r), ("top", b, t), ("far", n, f)):
        if hi == lo:
            raise ValueError(f"{name}: must differ from its opposite plane, got {hi} for both")
    return np.array(
        [
            [2.0 / (r - lt), 0.0, 0.0, -(r + lt) / (r - lt)],
            [0.0, 2.0 / (t - b), 0.0, -(t + b) / (t - b)],
            [0.0, 0.0, -2.0 / (f - n), -(f + n) / (f - n)],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def orbit(
    target: np.ndarray,
    radius: float,
    n_views: int,
    elevation_deg: float = 20.0,
) -> np.ndarray:
    """(n_views, 3) camera centres on a circle about the world z axis through ``target``.

    Parameters
    ----------
    target : (3,) float
        The circle's centre, world space.
    radius : float
        The centres' distance from ``target``.
    n_views : int
        Centres, at equal azimuth steps from +x, counter-clockwise seen from +z.
    elevation_deg : float
        Degrees above the plane z = target's z.

    Returns
    -------
    numpy.ndarray
        (n_views, 3), world space.

    Examples
    --------
    >>> orbit(np.zeros(3), 2.0, 4, 0.0).round(6)[:2]
    array([[2., 0., 0.],
           [0., 2., 0.]])
    """
    az = np.linspace(0.0, 2.0 * np.pi, n_views, endpoint=False)
    el = np.radians(elevation_deg)
    d = np.stack(
        [np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.full_like(az, np.sin(el))], 1
    )
    return np.asarray(target) + radius * d


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole camera (SPEC section 2), or a parallel projection (SPEC section 15).

    Build one with Camera.look_at(...), Camera.orthographic(...),
    Camera.from_intrinsics(...), Camera.from_opencv(...) or Camera.from_gl_pose(...).

    Parameters
    ----------
    position : (3,) float
        C, the centre, world space.
    rotation : (3, 3) float
        Rows x (right), y (up), z (viewing direction) in world space with x = z × y
        (det -1: the image is not mirrored).
    fx, fy : float
        Focal lengths in pixels, > 0.
    cx, cy : float
        The principal point in pixels (top-left origin, row 0 at the top; pixel centres
        at +0.5).
    rows, cols : int
        Resolution M x N.
    near, far : float, optional
        Clip planes (camera-space z), 0 < near < far; from the scene's bounds when None.
    projection : str
        ``"perspective"`` (SPEC section 2), or ``"orthographic"``: a parallel projection
        (SPEC section 15, ``Camera.orthographic``), whose fx and fy are pixels per world
        unit and whose viewer is at infinity.
    dist : (5,) float, optional
        OpenCV's lens distortion k1, k2, p1, p2, k3 (SPEC section 16,
        ``Camera.from_opencv``); None: none.

    Raises
    ------
    ValueError
        Naming the argument: a rotation that is not orthonormal right, up, forward with
        right = forward x up; a focal length not > 0; M or N not a positive integer;
        near not > 0 or far not > near; ``projection`` not one of PROJECTIONS;
        ``dist`` not 5 finite numbers, or given with an orthographic projection; NaN or
        Inf.
    """

    position: Any
    rotation: Any
    fx: float
    fy: float
    cx: float
    cy: float
    rows: int
    cols: int
    near: float | None = None
    far: float | None = None
    projection: str = "perspective"
    dist: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", as_float_array(self.position, "C", (3,)))
        r = as_float_array(self.rotation, "rotation", (3, 3))
        # rows x, y, z orthonormal with x = z cross y (SPEC section 2): a left-handed frame, det -1
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or np.linalg.det(r) > 0:
            raise ValueError(
                "rotation: rows must be orthonormal right, up, forward with right = forward x up"
            )
        object.__setattr__(self, "rotation", r)
        for name in ("fx", "fy"):
            v = as_scalar(getattr(self, name), name)
            if v <= 0:
                raise ValueError(f"{name}: focal length in pixels must be > 0, got {v}")
            object.__setattr__(self, name, v)
        for name in ("cx", "cy"):
            object.__setattr__(self, name, as_scalar(getattr(self, name), name))
        for name, label in (("rows", "M"), ("cols", "N")):
            object.__setattr__(self, name, as_positive_int(getattr(self, name), label))
        near = None if self.near is None else as_scalar(self.near, "near")
        far = None if self.far is None else as_scalar(self.far, "far")
        if near is not None and near <= 0:
            raise ValueError(f"near: must be > 0, got {near}")
        if near is not None and far is not None and far <= near:
            raise ValueError(f"far: must be > near ({near}), got {far}")
        object.__setattr__(self, "near", near)
        object.__setattr__(self, "far", far)
        if self.projection not in PROJECTIONS:
            raise ValueError(
                f"projection: expected one of {', '.join(PROJECTIONS)}, got {self.projection!r}"
            )
        if self.dist is not None:
            if self.projection == "orthographic":
                raise ValueError("dist: lens distortion is a pinhole camera's (SPEC section 16)")
            dist = as_float_array(self.dist, "dist", (None,) * np.ndim(self.dist)).reshape(-1)
            if dist.size != 5:
                raise ValueError(f"dist: expected k1, k2, p1, p2, k3, got {dist.size} numbers")
            # all zero is no distortion: the plain camera, its images and programs unchanged
            object.__setattr__(self, "dist", None if not dist.any() else tuple(map(float, dist)))

    @classmethod
    def look_at(
        cls,
        C: Any,
        K: Any,
        u: Any,
        f: float,
        H: float,
        W: float,
        M: int,
        N: int,
        near: float | None = None,
        far: float | None = None,
    ) -> Camera:
        """The assignment's camera (SPEC section 2).

        Parameters
        ----------
        C, K, u : (3,) float
            Camera centre, target point and up vector, world space.
        f, H, W : float
            Focal length and sensor height and width, one unit.
        M, N : int
            Image rows and columns.
        near, far : float, optional
            Clip planes (camera-space z); from the scene's bounds when None.

        Returns
        -------
        Camera

        Raises
        ------
        ValueError
            Naming the argument: K equal to C, u zero or parallel to the view, f, H or W
            not positive, M or N not a positive integer.

        Examples
        --------
        >>> cam = Camera.look_at((0, -5, 0), (0, 0, 0), (0, 0, 1), 1.0, 1.0, 1.0, 100, 100)
        >>> cam.fx, cam.cx
        (100.0, 50.0)
        """
        f = as_scalar(f, "f")
        H = as_scalar(H, "H")
        W = as_scalar(W, "W")
        for name, v in (("f", f), ("H", H), ("W", W)):
            if v <= 0:
                raise ValueError(f"{name}: must be > 0, got {v}")
        c, rot = _look_at_pose(C, K, u)
        fx, fy, cx, cy = sensor_intrinsics(
            f, H, W, as_positive_int(M, "M"), as_positive_int(N, "N")
        )
        return cls(c, rot, fx, fy, cx, cy, M, N, near, far)

    @classmethod
    def orthographic(
        cls,
        C: Any,
        K: Any,
        u: Any,
        H: float,
        W: float,
        M: int,
        N: int,
        near: float | None = None,
        far: float | None = None,
    ) -> Camera:
        """A parallel projection in SPEC section 2's frame (SPEC section 15).

        The view is H high and W wide in world units, centred on the line through C along
        the viewing direction; every pixel sees along that direction, so an object's image
        keeps its size whatever its distance.

        Parameters
        ----------
        C, K, u : (3,) float
            A point on the optical axis (the clip planes' depths are measured from it), the
            point it looks at and the up vector, world space.
        H, W : float
            The view's height and width, world units.
        M, N : int
            Image rows and columns.
        near, far : float, optional
            Clip planes (depth along the viewing direction from C); from the scene's bounds
            when None.

        Returns
        -------
        Camera
            With ``projection`` ``"orthographic"``, ``fx = N / W`` and ``fy = M / H`` in
            pixels per world unit, ``cx = N / 2``, ``cy = M / 2``.

        Raises
        ------
        ValueError
            Naming the argument: K equal to C, u zero or parallel to the view, H or W not
            positive, M or N not a positive integer.

        Examples
        --------
        >>> cam = Camera.orthographic((0, -5, 0), (0, 0, 0), (0, 0, 1), 2.0, 4.0, 100, 200)
        >>> cam.fx, cam.fy, cam.projection
        (50.0, 50.0, 'orthographic')
        """
        H = as_scalar(H, "H")
        W = as_scalar(W, "W")
        for name, v in (("H", H), ("W", W)):
            if v <= 0:
                raise ValueError(f"{name}: the view's extent in world units must be > 0, got {v}")
        c, rot = _look_at_pose(C, K, u)
        M, N = as_positive_int(M, "M"), as_positive_int(N, "N")
        return cls(c, rot, N / W, M / H, N / 2.0, M / 2.0, M, N, near, far, "orthographic")

    @classmethod
    def from_intrinsics(
        cls,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        M: int,
        N: int,
        C: Any,
        K: Any | None = None,
        u: Any | None = None,
        rotation: Any | None = None,
        near: float | None = None,
        far: float | None = None,
    ) -> Camera:
        """OpenCV-style intrinsics (pixels, top-left origin) with a pose given either as
        look-at (K, u) or as a rotation whose rows are right, up, forward.

        Parameters
        ----------
        fx, fy : float
            Focal lengths in pixels.
        cx, cy : float
            The principal point in pixels, glshade's convention (pixel centres at +0.5).
        M, N : int
            Image rows and columns.
        C : (3,) float
            Camera centre, world space.
        K, u : (3,) float, optional
            Target point and up vector, world space (both, or ``rotation``).
        rotation : (3, 3) float, optional
            Rows right, up, forward in world space (instead of K and u).
        near, far : float, optional
            Clip planes (camera-space z).

        Returns
        -------
        Camera

        Raises
        ------
        ValueError
            Naming the argument: neither a rotation nor both K and u; as ``look_at`` and
            the constructor.

        Examples
        --------
        >>> cam = Camera.from_intrinsics(500, 500, 320, 240, 480, 640, C=(0, -5, 0),
        ...                              K=(0, 0, 0), u=(0, 0, 1))
        >>> cam.fx, cam.rotation[2]
        (500.0, array([0., 1., 0.]))
        """
        if rotation is None:
            if K is None or u is None:
                raise ValueError("rotation: give either rotation or both K and u")
            C, rotation = _look_at_pose(C, K, u)
        return cls(C, rotation, fx, fy, cx, cy, M, N, near, far)

    @classmethod
    def from_opencv(
        cls,
        K: Any,
        R: Any,
        t: Any,
        M: int,
        N: int,
        near: float | None = None,
        far: float | None = None,
        dist: Any = None,
    ) -> Camera:
        """A camera from OpenCV's (or BOP's) K, R, t (SPEC section 11), and optionally its
        lens distortion (SPEC section 16).

        ``x_cam = R @ X_world + t`` with camera x right, y down, z forward, and the first
        pixel's centre at u = v = 0; every point lands on the pixel ``cv2.projectPoints``
        gives it, with ``dist`` as its distortion coefficients.

        Parameters
        ----------
        K : (3, 3) float
            Intrinsics [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew).
        R : (3, 3) float
            World-to-camera rotation (det +1).
        t : (3,) float
            Translation.
        M, N : int
            Image rows and columns.
        near, far : float, optional
            Clip planes (camera-space z).
        dist : (5,) float, optional
            OpenCV's distortion coefficients k1, k2, p1, p2, k3 (any shape holding 5,
            as ``cv2.calibrateCamera`` returns them); None or all zero: none.

        Returns
        -------
        Camera
            With ``cx = K[0, 2] + 0.5`` and ``cy = K[1, 2] + 0.5`` (glshade's pixel
            centres are at +0.5) and y flipped to point up.

        Raises
        ------
        ValueError
            Naming ``K``, ``R``, ``t`` or ``dist``.

        Examples
        --------
        >>> K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
        >>> cam = Camera.from_opencv(K, np.eye(3), (0, 0, 4), 480, 640)
        >>> cam.cx, cam.position
        (320.0, array([ 0.,  0., -4.]))
        """
        K = as_float_array(K, "K", (3, 3))
        R = as_float_array(R, "R", (3, 3))
        t = as_float_array(np.reshape(t, -1) if np.size(t) == 3 else t, "t", (3,))
        if K[0, 1] != 0 or K[1, 0] != 0 or np.any(K[2] != (0.0, 0.0, 1.0)):
            raise ValueError(f"K: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got {K.tolist()}")
        if not is_rotation(R):
            raise ValueError("R: expected a rotation matrix (orthonormal, det +1)")
        rotation = R * np.array([[1.0], [-1.0], [1.0]])  # OpenCV's y points down, ours up
        centre = -R.T @ t
        # OpenCV's first pixel centre is at 0, ours at 0.5 (SPEC section 11)
        return cls(
            centre,
            rotation,
            K[0, 0],
            K[1, 1],
            K[0, 2] + 0.5,
            K[1, 2] + 0.5,
            M,
            N,
            near,
            far,
            dist=dist,
        )

    @classmethod
    def from_gl_pose(
        cls,
        camera_to_world: Any,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        M: int,
        N: int,
        near: float | None = None,
        far: float | None = None,
    ) -> Camera:
        """A camera from an OpenGL / pyrender pose (SPEC section 11).

        Parameters
        ----------
        camera_to_world : (4, 4) float
            The pose of a camera that looks down its -z with y up (pyrender's node pose).
        fx, fy, cx, cy : float
            Intrinsics as pyrender's ``IntrinsicsCamera`` takes them: pixels, top-left
            origin, pixel centres at +0.5, the same convention as glshade's own.
        M, N : int
            Image rows and columns.
        near, far : float, optional
            Clip planes (camera-space z).

        Returns
        -------
        Camera

        Raises
        ------
        ValueError
            Naming ``camera_to_world``: not a rigid pose.
        """
        pose = as_float_array(camera_to_world, "camera_to_world", (4, 4))
        Rg = pose[:3, :3]
        if not np.allclose(pose[3], (0.0, 0.0, 0.0, 1.0)):
            raise ValueError("camera_to_world: the last row must be [0, 0, 0, 1]")
        if not is_rotation(Rg):
            raise ValueError("camera_to_world: the rotation part must be a rotation (det +1)")
        x, y, z = Rg.T  # the camera's axes in world space (columns of the pose)
        return cls(pose[:3, 3], np.stack([x, y, -z]), fx, fy, cx, cy, M, N, near, far)

    def opencv(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This camera in OpenCV's convention (see from_opencv); its ``dist`` apart.

        Returns
        -------
        K : (3, 3) float
            Intrinsics, the first pixel's centre at 0.
        R : (3, 3) float
            World-to-camera rotation, y down.
        t : (3,) float
            So that ``x_cam = R @ X_world + t``.

        Raises
        ------
        ValueError
            Naming ``camera``: an orthographic camera has no pinhole K (SPEC section 15).
        """
        if self.projection == "orthographic":
            raise ValueError(
                "camera: an orthographic camera has no pinhole intrinsics K (SPEC section 15)"
            )
        R, t = self.opencv_pose()
        K = np.array([[self.fx, 0.0, self.cx - 0.5], [0.0, self.fy, self.cy - 0.5], [0, 0, 1.0]])
        return K, R, t

    def opencv_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """This camera's pose in OpenCV's convention (x right, y down, z forward), of
        either projection.

        Returns
        -------
        R : (3, 3) float
            World-to-camera rotation, y down.
        t : (3,) float
            So that ``x_cam = R @ X_world + t``.
        """
        R = self.rotation * np.array([[1.0], [-1.0], [1.0]])
        return R, -R @ self.position

    def gl_pose(self) -> np.ndarray:
        """(4, 4) camera-to-world pose in OpenGL's convention (looks down -z, y up)."""
        x, y, z = self.rotation
        pose = np.eye(4)
        pose[:3, :3] = np.stack([x, y, -z], axis=1)
        pose[:3, 3] = self.position
        return pose

    def with_resolution(self, M: int, N: int) -> Camera:
        """The same view at another resolution (intrinsics scaled).

        Parameters
        ----------
        M, N : int
            The new rows and columns; fy and cy scale by M / rows, fx and cx by N / cols.

        Returns
        -------
        Camera

        Raises
        ------
        ValueError
            M or N not a positive integer.

        Examples
        --------
        >>> cam = Camera.look_at((0, -5, 0), (0, 0, 0), (0, 0, 1), 1.0, 1.0, 1.0, 100, 100)
        >>> cam.with_resolution(50, 200).fx, cam.with_resolution(50, 200).fy
        (200.0, 50.0)
        """
        sy, sx = as_positive_int(M, "M") / self.rows, as_positive_int(N, "N") / self.cols
        return Camera(
            self.position,
            self.rotation,
            self.fx * sx,
            self.fy * sy,
            self.cx * sx,
            self.cy * sy,
            M,
            N,
            self.near,
            self.far,
            self.projection,
            self.dist,
        )
