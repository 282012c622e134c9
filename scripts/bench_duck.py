"""Benchmark: the seed duck's eight-image figure on one reused Renderer.

Prints ms per image (render + readback, median over repeats) for the standard, the
seed-approx and the seed presets, and the total for the eight images against the 0.3 s
target. The first pass (program compilation, buffer upload) is reported separately.

    python scripts/bench_duck.py [--mat glshade/data/hw3.mat] [--repeats 10] [--platform egl]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import glshade

FIGURE = [(s, t) for s in ("gouraud", "phong") for t in ("ambient", "diffuse", "specular", "all")]
TARGET_S = 0.3


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--platform", default=None)
    args = parser.parse_args()

    t0 = time.perf_counter()
    renderer = glshade.Renderer(platform=args.platform)
    t_ctx = time.perf_counter() - t0
    scene = glshade.load_mat(args.mat)
    info = renderer.ctx.info
    print(f"renderer: {info['GL_RENDERER']} / {info['GL_VERSION']} via {renderer.platform}")
    print(
        f"scene: {len(scene.mesh.vertices)} vertices, {len(scene.mesh.faces)} triangles, "
        f"{scene.camera.rows} x {scene.camera.cols}; context {t_ctx * 1000:.0f} ms"
    )

    for preset in ("standard", "seed-approx", "seed"):
        t0 = time.perf_counter()
        for shading, terms in FIGURE:
            renderer.render(scene, shading=shading, terms=terms, preset=preset)
        first = time.perf_counter() - t0
        samples: dict[tuple[str, str], list[float]] = {k: [] for k in FIGURE}
        for _ in range(args.repeats):
            for key in FIGURE:
                t = time.perf_counter()
                renderer.render(scene, shading=key[0], terms=key[1], preset=preset)
                samples[key].append(time.perf_counter() - t)
        print(f"\npreset {preset}: ms per image, median of {args.repeats}")
        print(f"{'shading':<10}{'terms':<10}{'median':>9}{'min':>9}")
        for (shading, terms), s in samples.items():
            print(f"{shading:<10}{terms:<10}{statistics.median(s) * 1e3:>9.1f}{min(s) * 1e3:>9.1f}")
        total = sum(statistics.median(s) for s in samples.values())
        verdict = "meets" if total <= TARGET_S else "MISSES"
        print(
            f"eight images: {total * 1e3:.1f} ms (median per image, summed); first pass "
            f"with compilation and upload {first * 1e3:.1f} ms; {verdict} the "
            f"{TARGET_S * 1e3:.0f} ms target"
        )
    renderer.release()


if __name__ == "__main__":
    main()
