"""The error budget on the duck: Phong, Gouraud and ``max_error`` (default 1/255) at
256, 512 and 1200 pixels square, frames taken in turn (medians of --frames):
``max_error`` as the renderer chooses (the split where its cost model says it pays, else
plain Phong; target at most 1.05x Phong here) and the split forced (a GPU's row: target
0.7x); the split, the estimate's share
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
from glshade.gl.renderer import SPLIT_ALWAYS
from glshade.prepare import gouraud_error, prepare_frame
from glshade.scene import make_options


def barycentric_grid(n: int) -> np.ndarray:
    """(S, 3) the points (i, j, n - i - j) / n: for n divisible by 6, the centroid and the
    edge midpoints among them."""
    return np.array([(i, j, n - i - j) for i in range(n + 1) for j in range(n + 1 - i)]) / n


def frames(scene: Any, variants: dict[str, dict[str, Any]], n: int) -> dict[str, Any]:
    """Medians (ms) of ``n`` frames of each variant, taken in turn; the images; the
    estimate's seconds of the forced split. A variant's ``costs`` replace the renderer's
    cost table (SPLIT_ALWAYS: the split always); ``reuse`` renders the first split
    again (the estimate's floor: the split draw alone, a measurement, not a mode)."""
    samples: dict[str, list[float]] = {k: [] for k in variants}
    estimate: list[float] = []
    own_split = gl_renderer.Renderer._split
    with glshade.Renderer() as r:
        own_costs = r.costs
        held: list[Any] = []

        def reused(self: Any, *a: Any, **k: Any) -> Any:
            if not held:
                held.append(own_split(self, *a, **k))
            return held[0]

        def render(name: str) -> Any:
            v = dict(variants[name])
            r.costs = {**own_costs, **v.pop("costs", {})}
            gl_renderer.Renderer._split = reused if v.pop("reuse", False) else own_split  # type: ignore[method-assign]
            try:
                return r.render(scene, **v)
            finally:
                gl_renderer.Renderer._split = own_split  # type: ignore[method-assign]
                r.costs = own_costs

        images = {k: render(k) for k in variants}  # warm
        for _ in range(n):
            for name in variants:
                t = time.perf_counter()
                image = render(name)
                samples[name].append(time.perf_counter() - t)
                if name == SPLIT:
                    estimate.append(image.info["split"]["estimate_seconds"])
        images = {k: render(k) for k in variants}
    ms = {k: statistics.median(v) * 1e3 for k, v in samples.items()}
    return {"ms": ms, "images": images, "estimate": statistics.median(estimate) * 1e3}


AUTO, SPLIT, FLOOR = "max_error (auto)", "split (forced)", "split reused"


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mat", type=Path, default=default_mat)
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--budget", type=float, default=1 / 255)
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1200])
    args = ap.parse_args()
    duck = glshade.load_mat(args.mat)
    budget = {"shading": "phong", "max_error": args.budget}
    variants: dict[str, dict[str, Any]] = {
        "phong": {"shading": "phong"},
        "gouraud": {"shading": "gouraud"},
        AUTO: budget,  # the split where the cost model says it pays, else Phong
        SPLIT: {**budget, "costs": SPLIT_ALWAYS},  # the split always (a GPU's choice)
        FLOOR: {**budget, "costs": SPLIT_ALWAYS, "reuse": True},
    }
    for size in args.sizes:
        scene = duck.replace(camera=duck.camera.with_resolution(size, size))
        run = frames(scene, variants, args.frames)
        ms, images = run["ms"], run["images"]
        print(
            f"duck, {scene.n_faces} triangles, {size} x {size}, all terms, budget {args.budget:.4g}"
        )
        print(f"{'variant':<20}{'ms/frame':>10}{'/ phong':>9}")
        for name, t in ms.items():
            print(f"{name:<20}{t:>10.1f}{t / ms['phong']:>9.2f}")
        chosen = images[AUTO].info["budget"]
        print(
            f"max_error chose: {chosen}; auto / phong {ms[AUTO] / ms['phong']:.2f} (target <= 1.05)"
        )
        split = images[SPLIT].info["split"]
        print(
            f"split: {split['triangles_phong']} triangles Phong, {split['triangles_gouraud']} "
            f"Gouraud; estimated worst error of the Gouraud ones {split['estimated_max_error']:.2e}"
        )
        est = run["estimate"]
        print(f"estimate: {est:.2f} ms, {est / ms[SPLIT]:.1%} of the split frame (target 10%)")
        print(f"budgeted / phong: {ms[SPLIT] / ms['phong']:.2f} (target 0.7; the split forced)")
        for name in (AUTO, SPLIT):
            off = np.abs(images[name].color - images["phong"].color).max(axis=2)
            covered = int(images["phong"].mask.sum())
            n_off = int((off > args.budget).sum())
            print(
                f"{name} against full Phong: {n_off} of {covered} covered pixels "
                f"({n_off / covered:.3%}) beyond {args.budget:.4g} (target 0.1%), "
                f"max {off.max():.3g}"
            )
    scene = duck.replace(camera=duck.camera.with_resolution(args.sizes[-1], args.sizes[-1]))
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
