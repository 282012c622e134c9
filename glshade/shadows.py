"""Shadow maps in the contract's terms (SPEC section 14), prepared once for both renderers.

Each light that casts gets one square map ("tile") of ``shadow_map_size`` texels a side,
a point light six (a cube, one face per axis direction). A tile is two float64 matrices,
relative to an anchor point (the light's position, or for a sun the scene's centre), so
that per-object origins (SPEC section 8) keep their precision:

- ``clip_from_world``: GL clip coordinates for the depth pass, which rasterises every
  object with SPEC section 7's coverage rule and keeps, per texel, the least light depth
  (the depth along the tile's axis) of the surfaces covering its centre;
- ``texel_from_world``: homogeneous texel coordinates for the lookup, rows
  (x_texel * w, y_texel * w, depth, w), texel (0, 0) at the map's bottom-left as in GL.

The lookup (``shaders/shadow.glsl``, mirrored by ``glshade.reference.shadow``) moves the
point P along its normal by ``shadow_normal_offset`` texels, finds the texel holding it,
and counts which of the k x k texels around it store a depth no nearer than P's depth
minus the bias (``shadow_bias``): that fraction is the light's visibility at P.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import box_corners
from .camera import parallel_projection, world_to_camera
from .scene import DirectionalLight, PointLight, RenderOptions, Scene, SpotLight

__all__ = [
    "CLEAR_DEPTH",
    "CUBE_AXES",
    "SLOPE_MAX",
    "ShadowMaps",
    "ShadowTile",
    "light_frame",
    "lights_by_kind",
    "shadow_maps",
    "tile_count",
]

CLEAR_DEPTH = 3.0e38  # a texel no surface covers: farther than any point (float32-safe)
SLOPE_MAX = 20.0  # the receiver's depth step per texel (texels) where the bias stops growing
FIT_PAD = 0.01  # a sun's map is fitted to the scene's box seen from the light, padded 1%
NEAR_REL = 1e-4  # a point or spot map's least near plane, times the scene's size
COARSE_WARNING = 8.0  # warn when a map's texel is this many times a pixel's footprint

# the cube's six faces, in lookup order: +x, -x, +y, -y, +z, -z (shadow.glsl's cube_face)
CUBE_AXES = np.array(
    [[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]]
)
CUBE_AXES.flags.writeable = False
LIGHT_KINDS = ("point", "directional", "spot")  # Scene.light_counts' order


def light_frame(axis: np.ndarray) -> np.ndarray:
    """(3, 3) rows x, y, z of a frame whose z is the unit ``axis``, built as a camera's
    (SPEC section 2: x = z cross y); up is world +z unless the axis is within 25 degrees
    of it, then world +y.

    Parameters
    ----------
    axis : (3,) float
        A unit direction: the way the light travels, or a cube face's axis.

    Returns
    -------
    numpy.ndarray
        (3, 3) float64, rows x, y, z.

    Examples
    --------
    >>> light_frame(np.array([0.0, 0.0, -1.0])) + 0.0
    array([[ 1.,  0.,  0.],
           [ 0.,  1.,  0.],
           [ 0.,  0., -1.]])
    """
    z = np.asarray(axis, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = up - (up @ z) * z
    y /= np.linalg.norm(y)
    return np.array([np.cross(z, y), y, z])


@dataclass(frozen=True, eq=False)
class ShadowTile:
    """One square shadow map: a sun's, a spot's or one face of a point light's cube.

    Attributes
    ----------
    kind : str
        ``"point"``, ``"directional"`` or ``"spot"``.
    light : int
        The light's index among the scene's lights of its kind.
    face : int
        The cube face (index into CUBE_AXES) of a point light's tile; 0 otherwise.
    anchor : (3,) float64
        The world point the matrices are relative to.
    clip_from_world : (4, 4) float64
        [P - anchor, 1] to GL clip coordinates (the depth pass).
    texel_from_world : (4, 4) float64
        [P - anchor, 1] to (x_texel w, y_texel w, depth, w).
    texel_size : (2,) float64
        (a, b): a texel's side in world units at light depth z is a + b z (a sun's is a,
        a perspective map's b z).
    """

    kind: str
    light: int
    face: int
    anchor: np.ndarray
    clip_from_world: np.ndarray
    texel_from_world: np.ndarray
    texel_size: np.ndarray

    def relative(self, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tile's two matrices taking [P - centre, 1] instead (an object's frame).

        Parameters
        ----------
        centre : (3,) float
            The world point positions are relative to.

        Returns
        -------
        (clip_from_world, texel_from_world) : (4, 4) float64 each
        """
        shift = np.eye(4)
        shift[:3, 3] = np.asarray(centre, dtype=np.float64) - self.anchor
        return self.clip_from_world @ shift, self.texel_from_world @ shift


