"""Graded exercises: ``glshade exercise init DIR [--number N]`` writes a lighting.glsl
(or, for exercise 2, a camera.glsl, for exercise 5 a shadow.glsl) whose functions for
exercise N are TODOs, a README that states the task in the words of the spec, with
hints, and the command that grades it (``glshade check`` of that file).

The sequence (``EXERCISES``): 1, the three term functions of SPEC section 4; 2, the
vertex and fragment shaders' own steps (the lighting point in world space and the
normal matrix of SPEC section 8, the normal renormalised per fragment of SPEC section 6);
3, the sun and spot lights of SPEC section 13; 4, attenuation and Blinn's half-vector
(both of SPEC section 4); 5, applying each light's shadow-map visibility
(SPEC section 14). ``LEFT`` names any exercise of the sequence not built yet, and why
(none today).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .image import write_text
from .model import SPLICED_FILES, TERM_FUNCTIONS, function_spans

TODO = {
    "ambient_light": "ambient = ka * Ia",
    "diffuse_light": "diffuse = sum_i fatt(d_i) * I0_i * kd * max(N.L_i, 0)",
    "specular_light": (
        "specular = sum_i fatt(d_i) * I0_i * ks * [N.L_i > 0] * max(R_i.V, 0)^ncoeff,\n"
        "    //       R_i = 2 (N.L_i) N - L_i, V = (C - P)/|C - P|"
    ),
}

README = """# Exercise: Phong lighting in GLSL

Write the three functions of `lighting.glsl` marked TODO. For a surface point `P` with
unit normal `N`, viewer `C`, and light `i` at `S_i` with intensity `I0_i`
(SPEC section 4):

```
L_i = (S_i - P)/d_i,   d_i = |S_i - P|,   V = (C - P)/|C - P|
R_i = 2 (N.L_i) N - L_i
ambient  = ka * Ia
diffuse  = sum_i fatt(d_i) * I0_i * kd * max(N.L_i, 0)
specular = sum_i fatt(d_i) * I0_i * ks * [N.L_i > 0] * max(R_i.V, 0)^ncoeff
colour   = ambient + diffuse + specular        (per channel, unclamped float)
```

`[N.L_i > 0]` is 1 when the light is in front of the surface and 0 otherwise: no
highlight from a light behind it. `fatt` is `attenuation_factor(d)`. The hard cases have
defined results, never NaN: a light at `P` (`light_vector` returns false) adds nothing, a
camera at `P` adds no specular, `max(R.V, 0)^0` is 1 (use `phong_factor`, which also
keeps huge `ncoeff` from NaN).

Grade it (every case of the corpus, in flat, Gouraud and Phong shading; a report with
your images, the reference and their difference):

```sh
glshade check lighting.glsl --report report
```

It exits 0 when every case passes. A failing check says which function still fails
and, when your images match a known mistake, names it and gives a hint. To grade one
function at a time: `glshade check lighting.glsl --function diffuse_light`.
"""


CASTERS_README = """# Exercise 3: sun and spot lights in GLSL

Write the three functions of `lighting.glsl` marked TODO; the point lights' functions are
done. For a surface point `P` with unit normal `N` (SPEC section 13):

```
sun i:   L = -D_i (D_i: the way its light travels), fatt = 1, no distance test
spot i:  L = (S_i - P)/d_i as a point light's, times fatt(d_i) and
         cone = clamp((cos(theta) - cos(outer)) / (cos(inner) - cos(outer)), 0, 1),
         cos(theta) = (-L).D_i;  inner == outer: a hard edge, cos(theta) >= cos(outer)
each:    I0_i * caster_light(N, L, V, seen, kd, ks)   (its diffuse and specular share)
```

`directional_light` sums the suns (`NUM_DIRECTIONAL_LIGHTS`, `u_directional_direction`,
`u_directional_intensity`), `spot_light` the spots (`u_spot_position`, `u_spot_direction`,
`u_spot_cos`: cos(inner), cos(outer); `u_spot_intensity`), with `cone_factor` for the
cone. `view_vector` gives V, `light_vector` L and d (false for a light at P: it adds
nothing).

