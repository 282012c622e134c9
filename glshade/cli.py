"""The ``glshade`` command: demo, render, batch, parity, bench, shader, doctor, check,
grade and exercise.

``main(argv)`` runs it and returns the exit status: 0 on success, 1 when rendering
failed (no GL context, a GL error, a failed batch job), 2 for bad input or a missing
extra; a closed output pipe ends it quietly.
"""

from __future__ import annotations

import argparse
import dataclasses
import errno
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .compose import AMBIENT, BACKGROUND, load_scene, make_scene
from .demo import demo_scene
from .exercise import EXERCISES
from .extras import MissingExtraError, require_extra
from .figures import FIGURE_SHADINGS, FIGURE_TERMS, figure_grid
from .gl.context import GLContextError
from .image import Image, OutputError, atomic_write, write_png
from .loaders import load_mat
from .normals import WEIGHTINGS, vertex_normals
from .scene import (
    ATTENUATIONS,
    PRESETS,
    SHADINGS,
    SHADOWS,
    TERMS,
    Camera,
    DirectionalLight,
    Light,
    Mesh,
    Object,
    PointLight,
    RenderOptions,
    Scene,
    SpotLight,
)

DESCRIPTION = """\
Render triangle meshes with Phong lighting (ambient, diffuse and specular terms,
point lights) and flat, Gouraud or Phong shading, headlessly on OpenGL through EGL
or OSMesa, and check the result against a CPU reference renderer.

Sizes print as width x height in pixels; --size takes the height (rows) first,
then the width (columns), as a scene's M and N."""

EPILOG = """\
Run 'glshade COMMAND --help' for a command's options. When no OpenGL context can be
made, 'glshade doctor' says which platforms work and what to install."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's line breaks; adds "(default: ...)" to an option's help
    when it has a default worth showing."""

    def _get_help_string(self, action: argparse.Action) -> str:
        help = action.help or ""
        default = action.default
        if "(default" in help or default in (None, False, argparse.SUPPRESS):
            return help
        shown = " ".join(map(str, default)) if isinstance(default, list | tuple) else default
        return f"{help} (default: {shown})"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)


def size_text(image: Image) -> str:
    """``"W x H"``: an image's width and height as image tools print them.

    Parameters
    ----------
    image : Image
        A rendered image, (M, N): M rows (height), N columns (width).

    Returns
    -------
    str
        ``f"{N} x {M}"``.
    """
    rows, cols = image.shape
    return f"{cols} x {rows}"


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object on stdout instead of the text: what the command found "
        "or wrote, or the error (its keys: the usage page, 'JSON output')",
    )


