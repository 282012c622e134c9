"""Build docs/guide.md, the GLSL lighting guide, from the real files.

Every code excerpt is pulled from shaders/*.glsl and glshade/lighting.py when the guide
is built, so the guide cannot drift from the code (tests/test_guide.py rebuilds it and
compares); the figures are rendered by glshade into docs/img/.

    python scripts/build_guide.py [--out docs] [--no-images]
"""

from __future__ import annotations

import argparse
import ast
import html
import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHADERS = ROOT / "shaders"
LIGHTING_PY = ROOT / "glshade" / "lighting.py"
SHADOW_PY = ROOT / "glshade" / "reference" / "shadow.py"

PAIRS = [  # (GLSL function, NumPy function, what it is)
    ("ambient_light", "ambient_light", "Ambient: ka Ia, light from everywhere."),
    (
        "diffuse_light",
        "diffuse_light",
        "Diffuse: kd I0 max(N.L, 0) summed over the lights: Lambert's cosine law.",
    ),
    (
        "specular_light",
        "specular_light",
        "Specular: ks I0 max(R.V, 0)^n where N.L > 0, with R = 2(N.L)N - L, the mirror ray.",
    ),
    ("light_vector", "light_vector", "The direction and distance to a light, or none."),
    ("phong_factor", "phong_factor", "The highlight's falloff, (R.V)^n, computed stably."),
    ("attenuation_factor", "attenuation_factor", "fatt(d): 1, or 1/(c0 + c1 d + c2 d^2)."),
    ("safe_normalize", "safe_normalize", "Unit normals, and the zero vector for none."),
    ("phong_light", "phong_light", "The sum of the terms the program was built with."),
]

GUARDS = [  # (SPEC section 5 case, a line of shaders/lighting.glsl, why the guard is there)
    (
        "N of (near) zero length",
        "return len > EPSILON",
        "normalising a zero vector divides by zero; a vertex with no orientation (cancelling "
        "faces) or an interpolated normal passing through zero gets ambient light only",
    ),
    (
        "a light within epsilon of P",
        "if (d <= u_eps_distance) return false;",
        "L = (S - P)/d is 0/0 there; the light adds nothing",
    ),
    (
        "the camera within epsilon of P",
        "if (dc <= u_eps_distance) return vec3(0.0);",
        "V = (C - P)/|C - P| is 0/0 there; specular adds nothing",
    ),
    (
        "N.L = 0 (a light grazing the surface)",
        "if (n_dot_l <= EPS_COS) continue;",
        "float rounding of an exact 0 must not switch a highlight on or off",
    ),
    (
        "ncoeff = 0",
        "if (ncoeff == 0.0) return 1.0;",
        "GLSL's pow(0, 0) is undefined; SPEC section 5 says max(R.V, 0)^0 = 1 wherever N.L > 0",
    ),
    (
        "R.V <= 0",
        "if (r_dot_v <= 0.0) return 0.0;",
        "pow(x, n) is undefined for x < 0 in GLSL, and max(R.V, 0) is 0 there",
    ),
    (
        "ncoeff very large (1e4 and up)",
        "return exp(ncoeff * log_c);",
        "exp of a very negative number underflows to 0 cleanly; and log(R.V) comes from "
        "|R - V|^2/2, which keeps the digits that float32 R.V loses next to the highlight "
        "(GPU-vs-CPU difference at n = 1e4: 3.6e-4 with pow(R.V, n), 5.6e-6 with this)",
    ),
]


def glsl_function(name: str, path: Path = SHADERS / "lighting.glsl") -> str:
    """The text of GLSL function ``name``: from its signature to the closing brace."""
    text = path.read_text()
    m = re.search(rf"^\w+ {name}\(.*?^}}", text, flags=re.MULTILINE | re.DOTALL)
    if not m:
        raise ValueError(f"no GLSL function {name} in {path.name}")
    return m.group(0)


def glsl_main(path: Path) -> str:
    return glsl_function("main", path)


def python_function(name: str, path: Path = LIGHTING_PY) -> str:
    """The source of Python function ``name`` in ``path``, its docstring cut to the
    summary line (the Parameters and Returns sections are the API's, not the maths')."""
    text = path.read_text()
    for node in ast.parse(text).body:
        if isinstance(node, ast.FunctionDef) and node.name == name:
            segment = ast.get_source_segment(text, node)
            assert segment is not None
            doc = node.body[0]
            if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant):
                full = ast.get_source_segment(text, doc)
                assert full is not None
                summary = str(doc.value.value).strip().split("\n\n")[0]
                segment = segment.replace(full, f'"""{summary}"""', 1)
            return segment
    raise ValueError(f"no Python function {name} in {path.name}")


