"""The few OpenGL calls moderngl does not wrap, through ctypes: glClipControl and a
GL_DEPTH_COMPONENT32F depth buffer, for reversed-Z depth; glReadPixels of a rectangle
into a larger array (GL_PACK_ROW_LENGTH), for reading back the covered box only; the
glGet and state calls that keep a caller's context as it was (``glshade.gl.caller``).

Function addresses come from the context's own loader (glcontext's EGL context or our
OSMesa loader), so they belong to the context moderngl drives.
"""

from __future__ import annotations

import ctypes
from typing import Any

import moderngl

GL_RENDERBUFFER = 0x8D41
GL_FRAMEBUFFER = 0x8D40
GL_DEPTH_ATTACHMENT = 0x8D00
GL_DEPTH_COMPONENT32F = 0x8CAC
GL_LOWER_LEFT = 0x8CA1
GL_ZERO_TO_ONE = 0x935F
GL_DEPTH_BUFFER_BIT = 0x100
GL_COLOR_BUFFER_BIT = 0x4000
GL_READ_FRAMEBUFFER = 0x8CA8
GL_COLOR_ATTACHMENT0 = 0x8CE0
GL_PACK_ROW_LENGTH = 0x0D02
GL_PACK_ALIGNMENT = 0x0D05
GL_SCISSOR_TEST = 0x0C11
GL_COLOR_LOGIC_OP = 0x0BF2
GL_OR = 0x1507
GL_COLOR = 0x1800
GL_ARRAY_BUFFER = 0x8892
GL_TRIANGLES = 0x0004
GL_INT = 0x1404
GL_UNSIGNED_INT = 0x1405
GL_FLOAT = 0x1406
# (components, dtype) -> (format, type) for glReadPixels
READ_FORMATS = {
    (4, "f4"): (0x1908, 0x1406),  # GL_RGBA, GL_FLOAT
    (3, "f1"): (0x1907, 0x1401),  # GL_RGB, GL_UNSIGNED_BYTE
    (1, "i4"): (0x8D94, 0x1404),  # GL_RED_INTEGER, GL_INT
    (1, "u4"): (0x8D94, 0x1405),  # GL_RED_INTEGER, GL_UNSIGNED_INT
}

_u = ctypes.c_uint
_i = ctypes.c_int
_PROTOTYPES: dict[str, tuple[Any, ...]] = {
    "glClipControl": (None, _u, _u),
    "glGenRenderbuffers": (None, _i, ctypes.POINTER(_u)),
    "glDeleteRenderbuffers": (None, _i, ctypes.POINTER(_u)),
    "glBindRenderbuffer": (None, _u, _u),
    "glRenderbufferStorage": (None, _u, _u, _i, _i),
    "glRenderbufferStorageMultisample": (None, _u, _i, _u, _i, _i),
    "glBindFramebuffer": (None, _u, _u),
    "glFramebufferRenderbuffer": (None, _u, _u, _u, _u),
    "glClearDepth": (None, ctypes.c_double),
    "glClear": (None, _u),
    "glDepthMask": (None, ctypes.c_ubyte),
}
_REVERSED_Z = tuple(_PROTOTYPES)
_PROTOTYPES.update(
    {
        "glReadPixels": (None, _i, _i, _i, _i, _u, _u, ctypes.c_void_p),
        "glPixelStorei": (None, _u, _i),
        "glReadBuffer": (None, _u),
        "glColorMask": (None, ctypes.c_ubyte, ctypes.c_ubyte, ctypes.c_ubyte, ctypes.c_ubyte),
        "glScissor": (None, _i, _i, _i, _i),
        "glEnable": (None, _u),
        "glDisable": (None, _u),
        "glLogicOp": (None, _u),
        # an extra output cleared on the frame's own framebuffer, inside its scissor
        "glClearBufferiv": (None, _u, _i, ctypes.POINTER(_i)),
        "glClearBufferfv": (None, _u, _i, ctypes.POINTER(ctypes.c_float)),
        # a crowd's draw commands one at a time below GL 4.3 (glshade.gl.instancing): the
        # base instance is the offset of the instanced attributes
        "glVertexAttribPointer": (None, _u, _i, _u, ctypes.c_ubyte, _i, ctypes.c_void_p),
        "glVertexAttribIPointer": (None, _u, _i, _u, _i, ctypes.c_void_p),
        "glDrawElementsInstancedBaseVertex": (None, _u, _i, _u, ctypes.c_void_p, _i, _i),
    }
)
# what a caller's context's state is read and restored with (glshade.gl.caller.GLState)
_PROTOTYPES.update(
    {
        "glGetIntegerv": (None, _u, ctypes.POINTER(_i)),
        "glGetFloatv": (None, _u, ctypes.POINTER(ctypes.c_float)),
        "glGetDoublev": (None, _u, ctypes.POINTER(ctypes.c_double)),
        "glGetBooleanv": (None, _u, ctypes.POINTER(ctypes.c_ubyte)),
        "glIsEnabled": (ctypes.c_ubyte, _u),
        "glViewport": (None, _i, _i, _i, _i),
        "glDepthFunc": (None, _u),
        "glBlendFuncSeparate": (None, _u, _u, _u, _u),
        "glBlendEquationSeparate": (None, _u, _u),
        "glDepthRange": (None, ctypes.c_double, ctypes.c_double),
        "glClearColor": (None, ctypes.c_float, ctypes.c_float, ctypes.c_float, ctypes.c_float),
        "glFrontFace": (None, _u),
        "glCullFace": (None, _u),
        "glPolygonMode": (None, _u, _u),
        "glProvokingVertex": (None, _u),
        "glUseProgram": (None, _u),
        "glBindVertexArray": (None, _u),
        "glBindBuffer": (None, _u, _u),
        "glActiveTexture": (None, _u),
        "glBindTexture": (None, _u, _u),
        "glIsProgram": (ctypes.c_ubyte, _u),
        "glIsFramebuffer": (ctypes.c_ubyte, _u),
        "glIsBuffer": (ctypes.c_ubyte, _u),
        "glIsTexture": (ctypes.c_ubyte, _u),
    }
)


