"""The first frame of a big mesh against its steady frames, each run in a fresh process.

From arrays to image (the renderer and its GL context are made before the clock
starts): the Mesh and Scene are made, then the first frame is rendered (normals, the
closed-orientation test that culling reads, the bounding points of the screen box, the
upload, the compile), then --frames more (the steady frame: their median). A torus or an
icosphere of --triangles, at 512 x 512, Phong; the GPU path and the CPU reference, each
--runs times, each run in its own process.

Prints one row a run: first frame, steady frame, their ratio in wall-clock time and in
the process's CPU time (all its threads, llvmpipe's included: the steadier figure where
other work shares the machine), and the stages of the first frame that preparation owns,
timed alone afterwards (CPU time, best of three fresh meshes). Then per mesh and renderer
the ratio's range against its target (3x on the GPU path, 2x on the reference; judged on
wall-clock time), and the first frame's CPU time beyond a steady frame's ("once": what the
first frame pays once). --profile N adds, per renderer, the top N entries (cumulative) of
cProfile over the first frame of one more run of its own (not in the table: the profiler
slows it). --unculled adds the steady frame with cull="none" (one after each steady
frame): what culling, and so the closed-orientation test, buys. --against TREE runs
another checkout's glshade too (main's, say), one of its processes just before each of
this one's, so that before and after share the machine's load.

    python scripts/bench_first_frame.py [--mesh torus|icosphere] [--triangles 1000000]
        [--frames 3] [--runs 3] [--no-cpu] [--profile 25] [--unculled] [--against TREE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import cProfile, io, json, os, pstats, re, sys, time
import numpy as np
import glshade
from glshade.compose import default_lights, framing_camera
from glshade.demo import icosphere, torus
from glshade import prepare

kind, size, backend = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
frames, profile, unculled = int(sys.argv[4]), int(sys.argv[5]), sys.argv[6] == "1"
v, f = torus(n_major=size[0], n_minor=size[1]) if kind == "torus" else icosphere(size)
renderer = glshade.backends.make_backend(backend)
profiler = cProfile.Profile() if profile else None
if profiler:
    profiler.enable()
t0, c0 = time.perf_counter(), time.process_time()
mesh = glshade.Mesh(v, f, glshade.Material((0.1, 0.1, 0.1), (0.6, 0.5, 0.4), 0.5, 20))
camera = framing_camera(mesh, 512, 512, direction=[0.3, -1.0, 0.8])
scene = glshade.Scene(mesh=mesh, camera=camera, lights=default_lights(camera, mesh))
renderer.render(scene)
first, first_cpu = time.perf_counter() - t0, time.process_time() - c0
if profiler:
    profiler.disable()
steady, steady_cpu, no_cull = [], [], []
for _ in range(frames):
    t, c = time.perf_counter(), time.process_time()
    renderer.render(scene)
    steady.append(time.perf_counter() - t)
    steady_cpu.append(time.process_time() - c)
    if unculled:  # what the closed-orientation test buys: a frame with no culling, between
        t = time.perf_counter()
        renderer.render(scene, cull="none")
        no_cull.append(time.perf_counter() - t)
# the stages preparation owns, timed alone: CPU time, best of three fresh meshes of the
# same arrays (each result is cached per mesh)
stages = {}
for name, call in (
    ("normals", prepare.mesh_normals),
    ("closed orientation", prepare.closed_orientation),
    ("bounding points", prepare.hull_points),
):
    best = float("inf")
    for _ in range(3):
        fresh = glshade.Mesh(v, f)
        c = time.process_time()
        call(fresh)
        best = min(best, time.process_time() - c)
    stages[name] = best
text = ""
if profiler:
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("cumulative").print_stats(profile)
    # paths as the package and module names, not this machine's folders
    text = out.getvalue().replace(os.path.dirname(os.path.dirname(glshade.__file__)) + os.sep, "")
    text = re.sub(r"\S*/(site-packages|lib/python3\.\d+)/", "", text)
print(json.dumps({"triangles": len(f), "first": first, "steady": float(np.median(steady)),
                  "first_cpu": first_cpu, "steady_cpu": float(np.median(steady_cpu)),
                  "unculled": float(np.median(no_cull)) if no_cull else None,
                  "stages": stages, "profile": text}))
"""

# triangles: the mesh's size argument (demo.torus's (n_major, n_minor), making
# 2 n_major n_minor triangles; demo.icosphere's subdivisions, making 20 4^s triangles)
MESHES: dict[str, dict[int, object]] = {
    "torus": {250_000: (500, 250), 1_000_000: (1000, 500), 2_000_000: (1000, 1000)},
    # 80: a first frame that is almost all the process's start (compile, first clear)
    "icosphere": {80: 1, 327_680: 7, 1_310_720: 8},
}
TARGETS = {"gl": 3.0, "reference": 2.0}  # first frame / steady frame (issue 25)


