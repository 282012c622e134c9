"""The error budget on the duck: Phong, Gouraud and ``max_error`` (default 1/255) at
1200 x 1200, frames taken in turn (medians of --frames); the split, the estimate's share
of the frame, the pixels where the budgeted render differs from full Phong by more than
the budget, the frame with the split reused (the estimate's floor: the split draw alone),
and how often the four-point estimate underestimates: the triangles it keeps
Gouraud whose error on a dense barycentric grid (91 points, float64) exceeds the budget.
Prints a table.

    python scripts/bench_budget.py [--mat glshade/data/hw3.mat] [--frames 15] [--budget E]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

import glshade
from glshade.gl import renderer as gl_renderer
from glshade.prepare import gouraud_error, prepare_frame
from glshade.scene import make_options


def barycentric_grid(n: int) -> np.ndarray:
    """(S, 3) the points (i, j, n - i - j) / n: for n divisible by 6, the centroid and the
    edge midpoints among them."""
    return np.array([(i, j, n - i - j) for i in range(n + 1) for j in range(n + 1 - i)]) / n


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mat", type=Path, default=default_mat)
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--budget", type=float, default=1 / 255)
    args = ap.parse_args()
    scene = glshade.load_mat(args.mat)
    variants = {
        "phong": {"shading": "phong"},
        "gouraud": {"shading": "gouraud"},
        f"max_error={args.budget:.4g}": {"shading": "phong", "max_error": args.budget},
    }
    hybrid = list(variants)[2]
    # the estimate's floor: the budgeted frame with the first frame's split reused, so
    # what is left is the split draw itself (a measurement, not a mode of the renderer)
    floor = "split reused"
    samples: dict[str, list[float]] = {k: [] for k in [*variants, floor]}
    estimate: list[float] = []
    own_split = gl_renderer.Renderer._split
    with glshade.Renderer() as r:
        images = {k: r.render(scene, **o) for k, o in variants.items()}  # warm
        held: list[Any] = []

        def reused(self: Any, *a: Any) -> Any:
            if not held:
                held.append(own_split(self, *a))
            return held[0]

        for _ in range(args.frames):
            for name, options in [*variants.items(), (floor, variants[hybrid])]:
                gl_renderer.Renderer._split = reused if name == floor else own_split  # type: ignore[method-assign]
                t = time.perf_counter()
                image = r.render(scene, **options)
                samples[name].append(time.perf_counter() - t)
                if "split" in image.info and name != floor:
                    estimate.append(image.info["split"]["estimate_seconds"])
        gl_renderer.Renderer._split = own_split  # type: ignore[method-assign]
    ms = {k: statistics.median(v) * 1e3 for k, v in samples.items()}
    split = images[hybrid].info["split"]
    print(f"duck, {scene.n_faces} triangles, {scene.camera.cols} x {scene.camera.rows}, all terms")
    print(f"{'variant':<20}{'ms/frame':>10}{'/ phong':>9}")
    for name, t in ms.items():
        print(f"{name:<20}{t:>10.1f}{t / ms['phong']:>9.2f}")
    est = statistics.median(estimate) * 1e3
    print(
        f"split: {split['triangles_phong']} triangles Phong, {split['triangles_gouraud']} "
        f"Gouraud; estimated worst error of the Gouraud ones {split['estimated_max_error']:.2e}"
    )
    print(f"estimate: {est:.2f} ms, {est / ms[hybrid]:.1%} of the budgeted frame (target 10%)")
    print(f"budgeted / phong: {ms[hybrid] / ms['phong']:.2f} (target 0.7)")
    off = np.abs(images[hybrid].color - images["phong"].color).max(axis=2)
    covered = int(images["phong"].mask.sum())
    n_off = int((off > args.budget).sum())
    print(
        f"against full Phong: {n_off} of {covered} covered pixels ({n_off / covered:.3%}) "
        f"beyond {args.budget:.4g} (target 0.1%), max {off.max():.3g}"
    )
    opts = make_options(None, max_error=args.budget)
    frame = prepare_frame(scene, opts)
    dense = gouraud_error(frame, frame.items[0], opts, barycentric_grid(12))
    kept = np.ones(scene.n_faces, dtype=bool)
    kept[split["phong_faces"][0]] = False  # the estimate's Gouraud triangles
    missed = kept & (dense > args.budget)
    worst = float(dense[missed].max(initial=0.0))
    print(
        f"underestimates: {int(missed.sum())} of {int(kept.sum())} Gouraud triangles "
        f"({missed.sum() / kept.sum():.2%}) exceed the budget on the dense grid, by at most "
        f"{worst:.3g}; {int((dense > args.budget).sum())} triangles exceed it there in all"
    )


if __name__ == "__main__":
    main()
