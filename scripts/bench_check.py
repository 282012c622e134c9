"""How long `glshade check` takes: the corpus (``check.CASES`` x flat, Gouraud, Phong)
rendered by the GPU with a user's model and by the NumPy reference, compared case by case.

Prints the first check in a fresh process (context made, programs compiled) and the
next ones (programs cached), on glshade's own shaders/lighting.glsl, and the time of a
failing check with its diagnosis (the mistake models rendered too).

    python scripts/bench_check.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import glshade
from glshade.check import CASES, SHADINGS, run_check
from glshade.glsl import shader_dir
from glshade.mistakes import MISTAKES


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    t0 = time.perf_counter()
    renderer = glshade.Renderer()
    t_context = time.perf_counter() - t0
    model = glshade.ShadingModel.from_file(shader_dir() / "lighting.glsl")
    n = len(CASES) * len(SHADINGS)
    print(f"corpus: {len(CASES)} cases x {len(SHADINGS)} shadings = {n} renders a side")
    print(f"{'run':<34} {'seconds':>8}  result")
    print(f"{'GL context':<34} {t_context:>8.2f}")
    for i in range(args.repeats):
        t = time.perf_counter()
        result = run_check(model, renderer=renderer)
        label = "check, first (compiles programs)" if i == 0 else f"check, again ({i})"
        print(f"{label:<34} {time.perf_counter() - t:>8.2f}  {'PASS' if result.passed else 'FAIL'}")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "student.glsl"
        path.write_text(next(m for m in MISTAKES if m.name == "reflection_sign").glsl())
        t = time.perf_counter()
        result = run_check(glshade.ShadingModel.from_file(path), renderer=renderer)
        named = result.mistake[0] if result.mistake else "none"
        print(f"{'failing check + diagnosis':<34} {time.perf_counter() - t:>8.2f}  FAIL, {named}")
    print(f"whole script: {time.perf_counter() - t0:.2f} s (target: a check <= 5 s)")
    renderer.release()


if __name__ == "__main__":
    main()
