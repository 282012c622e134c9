"""SPEC section 14 on the CPU: the shadow maps rendered by the reference's own rasteriser,
their lookup (``shaders/shadow.glsl``, function by function), and exact visibility by ray
casting.

The maps follow the image's coverage rule (SPEC section 7): each texel keeps the least
light depth, interpolated perspective-correctly, of the triangles covering its centre,
as the GPU's depth pass keeps it by MIN blending. The lookup is the GLSL's arithmetic in
float64; where float32 rounding on the GPU could change a tap's outcome (a depth within
``DEPTH_EPS`` of the biased comparison, a lookup within ``TEXEL_EPS`` of a texel's edge)
``ambiguous`` says so, as ``ambiguous_pixels`` does for coverage.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable

import numpy as np

from ..lighting import EPS_COS
from ..prepare import DrawItem, Frame
from ..scene import Scene
from ..shadows import CLEAR_DEPTH, SLOPE_MAX, ShadowMaps, lights_by_kind
from .clip import clip_near_far
from .raster import barycentric, rasterize

__all__ = [
    "DEPTH_EPS",
    "EXACT_OFFSET_REL",
    "TEXEL_EPS",
    "cube_face",
    "depth_maps",
    "exact_visibility",
    "map_visibility",
    "scene_triangles",
    "tile_visibility",
    "receiver_slope",
    "ambiguous_points",
]

TEXEL_EPS = 0.02  # texels: float32 lookups on the GPU may land this far from float64's
DEPTH_EPS = 1e-5  # relative: a comparison this close to its bias may go either way
EXACT_OFFSET_REL = 1e-5  # "exact": rays start this far along N, times the scene's size


KEPT_BYTES = 64 << 20  # depth maps kept for frames of the same tiles and triangles
_KEPT: OrderedDict[str, np.ndarray] = OrderedDict()


def _maps_key(frame: Frame) -> str:
    """What depth_maps reads of ``frame``, hashed: the tiles' size and matrices, and each
    item's triangles and frame (not its material, the lights' colours or the shading)."""
    maps = frame.shadows
    assert maps is not None
    h = hashlib.sha256(str(maps.size).encode())
    for tile in maps.tiles:
        for a in (tile.anchor, tile.clip_from_world, tile.texel_from_world):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    for item in frame.items:
        for a in (item.centre, item.origin, item.world_from_local, item.mesh.vertices):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(item.mesh.faces, dtype=np.int64).tobytes())
    return h.hexdigest()


def depth_maps(frame: Frame) -> np.ndarray:
    """(T, S, S) float32: each tile's least light depth per texel, row 0 at the bottom
    (GL's texel rows), CLEAR_DEPTH where no triangle covers a texel's centre.

    The maps of a frame whose tiles and triangles were seen lately are not rendered
    again (``KEPT_BYTES`` of them, the latest kept): the check renders each of its
    shadow cases with many lighting models, and the maps do not depend on the lighting.

    Parameters
    ----------
    frame : Frame
        With ``shadows`` (``prepare_frame`` under ``shadows="map"``).

    Returns
    -------
    numpy.ndarray
        Read-only (it may be a kept one).
    """
    key = _maps_key(frame)
    if key in _KEPT:
        _KEPT.move_to_end(key)
        return _KEPT[key]
    out = _render_depth_maps(frame)
    out.flags.writeable = False
    if out.nbytes <= KEPT_BYTES:
        _KEPT[key] = out
        while sum(a.nbytes for a in _KEPT.values()) > KEPT_BYTES:
            _KEPT.popitem(last=False)
    return out


def _render_depth_maps(frame: Frame) -> np.ndarray:
    """depth_maps' work: the tiles rasterised."""
    from .render import _weights, _window  # the image's own window mapping and weights

    maps = frame.shadows
    assert maps is not None
    size = maps.size
    out = np.full((len(maps.tiles), size * size), CLEAR_DEPTH)
    for t, tile in enumerate(maps.tiles):
        clips, depths = [], []
        for item in frame.items:
            clip, texel = tile.relative(item.centre)
            local = item.mesh.vertices - item.origin  # as the GPU's buffers hold them
            h = np.concatenate([local, np.ones((len(local), 1))], axis=1)
            F = item.mesh.faces
            clips.append((h @ (clip @ item.world_from_local).T)[F])
            depths.append((h @ (texel @ item.world_from_local)[2])[F])
        corner_clip, corner_depth = np.concatenate(clips), np.concatenate(depths)
        src, pos, bary = clip_near_far(corner_clip)
        X, Y, x, y, _ = _window(pos, size, size)
        for tri, pixel in rasterize(X, Y, size, size):
            b = barycentric(x[tri], y[tri], pixel % size + 0.5, pixel // size + 0.5)
            w_src = corner_clip[src[tri], :, 3]
            coeff, _ = _weights(b, pos[tri, :, 3], bary[tri], w_src, screen=False)
            np.minimum.at(out[t], pixel, (coeff * corner_depth[src[tri]]).sum(axis=1))
    rows_down = out.reshape(len(maps.tiles), size, size)
    return np.ascontiguousarray(rows_down[:, ::-1]).astype(np.float32)


def cube_face(v: np.ndarray) -> np.ndarray:
    """(n,) int: the cube face (+x, -x, +y, -y, +z, -z) that sees each v = P - S, as
    shadow.glsl's cube_face: the largest component, ties to the earlier axis.

    Parameters
    ----------
    v : (n, 3) float

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> cube_face(np.array([[1.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -1.0]])).tolist()
    [0, 3, 5]
    """
    a = np.abs(v)
    x = (a[:, 0] >= a[:, 1]) & (a[:, 0] >= a[:, 2])
    y = ~x & (a[:, 1] >= a[:, 2])
    axis = np.where(x, 0, np.where(y, 1, 2))
    negative = v[np.arange(len(v)), axis] < 0.0
    return 2 * axis + negative


def receiver_slope(
    M: np.ndarray, N: np.ndarray, st: np.ndarray, size: int, ray_step: np.ndarray
) -> np.ndarray:
    """(n,) shadow.glsl's receiver_slope: the depth step per texel of the plane through
    each point with normal N, |N_x| + |N_y| over |N.r| in the tile's frame, r = (x, y, 1)
    the texel's ray (for a sun (0, 0, 1)), at most SLOPE_MAX.

    Parameters
    ----------
    M : (n, 4, 4) float
        Each point's tile's texel_from_world.
    N : (n, 3) float
        Unit (or zero) normals.
    st : (n, 2) float
        The lookups' texel coordinates.
    size : int
        Texels a side of a tile.
    ray_step : (n,) float
        The tiles' ``texel_size[1]`` (0 for a sun).

    Returns
    -------
    numpy.ndarray
    """
    z_axis = M[:, 2, :3]

    def along(row: np.ndarray) -> np.ndarray:
        v = row - np.einsum("nj,nj->n", row, z_axis)[:, None] * z_axis
        return np.einsum("nj,nj->n", N, v / np.linalg.norm(v, axis=1, keepdims=True))

    Nv = np.stack([along(M[:, 0, :3]), along(M[:, 1, :3]), np.einsum("nj,nj->n", N, z_axis)], 1)
    r = np.concatenate([(st - 0.5 * size) * ray_step[:, None], np.ones((len(st), 1))], axis=1)
    across = np.abs(Nv[:, 0]) + np.abs(Nv[:, 1])
    facing = np.abs(np.einsum("nj,nj->n", Nv, r))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(across < SLOPE_MAX * facing, across / facing, SLOPE_MAX)


def tile_visibility(
    maps: ShadowMaps,
    depth: np.ndarray,
    texel_from: np.ndarray,
    tiles: np.ndarray,
    P: np.ndarray,
    N: np.ndarray,
    cube: bool,
    nudge: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """(n,) float64 in [0, 1]: shadow.glsl's tile_visibility at each point.

    Parameters
    ----------
    maps : ShadowMaps
    depth : (T, S, S) float32
        ``depth_maps``.
    texel_from : (T, 4, 4) float
        Each tile's texel_from_world relative to the points' frame.
    tiles : (n,) int
        Each point's tile.
    P, N : (n, 3) float
        Points and unit (or zero) normals.
    cube : bool
        The tiles are a cube's faces: texels past an edge clamp to it.
    nudge : (float, float, float)
        Texels added to the lookup's x and y and the relative change of its depth
        (``ambiguous_points``); zero for the lookup itself.

    Returns
    -------
    numpy.ndarray
    """
    n = len(P)
    if n == 0:
        return np.ones(0)
    size, k = maps.size, maps.kernel
    M = texel_from[tiles]
    ones = np.ones((n, 1))
    z0 = np.einsum("nj,nj->n", M[:, 2], np.concatenate([P, ones], axis=1))
    texel_size = np.array([tile.texel_size for tile in maps.tiles])[tiles]
    texel = texel_size[:, 0] + texel_size[:, 1] * z0
    Q = P + N * (maps.normal_offset * texel)[:, None]
    h = np.einsum("nij,nj->ni", M, np.concatenate([Q, ones], axis=1))
    behind = h[:, 3] <= 0.0
    w = np.where(behind, 1.0, h[:, 3])
    reach = float(size + k)
    st = np.clip(h[:, :2] / w[:, None] + np.array(nudge[:2]), -reach, reach)
    slope = receiver_slope(M, N, st, size, texel_size[:, 1])
    bias = maps.bias * texel * (1.0 + 0.5 * (k + 1) * slope)
    lookup_depth = (h[:, 2] - bias) * (1.0 + nudge[2])
    centre = np.floor(st).astype(np.int64)
    radius = (k - 1) // 2
    lit = np.zeros(n)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            t = centre + np.array([dx, dy])
            if cube:
                t = np.clip(t, 0, size - 1)
                inside = np.ones(n, dtype=bool)
            else:
                inside = np.all((t >= 0) & (t < size), axis=1)
            tc = np.clip(t, 0, size - 1)
            stored = depth[tiles, tc[:, 1], tc[:, 0]]
            lit += np.where(inside, lookup_depth <= stored, True)
    return np.where(behind, 1.0, lit / (k * k))


NUDGES = (
    (TEXEL_EPS, 0.0, 0.0), (-TEXEL_EPS, 0.0, 0.0), (0.0, TEXEL_EPS, 0.0),
    (0.0, -TEXEL_EPS, 0.0), (0.0, 0.0, DEPTH_EPS), (0.0, 0.0, -DEPTH_EPS),
)  # fmt: skip


def ambiguous_points(
    scene: Scene,
    frame: Frame,
    depth: np.ndarray,
    item: DrawItem,
    P: np.ndarray,
    N: np.ndarray,
    visibility: dict[str, np.ndarray],
) -> np.ndarray:
    """(n,) bool: points whose visibility changes when the lookup moves TEXEL_EPS texels
    in x or y, or its depth by DEPTH_EPS (relative): where float32 on the GPU may decide
    a tap the other way. Parity checks report them apart, as ``ambiguous_pixels``.

    Parameters
    ----------
    scene, frame, depth, item, P, N
        As for ``map_visibility``.
    visibility : dict
        ``map_visibility``'s result at these points.

    Returns
    -------
    numpy.ndarray
    """
    out = np.zeros(len(P), dtype=bool)
    for nudge in NUDGES:
        moved = map_visibility(scene, frame, depth, item, P, N, nudge)
        for kind, vis in visibility.items():
            out |= np.any(moved[kind] != vis, axis=1)
    return out


def map_visibility(
    scene: Scene,
    frame: Frame,
    depth: np.ndarray,
    item: DrawItem,
    P: np.ndarray,
    N: np.ndarray,
    nudge: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> dict[str, np.ndarray]:
    """Each light's visibility at the points, by the shadow maps: shadow.glsl's
    shadow_lights.

    Parameters
    ----------
    scene : Scene
    frame : Frame
        With ``shadows``.
    depth : (T, S, S) float32
        ``depth_maps(frame)``.
    item : DrawItem
        The object the points lie on: P is world space relative to its centre.
    P, N : (n, 3) float
        Points and their unit (or zero) normals.
    nudge : (float, float, float)
        As for ``tile_visibility``.

    Returns
    -------
    dict of str to (n, L) float64
        ``"point"``, ``"directional"``, ``"spot"``: each kind's lights, in the scene's
        order (1 for a light that casts none or is at P), for the kinds the scene holds;
        ``glshade.lighting.phong_light``'s ``visibility``.
    """
    maps = frame.shadows
    assert maps is not None
    texel_from = np.array([tile.relative(item.centre)[1] for tile in maps.tiles])
    out: dict[str, np.ndarray] = {}
    for kind, lights in lights_by_kind(scene).items():
        if not lights:
            continue
        vis = np.ones((len(P), len(lights)))
        for i, light in enumerate(lights):
            first = int(maps.first[kind][i])
            if first < 0:
                continue
            if kind == "directional":
                L = np.broadcast_to(-light.direction, P.shape)
                tiles = np.full(len(P), first)
                v = tile_visibility(maps, depth, texel_from, tiles, P, N, False, nudge)
                vis[:, i] = np.where(np.einsum("nj,nj->n", N, L) > EPS_COS, v, 1.0)
                continue
            S = light.position - item.centre
            to_light = S - P
            d = np.linalg.norm(to_light, axis=1)
            L = to_light / np.where(d <= item.eps_distance, 1.0, d)[:, None]
            # not looked up (1): a light at P, behind the surface, or outside a spot's cone
            skip = (d <= item.eps_distance) | (np.einsum("nj,nj->n", N, L) <= EPS_COS)
            if kind == "spot":
                skip |= np.einsum("nj,j->n", -L, light.direction) < light.cos_cone[1]
            cube = kind == "point"
            tiles = first + (cube_face(P - S) if cube else np.zeros(len(P), dtype=np.int64))
            v = tile_visibility(maps, depth, texel_from, tiles, P, N, cube, nudge)
            vis[:, i] = np.where(skip, 1.0, v)
        out[kind] = vis
    return out


def scene_triangles(frame: Frame) -> np.ndarray:
    """(T, 3, 3) float64: every object's triangles in world space (``exact_visibility``).

    Parameters
    ----------
    frame : Frame

    Returns
    -------
    numpy.ndarray
    """
    parts = []
    for item in frame.items:
        local = item.mesh.vertices - item.origin
        world = local @ item.world_from_local[:3, :3].T + item.centre
        parts.append(world[item.mesh.faces])
    return np.concatenate(parts) if parts else np.zeros((0, 3, 3))


def exact_visibility(
    scene: Scene,
    item: DrawItem,
    P: np.ndarray,
    N: np.ndarray,
    blocked: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
) -> dict[str, np.ndarray]:
    """Each casting light's visibility at the points by ray casting (``shadows="exact"``):
    1 where the segment from P + eps N to the light (for a sun, the ray along -D) meets
    no triangle, else 0, with eps = EXACT_OFFSET_REL times the scene's size.

    Parameters
    ----------
    scene : Scene
    item : DrawItem
        P is world space relative to its centre.
    P, N : (n, 3) float
    blocked : callable
        ``(origins, directions, max_t) -> (n,) bool`` over the scene's triangles in world
        space (``glshade.reference.raycast``).

    Returns
    -------
    dict of str to (n, L) float64
        As ``map_visibility``.
    """
    bounds = scene.bounds
    eps = EXACT_OFFSET_REL * float(np.linalg.norm(bounds[1] - bounds[0]))
    origin = P + item.centre + N * eps
    out: dict[str, np.ndarray] = {}
    for kind, lights in lights_by_kind(scene).items():
        if not lights:
            continue
        vis = np.ones((len(P), len(lights)))
        for i, light in enumerate(lights):
            if not light.cast_shadows:
                continue
            if kind == "directional":
                directions = np.broadcast_to(-light.direction, origin.shape)
                max_t = np.full(len(P), np.inf)
            else:
                directions = light.position - origin
                max_t = np.ones(len(P))
            vis[:, i] = np.where(blocked(origin, np.ascontiguousarray(directions), max_t), 0.0, 1.0)
        out[kind] = vis
    return out
