"""Headless OpenGL contexts: EGL (the default) and OSMesa (the fallback).

The platform is chosen by argument, else by the GLSHADE_PLATFORM environment variable
('egl', 'osmesa' or 'auto'; GLSHADE_BACKEND, its former name, is still read); 'auto'
tries EGL, then OSMesa. GLSHADE_EGL_DEVICE picks the EGL device on a machine with
several GPUs. (A back end, ``glshade.backends``, is a renderer: "gl" runs on one of
these platforms.)
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from collections.abc import Callable
from typing import Any

import moderngl

PLATFORMS = ("auto", "egl", "osmesa")
GL_VERSION = 330

EGL_HELP = (
    "EGL: install an EGL driver, on Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri "
    "(Mesa's llvmpipe renders on the CPU)"
)
OSMESA_HELP = "OSMesa: install it, on Debian/Ubuntu: apt-get install libosmesa6"


class GLContextError(RuntimeError):
    """No OpenGL context could be made; the message says what to install."""


# OSMesa constants from GL/osmesa.h
_OSMESA_FORMAT = 0x22
_OSMESA_RGBA = 0x1908
_OSMESA_DEPTH_BITS = 0x30
_OSMESA_STENCIL_BITS = 0x31
_OSMESA_ACCUM_BITS = 0x32
_OSMESA_PROFILE = 0x33
_OSMESA_CORE_PROFILE = 0x34
_OSMESA_CONTEXT_MAJOR_VERSION = 0x36
_OSMESA_CONTEXT_MINOR_VERSION = 0x37
_GL_UNSIGNED_BYTE = 0x1401


class OSMesaLoader:
    """A moderngl loader over an OSMesa core-profile context made through ctypes.

    ``moderngl.init_context(loader)`` asks it for GL function addresses; the context draws
    into glshade's own framebuffers, so the OSMesa buffer it is made current on is 1 x 1.

    Parameters
    ----------
    library : str, optional
        The OSMesa shared library (default: GLSHADE_OSMESA_LIBRARY, else the one
        ``ctypes.util.find_library("OSMesa")`` finds).

    Raises
    ------
    GLContextError
        When the library cannot be found or loaded, or makes no GL 3.3 core context; the
        message says what to install.
    """

    def __init__(self, library: str | None = None) -> None:
        name = (
            library
            or os.environ.get("GLSHADE_OSMESA_LIBRARY")
            or ctypes.util.find_library("OSMesa")
        )
        if not name:
            raise GLContextError(f"libOSMesa not found. {OSMESA_HELP}")
        try:
            lib = ctypes.CDLL(name)
        except OSError as exc:
            raise GLContextError(f"libOSMesa could not be loaded ({exc}). {OSMESA_HELP}") from exc
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [
            ctypes.c_void_p,
            ctypes.c_void_p,
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.c_int,
        ]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
        attribs = (ctypes.c_int * 15)(
            _OSMESA_FORMAT,
            _OSMESA_RGBA,
            _OSMESA_DEPTH_BITS,
            24,
            _OSMESA_STENCIL_BITS,
            8,
            _OSMESA_ACCUM_BITS,
            0,
            _OSMESA_PROFILE,
            _OSMESA_CORE_PROFILE,
            _OSMESA_CONTEXT_MAJOR_VERSION,
            3,
            _OSMESA_CONTEXT_MINOR_VERSION,
            3,
            0,
        )
        handle = lib.OSMesaCreateContextAttribs(attribs, None)
        if not handle:
            raise GLContextError(f"OSMesa could not create a GL 3.3 core context. {OSMESA_HELP}")
        self._lib = lib
        self._handle: int | None = handle
        self._buffer = (ctypes.c_ubyte * 4)()
        self.make_current()

    def make_current(self) -> None:
        """Make this OSMesa context current on the calling thread.

        Raises
        ------
        GLContextError
            When OSMesa refuses.
        """
        if not self._lib.OSMesaMakeCurrent(self._handle, self._buffer, _GL_UNSIGNED_BYTE, 1, 1):
            raise GLContextError("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name: str) -> int:
        """The address of GL function ``name``, 0 when there is none.

        Parameters
        ----------
        name : str
            A GL function name, e.g. "glClear".

        Returns
        -------
        int
        """
        return self._lib.OSMesaGetProcAddress(name.encode()) or 0

    def __enter__(self) -> OSMesaLoader:
        self.make_current()
        return self

    def __exit__(self, *args: Any) -> None:
        pass

    def release(self) -> None:
        """Destroy the OSMesa context (once; later calls do nothing)."""
        if self._handle:
            self._lib.OSMesaDestroyContext(self._handle)
            self._handle = None


def _create_egl(device_index: int) -> moderngl.Context:
    try:
        settings: dict[str, Any] = {"backend": "egl", "device_index": device_index}
        return moderngl.create_standalone_context(require=GL_VERSION, **settings)
    except Exception as exc:  # glcontext raises plain Exceptions
        raise GLContextError(f"no EGL context ({exc}). {EGL_HELP}") from exc


def _create_osmesa() -> moderngl.Context:
    loader = OSMesaLoader()
    try:
        moderngl.init_context(loader)
        ctx = moderngl.get_context()
    except Exception as exc:
        loader.release()
        raise GLContextError(f"moderngl could not attach to OSMesa ({exc}). {OSMESA_HELP}") from exc
    ctx.extra = {"loader": loader}  # keeps the OSMesa handle alive with the context
    return ctx


def create_context(
    platform: str | None = None, device_index: int | None = None
) -> moderngl.Context:
    """A standalone moderngl context of at least OpenGL 3.3 core.

    Parameters
    ----------
    platform : {"egl", "osmesa", "auto"}, optional
        The context's platform; "auto" tries EGL, then OSMesa. None reads
        GLSHADE_PLATFORM, else GLSHADE_BACKEND (its former name; default "auto").
    device_index : int, optional
        The EGL device (see ``glshade doctor``); None reads GLSHADE_EGL_DEVICE (default 0).

    Returns
    -------
    moderngl.Context
        Its ``extra["platform"]`` names the platform that made it.

    Raises
    ------
    ValueError
        For an unknown platform or a negative or non-integer device index.
    GLContextError
        When no context can be made; the message says what to install.
    """
    platform = platform or platform_from_environment()
    if platform not in PLATFORMS:
        raise ValueError(f"platform: expected one of {', '.join(PLATFORMS)}, got {platform!r}")
    if device_index is None:
        raw = os.environ.get("GLSHADE_EGL_DEVICE", "0")
        try:
            device_index = int(raw)
        except ValueError:
            raise ValueError(f"GLSHADE_EGL_DEVICE: expected an integer, got {raw!r}") from None
    if device_index < 0:
        raise ValueError(f"device_index: must be >= 0, got {device_index}")
    if platform == "egl":
        return _tag(_create_egl(device_index), "egl")
    if platform == "osmesa":
        return _tag(_create_osmesa(), "osmesa")
    errors = []
    makers: tuple[tuple[str, Callable[[], moderngl.Context]], ...] = (
        ("egl", lambda: _create_egl(device_index)),
        ("osmesa", _create_osmesa),
    )
    for name, make in makers:
        try:
            return _tag(make(), name)
        except GLContextError as exc:
            errors.append(str(exc))
    raise GLContextError("no headless OpenGL context could be made:\n  " + "\n  ".join(errors))


def adopt_context(
    context: Any, platform: str | None = None, device_index: int | None = None
) -> moderngl.Context:
    """A caller's moderngl context, checked for what a Renderer needs of it; glshade
    draws on it and never releases it.

    Parameters
    ----------
    context : moderngl.Context
        Of OpenGL 3.3 core or later, not released.
    platform, device_index : None
        They choose a context glshade makes, so with ``context`` they must be None.

    Returns
    -------
    moderngl.Context
        ``context`` itself.

    Raises
    ------
    ValueError
        ``context`` is not a live moderngl Context of GL 3.3 or later, or a platform or
        device index was given with it.
    """
    if platform is not None or device_index is not None:
        raise ValueError(
            "context: a caller's context has its own platform and device; "
            "give context or platform/device_index, not both"
        )
    if not isinstance(context, moderngl.Context):
        raise ValueError(f"context: expected a moderngl.Context, got {type(context).__name__}")
    if isinstance(context.mglo, moderngl.InvalidObject):  # what release() leaves
        raise ValueError("context: it has been released")
    version = int(context.version_code)
    if version < GL_VERSION:
        raise ValueError(f"context: OpenGL {version} is older than the {GL_VERSION} glshade needs")
    return context


def platform_of(ctx: moderngl.Context) -> str:
    """The platform of a context: the one that made it (``create_context``), or
    ``"caller"`` for a context glshade was given.

    Parameters
    ----------
    ctx : moderngl.Context

    Returns
    -------
    str
    """
    extra = ctx.extra
    return str(extra["platform"]) if isinstance(extra, dict) and "platform" in extra else "caller"


def platform_from_environment() -> str:
    """GLSHADE_PLATFORM, else GLSHADE_BACKEND (its former name), else ``"auto"``.

    Returns
    -------
    str
    """
    return os.environ.get("GLSHADE_PLATFORM") or os.environ.get("GLSHADE_BACKEND") or "auto"


def _tag(ctx: moderngl.Context, platform: str) -> moderngl.Context:
    extra = ctx.extra if isinstance(ctx.extra, dict) else {}
    extra["platform"] = platform
    ctx.extra = extra
    return ctx
