"""The GLSL files of shaders/: where they are and their text, for every module that reads
them (the GL program assembly, a user's shading model, the exercises and the mistakes).
Nothing here needs a GL context.
"""

from __future__ import annotations

import os
import time
from functools import cache
from pathlib import Path
from typing import Any

__all__ = ["shader_dir", "read_shader", "shader_stamp"]


@cache
def shader_dir() -> Path:
    """Where the .glsl files live: inside the installed package, else the source tree.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        Neither holds lighting.glsl.
    """
    here = Path(__file__).resolve().parent
    for candidate in (here / "shaders", here.parent / "shaders"):
        if (candidate / "lighting.glsl").is_file():
            return candidate
    raise FileNotFoundError(f"glshade shaders not found next to {here}")


_STAMP: list[Any] = [0.0, None, ()]  # when, which folder, what it held
STAMP_SECONDS = 0.5  # how often the shader files are looked at again


def shader_stamp() -> tuple[tuple[str, int, int], ...]:
    """(name, mtime_ns, size) of every shader file, looked at again every STAMP_SECONDS:
    it changes when one is edited.

    Returns
    -------
    tuple of (str, int, int)
    """
    folder = shader_dir()
    now = time.monotonic()
    if now - _STAMP[0] > STAMP_SECONDS or _STAMP[1] != folder:
        with os.scandir(folder) as entries:
            stats = [(e.name, e.stat()) for e in entries if e.is_file()]
        _STAMP[:] = [now, folder, tuple(sorted((n, s.st_mtime_ns, s.st_size) for n, s in stats))]
    return _STAMP[2]


def read_shader(name: str) -> str:
    """The text of a file of shaders/ (read again when it is edited).

    Parameters
    ----------
    name : str
        E.g. ``"lighting.glsl"``.

    Returns
    -------
    str

    Raises
    ------
    FileNotFoundError
        No such file.
    """
    path = shader_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"shader file {name!r} not found in {shader_dir()}")
    stat = path.stat()
    return _read_file(path, stat.st_mtime_ns, stat.st_size)  # an edited file is read anew


@cache
def _read_file(path: Path, mtime_ns: int, size: int) -> str:
    return path.read_text()
