"""Where one frame's time goes: the duck, Phong, all terms, float output (Renderer.render).

Each stage is timed with glFinish after it, so the GPU's (llvmpipe's) work falls on the
stage that issued it: Python preparation (prepare_frame, the box, the pre-pass decision,
uniforms), the clear, the draw, the readback, and the CPU's fill of the background and
the mask. Two rows, their frames taken in turn: 'bare' draws as the floor does (no
culling, the whole image cleared and read back), 'now' as glshade does by default.
With --budget, two more: 'gouraud', and 'budget' (max_error 1/255), whose error
estimate is a stage of its own. The per-stage fences make every row a little slower
than an unfenced frame.

    python scripts/profile_frame.py [--size 1200] [--repeats 9] [--budget]
                                    [--mat glshade/data/hw3.mat]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import defaultdict
from pathlib import Path

import glshade
from glshade.gl import rawgl
from glshade.gl import renderer as gl_renderer

STAGES = ("python", "estimate", "clear", "draw", "readback", "cpu fill + mask")
ROWS = {  # name: render options
    "bare": {"cull": "none"},
    "now": {},
    "gouraud": {"shading": "gouraud"},
    "budget": {"max_error": 1 / 255},
}


class Stages:
    """Wraps the renderer's stage functions with a glFinish and a clock."""

    def __init__(self, renderer: glshade.Renderer) -> None:
        self.renderer = renderer
        self.spent: dict[str, float] = defaultdict(float)
        self.full = False
        wrap = self.wrap
        gl_renderer._Target.clear = wrap("clear", gl_renderer._Target.clear)
        gl_renderer.Renderer._draw_items = wrap("draw", gl_renderer.Renderer._draw_items)
        rawgl.RawGL.read_rect = wrap("readback", rawgl.RawGL.read_rect)
        gl_renderer._fill_outside = wrap("cpu fill + mask", gl_renderer._fill_outside)
        gl_renderer.Renderer._split = wrap("estimate", gl_renderer.Renderer._split)
        box = gl_renderer.screen_box
        gl_renderer.screen_box = lambda scene, frame: (
            (0, 0, scene.camera.cols, scene.camera.rows) if self.full else box(scene, frame)
        )

    def wrap(self, name: str, fn):
        def timed(*args, **kwargs):
            self.renderer.ctx.finish()
            t = time.perf_counter()
            out = fn(*args, **kwargs)
            self.renderer.ctx.finish()
            self.spent[name] += time.perf_counter() - t
            return out

        return timed

    def frame(self, scene: glshade.Scene, row: str) -> dict[str, float]:
        self.full = row == "bare"
        self.spent.clear()
        t = time.perf_counter()
        self.renderer.render(scene, **ROWS[row])
        total = time.perf_counter() - t
        spent = dict(self.spent)
        spent["python"] = total - sum(spent.values())  # the rest: Python, mask included
        spent["total"] = total
        return spent


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--size", type=int, default=1200)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--budget", action="store_true", help="add the gouraud and budget rows")
    args = parser.parse_args()
    duck = glshade.load_mat(args.mat)
    scene = duck.replace(camera=duck.camera.with_resolution(args.size, args.size))
    renderer = glshade.Renderer()
    stages = Stages(renderer)
    rows = list(ROWS) if args.budget else ["bare", "now"]
    samples: dict[str, list[dict[str, float]]] = {row: [] for row in rows}
    for row in rows:
        stages.frame(scene, row)
    for _ in range(args.repeats):
        for row in rows:
            samples[row].append(stages.frame(scene, row))
    print(f"{renderer.ctx.info['GL_RENDERER']}; duck {args.size} x {args.size}, ms, median")
    print(f"{'':<8}" + "".join(f"{s:>16}" for s in (*STAGES, "total")))
    for row in rows:
        med = {k: statistics.median(s.get(k, 0.0) for s in samples[row]) * 1e3 for k in STAGES}
        med["total"] = statistics.median(s["total"] for s in samples[row]) * 1e3
        print(f"{row:<8}" + "".join(f"{med[s]:>16.1f}" for s in (*STAGES, "total")))
    renderer.release()


if __name__ == "__main__":
    main()
