"""What keeping a caller's GL state costs: Renderer(context=ctx) against glshade's own
context, frames interleaved, and GLState's read and restore on their own.

    python scripts/bench_caller_context.py [--size 256] [--frames 40]

Prints the median milliseconds of a frame (render) each way, of render_to (the frame
copied into the caller's framebuffer), and of one GLState read plus restore.
"""

from __future__ import annotations

import argparse
import statistics
import time

import moderngl

import glshade
from glshade.demo import demo_scene
from glshade.gl.caller import GLState


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=256, help="square image size in pixels")
    parser.add_argument("--frames", type=int, default=40, help="timed frames each way")
    args = parser.parse_args()
    scene = demo_scene(args.size, args.size)
    own = glshade.Renderer(platform="egl")
    ctx = moderngl.create_standalone_context(backend="egl", require=330)
    fbo = ctx.framebuffer(ctx.texture((args.size, args.size), 4, dtype="f4"))
    caller = glshade.Renderer(context=ctx)
    times: dict[str, list[float]] = {"own": [], "caller": [], "render_to": [], "state": []}
    for renderer in (own, caller):  # warm: programs compiled, buffers uploaded
        renderer.render(scene)
    caller.render_to(fbo, scene)
    for _ in range(args.frames):
        for name, run in (
            ("own", lambda: own.render(scene)),
            ("caller", lambda: caller.render(scene)),
            ("render_to", lambda: caller.render_to(fbo, scene)),
            ("state", lambda: GLState(ctx, caller.gl).restore()),
        ):
            if name == "own":
                own.make_current()
            else:
                caller.make_current()
            t0 = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - t0)
    median = {k: 1e3 * statistics.median(v) for k, v in times.items()}
    print(f"{args.size} x {args.size}, {args.frames} frames each, interleaved (median ms):")
    print(f"  render, glshade's own context   {median['own']:.2f}")
    print(f"  render, the caller's context    {median['caller']:.2f}")
    print(f"  render_to the caller's fbo      {median['render_to']:.2f}")
    print(f"  GLState read + restore          {median['state']:.3f}")
    print(f"  caller / own                    {median['caller'] / median['own']:.2f}")
    caller.release()
    own.release()
    ctx.release()


if __name__ == "__main__":
    main()
