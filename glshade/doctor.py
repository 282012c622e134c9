"""``glshade doctor``: which headless OpenGL platforms work here, and what to install."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform
from collections.abc import Callable
from functools import partial
from typing import Any

from .gl.context import EGL_HELP, OSMESA_HELP, GLContextError

__all__ = ["egl_devices", "inspect", "report", "status"]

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


def _probe(platform: str, device_index: int | None = None) -> dict[str, Any]:
    """Make a Renderer on ``platform``, render a small scene, describe the context."""
    from .backends import make_gl
    from .demo import demo_scene

    with make_gl(platform=platform, device_index=device_index) as renderer:
        info = renderer.ctx.info
        covered = int(renderer.render(demo_scene(32, 32)).mask.sum())
        return {
            "working": covered > 0,
            "renderer": str(info["GL_RENDERER"]),
            "version": str(info["GL_VERSION"]),
            "max_size": int(renderer.max_size),
            "max_samples": int(renderer.max_samples),
            "reversed_z": bool(renderer.reversed_z),
            "test_render_covered": covered,
        }


def _attempt(probe: Callable[[], dict[str, Any]], help: str) -> dict[str, Any]:
    """The probe's description, or ``{"working": False, "error", "help"}``."""
    try:
        return probe()
    except (GLContextError, RuntimeError, ValueError) as exc:
        return {"working": False, "error": str(exc), "help": help}


def inspect() -> dict[str, Any]:
    """Probe EGL (every device) and OSMesa (``glshade doctor --json``).

    Returns
    -------
    dict of str to Any
        ``glshade`` (version), ``python``, ``system``, ``environment`` (the GLSHADE_
        variables set), ``egl`` (``devices``: None when libEGL or its device extension is
        missing, else one object per device: ``index``, ``device`` and what ``osmesa``
        holds; ``help``), ``osmesa`` (``working``; when working ``renderer``,
        ``version``, ``max_size``, ``max_samples``, ``reversed_z``,
        ``test_render_covered``; else ``error`` and ``help``) and ``working`` (how many
        contexts render).
    """
    from ._version import __version__

    variables = [
        "GLSHADE_PLATFORM",
        "GLSHADE_BACKEND",
        "GLSHADE_EGL_DEVICE",
        "GLSHADE_OSMESA_LIBRARY",
    ]
    names = egl_devices()
    devices = None
    if names is not None:
        devices = [
            {"index": k, "device": name, **_attempt(partial(_probe, "egl", k), EGL_HELP)}
            for k, name in enumerate(names)
        ]
    osmesa = _attempt(partial(_probe, "osmesa"), OSMESA_HELP)
    working = sum(d["working"] for d in devices or []) + osmesa["working"]
    return {
        "glshade": __version__,
        "python": platform.python_version(),
        "system": platform.platform(),
        "environment": {v: os.environ[v] for v in variables if os.environ.get(v)},
        "egl": {"devices": devices, "help": EGL_HELP},
        "osmesa": osmesa,
        "working": working,
    }


def report(write: Callable[[str], None] = print, found: dict[str, Any] | None = None) -> int:
    """Probe EGL (every device) and OSMesa, writing one section each through ``write``.

    Parameters
    ----------
    write : callable
        Takes one line of the report (default: print).
    found : dict, optional
        What ``inspect`` returned (default: probe now).

    Returns
    -------
    int
        0 when at least one platform renders, 1 when none does.
    """
    found = inspect() if found is None else found
    write(f"glshade {found['glshade']}, Python {found['python']}, {found['system']}")
    for variable, value in found["environment"].items():
        write(f"{variable}={value}")
    devices = found["egl"]["devices"]
    write("")
    if devices is None:
        write("EGL: libEGL or its device extension (EGL_EXT_device_enumeration) not found")
        write(f"  {EGL_HELP}")
    else:
        write(f"EGL: {len(devices)} device(s)")
        for device in devices:
            write(f"  device {device['index']}: {device['device']}")
            _section(write, device, "    ")
        if not devices:
            write(f"  {EGL_HELP}")
    write("")
    write("OSMesa:")
    _section(write, found["osmesa"], "  ")
    write("")
    working = found["working"]
    write(
        f"{working} working context(s)"
        if working
        else "no platform works: install one of the above, then run glshade doctor again"
    )
    return status(found)


def status(found: dict[str, Any]) -> int:
    """``glshade doctor``'s exit status for what ``inspect`` found: 0 when a context
    renders, 1 when none does.

    Parameters
    ----------
    found : dict

    Returns
    -------
    int
    """
    return 0 if found["working"] else 1


def _section(write: Callable[[str], None], found: dict[str, Any], indent: str) -> None:
    if "error" in found:
        write(f"{indent}not working: {found['error']}")
        if found["help"] not in found["error"]:
            write(f"{indent}{found['help']}")
        return
    rows, depth = found["max_size"], found["reversed_z"]
    covered = found["test_render_covered"]
    drawn = "ok" if covered else "NOTHING DRAWN"
    for line in (
        f"GL renderer   {found['renderer']}",
        f"GL version    {found['version']}",
        f"max size      {rows} x {rows} pixels",
        f"max samples   {found['max_samples']} (MSAA)",
        f"depth         {'reversed-Z, 32-bit float' if depth else '24-bit'}",
        f"test render   32 x 32, {covered} pixels covered: {drawn}",
    ):
        write(f"{indent}{line}")
