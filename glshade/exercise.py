"""Graded exercises: ``glshade exercise init DIR`` writes a lighting.glsl whose term
functions are TODOs, a README that states the task in the words of SPEC section 4, and
the command that grades it (``glshade check lighting.glsl``)."""

from __future__ import annotations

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


def skeleton() -> str:
    """glshade's lighting.glsl with the bodies of the term functions replaced by TODOs.

    Each of ``ambient_light``, ``diffuse_light`` and ``specular_light`` keeps its
    signature; its body becomes a ``// TODO:`` comment stating the term and
    ``return vec3(0.0);``.

    Returns
    -------
    str
        GLSL, the text of the exercise's lighting.glsl.

    Examples
    --------
    >>> "// TODO: ambient = ka * Ia" in skeleton()
    True
    """
    from .glsl import read_shader as _read

    text = _read("lighting.glsl")
    lines = text.split("\n")
    spans = function_spans(text)
    out: list[str] = []
    i = 0
    starts = {spans[name][0]: name for name in TERM_FUNCTIONS}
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
        out += [f"    // TODO: {TODO[name]}", "    return vec3(0.0);", "}"]
        i = last + 1
    return "\n".join(out)


def init(folder: str | Path, force: bool = False) -> list[Path]:
    """Write the exercise into ``folder``; refuses to overwrite unless ``force``.

    Parameters
    ----------
    folder : str or pathlib.Path
        Made when missing; gets ``lighting.glsl`` (``skeleton()``) and ``README.md``.
    force : bool
        Overwrite those files when they exist.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        One of the files exists and ``force`` is false, or ``folder`` is not a folder.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"DIR: {folder} exists and is not a folder (give a folder to make)")
    files = {folder / "lighting.glsl": skeleton(), folder / "README.md": README}
    existing = [p for p in files if p.exists()]
    if existing and not force:
        raise ValueError(f"DIR: {existing[0]} exists (--force overwrites)")
    return [atomic_write(p, lambda tmp, t=t: Path(tmp).write_text(t)) for p, t in files.items()]
