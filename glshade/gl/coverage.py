"""Each object's mask as it alone would render, for many objects in one pass: the
coverage pass (a BOP frame's amodal masks, ``glshade.bop.render_frame``).

Every object is drawn with no depth test into an unsigned integer target (the red of
RGBA32UI), each fragment writing the
object's bit (``1 << j``) with GL's logic op OR, so a pixel ends with the bits of every
object that covers its centre: ``BITS`` objects a pass, more passes beyond. Each object is
drawn as ``Renderer.render`` draws it alone: the DrawItem of ``prepare_frame`` of a scene
of that object only (its own near and far planes, clip matrix and culling), through the
same clip position (shaders/camera.glsl's ``clip_position``), and its mask is kept
inside that render's box (``screen_box``), outside which a render reads nothing. So the
masks are that render's ``mask``, bit for bit, without shading, readback or placing a
colour and depth image per object.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import moderngl
import numpy as np

from ..prepare import layout_kind, prepare_frame, screen_box
from ..scene import RenderOptions, Scene
from .binding import item_uniforms
from .program import program_key
from .rawgl import GL_COLOR_LOGIC_OP, GL_OR

if TYPE_CHECKING:
    from .renderer import Renderer

BITS = 32  # objects a pass: the bits of one texel's red


def coverage_masks(
    renderer: Renderer, scene: Scene, indices: Sequence[int], opts: RenderOptions
) -> list[np.ndarray]:
    """The masks of ``scene``'s objects ``indices``, each as
    ``renderer.render(scene.replace(objects=[scene.items[k]]), opts).mask`` gives it.

    Parameters
    ----------
    renderer : Renderer
        Current (``Renderer._begin`` made it so).
    scene : Scene
        An undistorted camera (a distorted one's render is remapped, SPEC section 16).
    indices : sequence of int
        Objects of ``scene``.
    opts : RenderOptions
        The options the renders alone would have; not the seed preset (its own
        scanline program, SPEC section 6).

    Returns
    -------
    list of (M, N) bool
        One new C-contiguous array per index, row 0 at the top.
    """
    rows, cols = scene.camera.rows, scene.camera.cols
    masks = [np.zeros((rows, cols), dtype=bool) for _ in indices]
    program = renderer.programs.get(program_key(opts, scene.light_counts, role="coverage"))
    bit = program["u_bit"]
    clip = program["u_clip_from_object"]
    assert isinstance(bit, moderngl.Uniform) and isinstance(clip, moderngl.Uniform)
    kind = layout_kind(opts)
    ctx, gl = renderer.ctx, renderer.gl
    target = renderer._framebuffer(rows, cols, "u4", 1)  # kept, as the renders' targets are
    fbo = target.fbo
    raw = target.scratch(0, 1, "u4")
    try:
        fbo.use()
        ctx.viewport = (0, 0, cols, rows)
        ctx.disable(moderngl.DEPTH_TEST)
        gl.glEnable(GL_COLOR_LOGIC_OP)
        gl.glLogicOp(GL_OR)
        for start in range(0, len(indices), BITS):
            group = list(indices)[start : start + BITS]
            frames, boxes = [], []
            for k in group:
                alone = scene.replace(objects=[scene.items[k]])
                frames.append(prepare_frame(alone, opts, renderer.reversed_z))
                boxes.append(screen_box(alone, frames[-1]))
            drawn = [box for box in boxes if box[2] > 0 and box[3] > 0]
            if not drawn:
                continue  # none covers anything (as their renders' empty boxes read nothing)
            x0, y0 = min(b[0] for b in drawn), min(b[1] for b in drawn)
            x1, y1 = max(b[0] + b[2] for b in drawn), max(b[1] + b[3] for b in drawn)
            union = (x0, y0, x1 - x0, y1 - y0)  # all that is read: all that need be cleared
            fbo.clear(0.0, 0.0, 0.0, 0.0, viewport=union)
            for j, (frame, box) in enumerate(zip(frames, boxes, strict=True)):
                if not frame.items or box[2] <= 0 or box[3] <= 0:
                    continue  # it covers nothing (as its render's empty box reads nothing)
                item = frame.items[0]
                buffers = renderer._buffers(item.mesh, item.material)
                vao = buffers.vertex_array(item.mesh, kind, program, None, item.material)
                bit.write(np.uint32(1 << j).tobytes())
                clip.write(np.asarray(item_uniforms(item)["u_clip_from_object"], "f4").tobytes())
                renderer._cull(item)
                vao.render(moderngl.TRIANGLES, vertices=3 * len(item.mesh.faces))
            ctx.disable(moderngl.CULL_FACE)
            gl.read_rect(fbo, 0, union, raw, 1, "u4")  # the boxes' only
            error = ctx.error
            if error != "GL_NO_ERROR":
                raise RuntimeError(f"OpenGL error after the coverage pass: {error}")
            bits = raw[::-1, :, 0]  # GL's first row is the bottom
            for j, (x, y, w, h) in enumerate(boxes):
                if w > 0 and h > 0:
                    top = rows - y - h  # the box in rows from the top
                    inside = bits[top : top + h, x : x + w]
                    mask = masks[start + j][top : top + h, x : x + w]
                    np.not_equal(inside & np.uint32(1 << j), 0, out=mask)
    finally:
        gl.glDisable(GL_COLOR_LOGIC_OP)
    return masks
