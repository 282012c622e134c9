"""Build docs/playground.html: the GLSL of shaders/ in WebGL2, on the built-in demo scene's
sphere on a floor, with the lighting functions in an editor.

The shaders are the package's own files, emitted as GLSL ES 3.00 by the same
#include/#define assembly (glshade.gl.program.assemble_mapped(..., es=True)) with the
text of lighting.glsl left as a slot and the light casters' #ifdef groups (SPEC section 13)
kept (and, for the programs with shadows, SHADOWS's, which includes shadow.glsl as
glshade does): the page fills the slot with the editor's text (yours) and with glshade's
own (the reference), leaves out the #ifdef groups whose defines are unset as
glshade.gl.program._drop_undefined does (so that its program text is glshade's), compiles
both as you type, and shows yours, the reference and their scaled |difference| with its
largest value in LSB (cleared on a compile error). The editor numbers its lines; compile
errors appear under the canvases with the editor's line numbers (lighting.glsl's lines
are numbered from LINE_BLOCK, as glshade numbers them), and the lines they name are marked.
Edits are kept in localStorage (a reset button restores glshade's functions); a share
link carries the text in the URL fragment, #src=<base64url of UTF-8>, which beats
?glsl=, which beats localStorage. Controls: the light's type (a point light, the sun:
glshade.DirectionalLight, or a spot: glshade.SpotLight), position (point, spot),
direction (sun, spot), cone half-angles (spot) and colour, ka, kd, ks, a logarithmic n
up to 1e6, the terms, Blinn, flat/Gouraud/Phong, attenuation (of the point and the spot
light: the sun is not attenuated, SPEC section 13), and shadows (SPEC section 14: the
light's shadow map, its tiles fitted as glshade.shadows fits them, rendered by
shaders/shadow.vert and .frag and looked up by shaders/shadow.glsl) with the map's size
and the percentage-closer filter's width (RenderOptions.shadow_kernel, one of
glshade.scene.SHADOW_KERNELS); #defines and uniforms are chosen as
glshade.gl.program.program_key and glshade.prepare choose them. The check view draws
glshade check's corpus (glshade.check.corpus, so every case of CASES) with your
functions and glshade's, each case's program key, uniforms and buffers made here by
glshade's own functions; a case the page cannot draw is listed with the reason.

Every control also reads the query string (?light=spot&ka=0.2&kd=0.7&ks=0.5&n=24
&lx=..&ly=..&lz=..&dx=..&dy=..&dz=..&inner=4&outer=8&lr=1&lg=1&lb=1&shading=gouraud
&terms=diffuse+specular&reflection=blinn&attenuation=quadratic&shadows=map&map=512
&kernel=3&glsl=<lighting.glsl text>: light is point, directional or spot, dx/dy/dz a
nonzero direction, normalised, 0 <= inner <= outer < 90 in degrees, map one of MAP_SIZES
and kernel one of SHADOW_KERNELS); a value out of range or unknown falls back to the
default and the page says so. The page
writes the canvas pixels of yours, base64, into <pre id="pixels">, the reference
program's vertex and fragment source (a JSON pair) into <pre id="source">, the shadow
tiles' texel_from_world matrices (relative to the object, JSON) into <pre id="tiles">,
the largest difference into <span id="maxlsb">, and compile errors into <pre
id="errors">: tests/test_playground.py reads them in headless Chromium.

    python scripts/build_playground.py [--out docs/playground.html]
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

import glshade
from glshade import check
from glshade._validate import box_corners
from glshade.gl.binding import (
    SHADOW_UNIT,
    attribute_name,
    frame_uniforms,
    item_shadow_uniforms,
    item_uniforms,
    shadow_tile_uniforms,
)
from glshade.gl.program import (
    LINE_BLOCK,
    PRUNED_GROUPS,
    _glsl_value,
    assemble_mapped,
    program_key,
)
from glshade.glsl import read_shader as _read
from glshade.image import write_text
from glshade.prepare import (
    layout_kind,
    mesh_normals,
    origin_and_scale,
    prepare_frame,
    vertex_attributes,
)
from glshade.scene import LIGHT_TYPES, SHADOW_KERNELS, Light, RenderOptions, Scene
from glshade.shadows import (
    CLEAR_DEPTH,
    CUBE_AXES,
    FIT_PAD,
    NEAR_REL,
    SLOPE_MAX,
    tile_count,
)

SIZE = 256
BASE_COLOR = (0.85, 0.55, 0.35)  # ka and kd are slider x this; ks is slider x white
DEFAULTS = {"ka": 0.3, "kd": 0.7, "ks": 0.6, "n": 24.0}
QUADRATIC = (1.0, 0.02, 0.01)  # the page's attenuation=quadratic coefficients
SLOT = "@LIGHTING@"
DIRECTION = (0.39, 0.65, -0.65)  # the sun's and the spot's default: at the sphere
CONE = (4.0, 8.0)  # the spot's default inner and outer half-angles, degrees
FLOOR = 2.5  # the floor under the sphere, to catch its shadow: a square this far each way
MAP_SIZES = (256, 512, 1024, 2048)  # the page's shadow-map sizes (a point light's 6 tiles fit)
# defined while the page's programs are assembled, so that their #ifdef groups stay in
# the text and the page leaves them out per light, as glshade does
CASTER_GROUPS = {"LIGHT_CASTERS": 1, "NUM_DIRECTIONAL_LIGHTS": 1, "NUM_SPOT_LIGHTS": 1}
PROGRAMS = ("gouraud.vert", "gouraud.frag", "phong.vert", "phong.frag")  # the page's files
# why a program needing one of the other pruned groups cannot run in the page: its
# programs are assembled without that group's code (and the page has no such pass)
MISSING_GROUP = {
    "TEXTURED": "textures: the page binds none",
    "ORTHOGRAPHIC": "an orthographic camera (SPEC section 15): not in the page's programs",
}


class _Slot:
    """A shading model whose lighting.glsl is a marker line the page replaces."""

    def lighting_source(self) -> str:
        return SLOT


def playground_scene(
    ka: float, kd: float, ks: float, n: float, light: np.ndarray | Light | None = None
) -> glshade.Scene:
    """The scene the page draws: the demo scene's sphere on a floor (one mesh), with
    uniform material from the slider values; ``light`` is a point light's position or a
    light of any type (None: the demo scene's)."""
    base = glshade.demo_scene(SIZE, SIZE)
    assert base.mesh is not None
    c = np.array(BASE_COLOR)
    material = glshade.Material(ka * c, kd * c, (ks, ks, ks), n)
    v = base.mesh.vertices
    low = float(v[:, 2].min())  # the floor touches the sphere's lowest point
    floor = np.array([[-FLOOR, -FLOOR, low], [FLOOR, -FLOOR, low], [FLOOR, FLOOR, low],
                      [-FLOOR, FLOOR, low]])  # fmt: skip
    faces = np.concatenate([base.mesh.faces, len(v) + np.array([[0, 1, 2], [0, 2, 3]])])
    mesh = glshade.Mesh(np.concatenate([v, floor]), faces, material)
    if light is None:
        lights = list(base.lights)
    elif isinstance(light, LIGHT_TYPES):
        lights = [light]
    else:
        lights = [glshade.PointLight(light)]
    return base.replace(mesh=mesh, lights=lights)


def _program(name: str, groups: dict[str, int] = CASTER_GROUPS) -> tuple[str, tuple[str, ...]]:
    """``name`` in GLSL ES with lighting.glsl's slot and the ``groups`` kept (the casters',
    and for the shadows' programs SHADOWS), but not their #define lines: the page puts its
    own after #version."""
    text, files = assemble_mapped(name, groups, es=True, model=_Slot())
    lines = text.split("\n")
    head = [f"#define {k} 1" for k in sorted(groups)]
    assert lines[1 : 1 + len(head)] == head, lines[:4]
    del lines[1 : 1 + len(head)]
    return "\n".join(lines), files


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode()


def _json_value(v: Any) -> Any:
    """A uniform's value as JSON: numbers, or a flat list (matrices already as GL reads
    them, binding's transposes)."""
    a = np.asarray(v)
    return a.item() if a.ndim == 0 else a.ravel().tolist()


def why_not_in_webgl(options: RenderOptions, defines: dict[str, Any]) -> list[str]:
    """Why the page cannot draw this case as glshade does (empty: it can)."""
    reasons = []
    if options.samples != 1:
        reasons.append(f"{options.samples}x MSAA: the page draws one sample a pixel")
    if options.visibility == "painter" or options.max_error is not None:
        reasons.append(
            "the painter's order or an error budget: the page draws one depth-tested pass"
        )
    for group in sorted((PRUNED_GROUPS - CASTER_GROUPS.keys() - {"SHADOWS"}) & defines.keys()):
        reasons.append(MISSING_GROUP.get(group, f"{group}: not in the page's programs"))
    return reasons


def _item_program(scene: Scene, options: RenderOptions, item: Any) -> Any:
    """The ProgramKey of one object, as Renderer.program_for asks program_key for it."""
    material = item.material
    return program_key(
        options, scene.light_counts, material.per_vertex, material.maps[1], item.rescaled,
        orthographic=scene.camera.projection == "orthographic",
        shadow_tiles=tile_count(scene, options),
    )  # fmt: skip


def _geometry(item: Any, options: RenderOptions, geometry: dict[str, Any]) -> str:
    """The object's vertex buffer as glshade's renderer lays it out, kept in ``geometry``
    once by its content (many cases draw one mesh); its key there."""
    kind, mesh = layout_kind(options), item.mesh
    attrs = vertex_attributes(mesh, mesh_normals(mesh), kind, item.origin, item.material)
    shape = {
        "attributes": [[attribute_name(k), a.shape[1]] for k, a in attrs.items()],
        "vertices": _b64(np.concatenate(list(attrs.values()), 1).astype("<f4")),
        "indices": _b64(mesh.faces.astype("<u2")) if kind == "indexed" else None,
        "count": int(mesh.faces.size),
    }
    name = hashlib.sha256(json.dumps(shape).encode()).hexdigest()[:12]
    geometry[name] = shape
    return name


def _uniforms(values: dict[str, Any]) -> dict[str, Any]:
    return {k: _json_value(v) for k, v in values.items() if v is not None}


def check_cases() -> dict[str, Any]:
    """``glshade check``'s corpus (glshade.check.corpus, whatever CASES holds), each case
    with what the page needs to draw it as glshade's renderer does: its frame's uniforms
    (binding.frame_uniforms) and per object its program's files and defines (program_key,
    as Renderer.program_for asks), its uniforms (binding.item_uniforms and, with shadow
    maps, item_shadow_uniforms), its cull sign and its vertex attributes (in ``geometry``,
    shared by the cases that draw one mesh); with shadow maps, each tile's depth-pass
    uniforms per object (binding.shadow_tile_uniforms). A case the page cannot draw has
    only why."""
    cases, geometry = [], {}
    for key, scene, options in check.corpus():
        frame = prepare_frame(scene, options, reversed_z=False)  # WebGL: [-1, 1] depth
        programs = [_item_program(scene, options, item) for item in frame.items]
        case: dict[str, Any] = {"case": key, "light": check.light_type(key)}
        reasons = []
        for program in {p.files: p for p in programs}.values():
            reasons += why_not_in_webgl(options, dict(program.defines))
            if set(program.files) - set(PROGRAMS):
                reasons.append(f"its program's files {', '.join(program.files)}")
        if reasons:
            cases.append({**case, "skipped": "; ".join(dict.fromkeys(reasons))})
            continue
        maps = frame.shadows if frame.shadows is not None and frame.shadows.tiles else None
        items = []
        for item, program in zip(frame.items, programs, strict=True):
            uniforms = dict(item_uniforms(item))
            if maps is not None:  # SPEC section 14: the lookup's matrices
                uniforms.update(item_shadow_uniforms(item, maps))
            items.append(
                {
                    "files": list(program.files),
                    "defines": {k: _glsl_value(v) for k, v in program.defines},
                    "uniforms": _uniforms(uniforms),
                    "geometry": _geometry(item, options, geometry),
                    "cull": item.cull,
                }
            )
        if maps is not None:  # the depth pass's, per tile, per object
            case["shadow"] = {
                "size": maps.size,
                "tiles": [
                    [_uniforms(shadow_tile_uniforms(item, tile)) for item in frame.items]
                    for tile in maps.tiles
                ],
            }
        cases.append(
            {
                **case,
                "uniforms": _uniforms(frame_uniforms(frame)),
                "items": items,
                "size": [scene.camera.rows, scene.camera.cols],
                "background": np.asarray(scene.bC).tolist(),
            }
        )
    return {"cases": cases, "geometry": geometry}


def page_data() -> dict[str, Any]:
    scene = playground_scene(DEFAULTS["ka"], DEFAULTS["kd"], DEFAULTS["ks"], DEFAULTS["n"])
    mesh = scene.mesh
    assert mesh is not None
    origin, scale = origin_and_scale(mesh)
    opts = glshade.RenderOptions()
    frame = prepare_frame(scene, opts, reversed_z=False)  # WebGL: [-1, 1] depth
    clip = frame.items[0].clip_from_local  # one object, at the identity pose
    attrs = np.concatenate([mesh.vertices - origin, mesh_normals(mesh)], axis=1)

    b64 = _b64
    programs: dict[str, dict[str, Any]] = {"off": {}, "map": {}}  # by RenderOptions.shadows
    for shadows, groups in (("off", CASTER_GROUPS), ("map", {**CASTER_GROUPS, "SHADOWS": 1})):
        for name in PROGRAMS:
            text, files = _program(name, groups)
            block = files.index("lighting.glsl") if "lighting.glsl" in files else -1
            programs[shadows][name] = {"text": text, "lighting_block": block}
    depth_pass = program_key(RenderOptions(), (1, 0, 0), role="shadow_depth").files
    shadow = RenderOptions(shadows="map")  # its defaults: docs/shadows.md's choice
    corners = box_corners(mesh.bounds) - origin  # shadows.shadow_maps' box, one object
    flat = vertex_attributes(mesh, mesh_normals(mesh), "flat", origin)
    flat_attrs = np.concatenate([flat[k] for k in ("position", "normal", "centroid")], 1)
    point = scene.lights[0]
    assert isinstance(point, glshade.PointLight)
    light = point.position - origin
    return {
        "size": SIZE,
        "vertices": b64(attrs.astype("<f4")),
        "indices": b64(mesh.faces.astype("<u2")),
        "flat": b64(flat_attrs.astype("<f4")),
        "lighting": _read("lighting.glsl"),
        "line_block": LINE_BLOCK,
        "slot": SLOT,
        "quadratic": list(QUADRATIC),
        "count": int(mesh.faces.size),
        "clip": clip.T.astype(np.float32).ravel().tolist(),  # column-major for GL
        "camera": (scene.camera.position - origin).tolist(),
        "origin": origin.tolist(),
        "light": light.tolist(),
        "direction": list(DIRECTION),
        "cone": list(CONE),
        "pruned": sorted(PRUNED_GROUPS),  # the groups glshade leaves out when undefined
        "ambient": scene.Ia.tolist(),
        "background": scene.bC.tolist(),
        "eps": 1e-6 * scale,
        "base": list(BASE_COLOR),
        "defaults": DEFAULTS,
        "programs": programs,
        "shadow": {  # glshade.shadows' constants and RenderOptions' defaults, for its tiles
            "sizes": list(MAP_SIZES),
            "size": shadow.shadow_map_size,
            "kernel": shadow.shadow_kernel,
            "kernels": list(SHADOW_KERNELS),  # the filter control's: RenderOptions' own
            "bias": [shadow.shadow_bias, shadow.shadow_normal_offset],
            "slope_max": _glsl_value(SLOPE_MAX),
            "clear": CLEAR_DEPTH,
            "fit_pad": FIT_PAD,
            "near_rel": NEAR_REL,
            "cube_axes": CUBE_AXES.tolist(),
            "unit": SHADOW_UNIT,
            "corners": corners.tolist(),
            "depth_pass": {n: assemble_mapped(n, {}, es=True)[0] for n in depth_pass},
        },
        "check": {
            **check_cases(),
            "lsb": check.Tolerance().lsb,
            "pixel_budget": check.Tolerance().pixel_budget,
        },
    }


TEMPLATE = (Path(__file__).resolve().parent / "playground_template.html").read_text()


def build() -> str:
    data = json.dumps(page_data(), separators=(",", ":"))
    return TEMPLATE.replace("@SIZE@", str(SIZE)).replace("@DATA@", data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    default = Path(__file__).resolve().parents[1] / "docs" / "playground.html"
    parser.add_argument("--out", type=Path, default=default)
    args = parser.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_text(args.out, build())
    print(args.out)


if __name__ == "__main__":
    main()