def to_json(value: Any) -> Any:
    """``value`` as JSON's types: dataclasses and mappings as objects, sequences and sets
    (sorted) as arrays, NumPy scalars and paths as what they hold, and a float that is
    not finite as the string ``"inf"``, ``"-inf"`` or ``"nan"`` (strict JSON has none).

    Parameters
    ----------
    value : Any

    Returns
    -------
    Any
        Of str, int, float, bool, None, list and dict only.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, set | frozenset):
        return [to_json(v) for v in sorted(value)]
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, np.generic | np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def emit(args: argparse.Namespace, status: int, result: dict[str, Any], lines: Any = ()) -> int:
    """The one way ``render``, ``parity``, ``doctor`` and ``check`` print what they did
    (and ``main`` their errors): with ``--json`` one JSON object on stdout,
    ``{"command", "status", **result}`` (``to_json``'s types, one line); else the text
    ``lines``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``command`` and ``json``.
    status : int
        The exit status the command returns.
    result : dict
        The command's keys (the usage page lists them).
    lines : iterable of str
        The text printed without ``--json``.

    Returns
    -------
    int
        ``status``.
    """
    if getattr(args, "json", False):
        whole = {"command": args.command, "status": status, **result}
        print(json.dumps(to_json(whole), allow_nan=False))
    else:
        for line in lines:
            print(line)
    return status


def _add_input(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "input",
        nargs="?",
        default="demo",
        help="'demo' (built-in), a seed .mat, or a mesh or scene file (OBJ with MTL, "
        "glTF, GLB, PLY, STL, OFF)",
    )


def _add_render_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("render options")
    g.add_argument(
        "--shading",
        choices=SHADINGS,
        default="phong",
        help="flat: one colour a triangle; gouraud: lit at the vertices, colours "
        "interpolated; phong: normals interpolated, lit at every pixel",
    )
    g.add_argument(
        "--terms",
        default="all",
        help=f"all, or one or more of {', '.join(TERMS)} joined by '+'",
    )
    g.add_argument(
        "--preset",
        choices=PRESETS,
        default="standard",
        help="seed: the seed's own program, exactly (its scanline fill; Gouraud or Phong, "
        "point lights); seed-approx: its choices (lighting at the triangle centroid, "
        "painter's algorithm, screen-space interpolation) on the standard pipeline",
    )
    g.add_argument(
        "--attenuation",
        choices=ATTENUATIONS,
        default="none",
        help="how light falls off with distance d",
    )
    g.add_argument(
        "--attenuation-coeffs",
        type=float,
        nargs=3,
        metavar=("C0", "C1", "C2"),
        help="with --attenuation quadratic: the factor 1/(c0 + c1 d + c2 d^2)",
    )
    g.add_argument(
        "--interpolation",
        choices=("perspective", "screen"),
        help="perspective-correct or screen-space interpolation (default: the preset's)",
    )
    g.add_argument(
        "--visibility",
        choices=("depth", "painter"),
        help="depth buffer or painter's algorithm (default: the preset's)",
    )
    g.add_argument(
        "--lighting-point",
        choices=("surface", "centroid"),
        help="light each surface point, or each triangle at its centroid (default: the preset's)",
    )
    g.add_argument(
        "--reflection",
        choices=("phong", "blinn"),
        default="phong",
        help="specular model: phong (R.V) or blinn (N.H)",
    )
    g.add_argument(
        "--max-error",
        type=float,
        metavar="E",
        help="error budget (colour units, e.g. 0.0039 for 1/255): Gouraud on the triangles "
        "whose estimated error against Phong is at most E, Phong on the rest",
    )
    g.add_argument(
        "--shadows",
        choices=SHADOWS,
        default="off",
        help="shadows of the lights that cast: shadow maps on both renderers, or exact "
        "ray-cast visibility on the CPU reference (default: off)",
    )
    for flag, kind, help_text in (
        ("--shadow-map-size", int, "texels a side of each shadow map"),
        ("--shadow-kernel", int, "the percentage-closer filter's width in texels (1: hard)"),
        ("--shadow-bias", float, "the slope-scaled depth bias, in texels"),
        ("--shadow-normal-offset", float, "the lookup's offset along the normal, in texels"),
    ):
        default = RenderOptions.__dataclass_fields__[flag[2:].replace("-", "_")].default
        g.add_argument(flag, type=kind, help=f"{help_text} (default {default})")


SHADOW_FLAGS = ("shadow_map_size", "shadow_kernel", "shadow_bias", "shadow_normal_offset")


def _options(args: argparse.Namespace, **override: Any) -> RenderOptions:
    fields = dict(
        shading=args.shading,
        terms=args.terms,
        preset=args.preset,
        attenuation=args.attenuation,
        attenuation_coeffs=tuple(args.attenuation_coeffs) if args.attenuation_coeffs else None,
        interpolation=args.interpolation,
        visibility=args.visibility,
        lighting_point=args.lighting_point,
        reflection=args.reflection,
        max_error=args.max_error,
        shadows=args.shadows,
    )
    fields.update({k: getattr(args, k) for k in SHADOW_FLAGS if getattr(args, k) is not None})
    fields.update(override)
    return RenderOptions(**fields)


def _add_scene_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scene overrides")
    g.add_argument(
        "--size",
        type=int,
        nargs=2,
        metavar=("ROWS", "COLS"),
        help="image height then width in pixels, as the scene's M and N "
        "(default: the scene's, or 512 512)",
    )
    g.add_argument("--ka", type=float, nargs=3, metavar=("R", "G", "B"), help="ambient reflectance")
    g.add_argument("--kd", type=float, nargs=3, metavar=("R", "G", "B"), help="diffuse reflectance")
    g.add_argument(
        "--ks", type=float, nargs=3, metavar=("R", "G", "B"), help="specular reflectance"
    )
    g.add_argument("--ncoeff", type=float, help="Phong exponent n >= 0")
    g.add_argument(
        "--light",
        type=float,
        nargs="+",
        action="append",
        metavar="X",
        help="a point light: X Y Z [R G B]; repeat for several (replaces the scene's)",
    )
    g.add_argument(
        "--sun",
        type=float,
        nargs="+",
        action="append",
        metavar="D",
        help="a directional light travelling along DX DY DZ [R G B]; repeatable (with "
        "--light and --spot, replaces the scene's lights)",
    )
    g.add_argument(
        "--spot",
        type=float,
        nargs="+",
        action="append",
        metavar="V",
        help="a spot light: X Y Z DX DY DZ INNER OUTER [R G B], cone half-angles in "
        "degrees, 0 <= INNER <= OUTER < 90; repeatable",
    )
    g.add_argument("--no-lights", action="store_true", help="render with zero lights")
    g.add_argument(
        "--camera",
        type=float,
        nargs=9,
        metavar=("Cx", "Cy", "Cz", "Kx", "Ky", "Kz", "ux", "uy", "uz"),
        help="look-at camera centre, target and up",
    )
    g.add_argument("--fov", type=float, default=40.0, help="vertical field of view, degrees")
    g.add_argument(
        "--ortho",
        type=float,
        metavar="H",
        help="an orthographic camera whose view is H world units high (its width from the "
        "image's aspect), from --camera's pose or the framing camera's",
    )
    g.add_argument(
        "--up",
        choices=("z", "y"),
        default="z",
        help="the world's up axis for the framing camera: z views from -y, y (glTF's, and "
        "most OBJ and PLY meshes', such as the Stanford bunny) views from +z",
    )
    g.add_argument(
        "--ambient", type=float, nargs=3, metavar=("R", "G", "B"), help="ambient light Ia"
    )
    g.add_argument(
        "--background", type=float, nargs=3, metavar=("R", "G", "B"), help="background colour"
    )
    g.add_argument(
        "--weld",
        action="store_true",
        help="merge coincident vertices (same position, and texture coordinate and "
        "per-vertex material where there are some) and compute normals across them: "
        "for files that repeat vertices along seams, such as npm's utah-teapot",
    )
    g.add_argument(
        "--normals",
        choices=WEIGHTINGS,
        help="recompute vertex normals, weighting each face by its area, its corner "
        "angle, or equally",
    )
    _add_platform(g)


def _add_platform(p: Any) -> None:
    """``--platform``: the OpenGL context's platform, from the GL back end's own list."""
    from .gl.context import PLATFORMS

    p.add_argument(
        "--platform",
        choices=PLATFORMS,
        help="OpenGL context: auto tries EGL, then OSMesa (default: GLSHADE_PLATFORM, else auto)",
    )


def _backend_name(value: str) -> str:
    """``--backend``: a registered back end; a platform's name says where it went."""
    from .backends import names
    from .gl.context import PLATFORMS

    if value in PLATFORMS:
        raise argparse.ArgumentTypeError(f"{value!r} is a platform: use --platform {value}")
    if value not in names():
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(names())}, got {value!r}")
    return value


