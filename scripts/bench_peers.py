"""glshade against its peers and the floor, in one run.

Scenes: the seed duck (glshade/data/hw3.mat) and icospheres of 1,280, 20,480 and 327,680 triangles,
at 512 x 512, 1200 x 1200 and 2048 x 2048, rendered by:
  glshade      Renderer.render: float colour, depth and mask read back (Phong, all terms)
  reuse        the same into the previous result (out=)
  x4           the same with 4x MSAA, as pyrender always renders
  uint8        Renderer.render_uint8: 8-bit colour only
  floor        bare moderngl: the same program, buffers and target, clear + draw (depth
               test, no culling) + read the whole float target back
  pyrender     OffscreenRenderer on the same EGL/llvmpipe, colour and depth read back
  reference    glshade's CPU reference
Prints ms per frame (median of --repeats, the renderers' frames taken in turn) and the
ratios; then context creation plus the first frame in a fresh process.
--before DIR: also glshade as it is in DIR (another checkout's root, loaded as a second
package), its frames taken in turn with the others; 'before' is its render, 'b/gl' and
'b8/u8' how many times faster this checkout is (render, render_uint8).

    python scripts/bench_peers.py [--repeats 7] [--mat glshade/data/hw3.mat] [--quick]
        [--before DIR] [--sizes 1200 ...] [--scenes duck ...] [--no-reference]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pyrender_peer import PyrenderPeer, pyrender_scene  # noqa: E402

import glshade  # noqa: E402
from glshade.compose import default_lights, framing_camera  # noqa: E402
from glshade.demo import icosphere


def timed(fn, repeats: int) -> float:
    fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out) * 1e3


def interleaved(fns: dict, repeats: int) -> dict[str, float]:
    """Median ms of each function, their frames taken in turn so that the machine's
    drift falls on all of them alike."""
    for fn in fns.values():
        fn()
    samples: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            samples[k].append(time.perf_counter() - t)
    return {k: statistics.median(v) * 1e3 for k, v in samples.items()}


def floor_fn(renderer: glshade.Renderer, scene: glshade.Scene, opts: glshade.RenderOptions):
    """A bare moderngl frame: glshade's own program, buffers and target, no Python
    preparation: clear, draw, read the float target back."""
    import moderngl

    renderer.render(scene, opts)  # builds everything once
    target = renderer._targets["f4", 1, ()]
    whole = (0, 0, scene.camera.cols, scene.camera.rows)
    buffers = renderer._buffers(scene.mesh)
    program = renderer.program_for(scene, opts)
    vao = buffers.vertex_array(scene.mesh, "indexed", program)  # the mesh's own faces
    rows, cols = target.size
    raw = np.empty((rows, cols, 4), np.float32)
    ctx = renderer.ctx

    def frame() -> None:
        target.clear(scene.bC, whole)
        ctx.disable(moderngl.CULL_FACE)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = ">" if renderer.reversed_z else "<"
        vao.render(moderngl.TRIANGLES)
        target.read_fbo.read_into(raw, components=4, dtype="f4")

    return frame


def scenes(mat: Path, quick: bool) -> dict[str, glshade.Scene]:
    out = {}
    if mat.is_file():
        out["duck"] = glshade.load_mat(mat)
    for k in (3, 5) if quick else (3, 5, 7):
        v, f = icosphere(k)
        mesh = glshade.Mesh(v, f, glshade.Material((0.1, 0.1, 0.1), (0.6, 0.5, 0.4), 0.5, 20))
        camera = framing_camera(mesh, 512, 512)
        out[f"icosphere{k}"] = glshade.Scene(
            mesh=mesh,
            camera=camera,
            lights=default_lights(camera, mesh),
            Ia=(0.3, 0.3, 0.3),
            bC=(1.0, 1.0, 1.0),
        )
    return out


def convert(scene: glshade.Scene, gs):
    """The same one-mesh scene in the classes of the package ``gs`` (a --before one)."""
    m, c, mat = scene.mesh, scene.camera, scene.mesh.material
    assert m is not None
    camera = gs.Camera(c.position, c.rotation, c.fx, c.fy, c.cx, c.cy, c.rows, c.cols)
    return gs.Scene(
        mesh=gs.Mesh(
            m.vertices, m.faces, gs.Material(mat.ka, mat.kd, mat.ks, mat.ncoeff), m.normals
        ),
        camera=camera,
        lights=[gs.PointLight(p.position, p.intensity) for p in scene.lights],
        Ia=scene.Ia,
        bC=scene.bC,
    )


def load_before(root: Path):
    """glshade as it is in the checkout ``root``, imported as the package glshade_before."""
    init = root / "glshade" / "__init__.py"
    spec = importlib.util.spec_from_file_location(
        "glshade_before", init, submodule_search_locations=[str(init.parent)]
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["glshade_before"] = module
    spec.loader.exec_module(module)
    return module


FIRST_FRAME = """
import time
t0 = time.perf_counter()
import glshade
t1 = time.perf_counter()
scene = glshade.load_mat({mat!r})
t2 = time.perf_counter()
r = glshade.Renderer()
r.render(scene)
t3 = time.perf_counter()
print(f"{{(t1 - t0) * 1e3:.0f}} {{(t3 - t2) * 1e3:.0f}}")
"""


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--quick", action="store_true", help="small scenes and sizes only")
    parser.add_argument("--sizes", type=int, nargs="+", help="image sizes (default: all)")
    parser.add_argument("--scenes", nargs="+", help="scene names (default: all)")
    parser.add_argument("--before", type=Path, help="another checkout to compare with")
    parser.add_argument("--no-reference", action="store_true", help="skip the CPU reference")
    args = parser.parse_args()
    before = load_before(args.before) if args.before else None
    renderer = glshade.Renderer()
    old = before.Renderer() if before else None
    peer = PyrenderPeer()
    sizes = args.sizes or ((512,) if args.quick else (512, 1200, 2048))
    print(f"{renderer.ctx.info['GL_RENDERER']}; ms per frame, median of {args.repeats}")
    head = (
        f"{'scene':<11}{'tris':>8}{'size':>6}{'glshade':>9}{'reuse':>7}{'x4':>7}{'uint8':>7}"
        f"{'floor':>7}{'pyrender':>10}{'reference':>10}{'pyr/gl':>8}{'pyr/x4':>8}"
        f"{'gl/floor':>9}{'reuse/fl':>9}"
    )
    if old is not None:
        head += f"{'before':>8}{'b/gl':>6}{'bx4/x4':>7}{'b8/u8':>6}"
    print(head)
    opts, opts4 = glshade.RenderOptions(), glshade.RenderOptions(samples=4)
    for name, base in scenes(args.mat, args.quick).items():
        if args.scenes and name not in args.scenes:
            continue
        for size in sizes:
            scene = base.replace(camera=base.camera.with_resolution(size, size))
            held = renderer.render(scene, opts)
            ps, _, _ = pyrender_scene(scene)

            def pyrender_frame(p=ps, n=size) -> None:
                peer.render(p, n, n)
                renderer.make_current()

            fns = {
                "gl": lambda s=scene: renderer.render(s, opts),
                "reuse": lambda s=scene, h=held: renderer.render(s, opts, out=h),
                "x4": lambda s=scene: renderer.render(s, opts4),
                "u8": lambda s=scene: renderer.render_uint8(s, opts),
                "floor": floor_fn(renderer, scene, opts),
                "pyr": pyrender_frame,
            }
            if old is not None and before is not None:
                b = convert(scene, before)
                b_opts, b_opts4 = before.RenderOptions(), before.RenderOptions(samples=4)

                def switch(fn):
                    def run() -> None:
                        fn()
                        renderer.make_current()

                    return run

                fns["before"] = switch(lambda s=b, o=b_opts: old.render(s, o))
                fns["bx4"] = switch(lambda s=b, o=b_opts4: old.render(s, o))
                fns["b8"] = switch(lambda s=b, o=b_opts: old.render_uint8(s, o))
                # each old frame right after its new one: neighbours alike
                pairs = ("gl", "before"), ("x4", "bx4"), ("u8", "b8")
                ahead = [k for pair in pairs for k in pair]
                fns = {k: fns[k] for k in [*ahead, *(k for k in fns if k not in ahead)]}
            t = interleaved(fns, args.repeats)
            ref = (
                float("nan")
                if args.no_reference
                else timed(lambda s=scene: glshade.render_reference(s), 1)
            )
            row = (
                f"{name:<11}{len(scene.mesh.faces):>8}{size:>6}{t['gl']:>9.1f}"
                f"{t['reuse']:>7.1f}{t['x4']:>7.1f}{t['u8']:>7.1f}{t['floor']:>7.1f}"
                f"{t['pyr']:>10.1f}{ref:>10.0f}{t['pyr'] / t['gl']:>8.1f}{t['pyr'] / t['x4']:>8.1f}"
                f"{t['gl'] / t['floor']:>9.2f}{t['reuse'] / t['floor']:>9.2f}"
            )
            if "before" in t:
                row += (
                    f"{t['before']:>8.1f}{t['before'] / t['gl']:>6.2f}"
                    f"{t['bx4'] / t['x4']:>7.2f}{t['b8'] / t['u8']:>6.2f}"
                )
            print(row, flush=True)
    peer.release()
    if old is not None:
        old.release()
    renderer.release()
    if args.mat.is_file():
        runs = []
        for _ in range(3):
            r = subprocess.run(
                [sys.executable, "-c", FIRST_FRAME.format(mat=str(args.mat))],
                capture_output=True,
                text=True,
                check=True,
            )
            runs.append([float(x) for x in r.stdout.split()])
        imp = statistics.median(x[0] for x in runs)
        first = statistics.median(x[1] for x in runs)
        print(
            f"fresh process: import glshade {imp:.0f} ms; Renderer() + first duck frame "
            f"(1200 x 1200, compile, upload, draw, readback) {first:.0f} ms "
            f"({'meets' if first <= 500 else 'MISSES'} the 500 ms target)"
        )


if __name__ == "__main__":
    main()