def guard_line(fragment: str) -> str:
    lines = [
        ln.strip() for ln in (SHADERS / "lighting.glsl").read_text().splitlines() if fragment in ln
    ]
    if not lines:
        raise ValueError(f"the guard {fragment!r} is not in shaders/lighting.glsl")
    return lines[0]


def side_by_side(
    left: str,
    right: str,
    files: tuple[str, str] = ("shaders/lighting.glsl", "glshade/lighting.py"),
) -> str:
    cell = '<td valign="top"><pre lang="{}">{}</pre></td>'
    return (
        f"<table><tr><th>GLSL ({files[0]})</th>"
        f"<th>NumPy ({files[1]})</th></tr>\n<tr>"
        + cell.format("glsl", html.escape(left))
        + cell.format("python", html.escape(right))
        + "</tr></table>"
    )


def vectors_svg() -> str:
    """The diagram of N, L, R, V and H at P, drawn from the model's own formulas."""
    N = np.array([0.0, 1.0])
    L = np.array([-np.sin(np.radians(50)), np.cos(np.radians(50))])
    V = np.array([np.sin(np.radians(25)), np.cos(np.radians(25))])
    R = 2 * (N @ L) * N - L
    H = (L + V) / np.linalg.norm(L + V)
    origin, scale = np.array([200.0, 200.0]), 150.0
    colours = {"N": "#000", "L": "#d80", "R": "#c00", "V": "#06c", "H": "#080"}
    parts = [
        '<svg xmlns="http://www.w3.org/2000/svg" width="400" height="272" '
        'font-family="sans-serif" font-size="16">',
        '<defs><marker id="a" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" '
        'markerHeight="7" orient="auto"><path d="M0,0 L10,5 L0,10 z"/></marker></defs>',
        '<line x1="20" y1="200" x2="380" y2="200" stroke="#888" stroke-width="3"/>',
        '<text x="300" y="225" fill="#888">surface</text>',
        '<circle cx="200" cy="200" r="4"/><text x="206" y="222">P</text>',
    ]
    for name, vec in (("N", N), ("L", L), ("R", R), ("V", V), ("H", H)):
        x, y = origin + scale * np.array([vec[0], -vec[1]])
        dash = ' stroke-dasharray="6,4"' if name == "H" else ""
        parts.append(
            f'<line x1="200" y1="200" x2="{x:.1f}" y2="{y:.1f}" stroke="{colours[name]}" '
            f'stroke-width="2.5" marker-end="url(#a)"{dash}/>'
        )
        tx, ty = origin + (scale + 14) * np.array([vec[0], -vec[1]])
        parts.append(
            f'<text x="{tx - 6:.1f}" y="{ty + 5:.1f}" fill="{colours[name]}">{name}</text>'
        )
    parts.append(  # under the surface's labels: above it, N's label would overlap it
        '<text x="20" y="258" fill="#444">R = 2(N.L)N - L;  H = (L + V)/|L + V|</text></svg>'
    )
    return "\n".join(parts) + "\n"


def render_images(img: Path) -> None:
    import glshade
    from glshade.figures import figure_grid
    from glshade.image import write_png

    img.mkdir(parents=True, exist_ok=True)
    scene = glshade.demo_scene(320, 320)
    with glshade.Renderer() as r:
        images = {
            (s, t): r.render(scene, shading=s, terms=t)
            for s in ("gouraud", "phong")
            for t in ("ambient", "diffuse", "specular", "all")
        }
        write_png(img / "figure.png", figure_grid(images, cell=240))
        g, p = (images[s, "all"].to_uint8() for s in ("gouraud", "phong"))
        highlight = images["phong", "specular"]
        spec = np.where(highlight.mask, highlight.color.max(axis=2), 0.0)  # not the background
        r0, c0 = np.unravel_index(np.argmax(spec), spec.shape)
        r0, c0 = int(np.clip(r0 - 24, 0, 320 - 48)), int(np.clip(c0 - 24, 0, 320 - 48))
        crops = [
            np.kron(x[r0 : r0 + 48, c0 : c0 + 48], np.ones((5, 5, 1), np.uint8)) for x in (g, p)
        ]
        gap = np.full((240, 8, 3), 255, np.uint8)
        write_png(img / "highlight.png", np.concatenate([crops[0], gap, crops[1]], axis=1))


