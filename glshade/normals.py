"""Vertex normals (SPEC section 3), vectorised NumPy with no Python loop over faces."""

from __future__ import annotations

import numpy as np

WEIGHTINGS = ("area", "angle", "uniform")
RTOL = 1e-12  # a sum cancelled below this share of its terms' length counts as zero


def face_normal_columns(
    vertices: np.ndarray, faces: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unnormalised face normals' x, y, z as three (T,) arrays, computed column by
    column: no (T, 3, 3) temporaries, about twice as fast as np.cross on gathered corners.

    Parameters
    ----------
    vertices : (V, 3) float64
        Vertex positions.
    faces : (T, 3) int
        0-based vertex indices.

    Returns
    -------
    (nx, ny, nz) : three (T,) float64
        (R[b] - R[a]) x (R[c] - R[a]), column by column.
    """
    x, y, z = (np.ascontiguousarray(vertices[:, k]) for k in range(3))
    a, b, c = (np.ascontiguousarray(faces[:, k]) for k in range(3))
    e1x, e1y, e1z = x[b] - x[a], y[b] - y[a], z[b] - z[a]
    e2x, e2y, e2z = x[c] - x[a], y[c] - y[a], z[c] - z[a]
    return e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unnormalised face normals (R[b] - R[a]) x (R[c] - R[a]), of length twice the area.

    Parameters
    ----------
    vertices : (V, 3) float
        Vertex positions, world space.
    faces : (T, 3) int
        0-based vertex indices, counter-clockwise seen from the front.

    Returns
    -------
    numpy.ndarray
        (T, 3) float64, world space.

    Examples
    --------
    >>> face_normals(np.eye(3), np.array([[0, 1, 2]]))
    array([[1., 1., 1.]])
    """
    return np.stack(face_normal_columns(np.asarray(vertices, np.float64), faces), axis=1)


def vertex_normals(
    vertices: np.ndarray,
    faces: np.ndarray,
    weighting: str = "area",
    face_columns: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Unit vertex normals, world space; zero where a vertex has no orientation.

    Zero-area faces add nothing; a vertex whose sum cancels to (near) zero, or that no face
    uses, gets the zero vector.

    Parameters
    ----------
    vertices : (V, 3) float
        Vertex positions, world space.
    faces : (T, 3) int
        0-based vertex indices.
    weighting : {"area", "angle", "uniform"}
        How each face's normal counts at its corners: by the face's area (the default), by
        the corner angle, or once.
    face_columns : (nx, ny, nz), optional
        The unnormalised face normals' columns of these vertices and faces, where the
        caller has them already (``glshade.prepare.closed_orientation`` makes them for
        its volumes); computed here otherwise, with the same arithmetic.

    Returns
    -------
    numpy.ndarray
        (V, 3) float64, unit length or zero.

    Raises
    ------
    ValueError
        When ``weighting`` is none of the three.

    Examples
    --------
    >>> vertex_normals(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]]), [[0, 1, 2]])
    array([[0., 0., 1.],
           [0., 0., 1.],
           [0., 0., 1.],
           [0., 0., 0.]])
    """
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting: expected one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    n_vertices = len(vertices)
    if len(faces) == 0:
        return np.zeros((n_vertices, 3))
    nx, ny, nz = face_columns if face_columns is not None else face_normal_columns(vertices, faces)
    area2 = np.sqrt(nx * nx + ny * ny + nz * nz)
    if weighting == "area":  # the face normal as it is, at each of its three corners
        weights = None
    else:
        inv = np.divide(1.0, area2, out=np.zeros_like(area2), where=area2 > 0)
        weights = (
            np.repeat(inv[:, None], 3, axis=1)
            if weighting == "uniform"
            else corner_angles(vertices, faces) * inv[:, None]  # unit normal x corner angle
        )
    corner_index = [np.ascontiguousarray(faces[:, k]) for k in range(3)]

    def scatter(values: np.ndarray) -> np.ndarray:
        """Sum a per-face value into each face's three vertices (with corner weights)."""
        total = np.zeros(n_vertices)
        for k, idx in enumerate(corner_index):
            w = values if weights is None else values * weights[:, k]
            total += np.bincount(idx, weights=w, minlength=n_vertices)
        return total

    # the 4th sum adds up the terms' lengths: the scale against which a sum has cancelled
    sx, sy, sz, scale = (scatter(c) for c in (nx, ny, nz, area2))
    length = np.sqrt(sx * sx + sy * sy + sz * sz)
    inv = np.divide(1.0, length, out=np.zeros_like(length), where=length > RTOL * scale)
    return np.stack([sx * inv, sy * inv, sz * inv], axis=1)


def corner_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The interior angle at each corner of each face.

    Parameters
    ----------
    vertices : (V, 3) float
        Vertex positions.
    faces : (T, 3) int
        0-based vertex indices.

    Returns
    -------
    numpy.ndarray
        (T, 3) float64 radians, in the order of the face's vertices.
    """
    p = vertices[faces]  # (T, 3, 3)
    e1 = np.roll(p, -1, axis=1) - p
    e2 = np.roll(p, 1, axis=1) - p
    cross = np.linalg.norm(np.cross(e1, e2), axis=2)
    dot = np.einsum("tij,tij->ti", e1, e2)
    return np.arctan2(cross, dot)
