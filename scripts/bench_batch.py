"""Benchmark `glshade batch`: the seed duck at 512 x 512, one job of N orbit views.

Runs the same job with PNG writing on and off (2 workers by default) and prints frames
per second over the whole run and after the workers' start-up, against the targets: at
least 100 frames/s writing PNG, and writing costing at most 10% of the throughput.
--frames 10000 also shows each worker's resident memory over a long run.

    python scripts/bench_batch.py [--mat ../shared/data/hw3.mat] [--frames 1000] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from glshade.batch import run_batch


def main() -> None:
    default_mat = Path(__file__).resolve().parents[2] / "shared" / "data" / "hw3.mat"
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        manifest = Path(tmp) / "duck.jsonl"
        job = {
            "id": "duck",
            "mat": str(args.mat.resolve()),
            "size": [512, 512],
            "cameras": {"orbit": {"views": args.frames}},
            "output": str(Path(tmp) / "out" / "{view:05d}"),
            "formats": ["png"],
        }
        manifest.write_text(json.dumps(job) + "\n")
        rows = {}
        for write in (False, True):
            s = run_batch(manifest, workers=args.workers, write=write, progress=False)
            assert s.done == args.frames, f"{s.failed_frames} frames failed"
            rows[write] = s
            label = "PNG written" if write else "no writing"
            print(
                f"{label:<12} {s.done} frames in {s.seconds:6.2f} s: {s.done / s.seconds:6.1f}"
                f" frames/s overall, {s.steady_fps:6.1f} after start-up"
            )
            for pid, first, last in s.workers:
                print(
                    f"             worker {pid}: {first:.0f} MB -> {last:.0f} MB resident "
                    f"({last - first:+.1f} MB)"
                )
        png = sorted((Path(tmp) / "out").glob("*.png"))
        print(f"{len(png)} PNG files, {sum(p.stat().st_size for p in png) / 2**20:.1f} MiB")
    w, n = rows[True], rows[False]
    ratio = w.steady_fps / n.steady_fps
    print(
        f"writing keeps {ratio:.0%} of the throughput (target >= 90%); "
        f"{w.steady_fps:.1f} frames/s with PNG after start-up "
        f"({'meets' if w.steady_fps >= 100 else 'MISSES'} the 100 frames/s target), "
        f"{w.done / w.seconds:.1f} overall"
    )


if __name__ == "__main__":
    main()
