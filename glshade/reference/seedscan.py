"""The seed's scanline fill on the CPU, as its program computes it (SPEC section 6).

Per triangle (corners sorted by scan position y), for each integer y from the first
corner to the last, the two active edges' crossings x1, x2 and the attribute values at
them are advanced one step at a time by their slopes, in float64 as the program adds
them; the span written is round(x1) : round(x2), both ends included (MATLAB's round,
half away from zero), and along it v(x) = v1 - (v1 - v2) / (a - b) * (a - x) between the
rounded ends a, b (v1 for a span of one pixel). Triangles are drawn in the painter's
order, each overwriting what it covers. Vectorised over triangles: one loop over the
scan step k, as long as the tallest triangle is wide.

Ties: where an edge's exact crossing (a rational with integer corners) is on x.5, the
incremental float sum may land either side of it, and a closed-form or integer rule (the
GPU's) can round the other way. ``seed_scan`` flags those ends (``float_ties``: the ones
whose float sum is off x.5); a pixel is ambiguous where the last triangle that writes it,
under either rounding of such ends, writes it with a span that has one (a tie moves the
span's end and so its interpolation: all of its pixels).
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np

from ..image import Image
from ..scene import RenderOptions, Scene, make_options
from ..seed import SeedFrame, prepare_seed, seed_light


class Spans(NamedTuple):
    """One span per (triangle, scan step), K in all, by triangle in drawing order.

    Attributes
    ----------
    tri : (K,) int64
        The triangle (index in drawing order).
    y : (K,) int64
        Scan position (1-based column).
    x1, x2 : (K,) float64
        The active edges' crossings as the program sums them.
    v1, v2 : (K, C) float64
        The attribute values at the crossings.
    tie1, tie2 : (K,) bool
        The exact crossing is on x.5.
    exact1, exact2 : (K,) int64
        The exact crossings rounded half away from zero.
    """

    tri: np.ndarray
    y: np.ndarray
    x1: np.ndarray
    x2: np.ndarray
    v1: np.ndarray
    v2: np.ndarray
    tie1: np.ndarray
    tie2: np.ndarray
    exact1: np.ndarray
    exact2: np.ndarray


def mround(v: np.ndarray) -> np.ndarray:
    """MATLAB's round: half away from zero, exact in float64.

    Parameters
    ----------
    v : float array

    Returns
    -------
    numpy.ndarray
        The same shape, float64, integral.

    Examples
    --------
    >>> mround(np.array([0.5, 1.5, 2.5, -0.5, 0.49999999999999994]))
    array([ 1.,  2.,  3., -1.,  0.])
    """
    t = np.trunc(v)
    return t + np.sign(v) * (np.abs(v - t) >= 0.5)


def _exact_round(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """num / den (den > 0, integers) rounded half away from zero, and whether it is a tie."""
    twice = 2 * num + den  # floor((2 num + den) / (2 den)) for num >= 0
    up = np.floor_divide(twice, 2 * den)
    down = -np.floor_divide(-2 * num + den, 2 * den)
    tie = np.remainder(twice, 2 * den) == 0
    return np.where(num >= 0, up, down), tie


def seed_scan(frame: SeedFrame, values: np.ndarray) -> Spans:
    """Every span the program writes, with its crossings and attribute values.

    Parameters
    ----------
    frame : SeedFrame
        Corners (sorted), in drawing order.
    values : (T, 3, C) float64
        The attributes interpolated, per sorted corner.

    Returns
    -------
    Spans
    """
    y, x = frame.y.astype(np.float64), frame.x.astype(np.float64)
    yi, xi = frame.y, frame.x
    height = frame.y[:, 2] - frame.y[:, 0]
    by_height = np.argsort(-height, kind="stable")  # the active triangles: a prefix
    y, x, yi, xi, height = (
        y[by_height],
        x[by_height],
        yi[by_height],
        xi[by_height],
        height[by_height],
    )
    val = values[by_height]
    pairs = ((0, 1), (0, 2), (1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        # as findActiveEdges: 1 / ((ya - yb) / (xa - xb)), (va - vb) / (ya - yb)
        slope = [1.0 / ((y[:, a] - y[:, b]) / (x[:, a] - x[:, b])) for a, b in pairs]
        grad = [(val[:, a] - val[:, b]) / (y[:, a] - y[:, b])[:, None] for a, b in pairs]
    x1, x2 = x[:, 0].copy(), x[:, 0].copy()
    v1, v2 = val[:, 0].copy(), val[:, 0].copy()
    s1, s2 = slope[0].copy(), slope[1]
    g1, g2 = grad[0].copy(), grad[1]
    steps = int(height.max(initial=-1)) + 1
    active = np.searchsorted(-height, -np.arange(steps), side="right")  # height >= k
    records: list[tuple[np.ndarray, ...]] = []
    for k in range(steps):
        n = int(active[k])
        scan = yi[:n, 0] + k
        second = scan == yi[:n, 1]
        if np.any(second):  # the second corner reached: edge 1 becomes edge 2-3
            r = np.flatnonzero(second)
            x1[r], s1[r], v1[r], g1[r] = x[r, 1], slope[2][r], val[r, 1], grad[2][r]
            last = r[scan[r] == yi[r, 2]]  # flat bottom: the third corner exactly
            x2[last], v2[last] = x[last, 2], val[last, 2]
            flat = last[scan[last] == yi[last, 0]]  # all three on one scanline
            x1[flat], v1[flat] = x[flat, 0], val[flat, 0]
        records.append(
            (np.arange(n), scan, x1[:n].copy(), x2[:n].copy(), v1[:n].copy(), v2[:n].copy())
        )
        with np.errstate(invalid="ignore"):  # inf/nan slopes of flat edges, never used
            x1[:n] += s1[:n]
            x2[:n] += s2[:n]
            v1[:n] += g1[:n]
            v2[:n] += g2[:n]
    if not records:
        empty = np.zeros(0, dtype=np.int64)
        c = values.shape[2]
        z = np.zeros(0)
        return Spans(
            empty,
            empty,
            z,
            z,
            np.zeros((0, c)),
            np.zeros((0, c)),
            empty.astype(bool),
            empty.astype(bool),
            empty,
            empty,
        )
    idx, scan, r_x1, r_x2, r_v1, r_v2 = (np.concatenate(p) for p in zip(*records, strict=True))
    e1, t1, e2, t2 = _exact_ends(xi[idx], yi[idx], scan)
    tri = by_height[idx]
    order = np.lexsort((scan, tri))  # by triangle (drawing order), then scan position
    return Spans(
        tri[order],
        scan[order],
        r_x1[order],
        r_x2[order],
        r_v1[order],
        r_v2[order],
        t1[order],
        t2[order],
        e1[order],
        e2[order],
    )


def _exact_ends(
    xi: np.ndarray, yi: np.ndarray, scan: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The exact crossings of edge 1 and edge 2 at ``scan``, rounded, and their ties."""

    def crossing(a: int, b: int, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dy = yi[rows, b] - yi[rows, a]
        num = xi[rows, a] * dy + (scan[rows] - yi[rows, a]) * (xi[rows, b] - xi[rows, a])
        return _exact_round(num, dy)

    n = len(scan)
    e1, t1 = np.empty(n, dtype=np.int64), np.zeros(n, dtype=bool)
    e2, t2 = np.empty(n, dtype=np.int64), np.zeros(n, dtype=bool)
    flat_all = yi[:, 0] == yi[:, 2]
    on_second = scan >= yi[:, 1]
    # edge 2: corner 1 to corner 3, or corner 3 itself on a flat bottom's last scanline
    corner3 = flat_all | ((yi[:, 1] == yi[:, 2]) & (scan == yi[:, 2]))
    e2[corner3] = xi[corner3, 2]
    rows = np.flatnonzero(~corner3)
    e2[rows], t2[rows] = crossing(0, 2, rows)
    # edge 1: corner 1 to 2 before the second corner, then 2 to 3 (corner 2 or 1 if flat)
    rows = np.flatnonzero(~on_second)
    e1[rows], t1[rows] = crossing(0, 1, rows)
    flat_second = on_second & (yi[:, 1] == yi[:, 2])
    e1[flat_second] = np.where(flat_all[flat_second], xi[flat_second, 0], xi[flat_second, 1])
    rows = np.flatnonzero(on_second & ~flat_second)
    e1[rows], t1[rows] = crossing(1, 2, rows)
    return e1, t1, e2, t2


class Fragments(NamedTuple):
    """The pixels the spans write, F in all, in drawing order.

    Attributes
    ----------
    pixel : (F,) int64
        row * cols + col, 0-based.
    span : (F,) int64
        Index into Spans.
    x : (F,) float64
        Span coordinate (1-based row).
    a, b : (F,) float64
        round(x1), round(x2) of the span.
    """

    pixel: np.ndarray
    span: np.ndarray
    x: np.ndarray
    a: np.ndarray
    b: np.ndarray


def fragments(spans: Spans, rows: int, cols: int, a: np.ndarray, b: np.ndarray) -> Fragments:
    """Expand spans with rounded ends ``a``, ``b`` (the span is a : sign : b, both ends
    included) to the image's pixels; those outside the image are dropped.

    Parameters
    ----------
    spans : Spans
    rows, cols : int
        The image's size.
    a, b : (K,) float or int
        Each span's rounded ends.

    Returns
    -------
    Fragments
    """
    lo, hi = np.minimum(a, b).astype(np.int64), np.maximum(a, b).astype(np.int64)
    length = hi - lo + 1
    span = np.repeat(np.arange(len(lo)), length)
    start = np.cumsum(length) - length
    x = lo[span] + (np.arange(len(span)) - start[span])  # 1-based row
    col = spans.y[span] - 1
    inside = (x >= 1) & (x <= rows) & (col >= 0) & (col < cols)
    span, x, col = span[inside], x[inside], col[inside]
    pixel = (x - 1) * cols + col
    return Fragments(pixel, span, x.astype(np.float64), a[span], b[span])


def last_writer(pixel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per covered pixel, the index of the last fragment (in drawing order) writing it.

    Parameters
    ----------
    pixel : (F,) int
        Fragments' pixels, in drawing order.

    Returns
    -------
    covered, last : (P,) int64
        The pixels written, sorted, and the index of the fragment each shows.
    """
    covered, first = np.unique(pixel[::-1], return_index=True)
    return covered, len(pixel) - 1 - first


def interpolate(
    v1: np.ndarray, v2: np.ndarray, a: np.ndarray, b: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """The program's colorInterp: v1 - (v1 - v2) / (a - b) * (a - x); v1 where a == b.

    Parameters
    ----------
    v1, v2 : (F, C) float64
        Values at the span's crossings.
    a, b : (F,) float64
        The span's rounded ends.
    x : (F,) float64
        Where along the span.

    Returns
    -------
    numpy.ndarray
        (F, C) float64.
    """
    one = a == b
    d = (v1 - v2) / np.where(one, 1.0, a - b)[:, None]
    return np.where(one[:, None], v1, v1 - d * (a - x)[:, None])


def corner_values(frame: SeedFrame, shading: str) -> np.ndarray:
    """What is interpolated, per sorted corner.

    Parameters
    ----------
    frame : SeedFrame
    shading : {'gouraud', 'phong'}

    Returns
    -------
    numpy.ndarray
        (T, 3, C) float64: Phong the normal, ka, kd, ks (C = 12); Gouraud the colour at
        each corner, lit at the centroid with the vertex normal (C = 3).
    """
    if shading == "phong":
        return frame.values
    v = frame.values.reshape(-1, 12)
    rep = np.repeat(np.arange(frame.n_triangles), 3)
    color = seed_light(
        v[:, 0:3], v[:, 3:6], v[:, 6:9], v[:, 9:12], frame.centroid[rep], frame.ncoeff[rep], frame
    )
    return color.reshape(-1, 3, 3)


def shade(frame: SeedFrame, shading: str, spans: Spans, frags: Fragments) -> np.ndarray:
    """The colour of ``frags``: Gouraud's interpolated, Phong's lit from its values.

    Parameters
    ----------
    frame : SeedFrame
    shading : {'gouraud', 'phong'}
    spans : Spans
        Their values ``corner_values``'.
    frags : Fragments

    Returns
    -------
    numpy.ndarray
        (F, 3) float64.
    """
    v = interpolate(spans.v1[frags.span], spans.v2[frags.span], frags.a, frags.b, frags.x)
    if shading != "phong":
        return v
    tri = spans.tri[frags.span]
    return seed_light(
        v[:, 0:3], v[:, 3:6], v[:, 6:9], v[:, 9:12], frame.centroid[tri], frame.ncoeff[tri], frame
    )


def render_seed(scene: Scene, opts: RenderOptions) -> Image:
    """The CPU reference of ``preset="seed"``: the program's image, float64 rounded to
    float32 (unclamped, background bC).

    Parameters
    ----------
    scene : Scene
    opts : RenderOptions
        preset 'seed'.

    Returns
    -------
    Image
        Depth: the mean camera depth of the triangle seen (the painter's key).
        ``info['seed']``: span ends on a tie, and those the program's float sums round
        otherwise than the exact rule.
    """
    t0 = time.perf_counter()
    frame = prepare_seed(scene, opts)
    rows, cols = frame.rows, frame.cols
    spans = seed_scan(frame, corner_values(frame, opts.shading))
    a, b = mround(spans.x1), mround(spans.x2)
    frags = fragments(spans, rows, cols, a, b)
    covered, last = last_writer(frags.pixel)
    seen = Fragments(*(f[last] for f in frags))
    color = np.empty((rows * cols, 3), dtype=np.float32)
    color[:] = frame.bC.astype(np.float32)
    color[covered] = shade(frame, opts.shading, spans, seen)
    depth = np.zeros(rows * cols, dtype=np.float32)
    depth[covered] = frame.depth[spans.tri[seen.span]]
    mask = np.zeros(rows * cols, dtype=bool)
    mask[covered] = True
    info = {
        "backend": "reference",
        "options": opts,
        "objects": len(scene.items),
        "seed": tie_counts(spans, a, b),
        "seconds": time.perf_counter() - t0,
    }
    return Image(
        color=color.reshape(rows, cols, 3),
        mask=mask.reshape(rows, cols),
        depth=depth.reshape(rows, cols),
        info=info,
    )


def float_ties(spans: Spans) -> tuple[np.ndarray, np.ndarray]:
    """(K,) bool each: span ends whose exact crossing is on x.5 but whose float64 sum is
    not: the program's rounding there follows its rounding errors, and another order of
    arithmetic can round the other way (where the sum is exactly on x.5, as it is for
    slopes of a power-of-two denominator, every rule rounds it up, as MATLAB does).

    Parameters
    ----------
    spans : Spans

    Returns
    -------
    off1, off2 : (K,) bool
        For edge 1's and edge 2's crossing.
    """

    def off(x: np.ndarray) -> np.ndarray:
        return np.asarray(x - np.floor(x) != 0.5)

    return spans.tie1 & off(spans.x1), spans.tie2 & off(spans.x2)


def tie_counts(spans: Spans, a: np.ndarray, b: np.ndarray) -> dict[str, int]:
    """Span ends whose exact crossing is on x.5; those whose float64 sum is off x.5
    (``float_ties``); those the program rounds otherwise than the exact crossing (half
    away from zero, the GPU's rule).

    Parameters
    ----------
    spans : Spans
    a, b : (K,) float
        The ends as the program rounds them.

    Returns
    -------
    dict
        tie_ends, tie_ends_off_half, tie_ends_rounded_otherwise.
    """
    off1, off2 = float_ties(spans)
    return {
        "tie_ends": int(spans.tie1.sum() + spans.tie2.sum()),
        "tie_ends_off_half": int(off1.sum() + off2.sum()),
        "tie_ends_rounded_otherwise": int(
            ((a != spans.exact1) & spans.tie1).sum() + ((b != spans.exact2) & spans.tie2).sum()
        ),
    }


def seed_ambiguous(scene: Scene, options: RenderOptions | None = None, **kwargs: Any) -> np.ndarray:
    """(M, N) bool: pixels of ``preset="seed"`` that a tie decides (see the module's
    docstring): the last triangle writing the pixel under either rounding of its tie
    ends writes it with a span that has a tie end. Off them, any renderer of the rule
    that rounds each exact crossing to one of its two neighbours (the program's float
    sums, the GPU's integers) gives the same pixels from the same triangle.

    Parameters
    ----------
    scene : Scene
    options : RenderOptions, optional
        Updated by the keyword arguments; preset 'seed' whatever they say.
    **kwargs
        RenderOptions fields.

    Returns
    -------
    numpy.ndarray
    """
    opts = make_options(options, **{**kwargs, "preset": "seed"})
    frame = prepare_seed(scene, opts)
    spans = seed_scan(frame, frame.values[:, :, :0])  # the spans only
    off1, off2 = float_ties(spans)
    # such a tie's candidates are its two integer neighbours (exact, half away from zero,
    # and the one below it on the visible side): the span widened to every candidate
    lo = np.minimum(spans.exact1 - off1, spans.exact2 - off2)
    hi = np.maximum(spans.exact1, spans.exact2)
    frags = fragments(spans, frame.rows, frame.cols, lo, hi)
    covered, last = last_writer(frags.pixel)
    tie = off1 | off2
    out = np.zeros(frame.rows * frame.cols, dtype=bool)
    out[covered[tie[frags.span[last]]]] = True
    return out.reshape(frame.rows, frame.cols)
