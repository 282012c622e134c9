"""Shader assembly: #include resolution, #define specialisation, a program cache.

Shaders are package files (shaders/ in the source tree, glshade/shaders in the wheel).
``#include "name.glsl"`` pulls a file in once (a missing file is an error, never an empty
string); specialisation lines ``#define NAME value`` go right after ``#version``, never
substituted into the text (three.js, pyrender). ``program_defines`` decides which
variant a scene needs, so the GLSL that runs models only that scene.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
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


_DIRECTIVE = re.compile(r"^[ \t]*#[ \t]*(ifdef|ifndef|if|elif|else|endif)\b[ \t]*(\w*)")


# The light casters' #ifdef groups (SPEC 13) and the textures' (SPEC 9): left out of the
# text where undefined, so a scene's program shows only the light types and textures it
# holds, and a scene of point lights and untextured materials gets exactly the source it
# had before either existed.
PRUNED_GROUPS = frozenset(
    {"LIGHT_CASTERS", "NUM_DIRECTIONAL_LIGHTS", "NUM_SPOT_LIGHTS", "TEXTURED"}
)


def _drop_undefined(text: str, defines: dict[str, Any]) -> str:
    """Leave out each ``#ifdef NAME`` ... ``#endif`` group with NAME in PRUNED_GROUPS but
    not among ``defines``: the compiler would skip it anyway; an ``#ifndef NAME`` group of
    such a NAME keeps its body without the two directive lines. A group with an #else or
    #elif of its own is kept whole."""
    lines = text.split("\n")
    out: list[str] = []
    unwrapped: set[int] = set()  # the #endif lines of unwrapped #ifndef groups
    i = 0
    while i < len(lines):
        m = _DIRECTIVE.match(lines[i])
        if m and m.group(1) in ("ifdef", "ifndef") and m.group(2) in PRUNED_GROUPS - defines.keys():
            end = _group_end(lines, i)
            if end is not None:
                if m.group(1) == "ifdef":
                    i = end + 1
                else:
                    unwrapped.add(end)
                    i += 1
                continue
        if i not in unwrapped:
            out.append(lines[i])
        i += 1
    return "\n".join(out)


def _group_end(lines: list[str], start: int) -> int | None:
    """The line of the #endif closing the group opened at ``start``; None when the group
    has an #else/#elif of its own, or no end."""
    depth = 0
    for j in range(start, len(lines)):
        m = _DIRECTIVE.match(lines[j])
        if m is None:
            continue
        word = m.group(1)
        if word in ("if", "ifdef", "ifndef"):
            depth += 1
        elif word == "endif":
            depth -= 1
            if depth == 0:
                return j
        elif depth == 1:  # else / elif of this group
            return None
    return None


def assemble(name: str, defines: dict[str, Any] | None = None, es: bool = False) -> str:
    """The full GLSL of shader file ``name``: includes resolved, defines after #version.

    es: emit GLSL ES 3.00 (WebGL2) instead: the same text under ``#version 300 es`` with
    high float precision.
    """
    text = _drop_undefined(_resolve(name, {name}), defines or {})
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
    options: RenderOptions,
    n_lights: int,
    per_vertex_material: bool,
    n_directional: int = 0,
    n_spot: int = 0,
    textures: Iterable[str] | Mapping[str, int] = (),
) -> dict[str, Any]:
    """The #defines of the program one scene needs (SPEC sections 4, 6, 9 and 13 options).

    n_lights counts point lights; n_directional and n_spot the light casters of SPEC 13,
    whose defines are only present where the scene holds them (and a lit term is on), so
    a scene of point lights gets exactly the point-light program.

    textures: the textured coefficients ('ka', 'kd', 'ks'; SPEC 9), each with the index
    of its texture among the material's distinct ones (Material.maps; a plain list of
    names gives each its own). Only a textured material adds TEXTURED (the number of
    distinct textures, each sampled once) and TEXTURE_KA/KD/KS (1 + that index, 0:
    untextured): an untextured one compiles no texture code, and its defines (the
    program cache key) are those it had before textures.
    """
    terms = options.terms
    lit = n_lights > 0  # no light: diffuse and specular are identically zero
    casters = n_directional + n_spot > 0 and bool(terms & {"diffuse", "specular"})
    flat = options.shading == "flat"
    slots = (
        dict(textures) if isinstance(textures, Mapping) else {k: i for i, k in enumerate(textures)}
    )
    unknown = set(slots) - {"ka", "kd", "ks"}
    if unknown:
        raise ValueError(f"textures: unknown coefficients {sorted(unknown)}; use ka, kd, ks")
    defines: dict[str, Any] = {
        "NUM_LIGHTS": n_lights,
        "TERM_AMBIENT": "ambient" in terms,
        "TERM_DIFFUSE": lit and "diffuse" in terms,
        "TERM_SPECULAR": lit and "specular" in terms,
        "ATTENUATION": options.quadratic is not None and (lit or n_spot > 0),
        "REFLECTION_BLINN": options.reflection == "blinn"
        and (lit or casters)
        and "specular" in terms,
        "MATERIAL_PER_VERTEX": per_vertex_material,
        "LIGHTING_POINT_CENTROID": flat or options.lighting_point == "centroid",
        "INTERPOLATION": "flat" if flat else "smooth",
        "SCREEN_SPACE": not flat and options.interpolation == "screen",
    }
    if casters:
        defines["LIGHT_CASTERS"] = 1
        defines["CASTER_DIFFUSE"] = "diffuse" in terms
        defines["CASTER_SPECULAR"] = "specular" in terms
        if n_directional:
            defines["NUM_DIRECTIONAL_LIGHTS"] = n_directional
        if n_spot:
            defines["NUM_SPOT_LIGHTS"] = n_spot
    if slots:
        defines["TEXTURED"] = len(set(slots.values()))
        for k in ("ka", "kd", "ks"):
            defines[f"TEXTURE_{k.upper()}"] = slots.get(k, -1) + 1
        defines["UV_SCREEN_SPACE"] = options.interpolation == "screen"  # flat shading too
    return defines


def shader_files(options: RenderOptions) -> tuple[str, str]:
    """(vertex, fragment) file names for the shading model."""
    if options.shading == "phong":
        return "phong.vert", "phong.frag"
    return "gouraud.vert", "gouraud.frag"  # flat is Gouraud with face normals, flat


def shader_sources(
    options: RenderOptions,
    n_lights: int,
    per_vertex_material: bool,
    es: bool = False,
    n_directional: int = 0,
    n_spot: int = 0,
    textures: Iterable[str] | Mapping[str, int] = (),
) -> tuple[str, str]:
    """The exact (vertex, fragment) GLSL that runs for these options (es: GLSL ES 3.00);
    n_lights point lights, n_directional and n_spot light casters; textures: the textured
    coefficients, as for program_defines."""
    defines = program_defines(
        options, n_lights, per_vertex_material, n_directional, n_spot, textures
    )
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
