"""Shading models as data (SPEC section 12): users' GLSL lighting with its NumPy mirror.

A ShadingModel holds GLSL functions with the signatures of ``shaders/lighting.glsl``
(all of them, or some, such as only ``specular_light``) and the NumPy functions they
should match (by default glshade's own ``glshade.lighting``). ``render(..., model=m)``
compiles the user's functions in place of glshade's, and ``render_reference(...,
model=m)`` shades with the NumPy functions; flat, Gouraud and Phong all run them, because
all three call the same lighting.

    model = glshade.ShadingModel.from_file("my_lighting.glsl", functions=["specular_light"])
    image = glshade.render(scene, model=model)

The file is read again at each compile, so an edited file is picked up by a live
Renderer. Splicing: each chosen function of the user's file replaces glshade's definition
of the same name, and the file's own helper functions (names lighting.glsl does not
define) go in before the first of them, after the file's own top-level ``const``
declarations and ``#define`` lines; the rest of the file (uniforms, ``#if`` groups) is
glshade's. A constant or macro whose name lighting.glsl already uses is refused
(``UserSourceError``), unless it is glshade's own line, as in a copy of the whole file.
``#line`` directives keep the user's file name and line numbers, so compile
errors point at them. The functions of shadow.glsl (SPEC section 14's lookup,
``SHADOW_FUNCTIONS``) are spliced into it the same way, where a light casts, and so are
camera.glsl's vertex steps (``CAMERA_FUNCTIONS``: the lighting point in world space and
the normal transform, which gouraud.vert and phong.vert call). A shader stage gets the
file's helpers and declarations once, in the first spliced file it includes that gets a
chosen function (camera.glsl comes first in the vertex stages, before lighting.glsl).
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import lighting

__all__ = [
    "CAMERA_FUNCTIONS",
    "CASTER_FUNCTIONS",
    "LIGHTING_FUNCTIONS",
    "NUMPY_FUNCTIONS",
    "SHADOW_FUNCTIONS",
    "SPLICED_FILES",
    "SPLICED_FUNCTIONS",
    "STAGE_FUNCTIONS",
    "TERM_FUNCTIONS",
    "NumpyLighting",
    "ShadingModel",
    "UserSourceError",
]

LIGHTING_FUNCTIONS = (
    "safe_normalize",
    "attenuation_factor",
    "phong_factor",
    "ambient_light",
    "light_vector",
    "diffuse_light",
    "specular_light",
    "phong_light",
)
TERM_FUNCTIONS = ("ambient_light", "diffuse_light", "specular_light")  # SPEC section 12
# SPEC section 13's light casters: a user's GLSL may replace them too (the check's sun and
# spot cases test them); a NumPy mirror may replace their two loops (the known mistakes
# of glshade.mistakes do), else it is glshade.lighting's own.
CASTER_FUNCTIONS = ("view_vector", "caster_light", "directional_light", "cone_factor", "spot_light")
# The shaders' own steps around the lighting: phong.frag's renormalised normal
# (SPEC section 6), so a user's GLSL and a NumPy mirror (a known mistake's) may replace it.
STAGE_FUNCTIONS = ("fragment_normal",)
# camera.glsl's steps of the vertex shaders (SPEC section 8): the lighting point taken to
# world space by the pose, and the normal by the normal matrix. A user's GLSL may replace
# them (exercise 2); their NumPy mirrors (glshade.lighting's, or a known mistake's) get
# the pose and the normal matrix. camera.glsl's clip_position stays glshade's.
CAMERA_FUNCTIONS = ("world_position", "world_normal")
NUMPY_FUNCTIONS = (
    *LIGHTING_FUNCTIONS,
    "directional_light",
    "spot_light",
    *STAGE_FUNCTIONS,
    *CAMERA_FUNCTIONS,
)
# SPEC section 14's lookup (shadow.glsl, compiled only where a light casts): a user's GLSL
# may replace it too (exercise 5 writes shadow_lights); its NumPy side stays glshade's
# (glshade.reference.shadow), which a NumPy phong_light sees as ``visibility``.
SHADOW_FUNCTIONS = ("receiver_slope", "tile_visibility", "cube_face", "shadow_lights")
# Each shader file a user's functions are spliced into -> its functions, in its order;
# the files in the order the shaders include them.
SPLICED_FILES = {
    "camera.glsl": CAMERA_FUNCTIONS,
    "lighting.glsl": (
        *LIGHTING_FUNCTIONS[:-1],
        *CASTER_FUNCTIONS,
        LIGHTING_FUNCTIONS[-1],
        *STAGE_FUNCTIONS,
    ),
    "shadow.glsl": SHADOW_FUNCTIONS,
}
# Every function a user's GLSL may replace, in SPLICED_FILES' order and each file's.
SPLICED_FUNCTIONS = tuple(f for functions in SPLICED_FILES.values() for f in functions)
_NOT_TYPES = {"return", "uniform", "const", "in", "out", "else", "if", "for", "while", "layout"}
_SIGNATURE = re.compile(r"(\w+)\s+(\w+)\s*\(")


class UserSourceError(ValueError):
    """A user's GLSL that glshade refuses before compiling it (the message says why).

    Examples
    --------
    >>> issubclass(UserSourceError, ValueError)
    True
    """


_DECLARATION = re.compile(
    r"^[ \t]*(?:const\s+(?:(?:highp|mediump|lowp)\s+)?\w+\s*(?:\[[^\]]*\]\s*)?(?P<const>\w+)"
    r"[^;]*;|#[ \t]*define[ \t]+(?P<macro>\w+)(?:[^\n]*\\\n)*[^\n]*)",
    re.M,
)


def declarations(text: str) -> list[tuple[str, int, str]]:
    """Top-level ``const`` declarations and ``#define`` lines of GLSL ``text``.

    Comments are ignored, and so is anything inside a function's body.

    Parameters
    ----------
    text : str
        GLSL source.

    Returns
    -------
    list of (str, int, str)
        Each one's name, first line (0-based) and text, in the file's order.

    Examples
    --------
    >>> declarations("const float K = 1.0;\\n#define TWO 2.0\\nfloat f() { const int j = 1; }")
    [('K', 0, 'const float K = 1.0;'), ('TWO', 1, '#define TWO 2.0')]
    """
    code = _blank_comments(text)
    inside: set[int] = set()
    for first, last in function_spans(text).values():
        inside.update(range(first, last + 1))
    out = []
    for m in _DECLARATION.finditer(code):
        line = code.count("\n", 0, m.start())
        if line in inside:
            continue
        out.append((m["const"] or m["macro"], line, text[m.start() : m.end()].strip()))
    return out


def _blank_comments(text: str) -> str:
    """``text`` with comments replaced by spaces (newlines kept), so offsets still match."""
    return re.sub(
        r"//[^\n]*|/\*.*?\*/", lambda m: re.sub(r"[^\n]", " ", m[0]), text, flags=re.DOTALL
    )


def function_spans(text: str) -> dict[str, tuple[int, int]]:
    """Top-level function definitions of GLSL ``text``: name -> (first, last) line, 0-based.

    A definition starts at a line-leading ``type name(`` outside any braces and ends at its
    matching ``}`` (the end of the text when a brace is missing). Comments are ignored;
    a declaration without a body (``vec3 f(vec3 x);``) is not a definition.

    Parameters
    ----------
    text : str
        GLSL source.

    Returns
    -------
    dict of str to (int, int)
        Each function's name -> its first and last line, 0-based and inclusive, in the
        order the definitions appear.

    Examples
    --------
    >>> function_spans("float f(float x)\\n{\\n    return x; // }\\n}\\nvoid main() {}\\n")
    {'f': (0, 3), 'main': (4, 4)}
    """
    return dict(_function_spans(text))


@functools.lru_cache(maxsize=64)
def _function_spans(text: str) -> tuple[tuple[str, tuple[int, int]], ...]:
    """function_spans' work, once per text: the splicing asks for the spans of glshade's
    files and the user's for every file, stage and model, and this loop over characters
    in Python is what costs (profiled under load: 2.3 s of a 16.5 s failing check, before
    this cache)."""
    code = _blank_comments(text)
    line_of = np.cumsum([0] + [c == "\n" for c in code])
    spans: dict[str, tuple[int, int]] = {}
    depth, i = 0, 0
    while i < len(code):
        c = code[i]
        if c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
        elif depth == 0 and (i == 0 or code[i - 1] == "\n"):
            k = i
            while k < len(code) and code[k] in " \t":
                k += 1
            m = _SIGNATURE.match(code, k)
            if m and m[1] not in _NOT_TYPES:
                body = re.compile(r"[;{]").search(code, m.end())
                if body and body[0] == "{":
                    j, level = body.start(), 0
                    while j < len(code):
                        level += {"{": 1, "}": -1}.get(code[j], 0)
                        if level == 0:
                            break
                        j += 1
                    spans[m[2]] = (int(line_of[i]), int(line_of[min(j, len(code) - 1)]))
                    i = j + 1
                    continue
        i += 1
    return tuple(spans.items())


class NumpyLighting:
    """glshade.lighting with some functions replaced, for the CPU reference to shade with.

    ``phong_light`` adds up the (replaced) term functions as glshade.lighting.phong_light
    does, unless ``phong_light`` itself is replaced.

    Parameters
    ----------
    overrides : mapping of str to callable, optional
        Functions by the name of the glshade.lighting function each replaces (one of
        ``NUMPY_FUNCTIONS``); default none, glshade's own model.

    Attributes
    ----------
    overrides : dict of str to callable
        A copy of ``overrides``.
    safe_normalize, ambient_light, diffuse_light, specular_light : callable
        The replacement where one is given, else glshade.lighting's.
    directional_light, spot_light : callable
        The light casters' loops (SPEC section 13): the replacement, else glshade's.
    fragment_normal : callable
        phong.frag's normal at a fragment: the replacement, else glshade's (with this
        object's ``safe_normalize``).
    world_position, world_normal : callable
        camera.glsl's vertex steps (the reference's ``DrawItem.world_attributes`` calls
        them with the pose and the normal matrix): the replacement, else glshade's.

    Raises
    ------
    ValueError
        A name that is not a lighting function.

    Examples
    --------
    >>> NumpyLighting().diffuse_light is lighting.diffuse_light
    True
    >>> NumpyLighting({"shade": print})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: numpy: 'shade' is not a lighting function (safe_normalize, ...)
    """

    def __init__(self, overrides: Mapping[str, Callable[..., Any]] | None = None) -> None:
        overrides = dict(overrides or {})
        for name in overrides:
            if name not in NUMPY_FUNCTIONS:
                raise ValueError(
                    f"numpy: {name!r} is not a lighting function ({', '.join(NUMPY_FUNCTIONS)})"
                )
        self.overrides = overrides
        self.safe_normalize: Callable[..., Any] = overrides.get(
            "safe_normalize", lighting.safe_normalize
        )
        self.ambient_light: Callable[..., Any] = overrides.get(
            "ambient_light", lighting.ambient_light
        )
        self.diffuse_light: Callable[..., Any] = overrides.get(
            "diffuse_light", lighting.diffuse_light
        )
        self.specular_light: Callable[..., Any] = overrides.get(
            "specular_light", lighting.specular_light
        )
        self.directional_light: Callable[..., Any] = overrides.get(
            "directional_light", lighting.directional_light
        )
        self.spot_light: Callable[..., Any] = overrides.get("spot_light", lighting.spot_light)
        self.world_position: Callable[..., Any] = overrides.get(
            "world_position", lighting.world_position
        )
        self.world_normal: Callable[..., Any] = overrides.get("world_normal", lighting.world_normal)
        if "fragment_normal" in overrides:
            self.fragment_normal = overrides["fragment_normal"]  # type: ignore[method-assign]
        if "phong_light" in overrides:
            self.phong_light = overrides["phong_light"]  # type: ignore[method-assign]

    def fragment_normal(self, interpolated: np.ndarray) -> np.ndarray:
        """glshade.lighting.fragment_normal with this object's ``safe_normalize``.

        Parameters
        ----------
        interpolated : (..., 3) float
            Normals interpolated across a triangle, world space.

        Returns
        -------
        numpy.ndarray
            (..., 3) unit normals, or zero where ``interpolated`` has no direction.
        """
        return lighting.fragment_normal(interpolated, self.safe_normalize)

    def phong_light(
        self,
        P: np.ndarray,
        N: np.ndarray,
        ka: np.ndarray,
        kd: np.ndarray,
        ks: np.ndarray,
        *,
        Ia: np.ndarray,
        C: np.ndarray,
        ncoeff: float,
        S: np.ndarray,
        I0: np.ndarray,
        terms: Iterable[str] = ("ambient", "diffuse", "specular"),
        **keywords: Any,
    ) -> np.ndarray:
        """ambient + diffuse + specular (the terms asked for), unclamped: (..., 3).

        glshade.lighting.phong_light's one sum, with this object's (possibly replaced)
        term functions for the point lights; directional and spot lights
        (SPEC section 13), when their keywords are given, through glshade.lighting's
        own loops.

        Parameters
        ----------
        P : (..., 3) float
            Surface points, world space.
        N : (..., 3) float
            Unit normals at P, world space (zero: ambient only).
        ka, kd, ks : (3,) or (..., 3) float
            Ambient, diffuse and specular reflectance.
        Ia : (3,) float
            Ambient light intensity.
        C : (3,) float
            The camera position, world space.
        ncoeff : float
            The Phong exponent n >= 0.
        S : (L, 3) float
            Point light positions, world space.
        I0 : (L, 3) float
            Point light intensities (RGB).
        terms : iterable of str
            Which of ``"ambient"``, ``"diffuse"``, ``"specular"`` to add.
        **keywords
            Passed on to the term functions: ``attenuation``, ``eps``, ``blinn`` (not to
            diffuse_light), and the light casters' arrays (``directional_direction``,
            ``directional_intensity``, ``spot_position``, ``spot_direction``,
            ``spot_cos``, ``spot_intensity``), as glshade.lighting.phong_light takes them.

        Returns
        -------
        numpy.ndarray
            (..., 3) colour, unclamped.
        """
        return lighting.phong_light(
            P, N, ka, kd, ks, Ia=Ia, C=C, ncoeff=ncoeff, S=S, I0=I0, terms=terms,
            functions=self, **keywords,
        )  # fmt: skip


@dataclass(frozen=True, eq=False)
class ShadingModel:
    """GLSL lighting functions (a file or a string) and the NumPy functions they mirror.

    Made most often with ``from_file`` or ``from_source``.

    Parameters
    ----------
    path : pathlib.Path, optional
        The GLSL file, read again at each use. Exactly one of ``path`` and ``text``.
    text : str, optional
        The GLSL as a string, named ``name``.
    name : str
        The file name that ``#line`` directives and compile errors give.
    functions : tuple of str, optional
        Which of the file's functions replace glshade's (default: every function of
        lighting.glsl the file defines).
    numpy : mapping of str to callable
        NumPy functions replacing glshade.lighting's of the same name (default: none,
        glshade's own model).

    Attributes
    ----------
    numpy_lighting : NumpyLighting
        glshade.lighting with ``numpy``'s functions in place, made on construction.

    Raises
    ------
    ValueError
        Both or neither of ``path`` and ``text``; a name in ``functions`` or ``numpy``
        that is not a lighting function.

    Examples
    --------
    >>> m = ShadingModel.from_source("vec3 ambient_light(vec3 ka, vec3 Ia) { return ka; }")
    >>> m.chosen()
    ('ambient_light',)
    """

    path: Path | None = None
    text: str | None = None
    name: str = "lighting.glsl"
    functions: tuple[str, ...] | None = None
    numpy: Mapping[str, Callable[..., Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if (self.path is None) == (self.text is None):
            raise ValueError("path: give a GLSL file or text, exactly one of them")
        if self.functions is not None:
            bad = [f for f in self.functions if f not in SPLICED_FUNCTIONS]
            if bad:
                raise ValueError(
                    f"functions: {', '.join(bad)} not in {', '.join(SPLICED_FILES)} "
                    f"({', '.join(SPLICED_FUNCTIONS)})"
                )
        object.__setattr__(self, "numpy_lighting", NumpyLighting(self.numpy))

    numpy_lighting: NumpyLighting = field(init=False, repr=False)

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        functions: Iterable[str] | None = None,
        numpy: Mapping[str, Callable[..., Any]] | None = None,
    ) -> ShadingModel:
        """A model of the GLSL functions in a file, read again at each compile.

        Parameters
        ----------
        path : str or pathlib.Path
            The GLSL file; also its ``name``.
        functions : iterable of str, optional
            Which of the file's functions replace glshade's (default: every function of
            lighting.glsl the file defines).
        numpy : mapping of str to callable, optional
            NumPy functions replacing glshade.lighting's of the same name.

        Returns
        -------
        ShadingModel

        Raises
        ------
        ValueError
            No such file; a name in ``functions`` or ``numpy`` that is not a lighting
            function.
        """
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"path: no such GLSL file: {path}")
        return cls(
            path=path,
            name=str(path),
            functions=None if functions is None else tuple(functions),
            numpy=dict(numpy or {}),
        )

    @classmethod
    def from_source(
        cls,
        text: str,
        name: str = "user.glsl",
        functions: Iterable[str] | None = None,
        numpy: Mapping[str, Callable[..., Any]] | None = None,
    ) -> ShadingModel:
        """A model of the GLSL functions in a string.

        Parameters
        ----------
        text : str
            GLSL source.
        name : str
            The file name that ``#line`` directives and compile errors give.
        functions : iterable of str, optional
            Which of the text's functions replace glshade's (default: every function of
            lighting.glsl it defines).
        numpy : mapping of str to callable, optional
            NumPy functions replacing glshade.lighting's of the same name.

        Returns
        -------
        ShadingModel

        Raises
        ------
        ValueError
            A name in ``functions`` or ``numpy`` that is not a lighting function.
        """
        return cls(
            text=text,
            name=name,
            functions=None if functions is None else tuple(functions),
            numpy=dict(numpy or {}),
        )

    def replace(self, **changes: Any) -> ShadingModel:
        """A copy with some fields changed, checked as on construction.

        Parameters
        ----------
        **changes
            New values of ``path``, ``text``, ``name``, ``functions`` or ``numpy``.

        Returns
        -------
        ShadingModel

        Raises
        ------
        ValueError
            As the constructor (e.g. both ``path`` and ``text`` given).
        TypeError
            A keyword that is not one of the fields.
        """
        fields = {k: getattr(self, k) for k in ("path", "text", "name", "functions", "numpy")}
        fields.update(changes)
        return ShadingModel(**fields)

    def cache_key(self) -> tuple[Any, ...]:
        """What the assembled source depends on (glshade.gl.program.ProgramCache keys by it).

        Returns
        -------
        tuple
            The name, the file's text as it is now, and the functions asked for.

        Raises
        ------
        OSError
            The file cannot be read.
        """
        return self.name, self.source(), self.functions

    def source(self) -> str:
        """The user's GLSL as it is now (a file is read again).

        Returns
        -------
        str

        Raises
        ------
        OSError
            The file cannot be read.
        """
        return self.path.read_text() if self.path is not None else str(self.text)

    def chosen(self, text: str | None = None) -> tuple[str, ...]:
        """The functions taken from the user's GLSL, in ``SPLICED_FUNCTIONS``' order.

        Parameters
        ----------
        text : str, optional
            The GLSL to look in (default: ``source()``).

        Returns
        -------
        tuple of str

        Raises
        ------
        ValueError
            A function of ``functions`` that the GLSL does not define; with ``functions``
            None, a GLSL that defines none of lighting.glsl's functions.

        Examples
        --------
        >>> ShadingModel.from_source("void helper() {}").chosen()  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: path: user.glsl defines none of lighting.glsl's functions (...)
        """
        spans = function_spans(self.source() if text is None else text)
        if self.functions is not None:
            missing = [f for f in self.functions if f not in spans]
            if missing:
                raise ValueError(f"functions: {', '.join(missing)} not defined in {self.name}")
            return tuple(f for f in SPLICED_FUNCTIONS if f in self.functions)
        chosen = tuple(f for f in SPLICED_FUNCTIONS if f in spans)
        if not chosen:
            raise ValueError(
                f"path: {self.name} defines none of lighting.glsl's functions "
                f"({', '.join(SPLICED_FUNCTIONS)})"
            )
        return chosen

    def lighting_source(self) -> str:
        """lighting.glsl with the chosen functions (and the file's helpers, unless a
        function of camera.glsl took them) spliced in: ``spliced_source("lighting.glsl")``.

        The text has symbolic ``#line N "file"`` directives (glshade.gl.program numbers
        them), so compile errors point at the user's file and lines.

        Returns
        -------
        str

        Raises
        ------
        UserSourceError
            A top-level constant or macro of the user's whose name lighting.glsl uses
            (other than glshade's own line, as in a copy of the file).
        ValueError
            As ``chosen``.
        OSError
            The user's file cannot be read.
        """
        return self.spliced_source("lighting.glsl")

    def spliced_source(self, file: str, included: Iterable[str] | None = None) -> str:
        """A shader file of ``SPLICED_FILES`` with the chosen functions of it spliced in.

        The file's helpers and top-level declarations go into the first spliced file of a
        shader stage that gets a chosen function: into this one, unless one of
        ``included`` got one. A file that gets none is glshade's text. A function of
        glshade's that is not to be replaced (camera.glsl's ``clip_position``) is left
        out when the file holds glshade's own text of it, as a copy of the file does.

        Parameters
        ----------
        file : str
            One of ``SPLICED_FILES``.
        included : iterable of str, optional
            The spliced files the shader stage included before ``file``
            (glshade.gl.program passes them); default: those before it in
            ``SPLICED_FILES``' order.

        Returns
        -------
        str
            As ``lighting_source``.

        Raises
        ------
        ValueError
            A file not in ``SPLICED_FILES``; as ``lighting_source``.
        UserSourceError
            As ``lighting_source``; also a function of glshade's that is not one to
            replace, with a text other than glshade's.
        """
        from .glsl import read_shader as _read

        if file not in SPLICED_FILES:
            raise ValueError(f"file: {file!r} is not one of {', '.join(SPLICED_FILES)}")
        names = list(SPLICED_FILES)
        if included is None:
            before = tuple(names[: names.index(file)])
        else:
            before = tuple(f for f in names if f in set(included) and f != file)
        bases = tuple(_read(name) for name in SPLICED_FILES)
        return _spliced(self, file, bases, self.source(), before)

    def _splice(self, file: str, bases: tuple[str, ...], user: str, before: tuple[str, ...]) -> str:
        """spliced_source's work on the texts given (``bases``: SPLICED_FILES' texts;
        ``before``: the spliced files the stage included before ``file``)."""
        names = list(SPLICED_FILES)
        base = bases[names.index(file)]
        chosen = self.chosen(user)
        base_spans, user_spans = function_spans(base), function_spans(user)
        base_lines, user_lines = base.split("\n"), user.split("\n")
        kept_own = _own_functions(bases)  # glshade's functions that are not to replace
        helpers = []
        for name in (n for n in user_spans if n not in SPLICED_FUNCTIONS):
            first, last = user_spans[name]
            if name not in kept_own:
                helpers.append(name)
            elif _normalised("\n".join(user_lines[first : last + 1])) != kept_own[name][1]:
                raise UserSourceError(
                    f"{self.name}:{first + 1}: '{name}' is a function of glshade's "
                    f"{kept_own[name][0]}, not one a file may replace "
                    f"({', '.join(SPLICED_FUNCTIONS)}): leave it as glshade's or give "
                    "yours another name"
                )
        own = {" ".join(t.split()) for b in bases for _, _, t in declarations(b)}
        used = {w for b in bases for w in re.findall(r"\w+", _blank_comments(b))}
        kept = []
        for name, line, text in declarations(user):
            if " ".join(text.split()) in own:
                continue  # glshade's own line, in a copy of lighting.glsl
            if name in used or name.startswith(("gl_", "GL_")):
                raise UserSourceError(
                    f"{self.name}:{line + 1}: '{name}' is a name of glshade's lighting.glsl "
                    "(a constant, macro, uniform or function the program defines); "
                    "a file may not redefine it: give yours another name"
                )
            kept.append((line, text))

        def chunk(name: str) -> list[str]:
            first, last = user_spans[name]
            return [f'#line {first + 1} "{self.name}"', *user_lines[first : last + 1]]

        replace = {base_spans[n][0]: (base_spans[n][1], n) for n in chosen if n in base_spans}
        # helpers and declarations: in the stage's first spliced file with a chosen function
        helpers_done = any(n in SPLICED_FILES[f] for f in before for n in chosen)
        out: list[str] = []
        i = 0
        while i < len(base_lines):
            if i not in replace:
                out.append(base_lines[i])
                i += 1
                continue
            last, name = replace[i]
            if not helpers_done:
                for line, text in kept:
                    out += [f'#line {line + 1} "{self.name}"', *text.split("\n")]
                for helper in helpers:
                    out += chunk(helper)
                helpers_done = True
            out += chunk(name)
            out.append(f'#line {last + 2} "{file}"')
            i = last + 1
        return "\n".join(out)


@functools.lru_cache(maxsize=64)
def _spliced(
    model: ShadingModel, file: str, bases: tuple[str, ...], user: str, before: tuple[str, ...]
) -> str:
    """``model._splice``, once per model, file, texts and stage: a check asks for it for
    every program variant and stage, and parsing the functions in Python is what costs
    (0.7 s a check, measured, before this cache)."""
    return model._splice(file, bases, user, before)


def _normalised(text: str) -> str:
    """GLSL text without comments, its whitespace runs as one space (to compare)."""
    return " ".join(_blank_comments(text).split())


@functools.lru_cache(maxsize=4)
def _own_functions(bases: tuple[str, ...]) -> dict[str, tuple[str, str]]:
    """The functions of SPLICED_FILES' texts ``bases`` that a user's file may not replace:
    name -> (its file, its text normalised)."""
    out = {}
    for file, base in zip(SPLICED_FILES, bases, strict=True):
        lines = base.split("\n")
        for name, (first, last) in function_spans(base).items():
            if name not in SPLICED_FUNCTIONS:
                out[name] = (file, _normalised("\n".join(lines[first : last + 1])))
    return out


def load_function(spec: str) -> tuple[str, Callable[..., Any]]:
    """Import the NumPy function that ``module:function`` (or ``path/file.py:function``) names.

    The function's name must be one of glshade.lighting's, whose function it replaces. A
    module is imported with the current directory on ``sys.path``; a ``.py`` path is run
    as a module of its own.

    Parameters
    ----------
    spec : str
        ``module:function`` or ``path/file.py:function``.

    Returns
    -------
    (str, callable)
        The function's name and the function, as ``ShadingModel(numpy=...)`` takes them.

    Raises
    ------
    ValueError
        No ``:``; a name that is not a lighting function; no such file; a module that
        cannot be imported; no callable of that name in it.

    Examples
    --------
    >>> load_function("glshade.lighting")
    Traceback (most recent call last):
    ...
    ValueError: numpy: expected module:function, got 'glshade.lighting'
    """
    import importlib
    import importlib.util
    import sys

    module_name, _, attr = spec.rpartition(":")
    if not module_name or not attr:
        raise ValueError(f"numpy: expected module:function, got {spec!r}")
    if attr not in NUMPY_FUNCTIONS:
        raise ValueError(
            f"numpy: {attr!r} is not a lighting function ({', '.join(NUMPY_FUNCTIONS)})"
        )
    if module_name.endswith(".py"):
        path = Path(module_name)
        if not path.is_file():
            raise ValueError(f"numpy: no such file: {path}")
        loader = importlib.util.spec_from_file_location(path.stem, path)
        assert loader is not None and loader.loader is not None
        module = importlib.util.module_from_spec(loader)
        loader.loader.exec_module(module)
    else:
        added = "" not in sys.path
        if added:
            sys.path.insert(0, "")  # a module beside the user's files, for this import only
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ValueError(f"numpy: cannot import {module_name!r}: {exc}") from None
        finally:
            if added and "" in sys.path:
                sys.path.remove("")
    function = getattr(module, attr, None)
    if not callable(function):
        raise ValueError(f"numpy: {module_name} has no function {attr!r}")
    return attr, function
