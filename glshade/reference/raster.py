"""A fixed-point edge-function rasteriser that covers the pixels llvmpipe covers.

SPEC section 7 in the terms measured on Mesa 22.3's llvmpipe (scripts/measure_coverage.py):
vertices snap to 1/256 pixel (8 sub-pixel bits, round to nearest) in GL window
coordinates; a pixel centre exactly on an edge belongs to the triangle when the edge is a
left edge or a bottom edge, as seen on screen (in image coordinates, rows down, the
interior is above a bottom edge; in GL's y-up window coordinates it is the edge of least
y). Zero-area triangles cover nothing. Coverage uses
the snapped positions; attributes interpolate from the unsnapped ones, as llvmpipe's do
(measured: 4e-6 against 3e-4 with snapped weights).

No Python loop over pixels: triangles are grouped by the power-of-two size of their
bounding box and each group is evaluated on a (triangles, rows, cols) grid in chunks
whose size bounds the memory used.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

SUBPIXEL_BITS = 8
ONE = 1 << SUBPIXEL_BITS
HALF = ONE // 2
CHUNK_CANDIDATES = 1 << 21  # candidate (triangle, pixel) pairs evaluated at once


def snap(v: np.ndarray, bits: int = SUBPIXEL_BITS) -> np.ndarray:
    """Window coordinates (pixels) to 1/256-pixel fixed point, rounded to nearest.

    Parameters
    ----------
    v : numpy.ndarray
        Window coordinates in pixels, any shape.
    bits : int
        Sub-pixel bits, at most SUBPIXEL_BITS: bits < 8 rounds to a coarser grid first
        (for scripts/measure_coverage.py).

    Returns
    -------
    numpy.ndarray
        int64 in 1/256 pixel, the shape of ``v``.

    Examples
    --------
    >>> snap(np.array([1.5, 0.3])), snap(np.array([0.3]), bits=4)
    (array([384,  77]), array([80]))
    """
    step = 1 << (SUBPIXEL_BITS - bits)
    return np.rint(v * (ONE // step)).astype(np.int64) * step


def edge_equations(
    X: np.ndarray, Y: np.ndarray, left: bool = True, bottom: bool = True
) -> tuple[np.ndarray, ...]:
    """Edge k (opposite corner k) as E_k(p) = A_k px + B_k py + C_k, positive inside.

    A centre is covered when E_k >= bias_k for every k; bias is 0 on left and bottom
    edges, 1 elsewhere.

    Parameters
    ----------
    X, Y : (T, 3) int64
        Fixed-point image coordinates (y down) of each triangle's corners.
    left, bottom : bool
        False flips the tie rule to right (and top) edges, for the measurement script.

    Returns
    -------
    A, B, C, bias : (T, 3) int64
        Oriented so that E_k is positive inside whatever the winding.
    area2 : (T,) int64
        Twice the triangle's area (its absolute value; 0: degenerate).
    """
    xa, ya = X[:, [1, 2, 0]], Y[:, [1, 2, 0]]
    xb, yb = X[:, [2, 0, 1]], Y[:, [2, 0, 1]]
    A = ya - yb
    B = xb - xa
    C = -(A * xa + B * ya)
    area2 = A[:, 0] * X[:, 0] + B[:, 0] * Y[:, 0] + C[:, 0]
    sign = np.sign(area2)[:, None]
    A, B, C = A * sign, B * sign, C * sign
    inward_x = A if left else -A  # > 0: the interior is to the right (a left edge)
    inward_up = -B if bottom else B  # > 0: the interior is above (rows down: a bottom edge)
    keep = (inward_x > 0) | ((A == 0) & (inward_up > 0))
    bias = np.where(keep, 0, 1)
    return A, B, C, bias, np.abs(area2)


def rasterize(
    X: np.ndarray,
    Y: np.ndarray,
    rows: int,
    cols: int,
    margin: float = 0.0,
    rule: tuple[bool, bool] = (True, True),
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Covered pixels of (T, 3) fixed-point triangles, yielded chunk by chunk.

    Parameters
    ----------
    X, Y : (T, 3) int64
        Fixed-point image coordinates (``snap``; y down).
    rows, cols : int
        The image's size; pixels outside it are never yielded.
    margin : float
        Move every edge outward by this many fixed-point units (negative: inward); 0 is
        the rasteriser llvmpipe matches.
    rule : (bool, bool)
        The (left, bottom) tie rule, see edge_equations.

    Yields
    ------
    tri : (F,) int
        Triangle index of each covered (triangle, pixel) pair.
    pixel : (F,) int
        Flat pixel index, row * cols + col.

    Examples
    --------
    >>> X, Y = snap(np.array([[0.0, 4.0, 0.0]])), snap(np.array([[0.0, 0.0, 4.0]]))
    >>> [pixel.tolist() for tri, pixel in rasterize(X, Y, 4, 4)]
    [[0, 1, 2, 4, 5, 8]]
    """
    A, B, C, bias, area2 = edge_equations(X, Y, *rule)
    if margin:
        bias = bias - np.rint(margin * np.hypot(A, B)).astype(np.int64)
    pad = int(np.ceil(max(margin, 0.0) * 2))
    c_lo = np.maximum(-((HALF + pad - X.min(axis=1)) // ONE), 0)  # ceil((xmin - 1/2) / 1)
    c_hi = np.minimum((X.max(axis=1) + pad - HALF) // ONE, cols - 1)
    r_lo = np.maximum(-((HALF + pad - Y.min(axis=1)) // ONE), 0)
    r_hi = np.minimum((Y.max(axis=1) + pad - HALF) // ONE, rows - 1)
    bw, bh = c_hi - c_lo + 1, r_hi - r_lo + 1
    live = np.nonzero((area2 > 0) & (bw > 0) & (bh > 0))[0]
    if len(live) == 0:
        return
    kw = np.ceil(np.log2(bw[live])).astype(np.int64)
    kh = np.ceil(np.log2(bh[live])).astype(np.int64)
    bucket = kw * 64 + kh
    order = np.argsort(bucket, kind="stable")
    bounds = np.nonzero(np.diff(bucket[order]))[0] + 1
    for group in np.split(live[order], bounds):
        if len(group) == 0:
            continue
        sw = 1 << int(np.ceil(np.log2(bw[group[0]])))
        sh = 1 << int(np.ceil(np.log2(bh[group[0]])))
        step = max(1, CHUNK_CANDIDATES // (sw * sh))
        jj, ii = np.arange(sw), np.arange(sh)
        for start in range(0, len(group), step):
            t = group[start : start + step]
            col = c_lo[t, None, None] + jj[None, None, :]
            row = r_lo[t, None, None] + ii[None, :, None]
            px, py = col * ONE + HALF, row * ONE + HALF
            inside = (jj[None, None, :] < bw[t, None, None]) & (
                ii[None, :, None] < bh[t, None, None]
            )
            for k in range(3):
                e = A[t, k, None, None] * px + B[t, k, None, None] * py + C[t, k, None, None]
                inside &= e >= bias[t, k, None, None]
            ti, ri, ci = np.nonzero(inside)
            yield t[ti], (r_lo[t[ti]] + ri) * cols + c_lo[t[ti]] + ci


def barycentric(x: np.ndarray, y: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """(F, 3) screen-space weights of points (px, py) in triangles x, y (F, 3), float64.

    Parameters
    ----------
    x, y : (F, 3) float
        Each triangle's corners, screen space.
    px, py : (F,) float
        One point per triangle.

    Returns
    -------
    numpy.ndarray
        (F, 3) weights summing to 1; 1/3 each for a triangle of zero area in float64.

    Examples
    --------
    >>> barycentric(np.array([[0.0, 1, 0]]), np.array([[0.0, 0, 1]]), np.array([0.25]),
    ...             np.array([0.25]))
    array([[0.5 , 0.25, 0.25]])
    """

    def edge(a: int, b: int) -> np.ndarray:
        return (x[:, b] - x[:, a]) * (py - y[:, a]) - (y[:, b] - y[:, a]) * (px - x[:, a])

    e = np.stack([edge(1, 2), edge(2, 0), edge(0, 1)], axis=1)
    total = e.sum(axis=1, keepdims=True)
    # a sliver can have zero area in float64 yet cover a centre after snapping
    return np.divide(e, total, out=np.full_like(e, 1.0 / 3.0), where=total != 0)
