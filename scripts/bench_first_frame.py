"""The first frame of a big mesh against its steady frames, each mesh in a fresh process.

From arrays to image: the Mesh and Scene are made, then the first frame is rendered
(normals, the closed-orientation test that culling reads, the bounding points of the
screen box, the upload, the compile), then --frames more (the steady frame: the median).
Tori of --triangles, at 512 x 512, Phong; the GPU path and the CPU reference. Prints a
table: first frame, steady frame, their ratio (targets: 3x on the GPU path, 2x on the
reference), and the stages of the first frame that preparation owns.

    python scripts/bench_first_frame.py [--triangles 250000 1000000] [--frames 3] [--no-cpu]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = """
import json, sys, time
import numpy as np
import glshade
from glshade.compose import default_lights, framing_camera
from glshade.demo import torus
from glshade import prepare

n_major, n_minor, frames = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[4])
backend = sys.argv[3]
v, f = torus(n_major=n_major, n_minor=n_minor)
t0 = time.perf_counter()
mesh = glshade.Mesh(v, f, glshade.Material((0.1, 0.1, 0.1), (0.6, 0.5, 0.4), 0.5, 20))
camera = framing_camera(mesh, 512, 512, direction=[0.3, -1.0, 0.8])
scene = glshade.Scene(mesh=mesh, camera=camera, lights=default_lights(camera, mesh))
renderer = glshade.backends.make_backend(backend)
t1 = time.perf_counter()
renderer.render(scene)
t2 = time.perf_counter()
steady = []
for _ in range(frames):
    t = time.perf_counter()
    renderer.render(scene)
    steady.append(time.perf_counter() - t)
# the stages preparation owns, timed alone on a fresh mesh of the same arrays
fresh = glshade.Mesh(v, f)
stages = {}
for name, call in (
    ("normals", lambda: prepare.mesh_normals(fresh)),
    ("closed orientation", lambda: prepare.closed_orientation(fresh)),
    ("bounding points", lambda: prepare.hull_points(fresh)),
):
    t = time.perf_counter()
    call()
    stages[name] = time.perf_counter() - t
print(json.dumps({"triangles": len(f), "scene": t1 - t0, "first": t2 - t1,
                  "steady": float(np.median(steady)), "stages": stages}))
"""

# triangles: (n_major, n_minor) of demo.torus, 2 n_major n_minor triangles
TORI = {250_000: (500, 250), 1_000_000: (1000, 500), 2_000_000: (1000, 1000)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, nargs="+", choices=sorted(TORI), default=[1_000_000])
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--no-cpu", action="store_true", help="the GPU path only")
    args = ap.parse_args()
    backends = ["gl"] if args.no_cpu else ["gl", "reference"]
    print(f"{'triangles':>10} {'backend':>10} {'scene s':>8} {'first s':>8} {'steady s':>9}"
          f" {'ratio':>6}  first-frame stages of preparation (s)")  # fmt: skip
    for n in args.triangles:
        for backend in backends:
            argv = [sys.executable, "-c", CHILD, *map(str, TORI[n]), backend, str(args.frames)]
            out = subprocess.run(argv, capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            stages = ", ".join(f"{k} {v:.2f}" for k, v in r["stages"].items())
            print(
                f"{r['triangles']:>10,} {backend:>10} {r['scene']:>8.2f} {r['first']:>8.2f}"
                f" {r['steady']:>9.3f} {r['first'] / r['steady']:>6.1f}  {stages}"
            )


if __name__ == "__main__":
    main()
