"""Benchmark: a point-light scene's frame time, this checkout against another revision.

Light types (SPEC section 13) must leave a scene of point lights as fast as before. This script
extracts the base revision's glshade/ and shaders/ (``git archive``) into a temporary
folder and starts two workers, one importing each version, each with its own Renderer on
the same scene. Rounds alternate between them (A B B A ...) so that both see the same
machine load; each round renders a few frames into a previous result (render(out=)).
Prints the median ms per frame of each version and their ratio, and the CPU time of the
per-frame setup where light types add work (prepare_frame and the program lookup).
``--base HEAD`` runs the same code twice: the harness's own noise floor.

    python scripts/bench_lights.py [--base main] [--mat glshade/data/hw3.mat]
                                   [--rounds 16] [--frames 4] [--backend egl]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
import timeit
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# (shading, preset, rows = cols or None for the scene's own size); the small image makes
# the per-frame CPU work, where light types could cost something, most of the frame
CASES = [
    ("phong", "standard", None),
    ("gouraud", "standard", None),
    ("phong", "seed-approx", None),
    ("phong", "standard", 96),
]


def worker(mat: str) -> None:
    """Answer 'CASE FRAMES' lines with the seconds those frames took (the platform from
    the environment, which every version reads)."""
    import glshade

    scene = glshade.load_mat(mat) if mat else glshade.demo_scene()
    renderer = glshade.Renderer()
    scenes, out = {}, {}
    for case, (shading, preset, size) in enumerate(CASES):  # compile, upload, allocate
        camera = scene.camera if size is None else scene.camera.with_resolution(size, size)
        scenes[case] = scene.replace(camera=camera)
        out[case] = renderer.render(scenes[case], shading=shading, preset=preset)
    light = type(scene.lights[0]).__name__ if scene.lights else "none"
    print(json.dumps({"version": glshade.__file__, "lights": light}), flush=True)
    from glshade.prepare import prepare_frame

    options = glshade.RenderOptions()
    for line in sys.stdin:
        case, frames = line.split()
        if case == "setup":  # the per-frame CPU work light types touch, 100 times a frame
            t0 = time.perf_counter()
            for _ in range(100 * int(frames)):
                prepare_frame(scene, options)
                renderer.program_for(scene, options)
            print((time.perf_counter() - t0) / 100, flush=True)
            continue
        shading, preset, _ = CASES[int(case)]
        t0 = time.perf_counter()
        for _ in range(int(frames)):
            renderer.render(scenes[int(case)], shading=shading, preset=preset, out=out[int(case)])
        print(time.perf_counter() - t0, flush=True)
    renderer.release()


def main() -> None:
    default_mat = REPO / "glshade" / "data" / "hw3.mat"
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", default="main", help="git revision to compare against")
    parser.add_argument("--mat", type=Path, default=default_mat, help="scene; demo if absent")
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--platform", default=None, help="egl or osmesa (default: auto)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    mat = str(args.mat) if args.mat.is_file() else ""
    if args.worker:
        worker(mat)
        return

    with tempfile.TemporaryDirectory(prefix="glshade-base-") as tmp:
        archive = subprocess.run(
            ["git", "archive", args.base, "glshade", "shaders"],
            cwd=REPO,
            check=True,
            capture_output=True,
        ).stdout
        tar_path = Path(tmp) / "base.tar"
        tar_path.write_bytes(archive)
        with tarfile.open(tar_path) as tar:
            tar.extractall(tmp, filter="data")
        commit = subprocess.run(
            ["git", "rev-parse", "--short", args.base], cwd=REPO, capture_output=True, text=True
        ).stdout.strip()
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True
        ).stdout.strip()
        versions = {f"base {args.base} ({commit})": tmp, f"this checkout ({head}+)": str(REPO)}
        argv = [sys.executable, __file__, "--worker", "--mat", str(args.mat)]
        workers = {}
        for name, path in versions.items():
            env = dict(os.environ, PYTHONPATH=path)
            if args.platform:  # the current name and the former one
                env.update(GLSHADE_PLATFORM=args.platform, GLSHADE_BACKEND=args.platform)
            workers[name] = subprocess.Popen(
                argv, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
            )
        for name, w in workers.items():
            assert w.stdout is not None
            hello = json.loads(w.stdout.readline())
            if not hello["version"].startswith(versions[name]):  # imported the wrong copy
                raise RuntimeError(f"{name}: the worker imported {hello['version']}")
            print(f"{name}: lights {hello['lights']}")
        print(f"scene: {'the seed duck' if mat else 'the demo scene'}")

        names = list(workers)
        times: dict[tuple[str, int | str], list[float]] = {
            (n, c): [] for n in names for c in [*range(len(CASES)), "setup"]
        }
        for r in range(args.rounds):
            order = names if r % 2 == 0 else names[::-1]  # A B, B A, ...
            for case in [*range(len(CASES)), "setup"]:
                for name in order:
                    w = workers[name]
                    assert w.stdin is not None and w.stdout is not None
                    w.stdin.write(f"{case} {args.frames}\n")
                    w.stdin.flush()
                    times[name, case].append(float(w.stdout.readline()) / args.frames)
        for w in workers.values():
            assert w.stdin is not None
            w.stdin.close()
            w.wait()

    print(f"\nms per frame over {args.rounds} rounds x {args.frames} frames, interleaved;")
    print("paired: median over rounds of this/base within a round (cancels load drift)")
    print(f"{'shading':<10}{'preset':<10}{'size':<6}{'med base':>10}{'med this':>10}{'paired':>9}")
    for case, (shading, preset, size) in enumerate(CASES):
        base, this = (times[n, case] for n in names)
        paired = statistics.median(t / b for b, t in zip(base, this, strict=True))
        print(
            f"{shading:<10}{preset:<10}{size or 'scene':<6}{statistics.median(base) * 1e3:>10.2f}"
            f"{statistics.median(this) * 1e3:>10.2f}{paired:>9.3f}"
        )
    base, this = (
        [sum(times[n, c][r] for c in range(len(CASES))) for r in range(args.rounds)] for n in names
    )
    paired = statistics.median(t / b for b, t in zip(base, this, strict=True))
    print(
        f"{'all':<26}{statistics.median(base) * 1e3:>10.2f}"
        f"{statistics.median(this) * 1e3:>10.2f}{paired:>9.3f}"
    )
    base, this = (times[n, "setup"] for n in names)
    paired = statistics.median(t / b for b, t in zip(base, this, strict=True))
    print(
        f"\nper-frame CPU setup (prepare_frame + program_for), us: base "
        f"{statistics.median(base) * 1e6:.1f}, this {statistics.median(this) * 1e6:.1f}, "
        f"paired {paired:.3f}"
    )
    # what this checkout adds to each frame, timed alone in-process: the light-type counts
    # (once per object's program lookup), the casters' arrays and S, I0 by type
    import glshade

    scene = glshade.load_mat(mat) if mat else glshade.demo_scene()
    n = 20000
    added = (
        min(
            timeit.repeat(
                lambda: (scene.light_counts, scene.light_arrays(), scene.S, scene.I0),
                number=n,
                repeat=5,
            )
        )
        / n
    )
    small = statistics.median(times[names[1], len(CASES) - 1])
    print(
        f"light-type work per frame (light_counts, light_arrays, S and I0 by type): "
        f"{added * 1e6:.1f} us = {added / small:.3%} of the {CASES[-1][2]}-pixel frame"
    )


if __name__ == "__main__":
    main()