def _add_backend(p: argparse.ArgumentParser) -> None:
    from .backends import names

    p.add_argument(
        "--backend",
        type=_backend_name,
        default="gl",
        help=f"the renderer: {' or '.join(names())} (the CPU reference, float64)",
    )


def _load(source: str | None, args: argparse.Namespace) -> Scene | list[Object]:
    if args.size and min(args.size) < 1:
        raise ValueError(f"--size: ROWS and COLS must be >= 1, got {args.size[0]} {args.size[1]}")
    if not 0 < args.fov < 180:
        raise ValueError(f"--fov: must be in (0, 180) degrees, got {args.fov:g}")
    size = args.size
    if source is None or source == "demo":  # framed at the size asked, not stretched to it
        return demo_scene(*size) if size else demo_scene()
    if not Path(source).exists():
        raise ValueError(f"INPUT: no such file: {source}")
    if Path(source).suffix.lower() == ".mat":
        return load_mat(source)  # the seed's scene: its camera, lights and background
    # a mesh or scene file: its objects, posed and textured as glshade.load_scene reads
    # them; the camera frames them and the default light lights them (make_scene)
    return list(load_scene(source).items)


def _flag_light(flag: str, k: int, kind: Any, *values: Any) -> Light:
    """A light from a command-line flag; its error names the flag and which one."""
    try:
        light: Light = kind(*values)
    except ValueError as exc:
        raise ValueError(f"{flag} (number {k + 1}): {exc}") from None
    return light


def _scene(loaded: Scene | list[Object], args: argparse.Namespace) -> Scene:
    """Apply the command line's overrides to a loaded scene or a file's objects."""
    base = loaded if isinstance(loaded, Scene) else None
    given = loaded.items if isinstance(loaded, Scene) else loaded
    objects = [_override(o, args) for o in given]
    rows, cols = args.size if args.size else (None, None)
    if args.camera:
        c = np.array(args.camera)
        h = 2 * np.tan(np.radians(args.fov) / 2)
        r, k = (rows or 512), (cols or 512)
        camera: Camera | None = Camera.look_at(c[:3], c[3:6], c[6:], 1.0, h, h * k / r, r, k)
    elif base is not None:
        camera = base.camera.with_resolution(*args.size) if args.size else base.camera
    else:
        camera = None  # make_scene frames it
    lights: list[Light] | None = None
    if args.no_lights and (args.light or args.sun or args.spot):
        raise ValueError("--no-lights: given with --light, --sun or --spot; give one or the other")
    if args.no_lights:
        lights = []
    elif args.light or args.sun or args.spot:
        lights = []
        for k, spec in enumerate(args.light or []):
            if len(spec) not in (3, 6):
                raise ValueError("--light: give X Y Z or X Y Z R G B")
            rgb = spec[3:] if len(spec) == 6 else (1.0, 1.0, 1.0)
            lights.append(_flag_light("--light", k, PointLight, spec[:3], rgb))
        for k, spec in enumerate(args.sun or []):
            if len(spec) not in (3, 6):
                raise ValueError("--sun: give DX DY DZ or DX DY DZ R G B")
            rgb = spec[3:] if len(spec) == 6 else 1.0
            lights.append(_flag_light("--sun", k, DirectionalLight, spec[:3], rgb))
        for k, spec in enumerate(args.spot or []):
            if len(spec) not in (8, 11):
                raise ValueError("--spot: give X Y Z DX DY DZ INNER OUTER [R G B]")
            rgb = spec[8:] if len(spec) == 11 else 1.0
            lights.append(
                _flag_light("--spot", k, SpotLight, spec[:3], spec[3:6], spec[6], spec[7], rgb)
            )
    elif base is not None:
        lights = list(base.lights)
    Ia = args.ambient if args.ambient else (base.Ia if base else AMBIENT)
    bC = args.background if args.background else (base.bC if base else BACKGROUND)
    # one mesh at the identity pose stays a one-mesh Scene (Scene.mesh), as it was
    single = base.mesh is not None if base is not None else len(objects) == 1
    single = single and objects[0].identity and objects[0].name is None
    source = objects[0].mesh if single else objects
    size = (rows or 512, cols or 512)
    scene = make_scene(source, camera, lights, Ia, bC, size, args.fov, args.up)
    if args.ortho is None:
        return scene
    if not args.ortho > 0:
        raise ValueError(f"--ortho: the view's height must be > 0 world units, got {args.ortho:g}")
    pinhole = scene.camera  # its pose: --camera's or the framing camera's
    C, (_, up, forward) = pinhole.position, pinhole.rotation
    H, W = args.ortho, args.ortho * pinhole.cols / pinhole.rows
    ortho = Camera.orthographic(C, C + forward, up, H, W, pinhole.rows, pinhole.cols)
    return scene.replace(camera=ortho)


