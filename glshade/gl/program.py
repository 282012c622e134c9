"""Shader assembly: #include resolution, #define specialisation, a program cache.

Shaders are package files (shaders/ in the source tree, glshade/shaders in the wheel).
``#include "name.glsl"`` pulls a file in once (a missing file is an error, never an empty
string); specialisation lines ``#define NAME value`` go right after ``#version``, never
substituted into the text (three.js, pyrender). ``program_defines`` decides which
variant a scene needs, so the GLSL that runs models only that scene.

Compiled sources carry ``#line`` directives, one source-string number per file, so a
compile error names its file and line (``lighting.glsl:81(5): error: ...``); a
ShadingModel (glshade.model) splices the user's functions into the files of
``model.SPLICED_FILES`` (camera.glsl, lighting.glsl, shadow.glsl), whose lines keep the
user's file and numbering. An INSTANCED program (glshade.gl.instancing)
is its shader's text with the per-instance uniforms' declarations left out and its
stage's shaders/instancing_*.glsl ahead of it; every other program's text is untouched.
Programs are cached by the hash of their assembled source, so an edited file is compiled
afresh.
"""

from __future__ import annotations

import ast
import hashlib
import operator
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from ..glsl import read_shader, shader_stamp
from ..model import SPLICED_FILES
from ..shadows import SLOPE_MAX
from .instancing import FIXED_TEXELS, FRAGMENT_FETCHES, INSTANCE_UNIFORMS, ROW_LINES, VARYINGS

if TYPE_CHECKING:
    import moderngl

    from ..scene import RenderOptions

_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]+"([^"]+)"[ \t]*$')
_LINE = re.compile(r'^#line (\d+) "([^"]+)"$')  # a symbolic #line: file name, not number


class LightingSource(Protocol):
    """What assembly needs of a shading model: the text that replaces lighting.glsl,
    with symbolic ``#line N "file"`` directives where its lines come from."""

    def lighting_source(self) -> str:
        """The text that replaces lighting.glsl, with symbolic ``#line N "file"`` lines."""
        ...


class ShaderCompileError(RuntimeError):
    """A GLSL compile or link error; the message names the user's file and line."""


def _resolve(name: str, seen: set[str], model: LightingSource | None) -> list[str]:
    """The lines of ``name`` with its includes pulled in, each file opened by a symbolic
    ``#line 1 "file"`` and the includer's numbering restored after it."""
    text = None
    spliced = getattr(model, "spliced_source", None)
    if spliced is not None and name in SPLICED_FILES:
        # a ShadingModel's functions of camera.glsl, lighting.glsl or shadow.glsl
        # (SPEC section 12); its helpers go into the first of them this stage includes
        text = spliced(name, included=seen - {name})
    elif model is not None and name == "lighting.glsl":
        text = model.lighting_source()
    out: list[str] = []
    for number, line in enumerate((text or read_shader(name)).split("\n"), start=1):
        match = _INCLUDE.match(line)
        if match is None:
            out.append(line)
            continue
        target = match.group(1)
        if target in seen:
            out.append(f"// {target} already included")
            continue
        seen.add(target)
        body = _resolve(target, seen, model)
        while body and not body[-1].strip():
            body.pop()
        out += [f"// begin {target}", f'#line 1 "{target}"', *body, f"// end {target}"]
        out.append(f'#line {number + 1} "{name}"')
    return out


_GROUP_DIRECTIVE = re.compile(r"^[ \t]*#[ \t]*(ifdef|ifndef|if|elif|else|endif)\b[ \t]*(\w*)")


# The light casters' #ifdef groups (SPEC section 13) and the textures' (SPEC section 9):
# left out of the text where undefined, so a scene's program shows only the light types and
# textures it holds, and a scene of point lights and untextured materials gets exactly the
# source it had before either existed.
PRUNED_GROUPS = frozenset(
    {
        "LIGHT_CASTERS",
        "NUM_DIRECTIONAL_LIGHTS",
        "NUM_SPOT_LIGHTS",
        "TEXTURED",
        "SHADOWS",
        "ORTHOGRAPHIC",
    }
)


DROPPED = "\0dropped"  # a line left out: blank in the compiled text, gone from the readable


