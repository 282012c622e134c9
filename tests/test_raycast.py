"""Exact visibility (glshade.reference.raycast): the hierarchy against brute force, and
the rules of the module's docstring (closed triangles, open segments, degenerate and
parallel cases, any scale) on inputs built to sit exactly on them."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from glshade.reference import raycast
from glshade.reference.raycast import RayCaster, pair_hits, segments_blocked

FLOOR = np.array(
    [[[-1.0, -1, 0], [1, -1, 0], [1, 1, 0]], [[-1.0, -1, 0], [1, 1, 0], [-1, 1, 0]]]
)  # z = 0, two triangles sharing the diagonal x = y
TILTED = np.array([[[0.1, 0.2, 0.3], [1.7, -0.4, 0.9], [0.3, 1.3, -0.8]]])  # no axis-aligned


def all_pairs(tri, o, d, max_t):
    """The module's own test over every (ray, triangle) pair: what the hierarchy must equal."""
    tri, o, d = (np.asarray(x, dtype=np.float64) for x in (tri, o, d))
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area2 = np.linalg.norm(np.cross(e1, e2), axis=1)
    keep = area2 > raycast.DEGENERATE_SIN * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    hits = pair_hits(
        tri[keep, 0][None], e1[keep][None], e2[keep][None], area2[keep][None],
        o[:, None], d[:, None], np.linalg.norm(d, axis=1)[:, None], 0.0,
        np.asarray(max_t, dtype=np.float64)[:, None],
    )  # fmt: skip
    return hits.any(axis=1)


def independent(tri, o, d, max_t):
    """Another formulation (the plane's hit, then signed areas), with each pair's margin.

    Returns (blocked, margin): margin is the smallest, over the pairs, of how far the
    pair is from a tie (barycentric 0, t at an end, the ray in the plane), relative.
    """
    blocked = np.zeros(len(o), dtype=bool)
    margin = np.full(len(o), np.inf)
    for tri_ in tri:
        a, b, c = tri_
        n = np.cross(b - a, c - a)
        denom = d @ n
        cos = np.abs(denom) / (np.linalg.norm(d, axis=1) * np.linalg.norm(n))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((a - o) @ n) / denom
        x = o + t[:, None] * d
        w = np.stack(
            [np.cross(c - b, x - b) @ n, np.cross(a - c, x - c) @ n, np.cross(b - a, x - a) @ n],
            axis=1,
        ) / (n @ n)
        hit = (cos > 0) & np.all(w >= 0, axis=1) & (t > 0) & (t < max_t)
        blocked |= hit
        scale = np.maximum(1.0, np.abs(max_t))
        near_end = np.minimum(np.abs(t), np.abs(t - max_t)) / np.where(np.isinf(scale), 1, scale)
        m = np.minimum(np.min(np.abs(w), axis=1), near_end)
        m = np.where(cos < 1e-6, 0.0, np.nan_to_num(m, nan=np.inf))
        margin = np.minimum(margin, m)
    return blocked, margin


def random_scene(seed, n_tri=60, n_ray=400, offset=0.0):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1, 1, (n_tri, 1, 3))
    sizes = rng.choice([0.05, 0.3, 1.5], size=(n_tri, 1, 1))
    tri = centres + sizes * rng.normal(size=(n_tri, 3, 3)) + offset
    o = rng.uniform(-1.5, 1.5, (n_ray, 3)) + offset
    d = rng.normal(size=(n_ray, 3)) * rng.choice([0.01, 1.0, 100.0], size=(n_ray, 1))
    max_t = rng.uniform(0, 3, n_ray) / np.linalg.norm(d, axis=1)
    max_t[::5] = np.inf  # suns
    return tri, o, d, max_t


@pytest.mark.parametrize("seed", range(6))
def test_the_hierarchy_answers_as_the_test_over_all_pairs(seed):
    tri, o, d, max_t = random_scene(seed)
    ours = segments_blocked(tri, o, d, max_t)
    assert np.array_equal(ours, all_pairs(tri, o, d, max_t))
    assert 0.05 < ours.mean() < 0.95  # the scenes both block and let through


