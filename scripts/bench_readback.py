"""The readback's two ways to C-contiguous arrays, row 0 at the top, measured on the duck:
one glReadPixels of the whole box into a scratch array, then one flipped copy into the
colour and depth arrays (what glshade does), against one glReadPixels per row straight
into its place (no copy, h calls). Then the whole frame: a fresh Image against ``out=``
(its arrays reused).

Medians of interleaved repeats, in milliseconds, and their ratios within the run.

    python scripts/bench_readback.py [--sizes 512 1200] [--repeats 15]
"""

from __future__ import annotations

import argparse
import ctypes
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import glshade
from glshade.gl.rawgl import (
    GL_COLOR_ATTACHMENT0,
    GL_PACK_ALIGNMENT,
    GL_READ_FRAMEBUFFER,
    READ_FORMATS,
)


def median_ms(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def ways(renderer: glshade.Renderer, scene: glshade.Scene) -> dict[str, Callable[[], Any]]:
    """The four ways, for one scene (its target and arrays made by a first frame)."""
    image = renderer.render(scene)  # the target, the programs, the scratch
    target = next(t for key, t in renderer._targets.items() if key[:2] == ("f4", 1))
    rows, cols = target.size
    box = (0, 0, cols, rows)
    color = np.empty((rows, cols, 3), np.float32)
    depth = np.empty((rows, cols), np.float32)
    rgba = np.empty((rows, cols, 4), np.float32)

    def once_and_flip() -> None:
        raw = renderer._read(target, 0, 4, np.float32, box)
        np.copyto(color, raw[::-1, :, :3])
        np.copyto(depth, raw[::-1, :, 3])

    def row_by_row() -> None:  # each GL row straight into its top-down place
        gl = renderer.gl
        gl.glBindFramebuffer(GL_READ_FRAMEBUFFER, target.read_fbo.glo)
        gl.glReadBuffer(GL_COLOR_ATTACHMENT0)
        gl.glPixelStorei(GL_PACK_ALIGNMENT, 1)
        fmt, typ = READ_FORMATS[4, "f4"]
        start, row_bytes = rgba.ctypes.data, rgba[0].nbytes
        for y in range(rows):
            where = ctypes.c_void_p(start + (rows - 1 - y) * row_bytes)
            gl.glReadPixels(0, y, cols, 1, fmt, typ, where)
        np.copyto(color, rgba[:, :, :3])  # still a copy: colour and depth are split
        np.copyto(depth, rgba[:, :, 3])

    return {
        "one read, one flipped copy": once_and_flip,
        "a read per row": row_by_row,
        "frame, fresh arrays": lambda: renderer.render(scene),
        "frame, out=": lambda: renderer.render(scene, out=image),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[512, 1200])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    duck = glshade.load_mat(glshade.data.DUCK_MAT)
    with glshade.Renderer() as renderer:
        for size in args.sizes:
            scene = duck.replace(camera=duck.camera.with_resolution(size, size))
            fns = ways(renderer, scene)
            ms: dict[str, list[float]] = {name: [] for name in fns}
            for _ in range(3):  # interleaved rounds: a busy moment slows each alike
                for name, fn in fns.items():
                    ms[name].append(median_ms(fn, args.repeats))
            best = {name: min(v) for name, v in ms.items()}
            print(f"duck {size} x {size}:")
            for name, value in best.items():
                print(f"  {name:28s} {value:8.2f} ms")
            per_row = best["a read per row"] / best["one read, one flipped copy"]
            reused = best["frame, out="] / best["frame, fresh arrays"]
            print(f"  a read per row / one read: {per_row:.2f}x; out= / fresh: {reused:.2f}x")


if __name__ == "__main__":
    main()