def _drop_undefined(lines: list[str], defines: dict[str, Any]) -> list[str]:
    """Mark as DROPPED each line of an ``#ifdef NAME`` ... ``#endif`` group with NAME in
    PRUNED_GROUPS but not among ``defines`` (the compiler would skip it anyway), and the
    two directive lines of an ``#ifndef NAME`` group of such a NAME (its body stays). A
    group with an #else or #elif of its own is kept whole; #line directives stay, so
    compiled line numbers keep naming the user's lines."""
    out = list(lines)
    i = 0
    while i < len(lines):
        m = _GROUP_DIRECTIVE.match(lines[i])
        if m and m.group(1) in ("ifdef", "ifndef") and m.group(2) in PRUNED_GROUPS - defines.keys():
            end = _group_end(lines, i)
            if end is not None:
                if m.group(1) == "ifdef":
                    for j in range(i, end + 1):
                        if not _LINE.match(lines[j]):
                            out[j] = DROPPED
                    i = end + 1
                else:
                    out[i] = out[end] = DROPPED
                    i += 1
                continue
        i += 1
    return out


def _group_end(lines: list[str], start: int) -> int | None:
    """The line of the #endif closing the group opened at ``start``; None when the group
    has an #else/#elif of its own, or no end."""
    depth = 0
    for j in range(start, len(lines)):
        m = _GROUP_DIRECTIVE.match(lines[j])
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


def assemble(
    name: str,
    defines: dict[str, Any] | None = None,
    es: bool = False,
    model: LightingSource | None = None,
) -> str:
    """The full GLSL of a shader file, to read: includes resolved, defines after
    #version, no #line directives (``assemble_mapped`` gives the text that is compiled).

    Parameters
    ----------
    name : str
        A file of shaders/, e.g. ``"phong.frag"``.
    defines : dict, optional
        ``#define NAME value`` lines put after #version (booleans as 1 and 0).
    es : bool
        GLSL ES 3.00 (WebGL2) instead: the same text under ``#version 300 es`` with high
        float precision.
    model : ShadingModel, optional
        Whose functions replace lighting.glsl's.

    Returns
    -------
    str

    Raises
    ------
    FileNotFoundError
        A missing file or include.
    ValueError
        A file that does not start with #version.
    """
    lines = _assembled(name, defines, es, model)
    return "\n".join(line for line in lines if line != DROPPED and not _LINE.match(line))


def assemble_mapped(
    name: str,
    defines: dict[str, Any] | None = None,
    es: bool = False,
    model: LightingSource | None = None,
) -> tuple[str, tuple[str, ...]]:
    """The GLSL that is compiled, with ``#line`` directives, and the file of each number.

    File k's line n is numbered k * LINE_BLOCK + n, source string k: Mesa 22.3 reports
    source 0 for some errors of other strings, but always the right line, so map_log
    reads the file from the line number.

    Parameters
    ----------
    name : str
        A file of shaders/, e.g. ``"phong.frag"``.
    defines : dict, optional
        ``#define NAME value`` lines put after #version (booleans as 1 and 0).
    es : bool
        GLSL ES 3.00 (WebGL2) instead.
    model : ShadingModel, optional
        Whose functions replace lighting.glsl's.

    Returns
    -------
    source : str
        The text to compile; lines left out of the readable text are blank, so line
        numbers hold.
    files : tuple of str
        File k of the numbering, in order of appearance.

    Raises
    ------
    FileNotFoundError
        A missing file or include.
    ValueError
        A file that does not start with #version.
    """
    files: list[str] = []
    out = []
    for line in _assembled(name, defines, es, model):
        if line == DROPPED:
            out.append("")
            continue
        match = _LINE.match(line)
        if match is not None:
            file = match.group(2)
            if file not in files:
                files.append(file)
            number = files.index(file)
            line = f"#line {number * LINE_BLOCK + int(match.group(1))} {number}"
        out.append(line)
    return "\n".join(out), tuple(files)


# an INSTANCED program's per-object uniforms' declarations, left out of its text (their
# names: glshade.gl.instancing's, read from shaders/instancing_vertex.glsl's row layout)
_INSTANCE_DECLARATION = re.compile(
    rf"^[ \t]*uniform[ \t]+\w+[ \t]+({'|'.join(INSTANCE_UNIFORMS)})[ \t]*(\[\w+\])?[ \t]*;"
)