@pytest.mark.parametrize("seed", range(6))
def test_brute_force_of_another_formulation_agrees_away_from_ties(seed):
    tri, o, d, max_t = random_scene(seed)
    ours = segments_blocked(tri, o, d, max_t)
    theirs, margin = independent(tri, o, d, max_t)
    clear = margin > 1e-9
    assert clear.mean() > 0.98  # the comparison covers nearly every ray
    assert np.array_equal(ours[clear], theirs[clear])


def test_an_icosphere_answers_as_the_test_over_all_pairs():
    from glshade.demo import icosphere

    v, f = icosphere(5)  # 20,480 triangles: the hierarchy 13 levels deep
    tri = v[f]
    rng = np.random.default_rng(3)
    o = rng.uniform(-2, 2, (3000, 3))
    light = np.array([0.4, 0.3, 3.0])
    d = light - o
    ours = RayCaster(tri).blocked(o, d, 1.0)
    assert np.array_equal(ours, all_pairs(tri, o, d, np.ones(len(o))))
    inside = np.linalg.norm(o, axis=1) < 0.99  # a ray from inside the sphere always leaves it
    assert ours[inside].all() and inside.sum() > 100


def test_edges_and_corners_block_closed_triangles_leave_no_crack():
    down = [[0.0, 0, -1]]
    # the shared diagonal of the floor, its corners, its outer edge
    for x, y in [(0.3, 0.3), (-0.7, -0.7), (1, 1), (-1, -1), (1, 0.2), (0.5, -1)]:
        assert segments_blocked(FLOOR, [[x, y, 1.0]], down, 2.0)[0], (x, y)
    # just outside an edge, by more than the boxes' pad
    assert not segments_blocked(FLOOR, [[1 + 1e-6, 0.2, 1.0]], down, 2.0)[0]
    # slanted rays aimed at points of the shared diagonal: none leaks through it
    s = np.random.default_rng(0).uniform(-0.9, 0.9, 10000)
    d = np.array([0.3, -0.1, -1.0])
    o = np.stack([s, s, np.zeros_like(s)], axis=1) - d
    assert segments_blocked(FLOOR, o, np.tile(d, (len(s), 1)), 5.0).all()


def point_on(tri, w):
    return w[0] * tri[0] + w[1] * tri[1] + w[2] * tri[2]


def test_a_segment_ending_on_a_triangle_is_not_blocked_by_it():
    w = np.random.default_rng(1).dirichlet([1, 1, 1], 200)
    ends = np.array([point_on(TILTED[0], x) for x in w])  # rounded onto the plane
    start = np.array([2.0, 3.0, 4.0])
    d = ends - start
    assert not segments_blocked(TILTED, np.tile(start, (200, 1)), d, 1.0).any()
    assert segments_blocked(TILTED, np.tile(start, (200, 1)), d, 1.0 + 1e-6).all()
    # exactly on an axis-aligned floor: t == max_t in exact arithmetic too
    assert not segments_blocked(FLOOR, [[0.2, 0.1, 1.0]], [[0, 0, -1.0]], 1.0)[0]


def test_a_ray_starting_on_a_triangle_is_not_blocked_by_it():
    w = np.random.default_rng(2).dirichlet([1, 1, 1], 200)
    starts = np.array([point_on(TILTED[0], x) for x in w])
    n = np.cross(TILTED[0, 1] - TILTED[0, 0], TILTED[0, 2] - TILTED[0, 0])
    for side in (1.0, -1.0):
        d = np.tile(side * n + [0.2, -0.1, 0.05], (200, 1))
        assert not segments_blocked(TILTED, starts, d, np.inf).any()
        # started a little behind the surface (the caller's eps the wrong way) it is blocked
        assert segments_blocked(TILTED, starts - 1e-6 * d, d, np.inf).all()
    assert not segments_blocked(FLOOR, [[0.2, 0.1, 0.0]], [[0, 0, 1.0]], np.inf)[0]