Grade it: `glshade check lighting.glsl --report report`. The point-light cases pass from
the start; the `light types:` line says whether the sun and spot cases do, and a known
mistake (a spot without its cone, a sun's D used as L) is named with a hint.
"""

ATTENUATION_README = """# Exercise 4: attenuation and Blinn in GLSL

Write `attenuation_factor` of `lighting.glsl` and the Blinn branch of `specular_light`
(both marked TODO). The fall-off of a point or spot light at distance `d`, and
Blinn-Phong's highlight, which replaces max(R.V, 0)^n (SPEC section 4):

```
fatt(d) = 1 / (c0 + c1 d + c2 d^2),   (c0, c1, c2) = u_attenuation   when ATTENUATION is 1
fatt(d) = 1                                                          when it is 0 (the seed's)
H = (L + V)/|L + V|,   factor = max(N.H, 0)^n             when REFLECTION_BLINN is 1
```

`ATTENUATION` and `REFLECTION_BLINN` are defines (`#if ... #else ... #endif`): the program
is built with or without each. `safe_normalize` makes H, and `phong_factor(N, H, n)` is
max(N.H, 0)^n for unit vectors. Grade it: `glshade check lighting.glsl --report report`;
the `attenuation` and `spot_sphere` cases light with attenuation, the `blinn` case with
Blinn's highlight. Dividing by d instead of d^2 is a known mistake the check names, and
so is Blinn's N.H where Phong's R.V was asked.
"""

VERTEX_README = """# Exercise 2: the vertex and fragment shaders of Gouraud and Phong

The lighting functions are done; this exercise is the shaders' own steps around them
(SPEC sections 6 and 8). Write the three functions of `camera.glsl` marked TODO: the
first two are camera.glsl's, which `gouraud.vert` and `phong.vert` call for every vertex;
the third is lighting.glsl's `fragment_normal`, which `phong.frag` calls for every pixel
(`glshade check` puts each function into its own file).

```
P = M p              the lighting point in world space: M = u_world_from_object, the pose
                     (its 3 x 3 part: positions are relative to the object's centre)
N = (M^-1)^T n       the normal in world space by the normal matrix: u_normal_from_object
                     (glshade makes it in float64), or transpose(inverse(mat3(M))) * n
N = N / |N|          Phong, per fragment: the interpolated normal is shorter than 1
                     inside a triangle; a zero one stays zero (safe_normalize)
```

Gouraud lights each vertex with `P` and `N` (`gouraud.vert`: `safe_normalize(world_normal(n))`)
and interpolates the colour; Phong interpolates `P` and `N` and lights each fragment with
`fragment_normal(N)`. The lights and the camera (`S_i`, `C`) are in world space, so `P`
and `N` must be too.

Grade it: `glshade check camera.glsl --report report`. Until written, the skeleton passes
each value through unchanged (object space as world space, the interpolated normal as
it is): the `posed` case (an ellipsoid: a sphere under a non-uniform scale, a rotation
and a translation) fails in every shading, and the Phong cases of curved meshes fail.

## Hints

- At the identity pose the two spaces are one, so only the `posed` case tells them
  apart: if only it fails, look at `world_position` and `world_normal`.
- The pose stretches the ellipsoid along its first axis; transformed by the pose, its
  normals lean along that axis too, off the surface. The normal matrix undoes that: a
  rotation's is itself, and a uniform scale changes only the length, which the shaders
  renormalise, so only a non-uniform scale shows the difference.
- If the Phong cases of the sphere dim between the vertices and only those fail,
  `fragment_normal` does not renormalise.
- Three mistakes are named with a hint: `lighting_point_object_space` (the lighting
  point left in object space), `normal_matrix_wrong` (the normal transformed by the
  pose) and `normal_not_renormalised`.
- These functions run in the vertex stage before lighting.glsl: they may use GLSL's
  built-ins and camera.glsl's uniforms, not lighting.glsl's functions (write
  `normalize`, not `safe_normalize`, there). `clip_position` is glshade's: leave it.
"""

SHADOWS_README = """# Exercise 5: shadows in GLSL

Write `shadow_lights` of `shadow.glsl` (marked TODO). glshade renders each casting
light's shadow map and looks it up for you (`tile_visibility(tile, P, N, cube)`: the
share of the k x k texels around P's whose stored depth is no nearer the light, 1 where
lit, 0 in shadow). Your part is where the visibility goes (SPEC section 14):