# where instancing_fragment.glsl takes instancing_vertex.glsl's row layout lines
_ROW_LINES_HERE = "// the row layout: instancing_vertex.glsl's"


def _instanced(name: str, lines: list[str], model: LightingSource | None) -> list[str]:
    """An INSTANCED program's stage: ``lines`` with each INSTANCE_UNIFORMS declaration
    left out (a comment in its place, so line numbers hold), after the stage's
    instancing file (shaders/instancing_vertex.glsl or instancing_fragment.glsl, which
    takes the former's row layout lines), which declares those names as globals, sets
    them from the object's row and renames the stage's main."""
    include = "instancing_vertex.glsl" if name.endswith(".vert") else "instancing_fragment.glsl"
    body = [
        f"// {m.group(1)}: per instance ({include})"
        if (m := _INSTANCE_DECLARATION.match(line))
        else line
        for line in lines[1:]
    ]
    prelude = _resolve(include, {include}, model)
    while prelude and not prelude[-1].strip():
        prelude.pop()
    if include == "instancing_fragment.glsl":  # the row layout's lines, stated once
        at = [line.strip() for line in prelude].index(_ROW_LINES_HERE)
        first, lines = ROW_LINES
        prelude[at : at + 1] = [
            f'#line {first} "instancing_vertex.glsl"',
            *lines,
            f'#line {at + 2} "{include}"',
        ]
    begin = [f"// begin {include}", f'#line 1 "{include}"']
    return [*begin, *prelude, f"// end {include}", f'#line 2 "{name}"', *body]


def _assembled(
    name: str, defines: dict[str, Any] | None, es: bool, model: LightingSource | None
) -> list[str]:
    lines = _drop_undefined(_resolve(name, {name}, model), defines or {})
    if not lines[0].startswith("#version"):
        raise ValueError(f"shader {name!r} must start with a #version line")
    head = [f"#define {k} {_glsl_value(v)}" for k, v in sorted((defines or {}).items())]
    if "INSTANCED" in (defines or {}):
        lines = [lines[0], *_instanced(name, lines, model)]
    start = f'#line 2 "{name}"'
    if es:
        return ["#version 300 es", *head, "precision highp float;", start, *lines[1:]]
    return [lines[0], *head, start, *lines[1:]]


LINE_BLOCK = 10000  # line numbers per file in compiled sources (see assemble_mapped)
_MESA_LOCATION = re.compile(r"\b(\d+):(\d+)\((\d+)\)")  # Mesa: 0:12(5)
_ANGLE_LOCATION = re.compile(r"\b(ERROR|WARNING): (\d+):(\d+):")  # ANGLE, glslang


def source_line(line: int, files: tuple[str, ...]) -> tuple[str, int]:
    """(file, line in that file) of a line number of a compiled source.

    Parameters
    ----------
    line : int
        A line number of ``assemble_mapped``'s source, k * LINE_BLOCK + n.
    files : tuple of str
        ``assemble_mapped``'s files.

    Returns
    -------
    (str, int)
        The file (``"?"`` past the list) and its line n.

    Examples
    --------
    >>> source_line(10081, ("phong.frag", "lighting.glsl"))
    ('lighting.glsl', 81)
    """
    number, line_in_file = divmod(line, LINE_BLOCK)
    return (files[number] if number < len(files) else "?"), line_in_file


def map_log(log: str, files: tuple[str, ...]) -> str:
    """A compiler's log with each SOURCE:LINE replaced by FILE:LINE.

    Reads Mesa's ``0:12(5)`` and ANGLE's or glslang's ``ERROR: 0:12:`` locations.

    Parameters
    ----------
    log : str
        The compile or link log.
    files : tuple of str
        ``assemble_mapped``'s files of the failing stage.

    Returns
    -------
    str

    Examples
    --------
    >>> map_log("0:10081(5): error: x", ("phong.frag", "lighting.glsl"))
    'lighting.glsl:81(5): error: x'
    """

    def where(line: str) -> str:
        file, n = source_line(int(line), files)
        return f"{file}:{n}"

    log = _MESA_LOCATION.sub(lambda m: f"{where(m[2])}({m[3]})", log)
    return _ANGLE_LOCATION.sub(lambda m: f"{m[1]}: {where(m[3])}:", log)