def test_degenerate_triangles_never_block():
    degenerate = np.array(
        [
            [[0.0, 0, 0], [0, 0, 0], [1, 1, 0]],  # two corners at one point
            [[-1.0, -1, 0], [0, 0, 0], [1, 1, 0]],  # collinear, exactly
            [[0.1, 0.2, 0], [0.3, 0.6, 0], [0.7, 1.4, 0]],  # collinear, up to rounding
            [[0.5, 0.5, 0]] * 3,  # a point
        ]
    )
    o = np.array([[0.0, 0, 1], [0.5, 0.5, 1], [0.3, 0.6, 1], [0.5, 0.5, 1], [0.2, 0.4, 1]])
    d = np.tile([0.0, 0, -1], (len(o), 1))
    assert RayCaster(degenerate).triangle_count == 0
    assert not segments_blocked(degenerate, o, d, np.inf).any()
    mixed = np.vstack([degenerate, FLOOR + [0, 0, -5]])
    assert RayCaster(mixed).triangle_count == 2
    assert segments_blocked(mixed, o, d, np.inf).all()  # the floor below still blocks


def test_rays_in_a_triangles_plane_are_not_blocked_by_it():
    o = np.array([[-2.0, 0.3, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, 1e-6]])
    d = np.tile([1.0, 0, 0], (3, 1))
    assert not segments_blocked(FLOOR, o, d, np.inf).any()  # across it, edge-on
    tilt = np.array([[1.0, 0, -1e-5]])  # grazing, not parallel: it meets the floor at x = 0.1
    assert segments_blocked(FLOOR, o[2:], tilt, np.inf)[0]
    in_plane = TILTED[0, 0] - (TILTED[0, 1] - TILTED[0, 0])  # behind corner 0, in the plane
    d = TILTED[0, 2] - in_plane  # through the inside of the triangle, in its plane
    assert not segments_blocked(TILTED, [in_plane], [d], np.inf)[0]
    # a fan of rays between points of the plane, rounded onto it: in it up to rounding
    rng = np.random.default_rng(4)
    w = rng.normal(size=(3000, 3))
    w[:, 2] = 1 - w[:, 0] - w[:, 1]  # affine weights: points of the plane, in or out
    a = np.array([point_on(TILTED[0], x) for x in w])
    b = np.array([point_on(TILTED[0], x) for x in rng.dirichlet([1, 1, 1], 3000)])
    assert not segments_blocked(TILTED, a, b - a, np.inf).any()


