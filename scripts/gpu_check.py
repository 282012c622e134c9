"""One command for a machine with a GPU: is glshade right there, and how fast?

  1. EGL devices: each one's GL_RENDERER; the first that is not a software rasteriser is
     chosen (or --device / GLSHADE_EGL_DEVICE).
  2. The coverage probe of scripts/measure_coverage.py: pixels the GPU gives to another
     triangle than the reference's rule (8 sub-pixel bits, left and bottom edges kept).
  3. Parity (glshade.testing.assert_parity) on the seed duck and the parity corpus of
     tests/corpus.py, with culling (auto) and the depth pre-pass forced on and off:
     coverage mismatches off ambiguous pixels must be 0.
  4. scripts/bench_peers.py's rows for the duck and an icosphere at 1200 x 1200 (its frames
     taken in turn), and the per-item costs of scripts/measure_costs.py for the pre-pass.
Prints one table; exits 1 when a check fails. Runs in well under 5 minutes on a GPU
(about 3 on two loaded llvmpipe cores).

    python scripts/gpu_check.py [--device N] [--mat glshade/data/hw3.mat] [--quick]
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "scripts"), str(ROOT)]

import bench_peers  # noqa: E402
import measure_costs  # noqa: E402
import measure_coverage  # noqa: E402

import glshade  # noqa: E402
from glshade.reference.probe import id_scene, jittered_grid, triangle_ids  # noqa: E402
from glshade.reference.render import ambiguous_pixels  # noqa: E402
from glshade.testing import assert_parity  # noqa: E402
from tests.corpus import corpus  # noqa: E402

EGL_EXTENSIONS = 0x3055
EGL_DRM_DEVICE_FILE_EXT = 0x3233


def egl_device_names() -> list[str]:
    """What EGL says of each device (its DRM node or extensions), through libEGL."""
    path = ctypes.util.find_library("EGL") or "libEGL.so.1"
    egl = ctypes.CDLL(path)
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    string = egl.eglGetProcAddress(b"eglQueryDeviceStringEXT")
    if not query:
        return []
    devices_fn = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query)
    string_fn = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(string)
    n = ctypes.c_int(0)
    devices_fn(0, None, ctypes.byref(n))
    handles = (ctypes.c_void_p * max(n.value, 1))()
    devices_fn(n.value, handles, ctypes.byref(n))
    names = []
    for handle in handles[: n.value]:
        node = string_fn(handle, EGL_DRM_DEVICE_FILE_EXT)
        if node:
            names.append(node.decode())
        else:
            ext = (string_fn(handle, EGL_EXTENSIONS) or b"").decode()
            names.append("software" if "MESA_device_software" in ext else "no DRM node")
    return names


def gl_renderer_of(device: int) -> str:
    try:
        with glshade.Renderer(platform="egl", device_index=device) as r:
            return str(r.ctx.info["GL_RENDERER"])
    except Exception as exc:  # a device EGL lists but cannot make a context on
        return f"no context ({type(exc).__name__})"


def coverage_probe(renderer: glshade.Renderer, seeds: int) -> tuple[int, int]:
    """(pixels given to another triangle than the reference, pixels) over jittered grids."""
    wrong = pixels = 0
    for seed in range(seeds):
        scene = id_scene(*jittered_grid(seed))
        gl = triangle_ids(renderer.render(scene, shading="flat", terms="ambient"))
        cpu = measure_coverage.cpu_ids(scene, 8, (True, True))
        wrong += int((gl != cpu).sum())
        pixels += gl.size
    return wrong, pixels


def parity(renderer: glshade.Renderer, scene: glshade.Scene, **options) -> tuple[bool, str]:
    """assert_parity's verdict and its figures: coverage mismatches off ambiguous pixels."""
    gl = renderer.render(scene, **options)
    cpu = glshade.render_reference(scene, **options)
    steady = ~ambiguous_pixels(scene, **options)
    off_ambiguous = int(((gl.mask != cpu.mask) & steady).sum())
    both = gl.mask & cpu.mask
    err = float(np.abs(gl.color - cpu.color)[both].max()) if both.any() else 0.0
    try:
        assert_parity(scene, renderer=renderer, **options)
        ok = off_ambiguous == 0
    except AssertionError:
        ok = False
    return ok, f"{off_ambiguous} mismatches off ambiguous, max |colour diff| {err:.1e}"


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--device", type=int, default=None)
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--quick", action="store_true", help="fewer seeds and repeats")
    args = parser.parse_args()
    t0 = time.perf_counter()
    rows: list[tuple[str, bool | None, str]] = []

    names = egl_device_names()
    renderers = [gl_renderer_of(i) for i in range(max(len(names), 1))]
    for i, (name, gl) in enumerate(zip(names or ["?"], renderers, strict=False)):
        rows.append((f"EGL device {i}", None, f"{name}: {gl}"))
    device = args.device
    if device is None and "GLSHADE_EGL_DEVICE" in os.environ:
        device = int(os.environ["GLSHADE_EGL_DEVICE"])
    if device is None:
        soft = ("llvmpipe", "softpipe", "swrast", "no context")
        device = next((i for i, g in enumerate(renderers) if not g.startswith(soft)), 0)
    renderer = glshade.Renderer(platform="egl", device_index=device)
    rows.append(("device chosen", True, f"{device}: {renderer.ctx.info['GL_RENDERER']}"))

    wrong, pixels = coverage_probe(renderer, 3 if args.quick else 8)
    rows.append(("coverage probe", None, f"{wrong} of {pixels} pixels to another triangle"))

    scenes = dict(corpus())
    duck = glshade.load_mat(args.mat) if args.mat.is_file() else None
    if duck is not None:
        scenes["duck 300"] = duck.replace(camera=duck.camera.with_resolution(300, 300))
    for name, scene in scenes.items():
        verdicts, detail = [], ""
        for shading in ("flat", "gouraud", "phong"):
            for preset in ("standard", "seed-approx"):
                for prepass in ("on", "off"):
                    ok, figures = parity(
                        renderer, scene, shading=shading, preset=preset, depth_prepass=prepass
                    )
                    verdicts.append(ok)
                    detail = detail if ok or not detail.startswith("ok") else figures
                    detail = detail or ("ok: " + figures if ok else figures)
        rows.append((f"parity {name}", all(verdicts), f"{sum(verdicts)}/{len(verdicts)} {detail}"))
    if duck is not None:
        ok, figures = parity(renderer, duck, depth_prepass="auto")
        rows.append(("parity duck 1200", ok, figures))
        for shading in ("gouraud", "phong"):  # the seed's program: its own scanline rule
            ok, figures = parity(renderer, duck, shading=shading, preset="seed")
            rows.append((f"parity duck 1200, seed, {shading}", ok, figures))
        info = renderer.render(duck).info
        rows.append(
            ("duck frame", None, f"culled {info['culled']}, pre-pass {info['depth_prepass']}")
        )

    bench = {"icosphere5": bench_peers.scenes(args.mat, True)["icosphere5"]}
    if duck is not None:
        bench["duck"] = duck
    opts = glshade.RenderOptions()
    for name, base in bench.items():
        scene = base.replace(camera=base.camera.with_resolution(1200, 1200))
        fns = {
            "gl": lambda s=scene: renderer.render(s, opts),
            "u8": lambda s=scene: renderer.render_uint8(s, opts),
            "floor": bench_peers.floor_fn(renderer, scene, opts),
        }
        t = bench_peers.interleaved(fns, 5 if args.quick else 9)
        rows.append(
            (
                f"bench {name} 1200",
                None,
                f"render {t['gl']:.1f} ms, uint8 {t['u8']:.1f} ms, floor {t['floor']:.1f} ms: "
                f"{t['gl'] / t['floor']:.2f}x the floor",
            )
        )
    renderer.release()

    costs = measure_costs_fit(args.quick)
    rows.append(("pre-pass costs (ns)", None, costs))

    width = max(len(r[0]) for r in rows)
    print(f"{'check':<{width}}  {'result':<6}  detail")
    for what, ok, detail in rows:
        verdict = "-" if ok is None else ("PASS" if ok else "FAIL")
        print(f"{what:<{width}}  {verdict:<6}  {detail}")
    failed = [r for r in rows if r[1] is False]
    print(f"{len(failed)} failed; {time.perf_counter() - t0:.0f} s")
    sys.exit(1 if failed else 0)


def measure_costs_fit(quick: bool) -> str:
    """scripts/measure_costs.py's fit, on one line."""
    import contextlib
    import io

    out = io.StringIO()
    argv = sys.argv
    sys.argv = ["measure_costs", "--size", "400", "--repeats", "3" if quick else "5"]
    try:
        with contextlib.redirect_stdout(out):
            measure_costs.main()
    finally:
        sys.argv = argv
    lines = out.getvalue().splitlines()[1:-1]
    return ", ".join(
        " ".join(line.split()) for line in lines if not line.strip().startswith("base")
    )


if __name__ == "__main__":
    main()
