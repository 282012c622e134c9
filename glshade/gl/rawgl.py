"""The few OpenGL calls moderngl does not wrap, through ctypes: glClipControl and a
GL_DEPTH_COMPONENT32F depth buffer, for reversed-Z depth.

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


class RawGL:
    """ctypes bindings of _PROTOTYPES for one context; missing functions are None."""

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
        return all(self.functions.values())


class FloatDepthBuffer:
    """A GL_DEPTH_COMPONENT32F renderbuffer attached to a moderngl framebuffer."""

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

    def clear(self, depth: float) -> None:
        """Enable depth writes and clear the bound framebuffer's depth.

        moderngl does not know this attachment: its use() turns depth writes off for a
        framebuffer it made without one, so this runs after every use().
        """
        self.gl.glDepthMask(1)
        self.gl.glClearDepth(depth)
        self.gl.glClear(GL_DEPTH_BUFFER_BIT)

    def release(self) -> None:
        if self.name:
            self.gl.glDeleteRenderbuffers(1, ctypes.byref(_u(self.name)))
            self.name = 0