def test_an_empty_scene_and_empty_batches():
    for empty in ([], np.zeros((0, 3, 3))):
        caster = RayCaster(empty)
        assert caster.triangle_count == 0
        assert not caster.blocked([[0.0, 0, 1]], [[0, 0, -1.0]], np.inf).any()
    out = segments_blocked(FLOOR, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    assert out.shape == (0,) and out.dtype == bool


def test_zero_directions_and_zero_lengths_are_never_blocked():
    o = [[0.2, 0.1, 1.0], [0.2, 0.1, 1.0], [0.2, 0.1, 0.0]]
    d = [[0.0, 0, 0], [0, 0, -1.0], [0, 0, 0]]
    assert not segments_blocked(FLOOR, o, d, [np.inf, 0.0, 1.0]).any()


@pytest.mark.parametrize("offset", [1e5, -3e7])
def test_far_from_the_origin_the_answers_are_the_same(offset):
    tri, o, d, max_t = random_scene(4)
    near = segments_blocked(tri, o, d, max_t)
    far = segments_blocked(tri + offset, o + offset, d, max_t)
    theirs, margin = independent(tri + offset, o + offset, d, max_t)
    # float64 resolves 1e5 to 1.5e-11: only rays within that of a tie may change
    clear = margin > 1e-6
    assert clear.mean() > 0.95
    assert np.array_equal(far[clear], near[clear])
    assert np.array_equal(far[clear], theirs[clear])
    # a shadow ray from 1e-4 above a floor at 1e5: float32 (Embree, open3d) cannot tell
    # its start from the floor (spacing 0.0078 there); the caster can
    floor = FLOOR * 10 + offset
    start = np.array([[offset + 0.5, offset + 0.25, offset + 1e-4]])
    assert not segments_blocked(floor, start, [[0.3, 0.2, 1.0]], np.inf)[0]
    assert segments_blocked(floor, start, [[0.3, 0.2, -1.0]], np.inf)[0]


@pytest.mark.parametrize("scale", [2.0**-900, 1e-200, 1.0, 3.7e150, 2.0**900])
def test_any_scale_gives_the_same_answers_and_no_warning(scale):
    tri, o, d, max_t = random_scene(5)
    expected = segments_blocked(tri, o, d, max_t)
    with np.errstate(under="ignore"):
        d2 = d * np.array([[1e-300], [1e300], [5e-324]] * (len(d) // 3) + [[1.0]] * (len(d) % 3))
    d2[::7, 0] = 0.0
    # underflow is NumPy's default ignore (a subnormal is not an error); the rest raise
    with warnings.catch_warnings(), np.errstate(over="raise", invalid="raise", divide="raise"):
        warnings.simplefilter("error")
        got = segments_blocked(tri * scale, o * scale, d * scale, max_t)
        if scale in (2.0**-900, 2.0**900):  # powers of two: exact, so every ray agrees
            assert np.array_equal(got, expected)
        else:
            _, margin = independent(tri, o, d, max_t)
            clear = margin > 1e-9
            assert np.array_equal(got[clear], expected[clear])
        # directions of any length, tiny components, huge max_t: no NaN, no warning
        out = segments_blocked(tri * scale, o * scale, d2, np.full(len(d), 1.7e308))
        assert out.dtype == bool and out.shape == (len(o),)


def test_an_origin_beyond_float64s_reach_is_refused_by_name():
    with pytest.raises(ValueError, match="origins: a ray starts more than"):
        segments_blocked(FLOOR, [[1e40, 0, 0]], [[1.0, 0, 0]], np.inf)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.zeros((2, 3)), [[0, 0, 1.0]], [[0, 0, 1.0]], 1.0), r"triangles: expected shape"),
        ((FLOOR * np.nan, [[0, 0, 1.0]], [[0, 0, 1.0]], 1.0), r"triangles: contains NaN"),
        ((["a"], [[0, 0, 1.0]], [[0, 0, 1.0]], 1.0), r"triangles: expected numbers"),
        ((FLOOR, [[0, 0]], [[0, 0, 1.0]], 1.0), r"origins: expected shape \(n, 3\)"),
        ((FLOOR, [[0, 0, np.inf]], [[0, 0, 1.0]], 1.0), r"origins: contains NaN or Inf"),
        ((FLOOR, [[0, 0, 1.0]], [[0, 0, 1.0]] * 2, 1.0), r"directions: expected 1 rows"),
        ((FLOOR, [[0, 0, 1.0]], [[0, np.nan, 1.0]], 1.0), r"directions: contains NaN"),
        ((FLOOR, [[0, 0, 1.0]], [[0, 0, 1.0]], -1.0), r"max_t: must be >= 0"),
        ((FLOOR, [[0, 0, 1.0]], [[0, 0, 1.0]], np.nan), r"max_t: must be >= 0"),
        ((FLOOR, [[0, 0, 1.0]], [[0, 0, 1.0]], [1.0, 2.0]), r"max_t: expected one number"),
        ((FLOOR, [[0, 0, 1.0]], [[0, 0, 1.0]], "x"), r"max_t: expected numbers"),
    ],
)
def test_bad_arguments_are_named(args, message):
    with pytest.raises(ValueError, match=message):
        segments_blocked(*args)


def test_a_caster_is_built_once_and_cast_many_times_in_chunks(monkeypatch):
    tri, o, d, max_t = random_scene(7, n_ray=1000)
    caster = RayCaster(tri)
    whole = caster.blocked(o, d, max_t)
    monkeypatch.setattr(raycast, "CHUNK_RAYS", 64)
    monkeypatch.setattr(raycast, "CHUNK_PAIRS", 100)
    assert np.array_equal(caster.blocked(o, d, max_t), whole)
    assert np.array_equal(caster.blocked(o[::-1], d[::-1], max_t[::-1]), whole[::-1])
