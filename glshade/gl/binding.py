"""The GL binding: the one module that gives a frame's values their GLSL names.

``prepare_frame``'s Frame and DrawItems hold the contract's quantities in its own terms
(matrices in their mathematical layout, positions relative to each object's centre,
materials, lights); here they become the shaders' uniforms (``u_*``, matrices transposed
because GL reads columns) and vertex attributes (``in_*``). The CPU reference reads the
same fields directly, so both renderers consume one frame. Which program runs, its
files and defines, is ``program.program_key``'s.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import weakref
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..prepare import DrawItem, Frame, Stacked

__all__ = [
    "SHADOW_UNIT",
    "atlas_origins",
    "attribute_name",
    "frame_uniforms",
    "item_uniforms",
    "item_shadow_uniforms",
    "shadow_tile_uniforms",
]

SHADOW_UNIT = 7  # the texture unit of the shadow atlas (materials use units 0 to 2)


def atlas_origins(n_tiles: int, size: int) -> np.ndarray:
    """(T, 2) int32: each shadow tile's first texel (x, y) in the atlas, the tiles laid
    out in rows of ceil(sqrt(T)).

    Parameters
    ----------
    n_tiles : int
    size : int
        Texels a side of a tile.

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> atlas_origins(3, 16).tolist()
    [[0, 0], [16, 0], [0, 16]]
    """
    columns = max(1, math.ceil(math.sqrt(n_tiles)))
    t = np.arange(n_tiles)
    return (np.stack([t % columns, t // columns], axis=1) * size).astype(np.int32)


def attribute_name(name: str) -> str:
    """The vertex shaders' name of a vertex attribute of ``prepare.vertex_attributes``.

    Parameters
    ----------
    name : str
        ``"position"``, ``"normal"``, ``"centroid"``, ``"ka"``, ``"kd"``, ``"ks"`` or
        ``"uv"``.

    Returns
    -------
    str

    Examples
    --------
    >>> attribute_name("position")
    'in_position'
    """
    return f"in_{name}"


def frame_uniforms(frame: Frame) -> dict[str, Any]:
    """The scene-wide uniforms of a frame: ambient, the lights' intensities and the light
    casters' arrays, attenuation.

    Parameters
    ----------
    frame : Frame

    Returns
    -------
    dict of str to Any
        By GLSL name; None where the program has no such uniform to write.
    """
    uniforms: dict[str, Any] = {
        "u_ambient_intensity": frame.Ia,
        "u_light_intensity": frame.I0,
        **{f"u_{k}": v for k, v in frame.casters.items()},  # SPEC section 13
        "u_attenuation": frame.attenuation,
        "u_depth_from_window": frame.depth_from_window,  # SPEC section 15 (orthographic)
    }
    maps = frame.shadows
    if maps is not None and maps.tiles:  # SPEC section 14: shadow.glsl's uniforms
        for name in ("u_light_intensity", "u_directional_intensity", "u_spot_intensity"):
            uniforms[f"{name}_unshadowed"] = uniforms.get(name)  # the lookup scales it
        uniforms["u_shadow_atlas"] = SHADOW_UNIT
        uniforms["u_shadow_bias"] = np.array([maps.bias, maps.normal_offset])
        uniforms["u_shadow_texel_size"] = np.array([tile.texel_size for tile in maps.tiles])
        uniforms["u_shadow_tile_origin"] = atlas_origins(len(maps.tiles), maps.size)
        for kind, first in maps.first.items():
            uniforms[f"u_{'light' if kind == 'point' else kind}_shadow"] = first.astype(np.int32)
    return uniforms


# each per-object uniform's value, by GLSL name: the DrawItem's attribute (a dotted path)
# and whether it is a matrix, transposed for GL (which reads columns)
_ITEM_VALUES: dict[str, tuple[str, bool]] = {
    "u_clip_from_object": ("clip_from_local", True),
    "u_world_from_object": ("world_from_local", True),
    "u_normal_from_object": ("normal_from_local", True),
    "u_camera_position": ("camera_position", False),
    "u_light_position": ("light_position", False),
    "u_spot_position": ("spot_position", False),  # SPEC section 13
    "u_eps_distance": ("eps_distance", False),
    "u_ncoeff": ("material.ncoeff", False),
    "u_ka": ("material.ka", False),
    "u_kd": ("material.kd", False),
    "u_ks": ("material.ks", False),
    "u_object_index": ("index", False),
    "u_view_offset": ("view_offset", False),  # SPEC section 15 (orthographic)
}

# an item's uniforms, made once: a frame writes them for each of its programs and, in the
# painter's order, for each run of its faces (items are immutable and live for a frame)
_ITEM_UNIFORMS: weakref.WeakKeyDictionary[DrawItem, dict[str, Any]] = weakref.WeakKeyDictionary()


def item_uniforms(item: DrawItem) -> dict[str, Any]:
    """One object's uniforms: its matrices (transposed: GL reads columns), the camera and
    lights relative to its centre, its material, its index and its texture units; made
    once per item, read only.

    Parameters
    ----------
    item : DrawItem

    Returns
    -------
    dict of str to Any
        By GLSL name.
    """
    cached = _ITEM_UNIFORMS.get(item)
    if cached is not None:
        return cached
    values = operator.attrgetter(*(path for path, _ in _ITEM_VALUES.values()))(item)
    uniforms = {
        name: value.T if transposed else value
        for (name, (_, transposed)), value in zip(_ITEM_VALUES.items(), values, strict=True)
    }
    for unit in range(len(item.material.maps[0])):  # sampler uniforms: texture units
        uniforms[f"u_map{unit}"] = unit
    _ITEM_UNIFORMS[item] = uniforms
    return uniforms


def uniform_columns(
    items: Sequence[DrawItem],
    names: Iterable[str],
    stacked: Stacked | None = None,
    rows: np.ndarray | None = None,
    kept: dict[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """Per-object uniforms ``names`` of many objects, each stacked over ``items``: the
    values ``item_uniforms`` gives, without making each object's dict.

    Parameters
    ----------
    items : sequence of DrawItem
        Of one frame (each uniform of the same shape in all).
    names : iterable of str
        Per-object uniforms of ``item_uniforms`` (not the samplers').
    stacked : Stacked, optional
        The frame's stacked arrays (``Frame.stacked``), of which ``items`` are the rows
        ``rows``: a uniform whose value is a field of it is that field's rows, one
        gather for all objects (the same float64 values each item holds a view of),
        not read object by object.
    rows : (len(items),) int, optional
        Each item's row of ``stacked`` (with ``stacked``).
    kept : dict of str to numpy.ndarray, optional
        Columns of the objects' materials (``material.*``: their own, immutable) for
        these items' objects in this order, kept by the caller: taken from it where it
        holds them, else made and put in it.

    Returns
    -------
    dict of str to numpy.ndarray
        By name: (len(items), ...) float64.
    """
    names = list(names)
    if not items or not names:
        return {name: np.zeros(0) for name in names}
    columns: dict[str, np.ndarray] = {}
    if stacked is not None:
        assert rows is not None and len(rows) == len(items)
        fields = {field.name for field in dataclasses.fields(stacked)}
        for name in names:
            path = _ITEM_VALUES[name][0]
            value = getattr(stacked, path) if path in fields else None
            if value is not None:
                columns[name] = value[rows].astype(np.float64, copy=False)
    if kept is not None:
        columns.update((name, kept[name]) for name in names if name in kept)
    read = [name for name in names if name not in columns]
    if read:
        get = operator.attrgetter(*(_ITEM_VALUES[name][0] for name in read))
        values = [get(item) for item in items]  # one call per item: every value at once
        if len(read) == 1:
            values = [(value,) for value in values]
        for name, column in zip(read, zip(*values, strict=True), strict=True):
            if isinstance(column[0], np.ndarray):  # one concatenation: 4x np.array's speed
                shape = (len(column), *column[0].shape)
                columns[name] = np.concatenate(column).reshape(shape).astype(np.float64, copy=False)
            else:
                columns[name] = np.array(column, dtype=np.float64)
            if kept is not None and _ITEM_VALUES[name][0].startswith("material."):
                columns[name].flags.writeable = False  # kept for frames to come
                kept[name] = columns[name]
    return {
        name: columns[name].swapaxes(1, 2) if _ITEM_VALUES[name][1] else columns[name]
        for name in names
    }


def shadow_tile_uniforms(item: DrawItem, tile: Any) -> dict[str, Any]:
    """The depth pass's uniforms for one object and one shadow tile (SPEC section 14).

    Parameters
    ----------
    item : DrawItem
    tile : glshade.shadows.ShadowTile

    Returns
    -------
    dict of str to Any
        By GLSL name.
    """
    clip, texel = tile.relative(item.centre)
    return {
        "u_shadow_clip_from_object": (clip @ item.world_from_local).T,  # GL reads columns
        "u_shadow_depth_from_object": (texel @ item.world_from_local)[2],
    }


def item_shadow_uniforms(item: DrawItem, maps: Any) -> dict[str, Any]:
    """The lookup's per-object uniform: each tile's texel_from_world relative to the
    object's centre (shadow.glsl).

    Parameters
    ----------
    item : DrawItem
    maps : glshade.shadows.ShadowMaps

    Returns
    -------
    dict of str to Any
    """
    cached = _ITEM_SHADOW_UNIFORMS.get(item)
    if cached is None:
        matrices = np.array([tile.relative(item.centre)[1].T for tile in maps.tiles])
        cached = {"u_shadow_texel_from_world": matrices}  # GL reads columns
        _ITEM_SHADOW_UNIFORMS[item] = cached
    return cached


_ITEM_SHADOW_UNIFORMS: weakref.WeakKeyDictionary[DrawItem, dict[str, Any]] = (
    weakref.WeakKeyDictionary()
)
