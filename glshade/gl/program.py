"""Shader assembly: #include resolution, #define specialisation, a program cache.

Shaders are package files (shaders/ in the source tree, glshade/shaders in the wheel).
``#include "name.glsl"`` pulls a file in once (a missing file is an error, never an empty
string); specialisation lines ``#define NAME value`` go right after ``#version``, never
substituted into the text (three.js, pyrender). ``program_defines`` decides which
variant a scene needs, so the GLSL that runs models only that scene.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import moderngl

    from ..scene import RenderOptions

_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]+"([^"]+)"[ \t]*$', re.MULTILINE)


def shader_dir() -> Path:
    """Where the .glsl files live: inside the installed package, else the source tree."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "shaders", here.parent / "shaders"):
        if (candidate / "lighting.glsl").is_file():
            return candidate
    raise FileNotFoundError(f"glshade shaders not found next to {here}")


@cache
def _read(name: str) -> str:
    path = shader_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"shader file {name!r} not found in {shader_dir()}")
    return path.read_text()


def _resolve(name: str, seen: set[str]) -> str:
    def include(match: re.Match[str]) -> str:
        target = match.group(1)
        if target in seen:
            return f"// {target} already included"
        seen.add(target)
        body = _resolve(target, seen)
        return f"// begin {target}\n{body.rstrip()}\n// end {target}"

    return _INCLUDE.sub(include, _read(name))


def assemble(name: str, defines: dict[str, Any] | None = None, es: bool = False) -> str:
    """The full GLSL of shader file ``name``: includes resolved, defines after #version.

    es: emit GLSL ES 3.00 (WebGL2) instead: the same text under ``#version 300 es`` with
    high float precision.
    """
    text = _resolve(name, {name})
    lines = text.split("\n")
    if not lines[0].startswith("#version"):
        raise ValueError(f"shader {name!r} must start with a #version line")
    head = [f"#define {k} {_glsl_value(v)}" for k, v in sorted((defines or {}).items())]
    if es:
        return "\n".join(["#version 300 es", *head, "precision highp float;", *lines[1:]])
    return "\n".join([lines[0], *head, *lines[1:]])


def _glsl_value(v: Any) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    return str(v)


def program_defines(
    options: RenderOptions, n_lights: int, per_vertex_material: bool
) -> dict[str, Any]:
    """The #defines of the program one scene needs (SPEC section 4 and 6 options)."""
    terms = options.terms
    lit = n_lights > 0  # no light: diffuse and specular are identically zero
    flat = options.shading == "flat"
    return {
        "NUM_LIGHTS": n_lights,
        "TERM_AMBIENT": "ambient" in terms,
        "TERM_DIFFUSE": lit and "diffuse" in terms,
        "TERM_SPECULAR": lit and "specular" in terms,
        "ATTENUATION": options.quadratic is not None and lit,
        "REFLECTION_BLINN": options.reflection == "blinn" and lit and "specular" in terms,
        "MATERIAL_PER_VERTEX": per_vertex_material,
        "LIGHTING_POINT_CENTROID": flat or options.lighting_point == "centroid",
        "INTERPOLATION": "flat" if flat else "smooth",
        "SCREEN_SPACE": not flat and options.interpolation == "screen",
    }


def shader_files(options: RenderOptions) -> tuple[str, str]:
    """(vertex, fragment) file names for the shading model."""
    if options.shading == "phong":
        return "phong.vert", "phong.frag"
    return "gouraud.vert", "gouraud.frag"  # flat is Gouraud with face normals, flat


def shader_sources(
    options: RenderOptions, n_lights: int, per_vertex_material: bool, es: bool = False
) -> tuple[str, str]:
    """The exact (vertex, fragment) GLSL that runs for these options (es: GLSL ES 3.00)."""
    defines = program_defines(options, n_lights, per_vertex_material)
    vert, frag = shader_files(options)
    return assemble(vert, defines, es), assemble(frag, defines, es)


class ProgramCache:
    """Programs of one context, cached by (files, defines)."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._programs: dict[tuple[Any, ...], moderngl.Program] = {}

    def get(self, files: tuple[str, str], defines: dict[str, Any]) -> moderngl.Program:
        key = (files, tuple(sorted(defines.items())))
        program = self._programs.get(key)
        if program is None:
            program = self.ctx.program(
                vertex_shader=assemble(files[0], defines),
                fragment_shader=assemble(files[1], defines),
            )
            self._programs[key] = program
        return program

    def __len__(self) -> int:
        return len(self._programs)

    def release(self) -> None:
        for program in self._programs.values():
            program.release()
        self._programs.clear()
