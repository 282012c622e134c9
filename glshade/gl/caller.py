"""A caller's own moderngl context: its GL state kept, its framebuffer or a texture filled.

``Renderer(context=ctx)`` draws on a context glshade did not make (a viewer's window, a
simulator's EGL context). Every public call of such a renderer reads the context's state
listed in :class:`GLState` first, sets the values glshade's frames assume (GL's defaults:
each table's entry value, ``GLState.enter``), and puts every one of them back as it was
when it returns or raises. moderngl's record of the bound framebuffer (``ctx.fbo``) is
put back too. The context is left current on the calling thread. The frame is drawn in
glshade's own framebuffers and read back, as ``Renderer.render`` does; ``render_to`` and
``render_texture`` then upload that image (a round trip through the CPU, so the caller
gets exactly its values).

Not kept, because glshade never changes it (or only while the caps that use it are off):
the stencil functions and operations, the blend colour, the line width and point size,
sampler objects, image units, indexed buffer bindings (uniform and transform feedback
bases), the bound transform feedback object, texture bindings other than
``GL_TEXTURE_2D``, and units glshade never binds (past ``TEXTURE_UNITS``, but moderngl's
default unit). moderngl's cached enable flags (``ctx.enable_only``'s record) are left as
glshade's calls last set them; GL's own are restored.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

import moderngl
import numpy as np

from ..image import Image
from .rawgl import GL_ARRAY_BUFFER, GL_LOWER_LEFT, GL_ZERO_TO_ONE, RawGL

GL_NEGATIVE_ONE_TO_ONE = 0x935E
GL_CLIP_ORIGIN = 0x935C
GL_CLIP_DEPTH_MODE = 0x935D
GL_TEXTURE0 = 0x84C0
GL_TEXTURE_2D = 0x0DE1
GL_TRANSFORM_FEEDBACK_BUFFER = 0x8C8E
GL_DRAW_FRAMEBUFFER = 0x8CA9
GL_READ_FRAMEBUFFER = 0x8CA8
GL_RENDERBUFFER = 0x8D41
GL_DRAW_INDIRECT_BUFFER = 0x8F3F
GL_DRAW_INDIRECT_BUFFER_BINDING = 0x8F43
GL_FRONT_AND_BACK = 0x0408

# caps (glIsEnabled) and the value each has on entry to a glshade call: GL's default
CAPS = {
    "blend": (0x0BE2, False),
    "color_logic_op": (0x0BF2, False),
    "cull_face": (0x0B44, False),
    "depth_clamp": (0x864F, False),
    "depth_test": (0x0B71, False),
    "dither": (0x0BD0, True),
    "framebuffer_srgb": (0x8DB9, False),
    "multisample": (0x809D, True),
    "polygon_offset_fill": (0x8037, False),
    "primitive_restart": (0x8F9D, False),
    "program_point_size": (0x8642, False),
    "rasterizer_discard": (0x8C89, False),
    "sample_alpha_to_coverage": (0x809E, False),
    "sample_alpha_to_one": (0x809F, False),
    "sample_coverage": (0x80A0, False),
    "sample_mask": (0x8E51, False),
    "scissor_test": (0x0C11, False),
    "stencil_test": (0x0B90, False),
}

# integer state: (glGet enum, values, the value on entry or None: left as the caller had it)
INTEGERS: dict[str, tuple[int, int, tuple[int, ...] | None]] = {
    "draw_framebuffer": (0x8CA6, 1, None),
    "read_framebuffer": (0x8CAA, 1, None),
    "renderbuffer": (0x8CA7, 1, None),
    "viewport": (0x0BA2, 4, None),
    "scissor_box": (0x0C10, 4, None),
    "depth_func": (0x0B74, 1, (0x0201,)),  # GL_LESS
    "front_face": (0x0B46, 1, (0x0901,)),  # GL_CCW
    "cull_face_mode": (0x0B45, 1, (0x0405,)),  # GL_BACK
    "polygon_mode": (0x0B40, 2, (0x1B02, 0x1B02)),  # GL_FILL (front, back)
    "provoking_vertex": (0x8E4F, 1, (0x8E4E,)),  # GL_LAST_VERTEX_CONVENTION
    "current_program": (0x8B8D, 1, None),
    "vertex_array": (0x85B5, 1, None),
    "array_buffer": (0x8894, 1, None),
    "transform_feedback_buffer": (0x8C8F, 1, None),
    "active_texture": (0x84E0, 1, None),
    "pack_alignment": (0x0D05, 1, (4,)),
    "pack_row_length": (0x0D02, 1, (0,)),
    "pack_skip_rows": (0x0D03, 1, (0,)),
    "pack_skip_pixels": (0x0D04, 1, (0,)),
    "unpack_alignment": (0x0CF5, 1, (4,)),
    "unpack_row_length": (0x0CF2, 1, (0,)),
    "unpack_skip_rows": (0x0CF3, 1, (0,)),
    "unpack_skip_pixels": (0x0CF4, 1, (0,)),
}
# state read with one glGet per value and set with one call: (the glGet enums, the value on
# entry or None); the shadow pass blends with MIN, the coverage pass ORs (logic op)
SEPARATE: dict[str, tuple[tuple[int, ...], tuple[int, ...] | None]] = {
    # GL_BLEND_SRC_RGB, GL_BLEND_DST_RGB, GL_BLEND_SRC_ALPHA, GL_BLEND_DST_ALPHA
    "blend_func": ((0x80C9, 0x80C8, 0x80CB, 0x80CA), None),
    "blend_equation": ((0x8009, 0x883D), None),  # GL_BLEND_EQUATION_RGB, _ALPHA
    "logic_op_mode": ((0x0BF0,), None),  # GL_LOGIC_OP_MODE
}
BOOLEANS: dict[str, tuple[int, int, tuple[int, ...] | None]] = {
    "depth_writemask": (0x0B72, 1, (1,)),
    "color_writemask": (0x0C23, 4, (1, 1, 1, 1)),
}
DOUBLES: dict[str, tuple[int, int, tuple[float, ...] | None]] = {
    "color_clear_value": (0x0C22, 4, None),
    "depth_clear_value": (0x0B73, 1, None),
    "depth_range": (0x0B70, 2, (0.0, 1.0)),
}
_PIXEL_STORE = {  # glPixelStorei's names are the glGet enums
    name: INTEGERS[name][0] for name in INTEGERS if name.startswith(("pack_", "unpack_"))
}
# the texture units a glshade call binds: below TEXTURE_UNITS (a material's maps, the
# error budget's tables, the seed's two: 7 at most in one program), and moderngl's
# ctx.default_texture_unit, which its uploads and reads use; reading all of a context's
# units (192 on llvmpipe) cost 10 ms a call
TEXTURE_UNITS = 16


class GLState:
    """The state of one context that a glshade call may change, read with glGet.

    Parameters
    ----------
    ctx : moderngl.Context
        The context, current on the calling thread.
    gl : RawGL
        Its raw bindings.

    Attributes
    ----------
    values : dict of str to tuple
        By the names of CAPS, INTEGERS, SEPARATE, BOOLEANS and DOUBLES, plus ``"textures_2d"`` (the
        GL_TEXTURE_2D bound on each unit of ``units``), where the context has
        glClipControl, ``"clip_control"`` (origin, depth mode), and from GL 4.0 on,
        ``"draw_indirect_buffer"`` (the multi-draws' commands are read from one).
    units : tuple of int
        The texture units kept: those below TEXTURE_UNITS and moderngl's default one.
    """

    def __init__(self, ctx: moderngl.Context, gl: RawGL) -> None:
        self.ctx = ctx
        self.gl = gl
        # moderngl's record of the bound framebuffer: the Python object (None on a
        # standalone context until a framebuffer is used) and the one its C side draws on
        self.fbo = ctx.fbo, ctx.mglo.fbo
        self.values: dict[str, tuple[Any, ...]] = {}
        for name, (cap, _) in CAPS.items():
            self.values[name] = (bool(gl.glIsEnabled(cap)),)
        for table, kind in ((INTEGERS, ctypes.c_int), (BOOLEANS, ctypes.c_ubyte)):
            getter = gl.glGetIntegerv if kind is ctypes.c_int else gl.glGetBooleanv
            for name, (enum, n, _) in table.items():
                buffer = (kind * n)()
                getter(enum, buffer)
                self.values[name] = tuple(int(v) for v in buffer)
        for name, (enums, _) in SEPARATE.items():
            self.values[name] = tuple(self._integer(enum) for enum in enums)
        for name, (enum, n, _) in DOUBLES.items():
            doubles = (ctypes.c_double * n)()
            gl.glGetDoublev(enum, doubles)
            self.values[name] = tuple(doubles)
        if gl.functions["glClipControl"]:
            self.values["clip_control"] = (self._integer(GL_CLIP_ORIGIN),) + (
                self._integer(GL_CLIP_DEPTH_MODE),
            )
        if ctx.version_code >= 400:  # GL 4.0's indirect draws (glshade.gl.instancing's)
            binding = self._integer(GL_DRAW_INDIRECT_BUFFER_BINDING)
            self.values["draw_indirect_buffer"] = (binding,)
        self.units = tuple(sorted({*range(TEXTURE_UNITS), int(ctx.default_texture_unit)}))
        textures = []
        for unit in self.units:
            gl.glActiveTexture(GL_TEXTURE0 + unit)
            textures.append(self._integer(0x8069))  # GL_TEXTURE_BINDING_2D
        gl.glActiveTexture(self.values["active_texture"][0])
        self.values["textures_2d"] = tuple(textures)

    def _integer(self, enum: int) -> int:
        value = ctypes.c_int()
        self.gl.glGetIntegerv(enum, ctypes.byref(value))
        return value.value

    def enter(self, reversed_z: bool) -> None:
        """Set the values glshade's frames assume (each table's entry value, and the clip
        control ``reversed_z`` asks for); the rest stays as the caller had it.

        Parameters
        ----------
        reversed_z : bool
            The renderer's depth convention (``set_clip_control``).
        """
        state: dict[str, tuple[Any, ...]] = {name: (on,) for name, (_, on) in CAPS.items()}
        tables: tuple[dict[str, tuple[int, int, tuple[Any, ...] | None]], ...]
        tables = (INTEGERS, BOOLEANS, DOUBLES)
        for table in tables:
            state.update({n: entry for n, (_, _, entry) in table.items() if entry is not None})
        state.update({n: entry for n, (_, entry) in SEPARATE.items() if entry is not None})
        self._apply(state)
        set_clip_control(self.gl, reversed_z)

    def restore(self) -> None:
        """Put every value back as it was read, and moderngl's bound framebuffer."""
        self.ctx.fbo, self.ctx.mglo.fbo = self.fbo  # the raw values below are what GL holds
        self._apply(self.values)
        gl = self.gl
        for unit, texture in zip(self.units, self.values["textures_2d"], strict=True):
            gl.glActiveTexture(GL_TEXTURE0 + unit)
            gl.glBindTexture(GL_TEXTURE_2D, texture)
        gl.glActiveTexture(self.values["active_texture"][0])
        if "clip_control" in self.values:
            gl.glClipControl(*self.values["clip_control"])
        if "draw_indirect_buffer" in self.values:
            gl.glBindBuffer(GL_DRAW_INDIRECT_BUFFER, self.values["draw_indirect_buffer"][0])

    def _apply(self, values: dict[str, tuple[Any, ...]]) -> None:
        """Set the named values (any subset of the tables' names) with GL's setters."""
        gl = self.gl
        for name, (cap, _) in CAPS.items():
            if name in values:
                (gl.glEnable if values[name][0] else gl.glDisable)(cap)
        setters: dict[str, Callable[[tuple[Any, ...]], None]] = {
            "draw_framebuffer": lambda v: gl.glBindFramebuffer(GL_DRAW_FRAMEBUFFER, v[0]),
            "read_framebuffer": lambda v: gl.glBindFramebuffer(GL_READ_FRAMEBUFFER, v[0]),
            "renderbuffer": lambda v: gl.glBindRenderbuffer(GL_RENDERBUFFER, v[0]),
            "viewport": lambda v: gl.glViewport(*v),
            "scissor_box": lambda v: gl.glScissor(*v),
            "depth_func": lambda v: gl.glDepthFunc(v[0]),
            "front_face": lambda v: gl.glFrontFace(v[0]),
            "cull_face_mode": lambda v: gl.glCullFace(v[0]),
            "polygon_mode": lambda v: gl.glPolygonMode(GL_FRONT_AND_BACK, v[0]),
            "provoking_vertex": lambda v: gl.glProvokingVertex(v[0]),
            "current_program": lambda v: gl.glUseProgram(v[0]),
            "vertex_array": lambda v: gl.glBindVertexArray(v[0]),
            "array_buffer": lambda v: gl.glBindBuffer(GL_ARRAY_BUFFER, v[0]),
            "transform_feedback_buffer": (
                lambda v: gl.glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, v[0])
            ),
            "active_texture": lambda v: gl.glActiveTexture(v[0]),
            "depth_writemask": lambda v: gl.glDepthMask(v[0]),
            "color_writemask": lambda v: gl.glColorMask(*v),
            "color_clear_value": lambda v: gl.glClearColor(*v),
            "depth_clear_value": lambda v: gl.glClearDepth(v[0]),
            "depth_range": lambda v: gl.glDepthRange(*v),
            "blend_func": lambda v: gl.glBlendFuncSeparate(*v),
            "blend_equation": lambda v: gl.glBlendEquationSeparate(*v),
            "logic_op_mode": lambda v: gl.glLogicOp(v[0]),
        }
        setters.update(
            {name: functools.partial(_pixel_store, gl, enum) for name, enum in _PIXEL_STORE.items()}
        )
        for name, setter in setters.items():
            if name in values:
                setter(values[name])