def _vec3_array(rows: Any) -> str:
    """A GLSL vec3 array constructor of (n, 3) floats, each written exactly (repr)."""
    items = ", ".join(f"vec3({', '.join(repr(float(x)) for x in row)})" for row in rows)
    return f"vec3[{len(rows)}]({items})"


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

    The light casters' defines are only present where the scene holds them (and a lit
    term is on), so a scene of point lights gets exactly the point-light program. Only a
    textured material adds TEXTURED (the number of distinct textures, each sampled once)
    and TEXTURE_KA/KD/KS (1 + the texture's index, 0: untextured): an untextured one
    compiles no texture code, and its defines (the program cache key) are those it had
    before textures.

    Parameters
    ----------
    options : RenderOptions
    n_lights : int
        Point lights.
    per_vertex_material : bool
        Whether ka, kd, ks come per vertex.
    n_directional, n_spot : int
        The light casters of SPEC section 13.
    textures : iterable of str or mapping of str to int
        The textured coefficients (``'ka'``, ``'kd'``, ``'ks'``; SPEC section 9), each with the
        index of its texture among the material's distinct ones (Material.maps; a plain
        list of names gives each its own).

    Returns
    -------
    dict of str to bool, int or str

    Raises
    ------
    ValueError
        A textured coefficient other than ka, kd, ks.

    Examples
    --------
    >>> from glshade.scene import RenderOptions
    >>> d = program_defines(RenderOptions(), 2, False)
    >>> d["NUM_LIGHTS"], d["INTERPOLATION"], "TEXTURED" in d
    (2, 'smooth', False)
    """
    terms = options.term_set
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
    """(vertex, fragment) file names for the shading model.

    Parameters
    ----------
    options : RenderOptions
        Its ``shading``: flat is Gouraud's files with face normals.

    Returns
    -------
    (str, str)

    Examples
    --------
    >>> from glshade.scene import RenderOptions
    >>> shader_files(RenderOptions(shading="flat"))
    ('gouraud.vert', 'gouraud.frag')
    """
    if options.shading == "phong":
        return "phong.vert", "phong.frag"
    return "gouraud.vert", "gouraud.frag"  # flat is Gouraud with face normals, flat


TABLE_WIDTH = 1024  # texels per row of the error budget's tables (estimate.frag)

#: The roles a program plays in a frame: the shading program, and the error budget's two
#: estimate programs (estimate.vert's corner colours by transform feedback, then
#: estimate.frag's error per face), the shadow maps' depth pass (SPEC section 14), and the
#: coverage pass's bit per object (``glshade.gl.coverage``).
ROLES = ("main", "estimate_corners", "estimate_faces", "shadow_depth", "coverage")


def shadow_defines(
    options: RenderOptions, shadow_tiles: int, defines: Mapping[str, Any]
) -> dict[str, Any]:
    """The shadow lookup's #defines (shaders/shadow.glsl, SPEC section 14): none without
    tiles or without a lit term, so such a program is exactly the one without shadows.

    Parameters
    ----------
    options : RenderOptions
        Its map size and filter.
    shadow_tiles : int
        The frame's tiles (``glshade.shadows.tile_count``).
    defines : mapping
        The program's other defines (``program_defines``): whether a light lights a term.

    Returns
    -------
    dict of str to int

    Examples
    --------
    >>> from glshade.scene import RenderOptions
    >>> d = program_defines(RenderOptions(shadows="map"), 1, False)
    >>> shadow_defines(RenderOptions(shadows="map"), 6, d)["NUM_SHADOW_TILES"]
    6
    """
    lit = defines.get("TERM_DIFFUSE") or defines.get("TERM_SPECULAR") or "LIGHT_CASTERS" in defines
    if not shadow_tiles or not lit:
        return {}
    return {
        "SHADOWS": 1,
        "NUM_SHADOW_TILES": shadow_tiles,
        "SHADOW_KERNEL": options.shadow_kernel,
        "SHADOW_SIZE": options.shadow_map_size,
        "SHADOW_SLOPE_MAX": SLOPE_MAX,
    }


def output_defines(outputs: frozenset[str]) -> dict[str, int]:
    """The extra outputs' #defines, each its fragment output location (none: not asked).

    Parameters
    ----------
    outputs : frozenset of str
        RenderOptions.outputs.

    Returns
    -------
    dict of str to int
        ``OUTPUT_<NAME>`` -> location 1, 2, ... in OUTPUTS's order (0 is the colour).

    Examples
    --------
    >>> output_defines(frozenset({"normals", "object_id"}))
    {'OUTPUT_OBJECT_ID': 1, 'OUTPUT_NORMALS': 2}
    """
    from ..scene import OUTPUTS

    names = [name for name in OUTPUTS if name in outputs]
    return {f"OUTPUT_{name.upper()}": location for location, name in enumerate(names, 1)}


@dataclass(frozen=True)
class ProgramKey:
    """Everything that decides a program: its shader files, its #defines and, for a
    transform-feedback program, the varyings it captures. ``program_key`` makes every
    one; the renderer's cache compiles it, and ``glshade shader`` prints its source.

    Parameters
    ----------
    files : tuple of str
        The shader files, vertex first (one file: a vertex stage alone).
    defines : tuple of (str, value)
        The #defines, sorted by name.
    varyings : tuple of str
        Captured by transform feedback; empty for a program with a fragment stage.
    """

    files: tuple[str, ...]
    defines: tuple[tuple[str, Any], ...]
    varyings: tuple[str, ...] = ()

    def define_dict(self) -> dict[str, Any]:
        """The defines as a dict.

        Returns
        -------
        dict of str to bool, int or str
        """
        return dict(self.defines)

    def sources(
        self, model: LightingSource | None = None, es: bool = False, live: bool = False
    ) -> tuple[str, ...]:
        """The readable GLSL of each stage (``assemble``), vertex first.

        Parameters
        ----------
        model : ShadingModel, optional
            Whose functions replace lighting.glsl's.
        es : bool
            GLSL ES 3.00 (the playground's).
        live : bool
            Only the branches of each #if that the defines keep (``live_branches``).

        Returns
        -------
        tuple of str
        """
        texts = tuple(assemble(f, self.define_dict(), es, model) for f in self.files)
        return tuple(live_branches(t) for t in texts) if live else texts

    def compiled_sources(
        self, model: LightingSource | None = None
    ) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """The text that is compiled for each stage and its file numbering
        (``assemble_mapped``), vertex first.

        Parameters
        ----------
        model : ShadingModel, optional

        Returns
        -------
        tuple of (str, tuple of str)
        """
        return tuple(assemble_mapped(f, self.define_dict(), model=model) for f in self.files)


def program_key(
    options: RenderOptions,
    lights: tuple[int, int, int],
    per_vertex: bool = False,
    textures: Mapping[str, int] | None = None,
    rescaled: bool = False,
    role: str = "main",
    orthographic: bool = False,
    shadow_tiles: int = 0,
    instanced: bool | int = False,
) -> ProgramKey:
    """The one place that decides a program's shader files and #defines.

    The shading program, the error budget's estimate programs and ``glshade shader``
    all take their key from here, so what is printed is what runs.

    Parameters
    ----------
    options : RenderOptions
        The frame's options (for the estimate roles, the budgeted frame's: the estimate
        leaves out ambient itself, ``prepare.estimate_options``).
    lights : (int, int, int)
        Point, directional and spot lights (``Scene.light_counts``).
    per_vertex : bool
        The object's ka, kd, ks come per vertex (``Material.per_vertex``).
    textures : mapping of str to int, optional
        Its textured coefficients, each with the index of its texture among the
        material's distinct ones (``Material.maps[1]``); the estimate reads none.
    rescaled : bool
        The object's pose has scale or shear (``DrawItem.rescaled``): normals are
        renormalised after the transform.
    role : str
        One of ``ROLES``.
    orthographic : bool
        The frame's camera is a parallel projection (SPEC section 15): ``ORTHOGRAPHIC``
        gives the lighting its viewer at infinity and the output its linear depth.
    shadow_tiles : int
        The frame's shadow-map tiles (``glshade.shadows.tile_count``; SPEC section 14):
        0 compiles no shadow code.
    instanced : bool or int
        A main program that draws many objects in one instanced draw, each object's
        INSTANCE_UNIFORMS read from a table (``glshade.gl.instancing``); only without
        textures, per-vertex material, shadows, spot lights and an orthographic camera.
        True or 1: its fragment stage's values come as flat varyings; 2
        (``instancing.FRAGMENT_FETCHES``): it fetches them from the table.

    Returns
    -------
    ProgramKey

    Raises
    ------
    ValueError
        An unknown role, or as ``program_defines``.

    Examples
    --------
    >>> from glshade.scene import RenderOptions
    >>> key = program_key(RenderOptions(shading="gouraud", outputs=("object_id",)), (1, 0, 0))
    >>> key.files, dict(key.defines)["OUTPUT_OBJECT_ID"]
    (('gouraud.vert', 'gouraud.frag'), 1)
    """
    from ..prepare import ESTIMATE_POINTS, estimate_options, layout_kind

    n_point, n_directional, n_spot = lights
    if role == "main":
        maps = textures or {}
        defines = program_defines(options, n_point, per_vertex, n_directional, n_spot, maps)
        defines.update(output_defines(options.output_set))
        defines.update(shadow_defines(options, shadow_tiles, defines))
        files: tuple[str, ...] = shader_files(options)
    elif role == "shadow_depth":  # SPEC section 14: the maps' depth pass
        defines, files = {}, ("shadow.vert", "shadow.frag")
    elif role == "coverage":  # each object's bit where it covers a pixel centre
        defines, files = {}, ("coverage.vert", "coverage.frag")
    elif role in ("estimate_corners", "estimate_faces"):
        est = estimate_options(options)
        defines = program_defines(est, n_point, per_vertex, n_directional, n_spot)
        corners = role == "estimate_corners"
        defines["ESTIMATE_CORNERS"] = corners
        if not corners:
            defines["TABLE_WIDTH"] = TABLE_WIDTH
            defines["COLORS_PER_CORNER"] = layout_kind(options) != "indexed"
            defines["NUM_ESTIMATE_POINTS"] = len(ESTIMATE_POINTS)
            defines["ESTIMATE_POINTS"] = _vec3_array(ESTIMATE_POINTS)
        files = ("estimate.vert",) if corners else ("estimate.vert", "estimate.frag")
    else:
        raise ValueError(f"role: {role!r} is not one of {', '.join(ROLES)}")
    if rescaled:
        defines["NORMALS_RESCALED"] = 1
    if orthographic:
        defines["ORTHOGRAPHIC"] = 1
    if not (isinstance(instanced, bool) or instanced in (VARYINGS, FRAGMENT_FETCHES)):
        raise ValueError(
            f"instanced: {instanced!r} is not False, True, VARYINGS ({VARYINGS}) or "
            f"FRAGMENT_FETCHES ({FRAGMENT_FETCHES})"
        )
    if instanced:
        if (
            role != "main"
            or per_vertex
            or textures
            or orthographic
            or n_spot
            or "SHADOWS" in defines
        ):
            raise ValueError(
                "instanced: only a main program without textures, per-vertex material, "
                "shadows, spot lights or an orthographic camera draws instanced"
            )
        defines["INSTANCED"] = int(instanced)
        defines["FIXED_TEXELS"] = FIXED_TEXELS  # the row layout's, parsed (instancing.py)
    varyings = ("v_color",) if role == "estimate_corners" else ()
    return ProgramKey(files, tuple(sorted(defines.items())), varyings)


def object_program_keys(
    options: RenderOptions,
    lights: tuple[int, int, int],
    per_vertex: bool = False,
    textures: Mapping[str, int] | None = None,
    rescaled: bool = False,
    orthographic: bool = False,
    shadow_tiles: int = 0,
    instanced: bool | int = False,
) -> dict[str, ProgramKey]:
    """Every program one object of a frame draws with, by what it does: its shading's
    program, or under an error budget (``options.max_error``) Gouraud's and Phong's and,
    where a light lights a term that the budget estimates, the two estimate programs.

    Parameters
    ----------
    options, lights, per_vertex, textures, rescaled, orthographic, shadow_tiles, instanced
        As for ``program_key`` (an error budget's programs are never instanced).

    Returns
    -------
    dict of str to ProgramKey
        ``"flat"``, ``"gouraud"`` or ``"phong"`` (the shading programs) and
        ``"estimate_corners"``, ``"estimate_faces"``.

    Examples
    --------
    >>> from glshade.scene import RenderOptions
    >>> sorted(object_program_keys(RenderOptions(max_error=0.01), (1, 0, 0)))
    ['estimate_corners', 'estimate_faces', 'gouraud', 'phong']
    """
    from ..scene import make_options

    shape = (per_vertex, textures, rescaled)
    if options.max_error is None:
        return {
            options.shading: program_key(
                options,
                lights,
                *shape,
                orthographic=orthographic,
                shadow_tiles=shadow_tiles,
                instanced=instanced,
            )
        }
    if instanced:
        raise ValueError("instanced: an error budget's programs are never instanced")
    keys = {
        shading: program_key(
            make_options(options, shading=shading, max_error=None),
            lights,
            *shape,
            orthographic=orthographic,
        )
        for shading in ("gouraud", "phong")
    }
    if sum(lights) and options.term_set - {"ambient"}:  # else Gouraud is Phong: no estimate
        for role in ("estimate_corners", "estimate_faces"):
            keys[role] = program_key(options, lights, *shape, role, orthographic)
    return keys


def shader_sources(
    options: RenderOptions,
    n_lights: int,
    per_vertex_material: bool,
    es: bool = False,
    n_directional: int = 0,
    n_spot: int = 0,
    textures: Iterable[str] | Mapping[str, int] = (),
    model: LightingSource | None = None,
    live: bool = False,
) -> tuple[str, str]:
    """The GLSL of the program for these options and counts, as ``program_key`` would
    decide it for an object of such a material at a rigid pose (``glshade shader``
    without a scene; with one, it prints ``program_key``'s own sources).

    Parameters
    ----------
    options : RenderOptions
    n_lights : int
        Point lights.
    per_vertex_material : bool
    es : bool
        GLSL ES 3.00 instead (the playground's).
    n_directional, n_spot : int
        Light casters (SPEC section 13).
    textures : iterable of str or mapping
        The textured coefficients, as for program_defines.
    model : ShadingModel, optional
        The user's lighting functions.
    live : bool
        Only the branches of each #if that the defines keep (``live_branches``).

    Returns
    -------
    (str, str)
        The vertex and fragment shaders.
    """
    slots = (
        dict(textures) if isinstance(textures, Mapping) else {k: i for i, k in enumerate(textures)}
    )
    key = program_key(options, (n_lights, n_directional, n_spot), per_vertex_material, slots)
    vert, frag = key.sources(model, es, live)
    return vert, frag


_DIRECTIVE = re.compile(r"^[ \t]*#[ \t]*(if|ifdef|ifndef|elif|else|endif|define)\b[ \t]*(.*)$")


_COMPARE = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
}
_ARITHMETIC = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul}


def _integer_expression(node: ast.expr) -> int:
    """The value of a preprocessor condition: integers, not/and/or, comparisons, + - *."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return int(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not | ast.USub):
        value = _integer_expression(node.operand)
        return int(not value) if isinstance(node.op, ast.Not) else -value
    if isinstance(node, ast.BoolOp):
        values = [bool(_integer_expression(v)) for v in node.values]
        return int(all(values) if isinstance(node.op, ast.And) else any(values))
    if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _COMPARE:
        left, right = _integer_expression(node.left), _integer_expression(node.comparators[0])
        return int(_COMPARE[type(node.ops[0])](left, right))
    if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
        return _ARITHMETIC[type(node.op)](
            _integer_expression(node.left), _integer_expression(node.right)
        )
    raise ValueError(f"text: a preprocessor condition glshade cannot read: {ast.dump(node)}")


def live_branches(text: str) -> str:
    """GLSL ``text`` with the branches of #if/#ifdef/#elif/#else that its own #defines
    rule out left out, and those directives with them (a small preprocessor for reading;
    the compiler sees the whole text).

    Parameters
    ----------
    text : str
        GLSL; an undefined name in a condition counts as 0.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        A condition it cannot evaluate (integers, ``defined``, ``!``, ``&&``, ``||``,
        comparisons and + - * only).

    Examples
    --------
    >>> print(live_branches("#define A 1\\n#if A\\nyes\\n#else\\nno\\n#endif"))
    #define A 1
    yes
    """
    values: dict[str, str] = {}
    stack: list[tuple[bool, bool]] = []  # (this branch is live, some branch was taken)
    out = []

    def evaluate(expr: str) -> bool:
        expr = re.sub(r"//.*", "", expr)
        expr = re.sub(r"defined\s*\(?\s*(\w+)\s*\)?", lambda m: str(int(m[1] in values)), expr)
        expr = re.sub(r"[A-Za-z_]\w*", lambda m: values.get(m[0], "0"), expr)
        expr = expr.replace("&&", " and ").replace("||", " or ")
        expr = re.sub(r"!(?!=)", " not ", expr)
        return bool(_integer_expression(ast.parse(expr.strip(), mode="eval").body))

    for line in text.split("\n"):
        match = _DIRECTIVE.match(line)
        live = all(branch for branch, _ in stack)
        if match is None:
            if live:
                out.append(line)
            continue
        kind, rest = match.groups()
        if kind == "define":
            if live:
                name, _, value = rest.partition(" ")
                if "(" not in name:
                    values[name] = value.strip() or "1"
                out.append(line)
        elif kind in ("if", "ifdef", "ifndef"):
            name = rest.split()[0] if rest.split() else ""
            if kind == "if":
                taken = evaluate(rest)
            else:
                taken = (name in values) == (kind == "ifdef")
            stack.append((taken, taken))
        elif kind == "elif":
            _, done = stack[-1]
            taken = not done and evaluate(rest)
            stack[-1] = (taken, done or taken)
        elif kind == "else":
            _, done = stack[-1]
            stack[-1] = (not done, True)
        else:
            stack.pop()
    return "\n".join(out)


class ProgramCache:
    """Programs of one context, cached by the hash of their assembled source.

    Assembling costs milliseconds, so the source hash is itself remembered by (files,
    defines, the model's text, the shader files' stamps): an edited file, the user's or
    glshade's, changes the key and is assembled and compiled afresh. ``len(cache)`` is
    the number of programs held.

    Parameters
    ----------
    ctx : moderngl.Context
        The context the programs are compiled in.
    """

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._programs: dict[str, moderngl.Program] = {}
        self._hashes: dict[tuple[Any, ...], str] = {}
        self._sources: dict[int, tuple[str, ...]] = {}  # by program.glo

    def get(self, key: ProgramKey, model: LightingSource | None = None) -> moderngl.Program:
        """The program of this key, compiled on first use.

        Parameters
        ----------
        key : ProgramKey
            From ``program_key``: the shader files, defines and varyings.
        model : ShadingModel, optional
            The user's lighting functions (keyed by its ``cache_key``, else its
            ``lighting_source``).

        Returns
        -------
        moderngl.Program

        Raises
        ------
        ShaderCompileError
            A compile or link error, the log mapped to the files and lines.
        FileNotFoundError
            A missing shader file or include.
        ValueError
            A shader that does not start with #version; a model whose functions cannot
            be chosen.
        """
        import moderngl

        token = None if model is None else getattr(model, "cache_key", model.lighting_source)()
        known = (key, token, shader_stamp())
        digest = self._hashes.get(known)
        program = None if digest is None else self._programs.get(digest)
        if program is not None:
            return program
        stages = key.compiled_sources(model)
        texts = tuple(text for text, _ in stages)
        digest = hashlib.sha256("\0".join((*texts, *key.varyings)).encode()).hexdigest()
        program = self._programs.get(digest)
        if program is None:
            vert, vert_files = stages[0]
            frag, frag_files = stages[1] if len(stages) > 1 else (None, ())
            try:
                program = self.ctx.program(
                    vertex_shader=vert, fragment_shader=frag, varyings=key.varyings
                )
            except moderngl.Error as exc:
                message = str(exc)
                stage = "fragment_shader" in message and "vertex_shader" not in message
                mapped = map_log(message, frag_files if stage else vert_files)
                raise ShaderCompileError(mapped) from None
            self._programs[digest] = program
            self._sources[program.glo] = texts
        if len(self._hashes) > 4096:
            self._hashes.clear()
        self._hashes[known] = digest
        return program

    def compiled_source(self, program: moderngl.Program) -> tuple[str, ...]:
        """The text each stage of a program of this cache was compiled from.

        Parameters
        ----------
        program : moderngl.Program
            One that ``get`` returned.

        Returns
        -------
        tuple of str
            Vertex first, as ``ProgramKey.compiled_sources`` gave it.

        Raises
        ------
        KeyError
            A program this cache did not compile.
        """
        return self._sources[program.glo]

    def __len__(self) -> int:
        return len(self._programs)

    def release(self) -> None:
        """Release every program and forget them all."""
        for program in self._programs.values():
            program.release()
        self._programs.clear()
        self._hashes.clear()
        self._sources.clear()
