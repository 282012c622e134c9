"""Coverage probes: a jittered grid of triangles whose vertices sit on pixel centres,
pixel corners and 1/256-pixel offsets, mapped exactly (dyadic numbers, float32-exact) to
window coordinates. The tests and scripts/measure_coverage.py hold the GL rasteriser's
coverage against the reference's with them (SPEC section 7)."""

from __future__ import annotations

import numpy as np

from .. import image as _image
from .. import scene as glshade

ROWS = COLS = 64


def exact_camera() -> glshade.Camera:
    """Pixel (col, row) of world point (COLS/2 - col, ROWS/2 - row, 1), exactly.

    Returns
    -------
    Camera
        At the origin looking down +z, focal length 1 pixel, ROWS x COLS pixels.
    """
    rotation = np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])  # right = forward x up
    return glshade.Camera.from_intrinsics(
        1.0, 1.0, COLS / 2, ROWS / 2, ROWS, COLS, C=[0.0, 0.0, 0.0], rotation=rotation
    )


def jittered_grid(seed: int = 0, spacing: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """(col, row) window positions (V, 2) and faces (T, 3) of a triangulated grid; each
    vertex lands on a pixel centre, a pixel corner, an edge midpoint, or a random
    1/256-pixel position, with both diagonals and many axis-aligned edges.

    Parameters
    ----------
    seed : int
        Seeds each vertex's kind, the random positions and each cell's diagonal.
    spacing : float
        Pixels between grid lines (before the jitter), over a little more than the
        COLS x ROWS image.

    Returns
    -------
    p : (V, 2) float64
        Window positions (col, row), rows down.
    faces : (T, 3) int

    Examples
    --------
    >>> p, faces = jittered_grid()
    >>> p.shape, faces.shape
    ((529, 2), (968, 3))
    """
    rng = np.random.default_rng(seed)
    n = int((COLS + 4) // spacing) + 1
    base = np.arange(n) * spacing - 2.0
    gx, gy = np.meshgrid(base, base, indexing="ij")
    p = np.stack([gx.ravel(), gy.ravel()], 1)
    kind = rng.integers(0, 4, len(p))
    p = np.floor(p)
    p[kind == 0] += 0.5  # pixel centre
    p[kind == 2] += [0.5, 0.0]  # middle of a horizontal pixel edge
    rand = kind == 3
    p[rand] += rng.integers(0, 256, (rand.sum(), 2)) / 256.0
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    b, c, d = a + n, a + n + 1, a + 1
    flip = rng.random(len(a)) < 0.5
    f1 = np.where(flip[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    f2 = np.where(flip[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return p, np.concatenate([f1, f2])


def id_scene(p: np.ndarray, faces: np.ndarray) -> glshade.Scene:
    """Each triangle its own corners, with ka encoding its index (flat shading reads it).

    Parameters
    ----------
    p : (V, 2) float
        Window positions (col, row), from ``jittered_grid``.
    faces : (T, 3) int

    Returns
    -------
    Scene
        Seen by ``exact_camera``, no lights, white ambient light: a pixel's colour is
        its triangle's ka (``triangle_ids`` reads it back; up to 64^3 triangles).
    """
    world = np.stack([COLS / 2 - p[:, 0], ROWS / 2 - p[:, 1], np.ones(len(p))], 1)
    corners = world[faces].reshape(-1, 3)
    ids = np.repeat(np.arange(len(faces)), 3)
    ka = np.stack([(ids % 64) / 63.0, (ids // 64 % 64) / 63.0, (ids // 4096) / 63.0], 1)
    mesh = glshade.Mesh(
        corners, np.arange(len(corners)).reshape(-1, 3), glshade.Material(ka=ka, kd=0.0, ks=0.0)
    )
    return glshade.Scene(mesh=mesh, camera=exact_camera(), Ia=(1.0, 1.0, 1.0))


def triangle_ids(image: _image.Image) -> np.ndarray:
    """(M, N) the triangle index each pixel shows, -1 on the background.

    Parameters
    ----------
    image : Image
        A flat-shaded render of an ``id_scene``.

    Returns
    -------
    numpy.ndarray
        (M, N) int64.
    """
    c = np.rint(image.color.astype(np.float64) * 63.0).astype(np.int64)
    ids = c[..., 0] + 64 * c[..., 1] + 4096 * c[..., 2]
    return np.where(image.mask, ids, -1)