def _pixel_store(gl: RawGL, enum: int, value: tuple[Any, ...]) -> None:
    gl.glPixelStorei(enum, value[0])


def set_clip_control(gl: RawGL, reversed_z: bool) -> None:
    """The clip convention of a renderer's frames: zero-to-one depth for reversed-Z, GL's
    default (negative one to one) otherwise; a context without glClipControl has only
    the default.

    Parameters
    ----------
    gl : RawGL
    reversed_z : bool
    """
    if gl.functions["glClipControl"]:
        gl.glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE if reversed_z else GL_NEGATIVE_ONE_TO_ONE)


P = ParamSpec("P")
R = TypeVar("R")


def keeps_caller_state(method: Callable[P, R]) -> Callable[P, R]:
    """Decorate a Renderer method that calls GL: on a caller's context (``owns_context``
    false) the state of :class:`GLState` is read before, set as glshade assumes, and
    restored after, once for the outermost such call.

    Parameters
    ----------
    method : callable
        A method of Renderer.

    Returns
    -------
    callable
        The method, wrapped (``__wrapped__`` is the method itself).
    """

    @functools.wraps(method)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        renderer: Any = args[0]
        if renderer.owns_context or renderer.__dict__.get("_caller_state") is not None:
            return method(*args, **kwargs)
        renderer.make_current()
        saved = renderer._caller_state = GLState(renderer.ctx, renderer.gl)
        try:
            saved.enter(renderer.reversed_z)
            return method(*args, **kwargs)
        finally:
            renderer._caller_state = None
            saved.restore()

    return wrapper