def _override(obj: Object, args: argparse.Namespace) -> Object:
    """One object with the command line's material, weld and normals overrides (its
    texture coordinates and the maps of the coefficients not replaced kept)."""
    from .loaders import override_material

    mesh, mat = obj.mesh, obj.material
    assert mat is not None
    if any(v is not None for v in (args.ka, args.kd, args.ks, args.ncoeff)):
        mat = override_material(mat, ka=args.ka, kd=args.kd, ks=args.ks, ncoeff=args.ncoeff)
    if args.weld:
        mesh = mesh.welded()
    if args.normals:
        normals = vertex_normals(mesh.vertices, mesh.faces, args.normals)
        mesh = Mesh(mesh.vertices, mesh.faces, mesh.material, normals, mesh.uv)
    if obj.identity and mesh is obj.mesh and mat is obj.mesh.material:
        return obj
    if obj.identity and obj.name is None:
        return Object(Mesh(mesh.vertices, mesh.faces, mat, mesh.normals, mesh.uv))
    return Object(mesh, obj.pose, mat, obj.name, obj.allow_scale)


def _renderer(args: argparse.Namespace, name: str = "gl") -> Any:
    """The command's back end (``--backend``, else ``name``), on ``--platform`` for GL."""
    from .backends import make_backend

    name = getattr(args, "backend", None) or name
    platform = getattr(args, "platform", None)
    return make_backend(name, platform=platform) if name == "gl" else make_backend(name)


def _where(image: Image) -> str:
    """Which back end (and platform) rendered an image, from its info."""
    info = image.info
    return str(info.get("platform") or info.get("backend", ""))


def cmd_demo(args: argparse.Namespace) -> int:
    """``glshade demo``: the eight-image figure and its labelled grid.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status, 0.
    """
    scene = _scene(_load(args.mat, args), args)
    out = Path(args.out)
    renderer = _renderer(args)
    images = {}
    total = 0.0
    for shading in FIGURE_SHADINGS:
        for term in FIGURE_TERMS:
            budget = args.max_error if shading == "phong" else None  # Phong's images only
            opts = _options(args, shading=shading, terms=term, max_error=budget)
            t0 = time.perf_counter()
            image = renderer.render(scene, opts)
            dt = time.perf_counter() - t0
            total += dt
            path = image.save(out / f"{shading}_{term}.png")
            images[shading, term] = image
            print(f"{path}  {size_text(image)}  {dt * 1000:.1f} ms")
    grid = write_png(out / "grid.png", figure_grid(images))
    print(f"{grid}  grid  (render + readback of 8 images: {total * 1000:.1f} ms)")
    renderer.release()
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    """``glshade render``: one image as PNG, and optionally its colour, depth and mask
    as .npy.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status, 0.
    """
    if Path(args.out).suffix.lower() != ".png":
        raise ValueError(f"--out: glshade render writes a PNG: give a .png name, got {args.out}")
    scene = _scene(_load(args.input, args), args)
    opts = _options(args)
    renderer = _renderer(args, "gl")
    t0 = time.perf_counter()
    image = renderer.render(scene, opts)
    dt = time.perf_counter() - t0
    path = image.save(args.out)
    split = image.info.get("split")
    budget = (
        f"  max_error {opts.max_error:g}: {split['triangles_phong']} of "
        f"{split['triangles_phong'] + split['triangles_gouraud']} triangles Phong"
        if split
        else ""
    )
    lines = [
        f"{path}  {size_text(image)}  {opts.shading}/{'+'.join(sorted(opts.terms))}"
        f"  {dt * 1000:.1f} ms  ({_where(image)}){budget}"
    ]
    arrays = {}
    for name, target, array in (
        ("float", args.float, image.color),
        ("depth", args.depth, image.depth),
        ("mask", args.mask, image.mask),
    ):
        if target:
            atomic_write(
                target, lambda tmp, a=array: np.save(tmp, np.ascontiguousarray(a)), suffix=".npy"
            )
            lines.append(f"{target}")
            arrays[name] = target
    renderer.release()
    rows, cols = image.mask.shape
    result = {
        "output": path,
        "arrays": arrays,
        "width": cols,
        "height": rows,
        "shading": opts.shading,
        "terms": opts.terms,
        "preset": opts.preset,
        "milliseconds": dt * 1000,
        "backend": image.info["backend"],
        "platform": image.info.get("platform"),
        "covered": int(image.mask.sum()),
        "split": split,
    }
    return emit(args, 0, result, lines)


def cmd_bench(args: argparse.Namespace) -> int:
    """``glshade bench``: the speed-against-error sweep (needs glshade[bench]).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status, 0.
    """
    from .bench import main as bench_main

    return bench_main(args)


