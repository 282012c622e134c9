"""Vertex normals (SPEC section 3), vectorised NumPy with no Python loop over faces."""

from __future__ import annotations

import numpy as np

WEIGHTINGS = ("area", "angle", "uniform")
RTOL = 1e-12  # a sum cancelled below this share of its terms' length counts as zero


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(T, 3) unnormalised face normals (R[b]-R[a]) x (R[c]-R[a]); length = 2 x area."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return np.cross(b - a, c - a)


def _normalize_rows(v: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Rows divided by their length; rows shorter than RTOL * scale become zero."""
    length = np.linalg.norm(v, axis=1)
    ok = length > RTOL * scale
    out = np.zeros_like(v)
    out[ok] = v[ok] / length[ok, None]
    return out


def _scatter(faces: np.ndarray, per_corner: np.ndarray, n_vertices: int) -> np.ndarray:
    """Sum (T, 3, k) corner values into (V, k) vertex values with one bincount per column."""
    idx = faces.reshape(-1)
    k = per_corner.shape[-1]
    flat = per_corner.reshape(-1, k)
    return np.stack(
        [np.bincount(idx, weights=flat[:, j], minlength=n_vertices) for j in range(k)], axis=1
    )


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, weighting: str = "area") -> np.ndarray:
    """(V, 3) unit vertex normals, world space; zero where a vertex has no orientation.

    vertices: (V, 3) float64; faces: (T, 3) int, 0-based.
    weighting: 'area' (the face normal's length, the default), 'angle' (the corner angle),
    or 'uniform' (each face counts once). Zero-area faces add nothing; a vertex whose sum
    cancels to (near) zero, or that no face uses, gets the zero vector.
    """
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting: expected one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    n_vertices = len(vertices)
    if len(faces) == 0:
        return np.zeros((n_vertices, 3))
    fn = face_normals(vertices, faces)
    area2 = np.linalg.norm(fn, axis=1)
    if weighting == "area":
        contrib = np.repeat(fn[:, None, :], 3, axis=1)
        weight_len = np.repeat(area2[:, None], 3, axis=1)
    else:
        unit = np.zeros_like(fn)
        nz = area2 > 0
        unit[nz] = fn[nz] / area2[nz, None]
        if weighting == "uniform":
            w = np.where(nz, 1.0, 0.0)[:, None].repeat(3, axis=1)
        else:
            w = corner_angles(vertices, faces) * nz[:, None]
        contrib = unit[:, None, :] * w[:, :, None]
        weight_len = w
    sums = _scatter(faces, np.concatenate([contrib, weight_len[:, :, None]], axis=2), n_vertices)
    return _normalize_rows(sums[:, :3], sums[:, 3])


def corner_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(T, 3) interior angle in radians at each corner of each face."""
    p = vertices[faces]  # (T, 3, 3)
    e1 = np.roll(p, -1, axis=1) - p
    e2 = np.roll(p, 1, axis=1) - p
    cross = np.linalg.norm(np.cross(e1, e2), axis=2)
    dot = np.einsum("tij,tij->ti", e1, e2)
    return np.arctan2(cross, dot)
