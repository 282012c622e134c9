"""Graded exercises: ``glshade exercise init DIR [--number N]`` writes a lighting.glsl
whose functions for exercise N are TODOs, a README that states the task in the words of
the spec, and the command that grades it (``glshade check lighting.glsl``).

The sequence (``EXERCISES``): 1, the three term functions of SPEC section 4; 3, the sun
and spot lights of SPEC section 13; 4, attenuation. ``LEFT`` says why 2, 5 and exercise
4's Blinn half are not here yet.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .image import atomic_write
from .model import TERM_FUNCTIONS, function_spans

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

ATTENUATION_README = """# Exercise 4: attenuation in GLSL

Write `attenuation_factor` of `lighting.glsl` (marked TODO): the fall-off of a point or
spot light at distance `d` (SPEC section 4):

```
fatt(d) = 1 / (c0 + c1 d + c2 d^2),   (c0, c1, c2) = u_attenuation   when ATTENUATION is 1
fatt(d) = 1                                                          when it is 0 (the seed's)
```

`ATTENUATION` is a define (`#if ATTENUATION ... #else ... #endif`): the program is built
with or without it. Grade it: `glshade check lighting.glsl --report report`; the
`attenuation` and `spot_sphere` cases light with it, and dividing by d instead of d^2 is
a known mistake the check names.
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
        Each function of lighting.glsl to write -> (its TODO comment, the statement its
        body holds until written, e.g. ``return vec3(0.0);``).
    readme : str
        The task, as README.md.
    """

    number: int
    title: str
    todo: dict[str, tuple[str, str]]
    readme: str


EXERCISES = {
    1: Exercise(
        1,
        "Phong lighting: ambient, diffuse and specular",
        {name: (TODO[name], "return vec3(0.0);") for name in TERM_FUNCTIONS},
        README,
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
    ),
}
LEFT = {
    2: "the vertex and fragment shaders of Gouraud and Phong: the check replaces "
    "lighting.glsl's functions, not whole shaders, so it cannot grade them yet",
    4: "its Blinn half: the check has no Blinn case yet (exercise 4 grades attenuation)",
    5: "shadows: not in the renderer yet",
}


def skeleton(number: int = 1) -> str:
    """glshade's lighting.glsl with the bodies of exercise ``number``'s functions replaced
    by TODOs.

    Each keeps its signature; its body becomes a ``// TODO:`` comment stating what it
    computes and a placeholder return (``return vec3(0.0);`` for exercise 1's terms).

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
        An exercise that is not in ``EXERCISES``.

    Examples
    --------
    >>> "// TODO: ambient = ka * Ia" in skeleton()
    True
    >>> skeleton(3).count("TODO")
    3
    """
    from .glsl import read_shader as _read

    exercise = _exercise(number)
    text = _read("lighting.glsl")
    lines = text.split("\n")
    spans = function_spans(text)
    out: list[str] = []
    i = 0
    starts = {spans[name][0]: name for name in exercise.todo}
    while i < len(lines):
        name = starts.get(i)
        if name is None:
            out.append(lines[i])
            i += 1
            continue
        first, last = spans[name]
        head = first
        while "{" not in lines[head]:
            head += 1
        out += lines[first : head + 1]
        comment, placeholder = exercise.todo[name]
        out += [f"    // TODO: {comment}", f"    {placeholder}", "}"]
        i = last + 1
    return "\n".join(out)


def _exercise(number: int) -> Exercise:
    if number not in EXERCISES:
        why = f" ({LEFT[number]})" if number in LEFT else ""
        known = ", ".join(map(str, EXERCISES))
        raise ValueError(f"number: exercise {number} is not one of {known}{why}")
    return EXERCISES[number]


def init(folder: str | Path, force: bool = False, number: int = 1) -> list[Path]:
    """Write exercise ``number`` into ``folder``; refuses to overwrite unless ``force``.

    Parameters
    ----------
    folder : str or pathlib.Path
        Made when missing; gets ``lighting.glsl`` (``skeleton(number)``) and
        ``README.md``.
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
    files = {folder / "lighting.glsl": skeleton(number), folder / "README.md": exercise.readme}
    existing = [p for p in files if p.exists()]
    if existing and not force:
        raise ValueError(f"DIR: {existing[0]} exists (--force overwrites)")
    return [atomic_write(p, lambda tmp, t=t: Path(tmp).write_text(t)) for p, t in files.items()]