def _rgba(image: Image) -> np.ndarray:
    """The image as GL's rows (bottom first) of RGBA float32: colour and coverage."""
    rgba = np.empty((*image.color.shape[:2], 4), dtype=np.float32)
    rgba[:, :, :3] = image.color
    rgba[:, :, 3] = image.mask
    return np.ascontiguousarray(rgba[::-1])


def image_texture(ctx: moderngl.Context, image: Image) -> moderngl.Texture:
    """A new RGBA float32 texture of ``image`` on ``ctx``: RGB its colour, A its coverage
    (1 where an object was drawn, 0 on the background), rows as GL's (the image's
    bottom row first), nearest-filtered. The caller owns it (and releases it).

    Parameters
    ----------
    ctx : moderngl.Context
    image : Image

    Returns
    -------
    moderngl.Texture
    """
    rows, cols = image.mask.shape
    texture = ctx.texture((cols, rows), 4, _rgba(image).tobytes(), dtype="f4")
    texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
    return texture


def write_framebuffer(
    ctx: moderngl.Context, framebuffer: moderngl.Framebuffer, image: Image
) -> None:
    """Copy ``image`` into ``framebuffer``'s colour buffers (those its draw buffers name):
    RGB its colour, A its coverage, as ``image_texture``; a float32 framebuffer receives
    the image's values exactly, a normalised one as GL converts them.

    Parameters
    ----------
    ctx : moderngl.Context
        The framebuffer's context.
    framebuffer : moderngl.Framebuffer
        Of the image's size (width N, height M).

    image : Image

    Raises
    ------
    ValueError
        ``framebuffer`` is not a moderngl Framebuffer of this context and this size.
    """
    if not isinstance(framebuffer, moderngl.Framebuffer):
        raise ValueError(
            f"framebuffer: expected a moderngl.Framebuffer, got {type(framebuffer).__name__}"
        )
    if framebuffer.ctx is not ctx:
        raise ValueError("framebuffer: it belongs to another context than the renderer's")
    rows, cols = image.mask.shape
    if tuple(framebuffer.size) != (cols, rows):
        raise ValueError(
            f"framebuffer: its size (width, height) is {tuple(framebuffer.size)}, "
            f"the scene's camera is ({cols}, {rows})"
        )
    texture = image_texture(ctx, image)
    source = ctx.framebuffer(color_attachments=[texture])
    try:
        ctx.copy_framebuffer(framebuffer, source)
    finally:
        source.release()
        texture.release()