class RawGL:
    """ctypes bindings of _PROTOTYPES for one context; missing functions are None.

    A function is called as an attribute (``gl.glClear(...)``); one the context lacks
    raises AttributeError.

    Parameters
    ----------
    ctx : moderngl.Context
        Whose loader gives the functions' addresses.
    """

    def __init__(self, ctx: moderngl.Context) -> None:
        load = ctx.mglo._context.load_opengl_function
        self.functions: dict[str, Any] = {}
        for name, (restype, *argtypes) in _PROTOTYPES.items():
            address = load(name)
            prototype = ctypes.CFUNCTYPE(restype, *argtypes)
            self.functions[name] = prototype(address) if address else None

    def __getattr__(self, name: str) -> Any:
        fn = self.__dict__["functions"].get(name)
        if fn is None:
            raise AttributeError(f"{name} is not available in this OpenGL context")
        return fn

    @property
    def has_reversed_z(self) -> bool:
        """glClipControl (GL 4.5 or ARB_clip_control) and float depth are available."""
        return all(self.functions[name] for name in _REVERSED_Z)

    def read_rect(
        self,
        fbo: moderngl.Framebuffer,
        attachment: int,
        box: tuple[int, int, int, int],
        into: Any,
        components: int,
        dtype: str,
    ) -> None:
        """Read the window rectangle ``box`` (x, y, w, h) of colour attachment
        ``attachment`` into the same rectangle of ``into``, a C-contiguous (rows, cols,
        components) array in GL's row order (first row at the bottom).

        Parameters
        ----------
        fbo : moderngl.Framebuffer
            Read from.
        attachment : int
            The colour attachment's index.
        box : (int, int, int, int)
            x, y, width, height in GL window pixels (y up); an empty box reads nothing.
        into : numpy.ndarray
            (rows, cols, components), C-contiguous, of ``dtype``.
        components : int
            4 (RGBA float), 3 (RGB bytes) or 1 (red integer).
        dtype : str
            ``"f4"``, ``"f1"`` (unsigned bytes), ``"i4"`` or ``"u4"``, with ``components`` as
            READ_FORMATS pairs them.
        """
        x, y, w, h = box
        if w <= 0 or h <= 0:
            return
        cols = into.shape[1]
        fmt, typ = READ_FORMATS[components, dtype]
        offset = (y * cols + x) * components * into.itemsize
        self.glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo.glo)
        self.glReadBuffer(GL_COLOR_ATTACHMENT0 + attachment)
        self.glPixelStorei(GL_PACK_ALIGNMENT, 1)
        self.glPixelStorei(GL_PACK_ROW_LENGTH, cols)
        try:
            self.glReadPixels(x, y, w, h, fmt, typ, ctypes.c_void_p(into.ctypes.data + offset))
        finally:
            self.glPixelStorei(GL_PACK_ROW_LENGTH, 0)


class FloatDepthBuffer:
    """A GL_DEPTH_COMPONENT32F renderbuffer attached to a moderngl framebuffer.

    Parameters
    ----------
    gl : RawGL
        The context's bindings (``has_reversed_z``).
    fbo : moderngl.Framebuffer
        Gets the renderbuffer as its depth attachment.
    size : (int, int)
        Width and height in pixels.
    samples : int
        Multisample count (0: none).
    """

    def __init__(
        self, gl: RawGL, fbo: moderngl.Framebuffer, size: tuple[int, int], samples: int = 0
    ) -> None:
        self.gl = gl
        name = _u(0)
        gl.glGenRenderbuffers(1, ctypes.byref(name))
        self.name = name.value
        gl.glBindRenderbuffer(GL_RENDERBUFFER, self.name)
        gl.glRenderbufferStorageMultisample(
            GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT32F, size[0], size[1]
        )
        gl.glBindRenderbuffer(GL_RENDERBUFFER, 0)
        gl.glBindFramebuffer(GL_FRAMEBUFFER, fbo.glo)
        gl.glFramebufferRenderbuffer(
            GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, self.name
        )

    def clear(self, depth: float, color: tuple[float, float, float, float] | None = None) -> None:
        """Enable depth writes and clear the bound framebuffer's depth and, given
        ``color``, its colour attachments too, in the same glClear.

        moderngl does not know this attachment: its use() turns depth writes off for a
        framebuffer it made without one, so this runs after every use() (or
        ``write_depth`` does).

        Parameters
        ----------
        depth : float
            The clear value (0 for reversed-Z's far plane).
        color : (float, float, float, float), optional
            RGBA for every colour attachment; None: colour is left as it is.
        """
        self.write_depth()
        self.gl.glClearDepth(depth)
        bits = GL_DEPTH_BUFFER_BIT
        if color is not None:
            self.gl.glClearColor(*color)
            bits |= GL_COLOR_BUFFER_BIT
        self.gl.glClear(bits)

    def write_depth(self) -> None:
        """Turn depth writes back on (after a moderngl use() turned them off)."""
        self.gl.glDepthMask(1)

    def release(self) -> None:
        """Delete the renderbuffer; releasing again does nothing."""
        if self.name:
            self.gl.glDeleteRenderbuffers(1, ctypes.byref(_u(self.name)))
            self.name = 0
