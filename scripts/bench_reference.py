"""Benchmark the CPU reference renderer: speed on the seed duck, memory on 1M triangles.

Prints ms per frame (median of repeats) for the duck at 1200 x 1200, Phong with all terms
(target: at most 1 s), the GPU's time for the same frame, and the peak memory the
reference allocates (tracemalloc, which sees NumPy's buffers) for a 1M-triangle torus at
1024 x 1024 (target: at most 2 GiB).

    python scripts/bench_reference.py [--mat glshade/data/hw3.mat] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc
from pathlib import Path

import glshade
from glshade.compose import default_lights, framing_camera
from glshade.demo import torus


def timed(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    duck = glshade.load_mat(args.mat)
    renderer = glshade.Renderer()
    print(f"duck: {len(duck.mesh.faces)} triangles at {duck.camera.rows} x {duck.camera.cols}")
    print(f"{'shading':<9}{'preset':<10}{'reference ms':>13}{'GPU ms':>9}{'ratio':>8}")
    for shading in ("flat", "gouraud", "phong"):
        for preset in ("standard", "seed-approx", "seed"):
            if preset == "seed" and shading == "flat":
                continue  # the seed's program has no flat shading
            kw = dict(shading=shading, preset=preset)
            renderer.render(duck, **kw)
            cpu = statistics.median(
                timed(lambda kw=kw: glshade.render_reference(duck, **kw), args.repeats)
            )
            gpu = statistics.median(timed(lambda kw=kw: renderer.render(duck, **kw), args.repeats))
            print(f"{shading:<9}{preset:<10}{cpu * 1e3:>13.1f}{gpu * 1e3:>9.1f}{cpu / gpu:>8.1f}")
    phong = statistics.median(timed(lambda: glshade.render_reference(duck), args.repeats))
    verdict = "meets" if phong <= 1.0 else "MISSES"
    print(f"phong/all/standard: {phong * 1e3:.0f} ms, {verdict} the 1000 ms target")

    v, f = torus(n_major=1000, n_minor=500)
    mesh = glshade.Mesh(v, f)
    camera = framing_camera(mesh, 1024, 1024, direction=[0.3, -1.0, 0.8])
    scene = glshade.Scene(mesh=mesh, camera=camera, lights=default_lights(camera, mesh))
    tracemalloc.start()
    t = time.perf_counter()
    image = glshade.render_reference(scene)
    dt = time.perf_counter() - t
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    gib = peak / 2**30
    verdict = "meets" if gib <= 2.0 else "MISSES"
    print(
        f"torus: {len(f)} triangles at 1024 x 1024 ({image.mask.sum()} pixels covered): "
        f"{dt:.2f} s, peak allocation {gib:.2f} GiB, {verdict} the 2 GiB target"
    )
    renderer.release()


if __name__ == "__main__":
    main()
