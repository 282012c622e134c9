"""Measure the GL rasteriser's coverage rule against candidate fixed-point rules.

For jittered 64 x 64 grids of triangles (vertices on pixel centres, corners, edge
midpoints and random 1/256 positions; see glshade/reference/probe.py) it prints, for each
candidate rule, how many pixels go to another triangle than on the GPU. The reference's
rule is 8 sub-pixel bits with left and bottom edges kept.

    python scripts/measure_coverage.py [--seeds 12] [--platform egl]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

import glshade
from glshade.prepare import layout_kind, prepare_frame
from glshade.reference import raster
from glshade.reference.probe import id_scene, jittered_grid, triangle_ids
from glshade.reference.render import _triangles


def cpu_ids(scene: glshade.Scene, bits: int, rule: tuple[bool, bool]) -> np.ndarray:
    """Triangle index per pixel under a candidate rule (the grid has no overlaps)."""
    rows, cols = scene.camera.rows, scene.camera.cols
    opts = glshade.RenderOptions(shading="flat", terms="ambient")
    *_, src, pos, _ = _triangles(prepare_frame(scene, opts), layout_kind(opts))
    w = pos[..., 3]
    x_win = (pos[..., 0] / w + 1.0) * (cols / 2.0)
    y_win = (pos[..., 1] / w + 1.0) * (rows / 2.0)
    X, Y = raster.snap(x_win, bits), rows * raster.ONE - raster.snap(y_win, bits)
    ids = np.full(rows * cols, -1)
    for tri, pixel in raster.rasterize(X, Y, rows, cols, rule=rule):
        ids[pixel] = src[tri]
    return ids.reshape(rows, cols)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=12)
    parser.add_argument("--platform", default=None)
    args = parser.parse_args()
    renderer = glshade.Renderer(platform=args.platform)
    print(
        f"GL: {renderer.ctx.info['GL_RENDERER']} ({renderer.platform}); "
        f"GL_SUBPIXEL_BITS = {renderer.ctx.info.get('GL_SUBPIXEL_BITS')}"
    )
    rules = list(
        itertools.product((8, 4), ((True, True), (True, False), (False, True), (False, False)))
    )
    counts = dict.fromkeys(rules, 0)
    reference = 0
    pixels = 0
    for seed in range(args.seeds):
        scene = id_scene(*jittered_grid(seed))
        gl = triangle_ids(renderer.render(scene, shading="flat", terms="ambient"))
        pixels += gl.size
        reference += int(
            (
                gl != triangle_ids(glshade.render_reference(scene, shading="flat", terms="ambient"))
            ).sum()
        )
        for bits, rule in rules:
            counts[bits, rule] += int((cpu_ids(scene, bits, rule) != gl).sum())
    print(f"{args.seeds} grids, {pixels} pixels; pixels given to another triangle than GL:")
    print(f"{'sub-pixel bits':>15} {'keeps':>14} {'mismatches':>11}")
    for (bits, (left, bottom)), n in counts.items():
        keeps = f"{'left' if left else 'right'}+{'bottom' if bottom else 'top'}"
        print(f"{bits:>15} {keeps:>14} {n:>11}")
    print(f"glshade.render_reference: {reference}")
    renderer.release()


if __name__ == "__main__":
    main()