def run(
    kind: str,
    triangles: int,
    backend: str,
    frames: int,
    profile: int,
    unculled: bool = False,
    tree: str | None = None,
) -> dict:
    """One fresh process's figures; ``tree``: a checkout whose glshade it imports (run
    in that folder, on PYTHONPATH) instead of the one this process imports."""
    size = json.dumps(MESHES[kind][triangles])
    argv = [sys.executable, "-c", CHILD, kind, size, backend, str(frames), str(profile)]
    argv.append("1" if unculled else "0")
    env = None if tree is None else {**os.environ, "PYTHONPATH": tree}
    out = subprocess.run(argv, capture_output=True, text=True, check=True, cwd=tree, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", choices=sorted(MESHES), default="torus")
    ap.add_argument("--triangles", type=int, nargs="+", default=[1_000_000])
    ap.add_argument("--frames", type=int, default=3, help="steady frames after the first")
    ap.add_argument("--runs", type=int, default=3, help="fresh processes per renderer")
    ap.add_argument("--no-cpu", action="store_true", help="the GPU path only")
    ap.add_argument("--profile", type=int, default=0, metavar="N", help="cProfile's top N")
    ap.add_argument(
        "--unculled", action="store_true", help="also the steady frame with cull='none'"
    )
    ap.add_argument(
        "--against",
        metavar="TREE",
        help="another checkout (main, say): each of its runs just before this one's",
    )
    args = ap.parse_args()
    for n in args.triangles:
        if n not in MESHES[args.mesh]:
            ap.error(f"--triangles: {args.mesh} takes one of {sorted(MESHES[args.mesh])}")
    if args.frames < 1 or args.runs < 1:
        ap.error("--frames and --runs: at least 1")
    backends = ["gl"] if args.no_cpu else ["gl", "reference"]
    # which checkouts, by label: "against" (--against) runs just before "here" each time
    trees: dict[str, str | None] = {"here": None}
    if args.against:
        trees = {"against": os.path.abspath(args.against), **trees}
    print(f"{'triangles':>10} {'backend':>10} {'tree':>8} {'run':>4} {'first s':>8}"
          f" {'steady s':>9} {'ratio':>6} {'CPU ratio':>9} {'once CPU s':>10}"
          "  preparation's stages, CPU s")  # fmt: skip
    ratios: dict[tuple[int, str, str], list[tuple[float, float, float]]] = {}
    profiles: list[tuple[int, str, dict]] = []
    for n in args.triangles:
        for backend in backends:
            if args.profile:  # a run of its own: the profiler slows the frame it times
                profiles.append((n, backend, run(args.mesh, n, backend, 1, args.profile)))
            for i in range(args.runs):
                for label, tree in trees.items():
                    r = run(args.mesh, n, backend, args.frames, 0, args.unculled, tree)
                    ratio, cpu = r["first"] / r["steady"], r["first_cpu"] / r["steady_cpu"]
                    once = r["first_cpu"] - r["steady_cpu"]  # the first frame's extra CPU
                    ratios.setdefault((n, backend, label), []).append((ratio, cpu, once))
                    stages = ", ".join(f"{k} {v:.2f}" for k, v in r["stages"].items())
                    print(
                        f"{r['triangles']:>10,} {backend:>10} {label:>8} {i + 1:>4}"
                        f" {r['first']:>8.2f} {r['steady']:>9.3f} {ratio:>6.1f} {cpu:>9.1f}"
                        f" {once:>10.2f}  {stages}"
                        + (f"; steady unculled {r['unculled']:.3f} s" if args.unculled else "")
                    )
    print()
    for (n, backend, label), rs in ratios.items():
        wall, cpu, once = ([r[k] for r in rs] for k in range(3))
        verdict = "met" if max(wall) <= TARGETS[backend] else "missed"
        print(
            f"{args.mesh} {n:,} {backend}{'' if label == 'here' else ' (against)'}:"
            f" first / steady {min(wall):.1f} to {max(wall):.1f}"
            f" (CPU time {min(cpu):.1f} to {max(cpu):.1f}; the first frame's extra CPU"
            f" {min(once):.2f} to {max(once):.2f} s) in {len(rs)} runs,"
            f" target {TARGETS[backend]:g}x: {verdict}"
        )
    for n, backend, r in profiles:
        print(f"\n{args.mesh} {n:,} {backend}: a profiled run's first frame, {r['first']:.2f} s")
        print(r["profile"])


if __name__ == "__main__":
    main()