def guide() -> str:
    from glshade.gl.program import shader_sources
    from glshade.scene import RenderOptions

    out = [
        "# Learning GLSL lighting with glshade",
        "",
        "<!-- Generated by scripts/build_guide.py from shaders/ and glshade/lighting.py; "
        "do not edit by hand. -->",
        "",
        "glshade implements the Phong reflection model once in GLSL "
        "(`shaders/lighting.glsl`) and once in NumPy (`glshade/lighting.py`), line by line "
        "alike; both renderers and the tests hold them to each other. This guide puts the "
        "two side by side, shows what Gouraud and Phong shading do with them, and why each "
        "guard against a hard case is there. Try it live in the "
        "[playground](playground.html).",
        "",
        "## The model",
        "",
        "For a surface point P with unit normal N, the camera at C and point lights i at "
        "S_i with intensity I0_i:",
        "",
        "```",
        "L_i = (S_i - P)/d_i,   d_i = |S_i - P|,   V = (C - P)/|C - P|",
        "R_i = 2 (N.L_i) N - L_i",
        "ambient  = ka * Ia",
        "diffuse  = sum_i fatt(d_i) * I0_i * kd * max(N.L_i, 0)",
        "specular = sum_i fatt(d_i) * I0_i * ks * [N.L_i > 0] * max(R_i.V, 0)^ncoeff",
        "colour   = ambient + diffuse + specular",
        "```",
        "",
        "![N, L, R, V and H at a surface point P](img/vectors.svg)",
        "",
        "- All vectors are unit length and point away from P: L to the light, V to the "
        "camera, N out of the surface. R is L mirrored about N.",
        "- `[N.L_i > 0]` is 1 when the light is in front of the surface and 0 when it is "
        "behind it or in its plane: a light behind the surface makes no highlight, even "
        "where R.V happens to be positive. The code tests `N.L > 1e-6` (`EPS_COS`), so "
        "that float rounding of an exact 0 cannot switch a highlight on.",
        "- `fatt(d)` is the attenuation: 1 by default (the assignment's choice), `1/d^2` "
        "with `attenuation=inverse_square`, or `1/(c0 + c1 d + c2 d^2)` with "
        "`attenuation=quadratic`.",
        "- Blinn-Phong (`reflection=blinn`) replaces max(R.V, 0) by max(N.H, 0) with the "
        "halfway vector H = (L + V)/|L + V|: the highlight is wider for the same n.",
        "- The colour is returned unclamped as a float image; the 8-bit image is "
        "`round(clamp(colour, 0, 1) * 255)`, so a colour above 1 clips to white.",
        "",
        "## Each function, in GLSL and in NumPy",
        "",
    ]
    for glsl_name, py_name, what in PAIRS:
        out += [
            f"### `{glsl_name}`",
            "",
            what,
            "",
            side_by_side(glsl_function(glsl_name), python_function(py_name)),
            "",
        ]
    out += [
        "## Light casters: the sun and the spot light",
        "",
        "Besides point lights, a scene may hold directional and spot lights "
        '(SPEC section 13; LearnOpenGL\'s "light casters"). A directional light, the sun, has '
        "a direction D, the way its light travels: L = -D at every point, fatt = 1 and no "
        "distance. A spot light is a point light at S with an axis D and two cone "
        "half-angles: inside the inner cone it shines fully, outside the outer not at "
        "all, and between them it fades with the cone factor "
        "`clamp((cos(theta) - cos(outer)) / (cos(inner) - cos(outer)), 0, 1)`, where "
        "`cos(theta) = (-L).D`. Every term sums over the lights of all types, and a "
        "program holds the loop of a type only when the scene has lights of it "
        "(`glshade shader --suns 1 --spots 1`). One light's diffuse and specular, seen "
        "along L, is shared by both loops:",
        "",
        side_by_side(glsl_function("caster_light"), python_function("caster_light")),
        "",
        side_by_side(glsl_function("cone_factor"), python_function("cone_factor")),
        "",
        side_by_side(glsl_function("spot_light"), python_function("spot_light")),
        "",
        "A point light, a sun and a spot light on the same scene "
        "(`python scripts/lights_figure.py`):",
        "",
        "![point, directional and spot lights](img/lights.png)",
        "",
        "## Shadows",
        "",
        "A light that casts (SPEC section 14) renders a depth map of the scene as it sees "
        "it: for each texel, the least depth along the light's axis of the surfaces there. "
        "A point is lit where its own depth, less a bias, is no deeper than the texels "
        "around it store: percentage-closer filtering over k x k texels "
        '(`shadows="map"`, `shadow_kernel=k`). Before any light function runs, '
        "`shadow_lights` sets each casting light's intensity to I0 times that visibility, "
        "so the functions above shadow diffuse and specular, and never ambient, with no "
        "change of signature. The lookup, in both languages:",
        "",
        side_by_side(
            glsl_function("tile_visibility", SHADERS / "shadow.glsl"),
            python_function("tile_visibility", SHADOW_PY),
            ("shaders/shadow.glsl", "glshade/reference/shadow.py"),
        ),
        "",
        "Too little bias and a lit surface shadows itself (acne); too much and a shadow "
        "leaves the foot of what casts it (peter-panning); a coarse map with a hard lookup "
        "is blocky, and the filter softens it (`python scripts/shadows_figure.py`; "
        "[shadows](shadows.md) has the measurements):",
        "",
        "![acne, peter-panning, a hard shadow and PCF, the defaults](img/shadows.png)",
        "",
        "## Gouraud and Phong shading",
        "",
        "Both call the same `phong_light`; they differ only in where. Gouraud shading "
        "calls it in the vertex shader, at each vertex, and the rasteriser interpolates "
        "the colours (`shaders/gouraud.vert`):",
        "",
        "```glsl",
        glsl_main(SHADERS / "gouraud.vert"),
        "```",
        "",
        "Phong shading interpolates position, normal and material and calls it for every "
        "fragment, after renormalising the normal (`shaders/phong.frag`):",
        "",
        "```glsl",
        glsl_main(SHADERS / "phong.frag"),
        "```",
        "",
        "Rows: Gouraud, Phong; columns: each term alone, then all three. On this coarse "
        "sphere (320 triangles) no vertex sits at the highlight's centre, so Gouraud's "
        "highlight is a dim, blurred patch spread over the triangles around the nearest "
        "vertices, and Phong's a bright round spot:",
        "",
        "![the demo figure](img/figure.png)",
        "",
        "The highlight, enlarged five times (Gouraud left, Phong right):",
        "",
        "![the highlight, Gouraud and Phong](img/highlight.png)",
        "",
        "Flat shading, for comparison, is the Gouraud program fed the face normal and "
        "the centroid at all three corners, with `flat` varyings.",
        "",
        "### How varyings cross the triangle",
        "",
        "`INTERPOLATION` is the interpolation qualifier of every varying: `smooth` "
        "(perspective-correct, the default) or `flat` (flat shading: one value per "
        "triangle). `TO_VARYING(a)` wraps each value the vertex shader hands on and "
        "`FROM_VARYING(a)` each value the fragment shader reads; with perspective-correct "
        "interpolation both are the identity, and with screen-space interpolation (the "
        "seed's, `SCREEN_SPACE` 1) they multiply by w and by 1/w, so that the GPU's "
        "perspective-correct interpolation becomes linear in screen space "
        "(`shaders/interpolation.glsl`):",
        "",
        "```glsl",
        (SHADERS / "interpolation.glsl").read_text().rstrip(),
        "```",
        "",
        "## The hard cases, and why each guard is there",
        "",
        "SPEC section 5 defines a result for each case where the equations divide by "
        "zero or leave GLSL's defined range. The guard, as it stands in "
        "`shaders/lighting.glsl` (NumPy has its twin):",
        "",
        "| case | guard | why |",
        "|---|---|---|",
    ]
    for case, fragment, why in GUARDS:
        why = why.replace("|", "\\|")  # a bar inside a table cell
        out.append(f"| {case} | `{guard_line(fragment)}` | {why} |")
    vert, frag = shader_sources(RenderOptions(shading="phong", terms="diffuse+specular"), 2, False)
    lines = frag.split("\n")
    defines = [lines[0]]
    for line in lines[1:]:
        if not line.startswith("#define"):
            break  # the head: the specialisation defines right after #version
        defines.append(line)
    out += [
        "",
        "## The program a scene gets",
        "",
        "Programs are specialised with `#define`s after `#version`, so a scene compiles "
        "only what it needs. `glshade shader --shading phong --terms diffuse+specular "
        "--lights 2` prints the whole source, with only the branches of each `#if` that "
        "these defines keep; its head:",
        "",
        "```glsl",
        *defines,
        "```",
        "",
    ]
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    parser.add_argument("--no-images", action="store_true")
    args = parser.parse_args()
    from glshade.image import write_text  # atomic: a page is never left half written

    write_text(args.out / "guide.md", guide())
    write_text(args.out / "img" / "vectors.svg", vectors_svg())
    if not args.no_images:
        render_images(args.out / "img")
    print(args.out / "guide.md")


if __name__ == "__main__":
    main()
