"""Exact visibility by ray casting: is a segment blocked by any triangle of a scene?

The engine behind ``shadows="exact"`` (SPEC section 14): for each shaded point, whether
the segment from it to a light (for a sun, the ray from it along ``-D``) meets a
triangle. It is a bounding-volume hierarchy built once per scene and traversed in NumPy
batches, with the Moller-Trumbore test in float64 at its leaves.

Why this engine (the figures: docs/shadows.md, "Exact visibility"; they come from
scripts/bench_raycast.py):

- **float64, as the rest of the reference.** Embree (``embreex``, trimesh's fast path)
  and open3d's ``RaycastingScene`` (Embree inside) intersect in float32. At 1e5 from
  the origin float32 resolves about 0.008 world units, so a shadow ray that starts one
  eps above a surface is tested against geometry it cannot tell apart from its own
  starting point; the reference's other arithmetic is float64 and its answers are
  meant to be the truth a shadow map is measured against.
- **No dependency.** open3d is about 400 MB; embreex is a binary wheel for a few
  platforms; trimesh's own ``ray_triangle`` needs ``rtree`` (a C library) and walks
  its candidates with Python-level bookkeeping. The reference must import with NumPy
  alone.
- **A structure that NumPy can walk.** A complete binary hierarchy (each node's
  triangles split in two halves at their median along its longest extent, down to
  leaves of ``LEAF_SIZE``; all leaves on the last level) is traversed one level at a
  time for a whole batch of rays: each step is a handful of array operations over the
  (ray, node) pairs still alive, with no per-ray loop. Median splits gave 1.9 times
  fewer box tests than a linear BVH (Morton order, pairs of neighbours) on the duck
  over a plane. A uniform grid would cost a 3D-DDA walk per ray (a loop over cells of
  varying count) and degrade on a small object over a large ground plane, the usual
  shadow scene.
- **What it costs**: 18 to 37 times open3d's time (Embree, float32) and over 100 times
  less than brute force; on the duck over a plane at 1200 x 1200 (464,516 rays), 3 to 5
  s a light on two shared cores, against the reference frame's quarter of a second.

The rules (each one decided here, once):

- **Closed triangles.** A ray meets a triangle when its barycentric ``u >= 0``,
  ``v >= 0`` and ``u + v <= 1`` (corner 0 is ``u = v = 0``): a ray through an edge or a
  corner is blocked by every triangle that has it, so no light leaks through the shared
  edge of a mesh (in exact arithmetic; Moller-Trumbore is not watertight in floating
  point, so a ray within rounding of a shared edge may miss both: none of the tests'
  10,000 rays aimed at a shared edge did). The same float64 expressions decide every
  (ray, triangle) pair
  whatever the traversal, so the hierarchy's answer is the brute-force answer of this
  test over all triangles (the hierarchy's boxes are padded by ``BOX_PAD`` of the
  scene's scale, so they never cull a pair the test would accept).
- **Open segments.** A hit counts when ``0 < t < max_t``: a segment that ends exactly
  on a triangle, or starts on one, is not blocked by it. Hits within ``END_GUARD`` of
  the scene's scale (its largest coordinate, the scale of float64's rounding) of
  either end count as the end itself, so that a point computed on a triangle is not
  blocked by that triangle through rounding. The caller still offsets a shaded point
  by its eps (SPEC section 14); this guard is about 1e-12 of that scale, far below it.
- **Degenerate triangles never block**: a triangle with ``|e1 x e2| <= DEGENERATE_SIN
  |e1| |e2|`` (zero area up to rounding) is dropped when the hierarchy is built.
- **Rays in a triangle's plane are not blocked by it**: ``|det| <= PARALLEL_COS |d|
  |e1 x e2|`` (a surface seen edge-on has no thickness). A zero direction is a segment
  of no length: never blocked.
- **Any scale.** Coordinates are scaled by a power of two (exact) so that the scene's
  largest is below 1, and each direction by its own power of two, with ``max_t``
  scaled to match; the test has no division (``u``, ``v`` and ``t`` are compared times
  ``|det|``). So no product overflows and no input gives NaN or a floating-point
  warning. Origins farther than ``MAX_REACH`` (2**100) times the scene's largest
  coordinate are refused, by name; triangles below about 1e-150 of it underflow to
  zero area and count as degenerate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import frozen

LEAF_SIZE = 4  # per leaf: 2.9 s on the duck against 2.8 at 2, 4.2 at 8 (bench_raycast.py)
CHUNK_RAYS = 1 << 15  # rays traversed together; bounds the (ray, node) pairs held at once
CHUNK_PAIRS = 1 << 18  # (ray, leaf) pairs whose triangles are tested at once
BOX_PAD = 1e-9  # boxes grow by this much of the scene's scale: they never cull a hit
END_GUARD = 1e-12  # a hit this close to an end of the segment (of the scale) is the end
DEGENERATE_SIN = 1e-10  # |e1 x e2| <= this * |e1| |e2|: zero area, never blocks
PARALLEL_COS = 1e-12  # |det| <= this * |d| |e1 x e2|: the ray lies in the plane
MAX_REACH = 2.0**100  # origins within this many times the scene's largest coordinate
_T_FAR = 2.0**110  # past every hit: |origin| <= MAX_REACH, the scene within 1, |d| >= 1/2
_INV_CAP = 2.0**800  # 1 / d where d is 0 (or nearly): finite, and conservative (see _scaled)


def _as_points(value: Any, name: str, rows: int | None = None) -> np.ndarray:
    """(n, 3) finite float64, or a ValueError naming ``name``."""
    try:
        a = np.array(value, dtype=np.float64, order="C", copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers, got {type(value).__name__}") from exc
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (n, 3), got {a.shape}")
    if rows is not None and a.shape[0] != rows:
        raise ValueError(f"{name}: expected {rows} rows (one per origin), got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf")
    return a


def _as_triangles(value: Any) -> np.ndarray:
    """(T, 3, 3) finite float64; an empty sequence is (0, 3, 3)."""
    try:
        a = np.array(value, dtype=np.float64, order="C", copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"triangles: expected numbers, got {type(value).__name__}") from exc
    if a.size == 0:
        return np.zeros((0, 3, 3))
    if a.ndim != 3 or a.shape[1:] != (3, 3):
        raise ValueError(f"triangles: expected shape (T, 3, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("triangles: contains NaN or Inf")
    return a


def _as_max_t(value: Any, rows: int) -> np.ndarray:
    """(rows,) float64 in [0, inf]: one number for every ray, or one per ray."""
    try:
        a = np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"max_t: expected numbers, got {type(value).__name__}") from exc
    if a.ndim == 0:
        a = np.full(rows, float(a))
    if a.shape != (rows,):
        raise ValueError(f"max_t: expected one number or shape ({rows},), got {a.shape}")
    if np.any(np.isnan(a)) or np.any(a < 0):
        raise ValueError("max_t: must be >= 0 (inf for a sun), got NaN or a negative value")
    return a


Vec = tuple[np.ndarray, np.ndarray, np.ndarray]  # a vector's x, y and z, broadcastable


def _axes(a: np.ndarray) -> Vec:
    """(..., 3) -> its three components (views)."""
    return a[..., 0], a[..., 1], a[..., 2]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: Vec, b: Vec) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _norm(a: Vec) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def _hits(
    v0: Vec,
    e1: Vec,
    e2: Vec,
    area2: np.ndarray,
    o: Vec,
    d: Vec,
    d_len: np.ndarray,
    t_lo: np.ndarray,
    t_hi: np.ndarray,
) -> np.ndarray:
    """``pair_hits`` on vectors given by their components (the hierarchy's leaves)."""
    p = _cross(d, e2)
    det = _dot(e1, p)
    parallel = np.abs(det) <= PARALLEL_COS * d_len * area2
    # no division: u, v and t times |det|, so that nothing overflows or is NaN
    sign = np.where(det < 0, -1.0, 1.0)
    size = np.abs(det)
    s = (o[0] - v0[0], o[1] - v0[1], o[2] - v0[2])
    u = _dot(s, p) * sign
    q = _cross(s, e1)
    v = _dot(d, q) * sign
    t = _dot(e2, q) * sign
    inside = (u >= 0) & (v >= 0) & (u + v <= size)
    return ~parallel & inside & (t > t_lo * size) & (t < t_hi * size)


def pair_hits(
    v0: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    area2: np.ndarray,
    o: np.ndarray,
    d: np.ndarray,
    d_len: np.ndarray,
    t_lo: Any,
    t_hi: Any,
) -> np.ndarray:
    """The one ray-triangle test: Moller-Trumbore in float64, by the module's rules.

    Every argument broadcasts over leading axes, with a last axis of 3 for vectors. The
    hierarchy's leaves run the same expressions (``_hits``) on the vectors' components.

    Parameters
    ----------
    v0, e1, e2 : numpy.ndarray
        A triangle's corner 0 and its edges ``v1 - v0``, ``v2 - v0``.
    area2 : numpy.ndarray
        ``|e1 x e2|`` (twice the area).
    o, d : numpy.ndarray
        The ray's origin and direction.
    d_len : numpy.ndarray
        ``|d|``.
    t_lo, t_hi : float or numpy.ndarray
        The open interval of ``t`` that counts: ``t_lo < t < t_hi``.

    Returns
    -------
    numpy.ndarray
        bool, the broadcast shape: whether the ray meets the closed triangle in it.

    Examples
    --------
    >>> tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    >>> o, d = np.array([[0.25, 0.25, 1], [0.5, 0.5, 1]]), np.array([0.0, 0, -1])
    >>> pair_hits(tri[0], e1, e2, np.float64(1), o, d, np.float64(1), 0.0, 2.0)
    array([ True,  True])
    """
    vectors = (_axes(np.asarray(x)) for x in (v0, e1, e2, o, d))
    v0_, e1_, e2_, o_, d_ = vectors
    return _hits(v0_, e1_, e2_, np.asarray(area2), o_, d_, np.asarray(d_len), t_lo, t_hi)


@dataclass(frozen=True)
class _Rays:
    """Rays in the caster's scaled coordinates, each with its open interval of t."""

    o_axes: np.ndarray  # (3, P): by axis, contiguous for the gathers (take) of pairs
    d_axes: np.ndarray  # (3, P)
    inv_axes: np.ndarray  # (3, P): 1 / d, huge where d is 0
    d_len: np.ndarray
    t_lo: np.ndarray
    t_hi: np.ndarray


def _median_order(centroids: np.ndarray, slots: int) -> np.ndarray:
    """The triangles in leaf order: each node's range split in two halves at its median.

    ``slots`` (the leaves times LEAF_SIZE, a power of two times it) holds every
    triangle's index once and -1 in the rest; level by level, each node's slots are
    partitioned at the median of their centroids along the node's longest extent, so
    that its two halves (its children) are the two sides of it. Empty slots go last.
    """
    order = np.full(slots, -1, dtype=np.int64)
    order[: len(centroids)] = np.arange(len(centroids))
    padded = np.vstack([centroids, np.full((1, 3), np.nan)])  # row -1: an empty slot
    nodes = 1
    while slots // nodes > LEAF_SIZE:
        c = [
            np.ascontiguousarray(padded[:, axis]).take(order).reshape(nodes, -1)
            for axis in range(3)
        ]
        lo = np.stack([np.fmin.reduce(x, axis=1) for x in c], axis=1)  # fmin: NaN ignored
        extent = np.stack([np.fmax.reduce(x, axis=1) for x in c], axis=1) - lo
        axis = np.argmax(np.nan_to_num(extent, nan=-1.0), axis=1)[:, None]
        key = np.choose(axis, c)
        key = np.where(np.isnan(key), np.inf, key)  # empty slots after the triangles
        half = np.argpartition(key, key.shape[1] // 2, axis=1)  # each node at its median
        order = np.take_along_axis(order.reshape(nodes, -1), half, axis=1).ravel()
        nodes *= 2
    return order


def _pair_up(
    lo: np.ndarray, hi: np.ndarray, full: np.ndarray
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Levels of (2, 3, n) boxes (lo and hi, by axis), root first, and which hold nothing.

    Node i of a level holds nodes 2i and 2i + 1 of the level below; the leaves' count
    is a power of two, so every node has both.
    """
    levels, empty = [frozen(np.stack([lo.T, hi.T]))], [frozen(~full)]
    while len(lo) > 1:
        lo = np.minimum(lo[0::2], lo[1::2])
        hi = np.maximum(hi[0::2], hi[1::2])
        full = full[0::2] | full[1::2]
        levels.append(frozen(np.stack([lo.T, hi.T])))
        empty.append(frozen(~full))
    return levels[::-1], empty[::-1]


class RayCaster:
    """A scene's triangles in a hierarchy, built once; ``blocked`` answers batches of rays.

    Parameters
    ----------
    triangles : array_like
        (T, 3, 3) world-space corners, finite; T may be 0 (nothing blocks).

    Raises
    ------
    ValueError
        Naming ``triangles`` for a wrong shape, a non-number, NaN or Inf.

    Examples
    --------
    >>> floor = [[[-1, -1, 0], [1, -1, 0], [1, 1, 0]], [[-1, -1, 0], [1, 1, 0], [-1, 1, 0]]]
    >>> caster = RayCaster(floor)
    >>> caster.triangle_count
    2
    >>> caster.blocked([[0, 0, 1], [0, 0, 1], [5, 0, 1]], [[0, 0, -1]] * 3, [2, 1, 2])
    array([ True, False, False])
    """

    def __init__(self, triangles: Any) -> None:
        tri = _as_triangles(triangles)
        self._scale_exp = int(np.frexp(np.max(np.abs(tri), initial=0.0))[1])
        tri = np.ldexp(tri, -self._scale_exp)
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        area2 = _norm(_cross(_axes(e1), _axes(e2)))
        keep = area2 > DEGENERATE_SIN * _norm(_axes(e1)) * _norm(_axes(e2))
        tri, e1, e2, area2 = tri[keep], e1[keep], e2[keep], area2[keep]
        self.triangle_count = int(len(tri))
        """Triangles that can block (the degenerate ones dropped)."""
        n_leaves = 1 << max(0, int(np.ceil(np.log2(max(1.0, len(tri) / LEAF_SIZE)))))
        order = _median_order(tri.mean(axis=1), n_leaves * LEAF_SIZE)
        filled = order >= 0

        def leafed(a: np.ndarray) -> np.ndarray:
            out = np.zeros((len(order),) + a.shape[1:])  # empty slots: e1 = e2 = 0, never hit
            out[filled] = a[order[filled]]
            return frozen(out.reshape((n_leaves, LEAF_SIZE) + a.shape[1:]))

        # (10, leaves, LEAF_SIZE): v0, e1, e2 by axis, then |e1 x e2|; gathered by row
        self._leaves = frozen(
            np.stack(
                [leafed(np.ascontiguousarray(a)) for a in (*tri[:, 0].T, *e1.T, *e2.T)]
                + [leafed(area2)]
            )
        )
        corners = leafed(tri)  # (leaves, LEAF_SIZE, 3, 3)
        slot_full = filled.reshape(n_leaves, LEAF_SIZE)
        inside = slot_full[..., None, None]
        big = np.finfo(np.float64).max
        lo = np.where(inside, corners, big).min(axis=(1, 2)) - BOX_PAD  # the scaled scene's
        hi = np.where(inside, corners, -big).max(axis=(1, 2)) + BOX_PAD  # scale: [0.5, 1)
        self._levels, self._empty = _pair_up(lo, hi, np.any(slot_full, axis=1))

    def blocked(self, origins: Any, directions: Any, max_t: Any) -> np.ndarray:
        """(P,) bool: whether ``origins[i] + t directions[i]`` meets a triangle, 0 < t < max_t.

        Parameters
        ----------
        origins, directions : array_like
            (P, 3) finite; directions need not be unit (t is in their units); a zero
            direction is never blocked.
        max_t : float or array_like
            One number or (P,), each >= 0; ``inf`` for a ray without end (a sun).

        Returns
        -------
        numpy.ndarray
            (P,) bool.

        Raises
        ------
        ValueError
            Naming ``origins``, ``directions`` or ``max_t`` for a wrong shape, a
            non-number, NaN or Inf (``max_t`` may be inf), or a negative ``max_t``.
        """
        o = _as_points(origins, "origins")
        d = _as_points(directions, "directions", rows=len(o))
        t_max = _as_max_t(max_t, len(o))
        out = np.zeros(len(o), dtype=bool)
        if not self.triangle_count:
            return out
        for start in range(0, len(o), CHUNK_RAYS):
            part = slice(start, start + CHUNK_RAYS)
            rays, live = self._scaled(o[part], d[part], t_max[part])
            out[part][live] = self._traverse(rays)
        return out

    def _scaled(self, o: np.ndarray, d: np.ndarray, t_max: np.ndarray) -> tuple[_Rays, np.ndarray]:
        """The rays that can be blocked, in the scaled coordinates, and which they are.

        The scene's coordinates are below 1 here, origins below MAX_REACH, each direction's
        largest component in [0.5, 1) and ``max_t`` below _T_FAR, so every product of the
        slab and triangle tests is finite. A component of ``d`` below 1 / _INV_CAP is
        taken as that (the slab test's interval shrinks towards t = 0, but past
        BOX_PAD * _INV_CAP, beyond every hit: the test stays conservative).
        """
        exp = self._scale_exp  # the triangles' scale, so that the two stay in one frame
        o = np.ldexp(o, -exp)
        if o.size and np.max(np.abs(o)) > MAX_REACH:
            raise ValueError(
                f"origins: a ray starts more than {MAX_REACH:.3g} times the scene's largest "
                "coordinate from the origin; float64 cannot resolve the scene from there"
            )
        # each direction to a largest component in [0.5, 1): t scales by 2**(d_exp - exp)
        d_exp = np.frexp(np.max(np.abs(d), axis=1))[1]
        d = np.ldexp(d, -d_exp[:, None])
        with np.errstate(over="ignore"):  # a max_t that overflows is past _T_FAR anyway
            t_max = np.minimum(np.ldexp(t_max, d_exp - exp), _T_FAR)
        d_len = _norm(_axes(d))
        live = (d_len > 0) & (t_max > 0)
        o, d, d_len, t_max = o[live], d[live], d_len[live], t_max[live]
        # the scene's scale is at most 2**0 here: the guard in t is END_GUARD / |d|
        guard = END_GUARD / d_len
        tiny = np.abs(d) < 1.0 / _INV_CAP
        inv = np.where(tiny, np.where(d < 0, -_INV_CAP, _INV_CAP), 1.0 / np.where(tiny, 1.0, d))
        axes = np.ascontiguousarray
        return _Rays(axes(o.T), axes(d.T), axes(inv.T), d_len, guard, t_max - guard), live

    def _traverse(self, rays: _Rays) -> np.ndarray:
        """Each ray's answer: its (ray, node) pairs walked down the levels, then its leaves."""
        ray = np.arange(len(rays.d_len))
        node = np.zeros(len(ray), dtype=np.int64)
        for depth, box in enumerate(self._levels):
            keep = self._box_hits(rays, ray, box, node)
            ray, node = ray[keep], node[keep]
            if depth + 1 < len(self._levels):
                ray = np.repeat(ray, 2)
                node = (2 * node[:, None] + np.arange(2)).ravel()
                full = ~self._empty[depth + 1][node]
                ray, node = ray[full], node[full]
        hit = np.zeros(len(rays.d_len), dtype=bool)
        for start in range(0, len(ray), CHUNK_PAIRS):
            r, n = ray[start : start + CHUNK_PAIRS], node[start : start + CHUNK_PAIRS]
            keep = ~hit[r]
            r, n = r[keep], n[keep]
            leaf = [part.take(n, axis=0) for part in self._leaves]
            ray_o = tuple(axis.take(r)[:, None] for axis in rays.o_axes)
            ray_d = tuple(axis.take(r)[:, None] for axis in rays.d_axes)
            hits = _hits(
                (leaf[0], leaf[1], leaf[2]),
                (leaf[3], leaf[4], leaf[5]),
                (leaf[6], leaf[7], leaf[8]),
                leaf[9],
                (ray_o[0], ray_o[1], ray_o[2]),
                (ray_d[0], ray_d[1], ray_d[2]),
                rays.d_len.take(r)[:, None],
                rays.t_lo.take(r)[:, None],
                rays.t_hi.take(r)[:, None],
            )
            hits = np.logical_or.reduce(hits.T)  # over the leaf's slots, elementwise
            hit[r[hits]] = True
        return hit

    @staticmethod
    def _box_hits(rays: _Rays, ray: np.ndarray, box: np.ndarray, node: np.ndarray) -> np.ndarray:
        """The slab test of each (ray, node) pair against the ray's interval of t.

        Axis by axis, with one-dimensional gathers (``take``) and elementwise operations:
        NumPy's gathers of rows and its reductions over an axis of 2 or 3 cost about five
        times as much (measured, 300 against 60 ns a pair).
        """
        near, far = np.zeros(len(ray)), rays.t_hi.take(ray)
        for axis in range(3):
            o, inv = rays.o_axes[axis].take(ray), rays.inv_axes[axis].take(ray)
            t1 = box[0, axis].take(node)
            t1 -= o
            t1 *= inv
            t2 = box[1, axis].take(node)
            t2 -= o
            t2 *= inv
            np.maximum(near, np.minimum(t1, t2), out=near)
            np.minimum(far, np.maximum(t1, t2), out=far)
        return near <= far


def segments_blocked(triangles: Any, origins: Any, directions: Any, max_t: Any) -> np.ndarray:
    """(P,) bool: whether the ray origins[i] + t directions[i] meets any triangle.

    For t in (0, max_t[i]) (max_t may be inf for a sun). A one-shot
    ``RayCaster(triangles).blocked(origins, directions, max_t)``: build the caster once
    to cast several batches (several lights) against one scene.

    Parameters
    ----------
    triangles : array_like
        (T, 3, 3) float64 world-space corners.
    origins, directions : array_like
        (P, 3) float64; directions need not be unit (t is in their units).
    max_t : float or array_like
        One number or (P,), each >= 0 or inf.

    Returns
    -------
    numpy.ndarray
        (P,) bool.

    Examples
    --------
    >>> tri = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]
    >>> segments_blocked(tri, [[0.2, 0.2, 1], [0.2, 0.2, 1]], [[0, 0, -1]] * 2, [np.inf, 1])
    array([ True, False])
    """
    return RayCaster(triangles).blocked(origins, directions, max_t)
