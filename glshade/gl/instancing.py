"""Instanced draws: many objects that share a mesh and a program in one draw call.

Each object of a crowd otherwise costs a program bind, a dozen uniform writes and a draw.
Objects next to each other in the draw order that share a vertex array (one mesh, one
program) and a culling sign are drawn as one instanced draw instead; their per-object
uniforms (``binding.item_uniforms``: the matrices, the camera and the point lights
relative to the object's own centre, its material and index) go into one RGBA32F table
uploaded once per frame, one row per instance, which an INSTANCED program
(``program.program_key(..., instanced=True)``, shaders/instancing_vertex.glsl) reads by
``texelFetch`` at ``gl_InstanceID``. The table holds the float32 values the uniforms
would, so an instanced draw's pixels are those of the objects drawn one by one: only
neighbours in the draw order are grouped (the first drawn keeps winning a depth tie), and
precision is the same (each object's positions are still relative to its own centre,
subtracted in float64, SPEC section 8).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .binding import item_uniforms

if TYPE_CHECKING:
    from ..prepare import DrawItem, Frame
    from ..scene import RenderOptions, Scene

__all__ = [
    "FIXED_TEXELS",
    "INSTANCE_UNIT",
    "MAX_INSTANCED_LIGHTS",
    "MIN_INSTANCES",
    "frame_instanceable",
    "instance_table",
    "item_instanceable",
    "runs",
]

INSTANCE_UNIT = 6  # the table's texture unit (materials use units 0 to 2, shadows 7)
MIN_INSTANCES = 2  # a run this long is drawn instanced: one object gains nothing
FIXED_TEXELS = 15  # texels of a row before the point lights (shaders/instancing_vertex.glsl)
# point lights an instanced draw takes: each is a flat varying of the fragment stage, and
# 16 + 3 x 8 components leave room for the shaders' own within GL 3.3's least 64
MAX_INSTANCED_LIGHTS = 8


def frame_instanceable(scene: Scene, opts: RenderOptions, frame: Frame, model: Any) -> bool:
    """Whether this frame's draws may be instanced: depth-tested draws of whole objects
    (no painter's order, no error budget's split), no shadow maps, spot lights or
    orthographic camera (their per-object uniforms are not in the table), at most
    MAX_INSTANCED_LIGHTS point lights, glshade's own lighting (a ShadingModel's text is
    the user's).

    Parameters
    ----------
    scene : Scene
    opts : RenderOptions
        The frame's options, as its passes use them (a budget that does not pay is gone).
    frame : Frame
    model : ShadingModel or None

    Returns
    -------
    bool
    """
    return (
        opts.visibility != "painter"
        and opts.max_error is None
        and (frame.shadows is None or not frame.shadows.tiles)
        and not frame.orthographic
        and scene.light_counts[2] == 0
        and scene.light_counts[0] <= MAX_INSTANCED_LIGHTS
        and model is None
    )


def item_instanceable(item: DrawItem) -> bool:
    """Whether an object may be one instance of a draw: its material is uniform and
    untextured (per-vertex coefficients are attributes, textures are bound per object).

    Parameters
    ----------
    item : DrawItem

    Returns
    -------
    bool
    """
    material = item.material
    return not material.per_vertex and not material.maps[0]


def instance_table(items: Sequence[DrawItem]) -> np.ndarray:
    """The rows of ``items``' instances: each its ``item_uniforms`` cast to float32, the
    texels shaders/instancing_vertex.glsl reads.

    Parameters
    ----------
    items : sequence of DrawItem
        Of one frame (the same number of point lights), in the order drawn.

    Returns
    -------
    numpy.ndarray
        (len(items), FIXED_TEXELS + lights, 4) float32.

    Examples
    --------
    >>> instance_table([]).shape
    (0, 15, 4)
    """
    n_lights = len(items[0].light_position) if items else 0
    table = np.zeros((len(items), FIXED_TEXELS + n_lights, 4), dtype=np.float64)
    if not items:
        return table.astype(np.float32)
    values = [item_uniforms(item) for item in items]

    def column(name: str) -> np.ndarray:
        """Every item's value of uniform ``name``, stacked (float64)."""
        return np.array([v[name] for v in values], dtype=np.float64)

    table[:, 0:4] = column("u_clip_from_object")  # transposed: row i is GL's column i
    table[:, 4:8] = column("u_world_from_object")
    table[:, 8:11, :3] = column("u_normal_from_object")
    for texel, (xyz, w) in enumerate(
        (("u_camera_position", "u_eps_distance"), ("u_ka", "u_ncoeff"), ("u_kd", "u_object_index")),
        start=11,
    ):
        table[:, texel, :3] = column(xyz)
        table[:, texel, 3] = column(w)
    table[:, 14, :3] = column("u_ks")
    table[:, FIXED_TEXELS:, :3] = column("u_light_position")
    return table.astype(np.float32)


def runs(keys: Sequence[Hashable | None]) -> list[tuple[int, int]]:
    """The (start, stop) of each run of at least MIN_INSTANCES equal keys next to each
    other; a None key is never part of a run.

    Parameters
    ----------
    keys : sequence of hashable or None
        One per draw, in draw order: what must be shared to draw as one.

    Returns
    -------
    list of (int, int)

    Examples
    --------
    >>> runs(["a", "a", "b", None, None, "a", "a", "a"])
    [(0, 2), (5, 8)]
    """
    out = []
    start = 0
    for k in range(1, len(keys) + 1):
        if k == len(keys) or keys[k] != keys[start] or keys[k] is None:
            if keys[start] is not None and k - start >= MIN_INSTANCES:
                out.append((start, k))
            start = k
    return out
