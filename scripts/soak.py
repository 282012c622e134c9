"""Soak test: many frames on one Renderer with changing cameras, lights and meshes.

Prints resident memory and the GL objects held every --every frames, and the growth
against the 50 MB target.

    python scripts/soak.py [--frames 10000] [--every 1000]
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import glshade  # noqa: E402
from tests.test_long_run import frames, rss_mb  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--every", type=int, default=1000)
    args = parser.parse_args()
    renderer = glshade.Renderer()
    for scene, shading in frames(60):  # warm up: every program compiled, caches full
        renderer.render(scene, shading=shading)
    renderer.forget()
    gc.collect()
    start_objects, rss0, t0 = renderer.live_objects(), rss_mb(), time.perf_counter()
    print(f"start: {rss0:.1f} MB resident, GL objects {start_objects}")
    for i, (scene, shading) in enumerate(frames(args.frames), start=1):
        renderer.render(scene, shading=shading)
        if i % args.every == 0:
            gc.collect()
            print(
                f"frame {i:>6}: {rss_mb():.1f} MB resident ({rss_mb() - rss0:+.1f} MB), "
                f"{i / (time.perf_counter() - t0):.0f} frames/s, {renderer.live_objects()}"
            )
    del scene
    gc.collect()
    renderer.forget()
    growth = rss_mb() - rss0
    end_objects = renderer.live_objects()
    print(
        f"end: growth {growth:+.1f} MB ({'meets' if growth <= 50 else 'MISSES'} the 50 MB "
        f"target); GL objects {end_objects} "
        f"({'back to' if end_objects == start_objects else 'DIFFER from'} the start)"
    )
    renderer.release()


if __name__ == "__main__":
    main()
