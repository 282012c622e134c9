"""``glshade doctor``: which headless OpenGL platforms work here, and what to install."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform
from collections.abc import Callable
from functools import partial

from .gl.context import EGL_HELP, OSMESA_HELP, GLContextError

__all__ = ["egl_devices", "report"]

_EGL_EXTENSIONS = 0x3055
_EGL_DRM_DEVICE_FILE_EXT = 0x3233


def egl_devices() -> list[str] | None:
    """Describe the EGL devices that ``eglQueryDevicesEXT`` lists, in device-index order.

    Returns
    -------
    list of str or None
        One line a device: its DRM device file, or "software renderer" (Mesa's
        llvmpipe); None when libEGL or the device extension is missing.
    """
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        lib = ctypes.CDLL(name)
    except OSError:
        return None
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query_address = lib.eglGetProcAddress(b"eglQueryDevicesEXT")
    string_address = lib.eglGetProcAddress(b"eglQueryDeviceStringEXT")
    if not query_address or not string_address:
        return None
    query = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_address)
    device_string = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(string_address)
    count = ctypes.c_int(0)
    if not query(0, None, ctypes.byref(count)) or count.value <= 0:
        return []
    devices = (ctypes.c_void_p * count.value)()
    query(count.value, devices, ctypes.byref(count))
    lines = []
    for device in devices[: count.value]:
        extensions = (device_string(device, _EGL_EXTENSIONS) or b"").decode(errors="replace")
        drm = device_string(device, _EGL_DRM_DEVICE_FILE_EXT) if "drm" in extensions else None
        if drm:
            lines.append(drm.decode(errors="replace"))
        elif "EGL_MESA_device_software" in extensions:
            lines.append("software renderer")
        else:
            lines.append("device without a DRM file")
    return lines


def _probe(platform: str, device_index: int | None = None) -> list[str]:
    """Make a Renderer on ``platform``, render a small scene, describe the context."""
    from .backends import make_gl
    from .demo import demo_scene

    with make_gl(platform=platform, device_index=device_index) as renderer:
        info = renderer.ctx.info
        image = renderer.render(demo_scene(32, 32))
        covered = int(image.mask.sum())
        return [
            f"GL renderer   {info['GL_RENDERER']}",
            f"GL version    {info['GL_VERSION']}",
            f"max size      {renderer.max_size} x {renderer.max_size} pixels",
            f"max samples   {renderer.max_samples} (MSAA)",
            f"depth         {'reversed-Z, 32-bit float' if renderer.reversed_z else '24-bit'}",
            f"test render   32 x 32, {covered} pixels covered: "
            + ("ok" if covered else "NOTHING DRAWN"),
        ]


def report(write: Callable[[str], None] = print) -> int:
    """Probe EGL (every device) and OSMesa, writing one section each through ``write``.

    Parameters
    ----------
    write : callable
        Takes one line of the report (default: print).

    Returns
    -------
    int
        0 when at least one platform renders, 1 when none does.
    """
    from ._version import __version__

    write(f"glshade {__version__}, Python {platform.python_version()}, {platform.platform()}")
    for variable in (
        "GLSHADE_PLATFORM",
        "GLSHADE_BACKEND",
        "GLSHADE_EGL_DEVICE",
        "GLSHADE_OSMESA_LIBRARY",
    ):
        if os.environ.get(variable):
            write(f"{variable}={os.environ[variable]}")
    working = 0
    devices = egl_devices()
    write("")
    if devices is None:
        write("EGL: libEGL or its device extension (EGL_EXT_device_enumeration) not found")
        write(f"  {EGL_HELP}")
    else:
        write(f"EGL: {len(devices)} device(s)")
        for index, device in enumerate(devices):
            write(f"  device {index}: {device}")
            working += _section(write, partial(_probe, "egl", index), EGL_HELP, "    ")
        if not devices:
            write(f"  {EGL_HELP}")
    write("")
    write("OSMesa:")
    working += _section(write, partial(_probe, "osmesa"), OSMESA_HELP, "  ")
    write("")
    write(
        f"{working} working context(s)"
        if working
        else "no platform works: install one of the above, then run glshade doctor again"
    )
    return 0 if working else 1


def _section(
    write: Callable[[str], None], probe: Callable[[], list[str]], help: str, indent: str
) -> int:
    try:
        lines = probe()
    except (GLContextError, RuntimeError, ValueError) as exc:
        write(f"{indent}not working: {exc}")
        if help not in str(exc):
            write(f"{indent}{help}")
        return 0
    for line in lines:
        write(f"{indent}{line}")
    return 1 if lines[-1].endswith("ok") else 0