def cmd_batch(args: argparse.Namespace) -> int:
    """``glshade batch``: render a manifest's jobs, or its ``--dry-run`` or ``--status``;
    or print the manifest's JSON Schema (``--schema``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (glshade.batch.main's): 0 every frame of the shard done, 1 a
        frame or job failed, 2 another batch holds the results file, 130 interrupted.
    """
    import warnings

    from .batch import main as batch_main
    from .batch.manifest import manifest_schema

    if args.schema is not None:
        print(json.dumps(manifest_schema(args.schema), indent=2))
        return 0
    if args.jobs is None:
        raise ValueError("JOBS: give a manifest (or --schema)")

    def say(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        print(f"glshade batch: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = say  # the journal's skipped lines, said as the command says
        return batch_main(args)


def cmd_parity(args: argparse.Namespace) -> int:
    """``glshade parity``: the GPU and CPU reference renders compared, with a heat-map.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status, 0.
    """
    from .compare import compare, heatmap
    from .reference import as_rendered, render_reference

    scene = _scene(_load(args.input, args), args)
    opts = _options(args)
    renderer = _renderer(args, "gl")
    t0 = time.perf_counter()
    gl = renderer.render(scene, opts)
    t1 = time.perf_counter()
    cpu = render_reference(scene, opts, **as_rendered(gl))
    t2 = time.perf_counter()
    c = compare(gl, cpu, tol=args.tol)
    path = write_png(args.out, heatmap(gl, cpu))
    renderer.release()
    lines = [
        f"{opts.shading}/{'+'.join(sorted(opts.terms))}, preset {opts.preset}, "
        f"{size_text(gl)}: GPU ({_where(gl)}) {1e3 * (t1 - t0):.1f} ms, "
        f"CPU reference {1e3 * (t2 - t1):.1f} ms",
        c.table(),
        f"{path}  difference heat-map (black 0, yellow {c.max_abs:.3g}; cyan: coverage)",
    ]
    rows, cols = gl.mask.shape
    result = {
        "heatmap": path,
        "width": cols,
        "height": rows,
        "shading": opts.shading,
        "terms": opts.terms,
        "preset": opts.preset,
        "gpu_milliseconds": 1e3 * (t1 - t0),
        "cpu_milliseconds": 1e3 * (t2 - t1),
        "platform": gl.info.get("platform"),
        "comparison": c,
    }
    return emit(args, 0, result, lines)


def _shader_keys(args: argparse.Namespace, opts: RenderOptions) -> list[tuple[str, Any]]:
    """(label, ProgramKey) of each distinct program ``glshade shader`` prints: a scene's
    objects' programs when INPUT is given, else the one the counting flags describe."""
    from .gl.program import object_program_keys

    counts = {f: getattr(args, f) for f in ("lights", "suns", "spots")}
    if args.input is None:
        for flag, n in counts.items():
            if n is not None and n < 0:
                raise ValueError(f"--{flag}: must be >= 0, got {n}")
        textured = [t for t in (args.textured or "").replace("+", ",").split(",") if t]
        lights = (
            1 if counts["lights"] is None else counts["lights"],
            counts["suns"] or 0,
            counts["spots"] or 0,
        )
        slots = {k: i for i, k in enumerate(textured)}  # each coefficient its own image
        keys = object_program_keys(opts, lights, args.per_vertex, slots)
        return [(role, key) for role, key in keys.items()]
    given = [f"--{f}" for f, n in counts.items() if n is not None]
    given += ["--per-vertex"] * bool(args.per_vertex) + ["--textured"] * bool(args.textured)
    if given:
        raise ValueError(f"{', '.join(given)}: not with INPUT, whose scene says what it holds")
    scene = _scene(_load(args.input, args), args)
    users: dict[Any, list[str]] = {}  # each distinct program, and what draws with it
    for k, obj in enumerate(scene.items):
        m = obj.material
        assert m is not None  # an Object's is set on construction
        lights, rescaled = scene.light_counts, obj.allow_scale
        programs = object_program_keys(opts, lights, m.per_vertex, m.maps[1], rescaled)
        for role, key in programs.items():
            users.setdefault(key, []).append(f"{obj.name or f'object {k}'} {role}")
    return [(", ".join(names), key) for key, names in users.items()]


def cmd_shader(args: argparse.Namespace) -> int:
    """``glshade shader``: print the specialised GLSL of a scene's programs.

    Each program's key comes from ``glshade.gl.program.program_key``, as the renderer's
    does, so the text is that of the program that runs: its live branches (default) or,
    with ``--compiled``, byte for byte the text handed to the GL compiler.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status, 0.
    """
    from .model import ShadingModel

    opts = _options(args, outputs=tuple(args.outputs.split(",")) if args.outputs else ())
    model = ShadingModel.from_file(args.model) if args.model else None
    for label, key in _shader_keys(args, opts):
        if args.compiled:
            texts = tuple(text for text, _ in key.compiled_sources(model))
        else:
            texts = key.sources(model, live=True)
        names = dict(zip(("vertex", "fragment"), texts, strict=False))
        for stage in ("vertex", "fragment"):
            if args.stage in (stage, "both") and stage in names:
                print(f"// ---- {stage} shader ({label}) ----\n{names[stage]}")
    return 0


def cmd_doctor(args: argparse.Namespace) -> int:
    """``glshade doctor``: the working OpenGL backends, their versions and limits.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 when a backend renders, 1 when none does.
    """
    from .doctor import inspect, report, status

    found = inspect()
    lines: list[str] = []
    report(lines.append, found)
    return emit(args, status(found), found, lines)


def cmd_check(args: argparse.Namespace) -> int:
    """``glshade check``: a GLSL lighting file against its NumPy functions, case by case.

    Prints the check's summary (and the report's page with ``--report``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 every case passed; 1 a case failed, the GLSL did not
        compile, or the check ran past ``--timeout`` or crashed (the GPU part runs in a
        worker process with a time and a memory limit: glshade.grade.Worker).
    """
    from .grade import Job, check_isolated
    from .model import ShadingModel, load_function

    numpy = dict(load_function(spec) for spec in args.numpy or [])
    model = ShadingModel.from_file(args.file, args.function, numpy)
    model.chosen()  # its errors here: bad input, exit 2
    job = Job(
        model.name,
        str(args.file),
        None if args.function is None else tuple(args.function),
        tuple(args.numpy or ()),
        report=args.report,
        grade=False,
    )
    memory = args.memory or None
    kind, result = check_isolated(job, args.timeout, memory, getattr(args, "platform", None))
    if kind != "done":
        what = "timed out" if kind == "timeout" else "crashed"
        lines = [f"glshade check {model.name}: the check {what}: {result}", "FAIL"]
        return emit(args, 1, {"outcome": kind, "passed": False, "error": str(result)}, lines)
    lines = [result.summary()]
    report = None if not args.report else Path(args.report) / "index.html"
    if report is not None:
        lines.append(f"{report}  report")
    found = {"outcome": kind, **result.as_dict(), "report": report}
    return emit(args, 0 if result.passed else 1, found, lines)


def cmd_grade(args: argparse.Namespace) -> int:
    """``glshade grade FOLDER``: every student's GLSL checked and scored.

    Prints one line per student and the counts per status; writes ``--json`` and
    ``--csv``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 every student graded; 1 some student ended as
        ``compile_error``, ``timeout`` or ``crash`` (scored 0; the outputs are
        complete); 2 bad input (no folder, no students, a bad rubric or reference),
        nothing graded; 3 no OpenGL context, nothing graded.
    """
    from .grade import STATUSES, Rubric, grade_folder, write_csv, write_json

    rubric = Rubric.load(args.rubric)

    def line(g: Any) -> None:
        why = (g.message.strip().splitlines() or [""])[-1][:100]
        mistakes = ",".join(g.mistakes) or "-"
        print(f"{g.student:<24} {g.status:<13} {g.score:>5.1f}  {mistakes:<18} {why}".rstrip())

    t0 = time.perf_counter()
    print(f"{'student':<24} {'status':<13} {'score':>5}  {'mistakes':<18} message")
    try:
        grades = grade_folder(
            args.folder,
            rubric,
            reference=args.reference,
            functions=args.function,
            workers=args.workers,
            timeout=args.timeout,
            memory=args.memory or None,
            report=args.report,
            platform=getattr(args, "platform", None),
            progress=line,
        )
    except GLContextError as exc:
        print(f"glshade grade: {exc}", file=sys.stderr)
        return 3
    counts = {s: sum(g.status == s for g in grades) for s in STATUSES}
    print(
        f"{len(grades)} students in {time.perf_counter() - t0:.1f} s: "
        + ", ".join(f"{n} {s}" for s, n in counts.items())
    )
    if args.json:
        print(f"{write_json(grades, args.json)}  json")
    if args.csv:
        print(f"{write_csv(grades, args.csv)}  csv")
    return 0 if counts["graded"] == len(grades) else 1


def cmd_exercise(args: argparse.Namespace) -> int:
    """``glshade exercise init DIR``: write the graded exercise and say how to grade it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status, 0.
    """
    from .exercise import init

    for path in init(args.dir, force=args.force, number=args.number):
        print(path)
    file = EXERCISES[args.number].file  # init took the number: it is one of them
    print(f"grade it: glshade check {Path(args.dir) / file} --report report")
    return 0


COMPLETION_SHELLS = ("bash", "zsh")  # shtab's shells that complete each command's options


def cmd_completion(args: argparse.Namespace) -> int:
    """``glshade completion SHELL``: the shell's completion script for every command and
    option, generated from this parser by shtab.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``shell``.

    Returns
    -------
    int
        The exit status, 0.
    """
    import shtab

    print(shtab.complete(build_parser(), shell=args.shell), end="")
    return 0


def _positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def _positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    value = float(text)
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def _add_limits(p: Any) -> None:
    """``--timeout`` and ``--memory``: the worker process's limits (glshade.grade)."""
    from .grade import MEMORY, TIMEOUT

    p.add_argument(
        "--timeout",
        type=_positive_float,
        default=TIMEOUT,
        metavar="S",
        help="seconds the check may take, per student",
    )
    p.add_argument(
        "--memory",
        type=int,
        default=MEMORY,
        metavar="MIB",
        help="address space of the worker process, MiB; 0: no limit",
    )


def _add_check_parsers(sub: Any) -> None:
    p = sub.add_parser("check", help="check your GLSL lighting against the NumPy reference")
    p.add_argument("file", help="GLSL with lighting.glsl's signatures (all or some functions)")
    p.add_argument("--function", action="extend", nargs="+", metavar="NAME", help="take only these")
    p.add_argument(
        "--numpy",
        action="extend",
        nargs="+",
        metavar="MODULE:FUNCTION",
        help="the NumPy functions it must match (default: glshade.lighting's)",
    )
    p.add_argument("--report", metavar="DIR", help="images, heat-maps and index.html here")
    _add_limits(p)
    _add_platform(p)
    _add_json(p)
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("grade", help="grade a class: one student per .glsl file or subfolder")
    p.add_argument("folder", metavar="FOLDER", help="one student per .glsl file or subfolder")
    p.add_argument("--rubric", metavar="FILE", help="weights, TOML or JSON (default: the built-in)")
    p.add_argument(
        "--reference",
        metavar="FILE",
        help="the instructor's NumPy functions, a .py file (default: glshade's model)",
    )
    p.add_argument("--function", action="extend", nargs="+", metavar="NAME", help="take only these")
    p.add_argument("--json", metavar="FILE", help="one object per student")
    p.add_argument("--csv", metavar="FILE", help="one row per student")
    p.add_argument("--report", metavar="DIR", help="one HTML report per student, DIR/STUDENT/")
    p.add_argument(
        "--workers", type=_positive_int, metavar="N", help="worker processes (default: 2)"
    )
    _add_limits(p)
    _add_platform(p)
    p.set_defaults(func=cmd_grade)
    p = sub.add_parser("exercise", help="graded exercises: 'init DIR' writes a skeleton")
    p.add_argument("action", choices=("init",))
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument(
        "--number",
        type=int,
        default=1,
        choices=sorted(EXERCISES),
        help="which: " + "; ".join(f"{k}, {e.title.lower()}" for k, e in sorted(EXERCISES.items())),
    )
    p.set_defaults(func=cmd_exercise)


def build_parser() -> argparse.ArgumentParser:
    """The ``glshade`` argument parser, with one subparser a command.

    Returns
    -------
    argparse.ArgumentParser
        Parses to a namespace whose ``func`` runs the command.
    """
    parser = _Parser(prog="glshade", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"glshade {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )

    p = sub.add_parser(
        "demo",
        help="the eight-image figure: ambient, diffuse, specular and all terms, each "
        "with Gouraud and Phong shading, plus a labelled grid",
    )
    p.add_argument("--mat", help="a seed .mat scene (default: the built-in procedural scene)")
    p.add_argument("--out", default="out/demo", help="output folder")
    _add_render_options(p)
    _add_scene_options(p)
    _add_backend(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("render", help="render one image")
    _add_input(p)
    p.add_argument("--out", "-o", default="out/render.png", help="the 8-bit PNG to write")
    p.add_argument("--float", help="also write the float32 colour image as .npy")
    p.add_argument("--depth", help="also write the float32 depth image as .npy")
    p.add_argument("--mask", help="also write the coverage mask as .npy")
    _add_render_options(p)
    _add_scene_options(p)
    _add_backend(p)
    _add_json(p)
    p.set_defaults(func=cmd_render)

    from .batch.manifest import manifest_help

    p = sub.add_parser(
        "batch",
        help="render the jobs of a manifest (JSON Lines or TOML)",
        description="Render the jobs of a manifest.",
        epilog=manifest_help(),
    )
    p.add_argument(
        "jobs",
        nargs="?",
        help="manifest: .jsonl (one job a line) or .toml ([[job]] tables)",
    )
    p.add_argument(
        "--schema",
        nargs="?",
        const="jsonl",
        choices=("jsonl", "toml"),
        help="render nothing: print the JSON Schema of a job (jsonl, the default: each line "
        "of a JSON Lines manifest) or of a TOML manifest (toml), for editors and CI",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes, one GL context each (default: the CPU count)",
    )
    p.add_argument("--shard", help="i/n: render the i-th of n deterministic slices")
    p.add_argument("--resume", action="store_true", help="skip frames whose outputs exist")
    p.add_argument(
        "--status",
        action="store_true",
        help="render nothing: print what the results journal and the outputs say is done, "
        "failed and missing (exit status 0 when every frame is done)",
    )
    p.add_argument(
        "--dry-run", action="store_true", help="print each frame and its output paths only"
    )
    p.add_argument(
        "--verify",
        action="store_true",
        help="with --resume or --status: decode every output in full (PNG, NPY) before a "
        "frame counts done, so one corrupt inside is rendered again",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=2,
        help="fresh workers a chunk gets after the worker holding it died (default 2)",
    )
    p.add_argument(
        "--frame-timeout",
        type=float,
        default=600.0,
        metavar="SECONDS",
        help="a worker process that holds frames and sends no result for this long (or "
        "takes this long to start) is killed as hung and its frames go to a fresh worker; "
        "0: no limit (default 600)",
    )
    p.add_argument(
        "--allow-path",
        action="append",
        metavar="DIR",
        help="a folder besides the manifest's from which jobs and their assets may read "
        "files, and to which they may write (repeatable)",
    )
    p.add_argument(
        "--output-root",
        metavar="DIR",
        help="the folder jobs may write in, instead of the manifest's: every output must "
        "lie in it after symlinks (relative outputs still resolve against the manifest's "
        "folder)",
    )
    p.add_argument("--no-write", action="store_true", help="render but write no image")
    p.add_argument(
        "--results",
        help="results journal, appended to (default: the manifest's name + .results.jsonl, "
        "jobs.jsonl.results.jsonl for jobs.jsonl)",
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar (default: when stderr is a terminal)",
    )
    _add_platform(p)
    p.add_argument(
        "--engine",
        choices=("processes", "ray"),
        default="processes",
        help="worker processes here, or Ray actors (a local Ray instance, or the "
        "cluster ray.init finds through RAY_ADDRESS)",
    )
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser("bench", help="speed against error: icospheres against the exact sphere")
    p.add_argument(
        "--subdivisions",
        type=int,
        nargs="+",
        default=list(range(8)),
        help="icosphere subdivision levels (level s has 20 x 4^s triangles)",
    )
    p.add_argument(
        "--resolutions",
        type=int,
        nargs="+",
        default=[256, 512, 1024],
        help="square image sizes in pixels",
    )
    p.add_argument(
        "--samples",
        type=int,
        nargs="+",
        default=[1, 4, 8],
        help="MSAA sample counts (those past the context's limit are left out)",
    )
    p.add_argument("--no-cpu", action="store_true", help="leave out the CPU reference")
    p.add_argument("--repeats", type=int, default=5, help="timed frames per configuration")
    p.add_argument("--out", default="out/bench", help="folder for the CSV, table and plot")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("parity", help="render on the GPU and the CPU reference and compare")
    _add_input(p)
    p.add_argument("--out", "-o", default="out/parity.png", help="heat-map PNG path")
    p.add_argument("--tol", type=float, default=1e-4, help="colour difference counted as off")
    _add_render_options(p)
    _add_scene_options(p)
    _add_json(p)
    p.set_defaults(func=cmd_parity)

    p = sub.add_parser("shader", help="print the specialised GLSL that runs for a scene")
    p.add_argument(
        "input",
        nargs="?",
        help="a scene ('demo', a seed .mat, or a mesh or scene file): print the programs "
        "its objects render with (default: the one the counting flags below describe)",
    )
    p.add_argument("--lights", type=int, help="number of point lights (default 1)")
    p.add_argument("--suns", type=int, help="number of directional lights (default 0)")
    p.add_argument("--spots", type=int, help="number of spot lights (default 0)")
    p.add_argument("--per-vertex", action="store_true", help="per-vertex ka/kd/ks")
    p.add_argument(
        "--textured",
        metavar="TERMS",
        help="textured coefficients, e.g. kd or ka,kd,ks (each its own texture)",
    )
    p.add_argument(
        "--stage",
        choices=("vertex", "fragment", "both"),
        default="both",
        help="which shader to print",
    )
    p.add_argument(
        "--outputs",
        metavar="NAMES",
        help="extra outputs the program writes: object_id, normals, or both joined by ','",
    )
    p.add_argument("--model", metavar="FILE", help="a GLSL file of your lighting functions")
    p.add_argument(
        "--compiled",
        action="store_true",
        help="the exact text handed to the GL compiler (#line directives, dead branches "
        "kept) instead of the live branches",
    )
    _add_render_options(p)
    _add_scene_options(p)
    p.set_defaults(func=cmd_shader)

    p = sub.add_parser(
        "doctor",
        help="which OpenGL platforms work here (EGL devices, OSMesa), their versions and "
        "limits, and what to install when one is missing",
    )
    _add_json(p)
    p.set_defaults(func=cmd_doctor)

    _add_check_parsers(sub)

    p = sub.add_parser(
        "completion",
        help="print a shell completion script for every command and option",
        description="Print a completion script of every command and option.\n"
        'bash: add  eval "$(glshade completion bash)"  to ~/.bashrc\n'
        "zsh:  glshade completion zsh > ~/.zfunc/_glshade, with ~/.zfunc on fpath before "
        "compinit",
    )
    p.add_argument("shell", choices=COMPLETION_SHELLS)
    p.set_defaults(func=cmd_completion)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``glshade`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 success; 1 rendering failed (no GL context, a GL error, a
        failed batch job); 2 bad input, or a missing extra (said before any work);
        141 the output pipe was closed (``glshade shader | head``), quietly.
    """
    name = "glshade"
    try:
        args = build_parser().parse_args(argv)  # --help writes to stdout too
        name = f"glshade {args.command}"
        if sys.stdout is None:  # started with stdout closed (`glshade render >&-`)
            print(f"{name}: stdout is closed (redirect it, e.g. >/dev/null)", file=sys.stderr)
            return 1
        status = _run(args)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return status
    except BrokenPipeError:
        # the reader has gone (head, less): stop quietly, and let the exit flush go nowhere
        _stdout_to_devnull()
        return 128 + 13  # as a process killed by SIGPIPE
    except OSError as exc:  # stdout on a full disk (/dev/full), a bad descriptor
        print(f"{name}: could not write to stdout ({exc.strerror or exc})", file=sys.stderr)
        _stdout_to_devnull()
        return 1


def _stdout_to_devnull() -> None:
    """Point stdout's descriptor at /dev/null, so the interpreter's flush at exit is quiet."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def _stdout_failed(exc: OSError) -> bool:
    """Whether ``exc`` is stdout's (a full disk, a bad descriptor): an error writing a file
    is an OutputError naming it, and the system's errors carry a file name; then stdout
    goes to /dev/null, so the interpreter's flush at exit is quiet."""
    if isinstance(exc, OutputError) or exc.filename is not None:
        return False
    if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EBADF):
        return False
    _stdout_to_devnull()
    return True


def _run(args: argparse.Namespace) -> int:
    try:
        if getattr(args, "engine", None) == "ray":
            require_extra("ray", "ray", "glshade batch --engine ray")
        return int(args.func(args))
    except (MissingExtraError, ValueError, FileNotFoundError) as exc:
        return _failed(args, 2, f"error: {exc}", "input")
    except MemoryError as exc:  # a file within the limits that this machine cannot hold
        return _failed(args, 1, str(exc) or "memory ran out", "memory")
    except RuntimeError as exc:  # GLContextError and GL errors
        hint = None
        if isinstance(exc, GLContextError) and args.command != "doctor":
            hint = "glshade doctor says which platforms work and what to install"
        kind = "context" if isinstance(exc, GLContextError) else "render"
        return _failed(args, 1, str(exc), kind, hint)
    except BrokenPipeError:
        raise  # main's: the reader has gone
    except OSError as exc:  # a file that could not be written (OutputError names it)
        if _stdout_failed(exc):
            exc = OSError(f"could not write to stdout ({exc.strerror or exc})")
            args.json = False  # stdout is what failed: the message goes to stderr alone
        return _failed(args, 1, str(exc), "output")


def _failed(
    args: argparse.Namespace, status: int, message: str, kind: str, hint: str | None = None
) -> int:
    """Say why the command failed on stderr (and the hint on a line of its own); with
    ``--json`` also as ``emit``'s object on stdout: ``error`` ``{"kind", "message",
    "hint"}``, kind one of input, memory, context, render and output."""
    print(f"glshade {args.command}: {message}", file=sys.stderr)
    if hint:
        print(hint, file=sys.stderr)
    text = message.removeprefix("error: ")
    return emit(args, status, {"error": {"kind": kind, "message": text, "hint": hint}})


if __name__ == "__main__":
    sys.exit(main())
