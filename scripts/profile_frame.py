"""Where one frame's time goes: the duck, Phong, all terms, float output (Renderer.render).

Each stage is timed with glFinish after it, so the GPU's (llvmpipe's) work falls on the
stage that issued it: Python preparation (prepare_frame, the box, the pre-pass decision,
uniforms), the clear, the draw, the readback, and the CPU's fill of the background and
the mask. Two rows, their frames taken in turn: 'bare' draws as the floor does (no
culling, the whole image cleared and read back), 'now' as glshade does by default.
The per-stage fences make both a little slower than an unfenced frame.

    python scripts/profile_frame.py [--size 1200] [--repeats 9] [--mat ../shared/data/hw3.mat]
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

STAGES = ("python", "clear", "draw", "readback", "cpu fill + mask")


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

    def frame(self, scene: glshade.Scene, bare: bool) -> dict[str, float]:
        self.full = bare
        self.spent.clear()
        t = time.perf_counter()
        self.renderer.render(scene, cull="none" if bare else "auto")
        total = time.perf_counter() - t
        spent = dict(self.spent)
        spent["python"] = total - sum(spent.values())  # the rest: Python, mask included
        spent["total"] = total
        return spent


def main() -> None:
    default_mat = Path(__file__).resolve().parents[2] / "shared" / "data" / "hw3.mat"
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--size", type=int, default=1200)
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()
    duck = glshade.load_mat(args.mat)
    scene = duck.replace(camera=duck.camera.with_resolution(args.size, args.size))
    renderer = glshade.Renderer()
    stages = Stages(renderer)
    samples: dict[bool, list[dict[str, float]]] = {True: [], False: []}
    for bare in (True, False):
        stages.frame(scene, bare)
    for _ in range(args.repeats):
        for bare in (True, False):
            samples[bare].append(stages.frame(scene, bare))
    print(f"{renderer.ctx.info['GL_RENDERER']}; duck {args.size} x {args.size}, ms, median")
    print(f"{'':<6}" + "".join(f"{s:>17}" for s in (*STAGES, "total")))
    for bare in (True, False):
        med = {k: statistics.median(s[k] for s in samples[bare]) * 1e3 for k in samples[bare][0]}
        print(
            f"{'bare' if bare else 'now':<6}"
            + "".join(f"{med.get(s, 0.0):>17.1f}" for s in (*STAGES, "total"))
        )
    renderer.release()


if __name__ == "__main__":
    main()
