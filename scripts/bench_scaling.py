"""Scaling: time and peak memory against triangles and against pixels, with the slope.

Triangles: tori of 1k to 2M triangles at 512 x 512; pixels: the same 20k-triangle torus
from 256 x 256 to 4096 x 4096. Each row: GPU ms per frame (median), the CPU reference's
ms, and the peak memory the frame allocates on the Python side (tracemalloc: NumPy's
buffers included, the driver's not). The slope is d log(time) / d log(size), fitted
over the rows. Also: vertex normals of 1M triangles (target: at most 100 ms).

    python scripts/bench_scaling.py [--no-cpu]
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc

import numpy as np

import glshade
from glshade.compose import default_lights, framing_camera
from glshade.demo import torus
from glshade.normals import vertex_normals

TORI = {
    1_000: (25, 20),
    10_000: (100, 50),
    100_000: (250, 200),
    1_000_000: (1000, 500),
    2_000_000: (1000, 1000),
}


def scene_of(n_major: int, n_minor: int, size: int) -> glshade.Scene:
    v, f = torus(n_major=n_major, n_minor=n_minor)
    mesh = glshade.Mesh(v, f, glshade.Material((0.1, 0.1, 0.1), (0.6, 0.5, 0.4), 0.5, 20))
    camera = framing_camera(mesh, size, size, direction=[0.3, -1.0, 0.8])
    return glshade.Scene(mesh=mesh, camera=camera, lights=default_lights(camera, mesh))


def measure(fn, repeats: int) -> tuple[float, float]:
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return statistics.median(times) * 1e3, peak / 2**20


def slope(xs: list[float], ys: list[float]) -> float:
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--no-cpu", action="store_true")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    renderer = glshade.Renderer()
    print(f"{'triangles':>10}{'pixels':>12}{'GPU ms':>9}{'GPU MiB':>9}{'CPU ms':>9}{'CPU MiB':>9}")
    sweeps = {
        "triangles": [(n, *TORI[n], 512) for n in TORI],
        "pixels": [(20_000, 100, 100, s) for s in (256, 512, 1024, 2048, 4096)],
    }
    for label, cases in sweeps.items():
        xs, gpu_t, cpu_t = [], [], []
        for _tris, a, b, size in cases:
            scene = scene_of(a, b, size)
            g_ms, g_mb = measure(lambda s=scene: renderer.render(s), args.repeats)
            c_ms, c_mb = (float("nan"), float("nan"))
            if not args.no_cpu:
                c_ms, c_mb = measure(lambda s=scene: glshade.render_reference(s), 1)
            xs.append(len(scene.mesh.faces) if label == "triangles" else size * size)
            gpu_t.append(g_ms)
            cpu_t.append(c_ms)
            print(
                f"{len(scene.mesh.faces):>10}{size * size:>12}{g_ms:>9.1f}{g_mb:>9.1f}"
                f"{c_ms:>9.0f}{c_mb:>9.0f}",
                flush=True,
            )
        cpu_slope = "" if args.no_cpu else f", CPU reference {slope(xs, cpu_t):.2f}"
        print(f"slope of time against {label}: GPU {slope(xs, gpu_t):.2f}{cpu_slope}\n")
    v, f = torus(n_major=1000, n_minor=500)
    times = []
    for _ in range(7):
        t = time.perf_counter()
        vertex_normals(v, f)
        times.append(time.perf_counter() - t)
    ms = statistics.median(times) * 1e3
    print(
        f"vertex normals, {len(f)} triangles: {ms:.0f} ms median of 7 "
        f"({'meets' if ms <= 100 else 'MISSES'} the 100 ms target)"
    )
    renderer.release()


if __name__ == "__main__":
    main()