```
vis_i = tile_visibility(tile of light i, P, N, cube)    where light i casts (tile >= 0),
                                                        lights P (light_vector true) and
                                                        faces it (N.L > EPS_COS), and for
                                                        a spot, P is inside the outer cone
vis_i = 1                                               everywhere else
I0_i  <- I0_i * vis_i  (u_light_intensity[i] = u_light_intensity_unshadowed[i] * vis)
```

Each light function reads I0_i, so a shadow takes the diffuse and specular share of
that light, and never the ambient term. A point light's tile is its first of six
(`u_light_shadow[i]`) plus `cube_face(P - S_i)`; a sun's is `u_directional_shadow[i]`
(L = -D), a spot's `u_spot_shadow[i]`. Until written, the skeleton lights every point as
if nothing cast a shadow.

Grade it: `glshade check shadow.glsl --report report`. The `shadow`, `sun_shadow` and
`spot_shadow` cases (a ball over a quad, one light of each type) fail until it works; an
inverted visibility (I0 (1 - vis)) is a known mistake the check names.
"""


@dataclass(frozen=True)
class Exercise:
    """One exercise of the sequence: the functions a student writes and the task.

    Parameters
    ----------
    number : int
        Its place in the sequence.
    title : str
    todo : dict of str to (str, str)
        Each function of ``file`` to write -> (its TODO comment, the statements its
        body holds until written, e.g. ``return vec3(0.0);``).
    readme : str
        The task, as README.md.
    parts : dict of str to (str, str)
        Each function of which only a part is to write -> (glshade's text of that part,
        exactly once in the file; the skeleton's, holding a TODO).
    file : str
        The shader file the student writes, one of glshade.model.SPLICED_FILES.
    borrowed : tuple of (str, str)
        Functions of other spliced files that the student writes in ``file`` too: (the
        file, the function), appended to ``file``'s text with their comment lines
        (the check splices each into its own file).
    """

    number: int
    title: str
    todo: dict[str, tuple[str, str]]
    readme: str
    parts: dict[str, tuple[str, str]] = field(default_factory=dict)
    file: str = "lighting.glsl"
    borrowed: tuple[tuple[str, str], ...] = ()

    @property
    def functions(self) -> tuple[str, ...]:
        """The functions that hold a TODO in the skeleton: ``todo``'s, then ``parts``'."""
        return (*self.todo, *self.parts)


EXERCISES = {
    1: Exercise(
        1,
        "Phong lighting: ambient, diffuse and specular",
        {name: (TODO[name], "return vec3(0.0);") for name in TERM_FUNCTIONS},
        README,
    ),
    2: Exercise(
        2,
        "The vertex and fragment shaders: spaces, the normal matrix, renormalisation",
        {
            "world_position": (
                "the lighting point in world space: P = M [p, 1], M = "
                "u_world_from_object\n    //       (the pose, a mat4)",
                "return position_object;",
            ),
            "world_normal": (
                "the normal in world space by the normal matrix (M^-1)^T of the pose's "
                "3 x 3 part,\n    //       not by the pose M (u_normal_from_object holds "
                "it)",
                "return normal_object;",
            ),
            "fragment_normal": (
                "phong.frag's N: the interpolated normal renormalised (a zero one stays "
                "zero),\n    //       safe_normalize(interpolated)",
                "return interpolated;",
            ),
        },
        VERTEX_README,
        file="camera.glsl",
        borrowed=(("lighting.glsl", "fragment_normal"),),
    ),
    3: Exercise(
        3,
        "Sun and spot lights",
        {
            "directional_light": (
                "sum over the suns of u_directional_intensity[i] * caster_light(N, L, V, "
                "seen, kd, ks),\n    //       L = -u_directional_direction[i]",
                "return vec3(0.0);",
            ),
            "cone_factor": (
                "clamp((cos_theta - cos(outer)) / (cos(inner) - cos(outer)), 0, 1),\n"
                "    //       cos_cone = (cos(inner), cos(outer)); inner == outer: a hard edge",
                "return 0.0;",
            ),
            "spot_light": (
                "sum over the spots of fatt(d) * cone_factor((-L).D, u_spot_cos[i]) *\n"
                "    //       u_spot_intensity[i] * caster_light(N, L, V, seen, kd, ks)",
                "return vec3(0.0);",
            ),
        },
        CASTERS_README,
    ),
    4: Exercise(
        4,
        "Attenuation",
        {
            "attenuation_factor": (
                "fatt = 1/(c0 + c1 d + c2 d^2), (c0, c1, c2) = u_attenuation, when "
                "ATTENUATION is 1;\n    //       fatt = 1 when it is 0",
                "return 1.0;",
            )
        },
        ATTENUATION_README,
        parts={
            "specular_light": (
                "        float factor = phong_factor(N, safe_normalize(L + V), ncoeff);"
                "  // (N.H)^n\n",
                "        // TODO: Blinn: factor = max(N.H, 0)^ncoeff, H = (L + V)/|L + V|\n"
                "        float factor = 0.0;\n",
            )
        },
    ),
    5: Exercise(
        5,
        "Shadows: each light's visibility",
        {
            "shadow_lights": (
                "each casting light's I0 times its visibility at P (1 where it is not looked"
                " up):\n    //       u_light_intensity[i] = u_light_intensity_unshadowed[i]"
                " * vis,\n    //       and the suns' and the spots' alike",
                "#if NUM_LIGHTS > 0\n"
                "for (int i = 0; i < NUM_LIGHTS; ++i) u_light_intensity[i] = "
                "u_light_intensity_unshadowed[i];\n#endif\n"
                "#ifdef NUM_DIRECTIONAL_LIGHTS\n"
                "for (int i = 0; i < NUM_DIRECTIONAL_LIGHTS; ++i)\n"
                "    u_directional_intensity[i] = u_directional_intensity_unshadowed[i];\n"
                "#endif\n#ifdef NUM_SPOT_LIGHTS\n"
                "for (int i = 0; i < NUM_SPOT_LIGHTS; ++i) u_spot_intensity[i] = "
                "u_spot_intensity_unshadowed[i];\n#endif",
            )
        },
        SHADOWS_README,
        file="shadow.glsl",
    ),
}
LEFT: dict[int, str] = {}  # an exercise of the sequence not built yet -> why (none today)


def solution(number: int = 1) -> str:
    """glshade's own text of exercise ``number``'s file: its ``file``, with each of its
    ``borrowed`` functions appended (with its comment lines). What the skeleton's TODOs
    stand for; it passes the check.

    Parameters
    ----------
    number : int
        A key of ``EXERCISES``.

    Returns
    -------
    str
        GLSL.

    Raises
    ------
    ValueError
        An exercise that is not in ``EXERCISES``.

    Examples
    --------
    >>> "vec3 fragment_normal(vec3 interpolated)" in solution(2)
    True
    """
    from .glsl import read_shader as _read

    exercise = _exercise(number)
    text = _read(exercise.file)
    for file, name in exercise.borrowed:
        if file not in SPLICED_FILES or name not in SPLICED_FILES[file]:
            raise ValueError(f"number: exercise {number} borrows {name!r} of {file!r}")
        lines = _read(file).split("\n")
        first, last = function_spans("\n".join(lines))[name]
        while first > 0 and lines[first - 1].startswith("//"):
            first -= 1  # the function's own comment lines
        text = (
            text.rstrip("\n")
            + f"\n\n// {file}'s {name}: written here too; glshade check puts it into {file}.\n"
            + "\n".join(lines[first : last + 1])
            + "\n"
        )
    return text


def skeleton(number: int = 1) -> str:
    """glshade's lighting.glsl (or the exercise's ``file``, with its ``borrowed``
    functions: ``solution``) with the bodies of exercise ``number``'s functions replaced
    by TODOs.

    Each keeps its signature; its body becomes a ``// TODO:`` comment stating what it
    computes and a placeholder (``return vec3(0.0);`` for exercise 1's terms). Each of
    its ``parts`` is replaced by the skeleton's text.

    Parameters
    ----------
    number : int
        A key of ``EXERCISES``.

    Returns
    -------
    str
        GLSL, the text of the exercise's lighting.glsl.

    Raises
    ------
    ValueError
        An exercise that is not in ``EXERCISES``; a part whose text is not once in the
        file.

    Examples
    --------
    >>> "// TODO: ambient = ka * Ia" in skeleton()
    True
    >>> skeleton(3).count("TODO")
    3
    """
    exercise = _exercise(number)
    text = solution(number)
    for name, (old, new) in exercise.parts.items():
        if text.count(old) != 1:
            raise ValueError(
                f"number: exercise {number}'s part of {name} is not once in {exercise.file}"
            )
        text = text.replace(old, new)
    lines = text.split("\n")
    spans = function_spans(text)
    out: list[str] = []
    i = 0
    starts = {spans[name][0]: name for name in exercise.todo}
    while i < len(lines):
        if i not in starts:
            out.append(lines[i])
            i += 1
            continue
        name = starts[i]
        first, last = spans[name]
        head = first
        while "{" not in lines[head]:
            head += 1
        out += lines[first : head + 1]
        comment, placeholder = exercise.todo[name]
        body = [line if line.startswith("#") else f"    {line}" for line in placeholder.split("\n")]
        out += [f"    // TODO: {comment}", *body, "}"]
        i = last + 1
    return "\n".join(out)


def _exercise(number: int) -> Exercise:
    if number not in EXERCISES:
        why = f" ({LEFT[number]})" if number in LEFT else ""
        known = ", ".join(map(str, EXERCISES))
        raise ValueError(f"number: exercise {number} is not one of {known}{why}")
    return EXERCISES[number]


SPEC_NOTE = """
The citations ("SPEC section 4") are the sections of `spec.md`, glshade's rendering
contract, written beside this file.
"""


def spec_path() -> Path:
    """glshade's rendering contract, which "SPEC section N" cites: ``docs/spec.md`` of a
    checkout, or the copy a wheel ships as ``glshade/spec.md``.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        Neither is there.
    """
    here = Path(__file__).resolve().parent
    for candidate in (here / "spec.md", here.parent / "docs" / "spec.md"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"glshade's spec.md not found next to {here}")


def init(folder: str | Path, force: bool = False, number: int = 1) -> list[Path]:
    """Write exercise ``number`` into ``folder``; refuses to overwrite unless ``force``.

    Parameters
    ----------
    folder : str or pathlib.Path
        Made when missing; gets the exercise's ``file`` (``skeleton(number)``: a
        ``lighting.glsl``, exercise 2's ``camera.glsl`` or exercise 5's ``shadow.glsl``),
        ``README.md`` and ``spec.md`` (the contract its README cites).
    force : bool
        Overwrite those files when they exist.
    number : int
        A key of ``EXERCISES`` (default 1).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        One of the files exists and ``force`` is false, ``folder`` is not a folder, or
        the exercise is not in ``EXERCISES``.
    """
    exercise = _exercise(number)
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"DIR: {folder} exists and is not a folder (give a folder to make)")
    files = {
        folder / exercise.file: skeleton(number),
        folder / "README.md": exercise.readme + SPEC_NOTE,
        folder / "spec.md": spec_path().read_text(encoding="utf-8"),
    }
    existing = [p for p in files if p.exists()]
    if existing and not force:
        raise ValueError(f"DIR: {existing[0]} exists (--force overwrites)")
    return [write_text(p, t) for p, t in files.items()]
