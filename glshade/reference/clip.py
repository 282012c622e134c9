"""Homogeneous clipping against GL's near and far planes, vectorised.

x/y clipping is left out on purpose: the rasteriser only visits pixels inside the image,
so it changes no covered pixel (GL's guard band does the same). Every output vertex
carries barycentric weights over its source triangle's three corners, so attributes
interpolate from the original corners, linearly in clip space as GL's clipper does.
"""

from __future__ import annotations

import numpy as np

# plane . (x, y, z, w) >= 0 keeps a point: near is z >= -w, far is z <= w
NEAR = np.array([0.0, 0.0, 1.0, 1.0])
FAR = np.array([0.0, 0.0, -1.0, 1.0])


def _clip_plane(
    src: np.ndarray, pos: np.ndarray, bary: np.ndarray, plane: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    d = pos @ plane  # (T, 3) signed distances
    inside = d >= 0.0
    n_in = inside.sum(axis=1)
    keep = n_in == 3
    out_src, out_pos, out_bary = [src[keep]], [pos[keep]], [bary[keep]]

    def rotate(sel: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, ...]:
        """Roll each selected triangle so corner ``first`` comes first (winding kept)."""
        order = (first[:, None] + np.arange(3)) % 3
        rows = np.nonzero(sel)[0][:, None]
        return pos[rows, order], bary[rows, order], d[rows, order], src[sel]

    def cut(p, b, dd, i, j):
        """The point where edge i -> j meets the plane."""
        t = dd[:, i] / (dd[:, i] - dd[:, j])
        return p[:, i] + t[:, None] * (p[:, j] - p[:, i]), b[:, i] + t[:, None] * (
            b[:, j] - b[:, i]
        )

    one = n_in == 1  # corner A in: the triangle A, AB, AC
    if one.any():
        p, b, dd, s = rotate(one, np.argmax(inside[one], axis=1))
        ab, bab = cut(p, b, dd, 0, 1)
        ac, bac = cut(p, b, dd, 0, 2)
        out_src.append(s)
        out_pos.append(np.stack([p[:, 0], ab, ac], axis=1))
        out_bary.append(np.stack([b[:, 0], bab, bac], axis=1))
    two = n_in == 2  # corner C out, A and B in: the quad A, B, BC, CA as two triangles
    if two.any():
        p, b, dd, s = rotate(two, np.argmin(inside[two], axis=1))
        # after the roll: corner 0 is C (out), 1 is A, 2 is B
        bc, bbc = cut(p, b, dd, 2, 0)
        ca, bca = cut(p, b, dd, 0, 1)
        out_src += [s, s]
        out_pos += [np.stack([p[:, 1], p[:, 2], bc], 1), np.stack([p[:, 1], bc, ca], 1)]
        out_bary += [np.stack([b[:, 1], b[:, 2], bbc], 1), np.stack([b[:, 1], bbc, bca], 1)]
    return np.concatenate(out_src), np.concatenate(out_pos), np.concatenate(out_bary)


def clip_near_far(pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip (T, 3, 4) clip-space triangles to the near and far planes.

    A triangle wholly inside is kept as it is; one cut by a plane becomes one or two
    triangles (winding kept); one wholly outside is dropped. Triangles needing no clip
    come first, in order.

    Parameters
    ----------
    pos : (T, 3, 4) float
        GL clip coordinates (x, y, z, w) of each triangle's corners.

    Returns
    -------
    src : (T',) int
        The source triangle of each output triangle.
    pos : (T', 3, 4) float
        The output triangles' corners, clip space.
    bary : (T', 3, 3) float
        Each output corner's weights over its source triangle's corners.

    Examples
    --------
    >>> pos = np.array([[[0, 0, -2, 1], [1, 0, 0.5, 1], [0, 1, 0.5, 1]]], float)
    >>> src, clipped, bary = clip_near_far(pos)
    >>> src, clipped.shape
    (array([0, 0]), (2, 3, 4))
    """
    src = np.arange(len(pos))
    bary = np.broadcast_to(np.eye(3), (len(pos), 3, 3))
    needs = np.any(pos @ NEAR < 0.0, axis=1) | np.any(pos @ FAR < 0.0, axis=1)
    if not needs.any():
        return src, pos, np.ascontiguousarray(bary)
    s, p, b = src[needs], pos[needs], bary[needs]
    for plane in (NEAR, FAR):
        s, p, b = _clip_plane(s, p, b, plane)
    keep = ~needs
    return (
        np.concatenate([src[keep], s]),
        np.concatenate([pos[keep], p]),
        np.concatenate([bary[keep], b]),
    )