@dataclass(frozen=True, eq=False)
class ShadowMaps:
    """The shadow maps of one frame (``shadow_maps``).

    Attributes
    ----------
    size : int
        Texels a side of every tile.
    kernel : int
        The percentage-closer filter's width, odd (1: hard).
    bias, normal_offset : float
        ``RenderOptions.shadow_bias`` and ``shadow_normal_offset``, in texels.
    tiles : tuple of ShadowTile
        In order: each casting light's, by kind (point, directional, spot), a point
        light's six faces together.
    first : dict of str to (L,) int64
        Per light kind the scene holds, each light's first tile, -1 for a light that
        casts none.
    """

    size: int
    kernel: int
    bias: float
    normal_offset: float
    tiles: tuple[ShadowTile, ...]
    first: dict[str, np.ndarray]


def _texel_matrix(clip: np.ndarray, view: np.ndarray, size: int) -> np.ndarray:
    """texel_from_world from a tile's clip matrix and its view (whose z row is depth)."""
    half = size / 2.0
    return np.array([half * (clip[0] + clip[3]), half * (clip[1] + clip[3]), view[2], clip[3]])


def _view(frame: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(4, 4) world-relative-to-anchor to light coordinates, the eye at ``eye``."""
    view = np.eye(4)
    view[:3, :3] = frame
    view[:3, 3] = -frame @ eye
    return view


def _perspective(half_angle: float, near: float, far: float, reversed_z: bool) -> np.ndarray:
    """A square frustum's projection: clip w = depth, x and y at +-tan(half) depth to +-w."""
    t = np.tan(half_angle)
    z = (
        [0.0, 0.0, -near / (far - near), far * near / (far - near)]
        if reversed_z
        else [0.0, 0.0, (far + near) / (far - near), -2.0 * far * near / (far - near)]
    )
    return np.array([[1.0 / t, 0, 0, 0], [0, 1.0 / t, 0, 0], z, [0, 0, 1.0, 0]])


def _range_from(point: np.ndarray, corners: np.ndarray, size: float) -> tuple[float, float]:
    """Near and far distances of a light at ``point`` to the scene's box corners."""
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    nearest = float(np.linalg.norm(np.clip(point, lo, hi) - point))
    farthest = float(np.linalg.norm(corners - point, axis=1).max())
    near = max(nearest * 0.99, NEAR_REL * size)
    return near, max(farthest * 1.01, near * 2.0)


def lights_by_kind(scene: Scene) -> dict[str, tuple[Any, ...]]:
    """The scene's lights by kind, in LIGHT_KINDS' order, each kind's in the scene's order:
    the order of ``ShadowMaps.first`` and of a frame's visibility arrays.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    dict of str to tuple of lights
        ``"point"``, ``"directional"``, ``"spot"`` (empty where the scene has none).
    """
    classes = (PointLight, DirectionalLight, SpotLight)
    return {kind: scene.lights_of(cls) for kind, cls in zip(LIGHT_KINDS, classes, strict=True)}


def tile_count(scene: Scene, options: RenderOptions) -> int:
    """How many tiles ``shadow_maps`` makes: six per casting point light, one per casting
    sun or spot; 0 unless ``options.shadows == "map"``.

    Parameters
    ----------
    scene : Scene
    options : RenderOptions

    Returns
    -------
    int

    Examples
    --------
    >>> from glshade.scene import RenderOptions, PointLight, DirectionalLight
    >>> from glshade.demo import demo_scene
    >>> scene = demo_scene().replace(lights=[PointLight((0, 0, 5)), DirectionalLight((0, 0, -1))])
    >>> tile_count(scene, RenderOptions(shadows="map"))
    7
    """
    if options.shadows != "map":
        return 0
    return sum(
        (len(CUBE_AXES) if isinstance(light, PointLight) else 1)
        for light in scene.lights
        if light.cast_shadows
    )


def shadow_maps(
    scene: Scene, options: RenderOptions, reversed_z: bool = False
) -> ShadowMaps | None:
    """The frame's shadow maps: None unless ``options.shadows == "map"``.

    A sun's map is orthographic, fitted to the scene's box seen from the light; a spot's
    is a perspective map covering its outer cone; a point light's a cube of six 90-degree
    perspective maps. Near and far come from the scene's box; geometry nearer a point
    or spot light than 1e-4 of the scene's size is clipped and casts nothing.

    Parameters
    ----------
    scene : Scene
    options : RenderOptions
    reversed_z : bool
        Clip depth for glClipControl's zero-to-one range (the GPU's), as
        ``prepare_frame`` takes it.

    Returns
    -------
    ShadowMaps or None

    Warns
    -----
    UserWarning
        Where a map's texel, at the scene's centre, is more than 8 times a pixel's
        footprint there: the scene is larger than the map resolves, so its shadows will
        be blocky (raise ``shadow_map_size``).
    """
    if options.shadows != "map":
        return None
    size = options.shadow_map_size
    bounds = scene.bounds
    corners = np.concatenate([box_corners(o.bounds) for o in scene.items if len(o.mesh.faces)])
    centre = bounds.mean(axis=0)
    extent = float(np.linalg.norm(bounds[1] - bounds[0])) or 1.0
    tiles: list[ShadowTile] = []
    first: dict[str, np.ndarray] = {}
    for kind, lights in lights_by_kind(scene).items():
        if not lights:
            continue
        firsts = np.full(len(lights), -1, dtype=np.int64)
        for index, light in enumerate(lights):
            if not light.cast_shadows:
                continue
            firsts[index] = len(tiles)
            if isinstance(light, DirectionalLight):
                tiles.append(_sun_tile(index, light, corners, centre, size, reversed_z))
            elif isinstance(light, SpotLight):
                near, far = _range_from(light.position, corners, extent)
                half = np.radians(max(light.outer, 1e-3))
                tiles.append(
                    _perspective_tile(
                        kind, index, 0, light.position, light.direction, half, near, far, size,
                        reversed_z,
                    )
                )  # fmt: skip
            else:
                near, far = _range_from(light.position, corners, extent)
                for face, axis in enumerate(CUBE_AXES):
                    tiles.append(
                        _perspective_tile(
                            kind, index, face, light.position, axis, np.pi / 4, near, far,
                            size, reversed_z,
                        )
                    )  # fmt: skip
        first[kind] = firsts
    maps = ShadowMaps(
        size, options.shadow_kernel, options.shadow_bias, options.shadow_normal_offset,
        tuple(tiles), first,
    )  # fmt: skip
    _warn_coarse(scene, maps, centre)
    return maps


def _sun_tile(
    index: int,
    light: DirectionalLight,
    corners: np.ndarray,
    centre: np.ndarray,
    size: int,
    reversed_z: bool,
) -> ShadowTile:
    frame = light_frame(light.direction)
    local = (corners - centre) @ frame.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    mid = (lo + hi) / 2.0
    half = max(float((hi - lo)[:2].max()) / 2.0, 1e-12) * (1.0 + FIT_PAD)
    pad = max(float(hi[2] - lo[2]), half) * FIT_PAD
    clip = parallel_projection(
        mid[0] - half, mid[0] + half, mid[1] - half, mid[1] + half,
        lo[2] - pad, hi[2] + pad, reversed_z,
    )  # fmt: skip
    view = _view(frame, np.zeros(3))
    clip = clip @ view
    return ShadowTile(
        "directional", index, 0, centre.copy(), clip, _texel_matrix(clip, view, size),
        np.array([2.0 * half / size, 0.0]),
    )  # fmt: skip


def _perspective_tile(
    kind: str,
    index: int,
    face: int,
    position: np.ndarray,
    axis: np.ndarray,
    half: float,
    near: float,
    far: float,
    size: int,
    reversed_z: bool,
) -> ShadowTile:
    view = _view(light_frame(axis), np.zeros(3))
    clip = _perspective(half, near, far, reversed_z) @ view
    return ShadowTile(
        kind, index, face, np.asarray(position, dtype=np.float64).copy(), clip,
        _texel_matrix(clip, view, size), np.array([0.0, 2.0 * np.tan(half) / size]),
    )  # fmt: skip


def _warn_coarse(scene: Scene, maps: ShadowMaps, centre: np.ndarray) -> None:
    """Warn where a tile's texel at the scene's centre is far coarser than a pixel."""
    camera = scene.camera
    zc = float(world_to_camera(centre[None], camera)[0, 2])
    if zc <= 0:
        return
    scale = 1.0 if camera.projection == "orthographic" else zc  # SPEC section 15: px / unit
    pixel = scale / max(camera.fx, camera.fy)
    for tile in maps.tiles:
        h = tile.texel_from_world @ np.append(centre - tile.anchor, 1.0)
        texel = float(tile.texel_size[0] + tile.texel_size[1] * h[2])
        if texel > COARSE_WARNING * pixel:
            warnings.warn(
                f"shadow_map_size: the {tile.kind} light {tile.light}'s map has texels "
                f"{texel / pixel:.0f} times a pixel's size at the scene's centre; the "
                "scene is larger than the map resolves, so its shadows will be blocky",
                stacklevel=3,
            )
            return
