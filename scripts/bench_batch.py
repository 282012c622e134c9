"""Benchmark `glshade batch`: the seed duck at 512 x 512, one job of N orbit views.

Runs the same job with PNG writing on and off (2 workers by default) and prints frames
per second over the whole run and after the workers' start-up, against the targets: at
least 100 frames/s writing PNG, and writing costing at most 10% of the throughput.
--frames 10000 also shows each worker's resident memory over a long run.

--against DIR (a checkout of another commit, e.g. `git worktree add /tmp/before HEAD~1`)
instead runs the PNG-writing job --rounds times with each tree's code, in turn and in
alternating order, each in a fresh process, and prints per run the steady frames/s and
the CPU time a frame of the batch process and of its workers, then the ratios (this tree
over DIR's): on a shared machine, CPU a frame is steadier than frames per second.

    python scripts/bench_batch.py [--mat glshade/data/hw3.mat] [--frames 1000] [--workers 2]
    python scripts/bench_batch.py --against /tmp/before [--frames 400] [--rounds 6]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import glshade
from glshade.batch import run_batch


def main() -> None:
    default_mat = glshade.data.DUCK_MAT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mat", type=Path, default=default_mat)
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--against", type=Path, help="another checkout to compare with")
    parser.add_argument("--rounds", type=int, default=6)
    args = parser.parse_args()
    if args.against:
        return against(args)
    with tempfile.TemporaryDirectory() as tmp:
        manifest = Path(tmp) / "duck.jsonl"
        job = {
            "id": "duck",
            "mat": str(shutil.copy(args.mat, tmp)),  # beside the manifest (confinement)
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


ONE_RUN = """
import json, resource, sys
from glshade.batch import run_batch
s = run_batch(sys.argv[1], workers=int(sys.argv[2]), write=True, progress=False)
me, ch = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"done": s.done, "fps": s.steady_fps, "batch": me.ru_utime + me.ru_stime,
                  "workers": ch.ru_utime + ch.ru_stime}))
"""


def against(args: argparse.Namespace) -> None:
    trees = {"this": Path(__file__).resolve().parents[1], "other": args.against.resolve()}
    runs: dict[str, list[dict]] = {"this": [], "other": []}
    with tempfile.TemporaryDirectory() as tmp:
        manifest = Path(tmp) / "duck.jsonl"
        job = {
            "id": "duck",
            "mat": str(shutil.copy(args.mat, tmp)),  # beside the manifest (confinement)
            "size": [512, 512],
            "cameras": {"orbit": {"views": args.frames}},
            "output": str(Path(tmp) / "out" / "{view:05d}"),
            "formats": ["png"],
        }
        manifest.write_text(json.dumps(job) + "\n")
        for k in range(args.rounds):
            for name in ("this", "other") if k % 2 == 0 else ("other", "this"):
                for f in Path(tmp).glob("duck.jsonl.results*"):
                    f.unlink()  # the older code has no journal to append to
                env = {**os.environ, "PYTHONPATH": str(trees[name])}
                cmd = [sys.executable, "-c", ONE_RUN, str(manifest), str(args.workers)]
                out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
                r = json.loads(out.stdout.strip().splitlines()[-1])
                assert r["done"] == args.frames, out.stderr
                runs[name].append(r)
                print(
                    f"round {k} {name:<5} {r['fps']:6.1f} frames/s after start-up; CPU a frame: "
                    f"batch {1e6 * r['batch'] / args.frames:5.0f} us, "
                    f"workers {1e3 * r['workers'] / args.frames:6.2f} ms",
                    flush=True,
                )

    def ratios(key: str) -> str:
        rs = [a[key] / b[key] for a, b in zip(runs["this"], runs["other"], strict=True)]
        return f"{', '.join(f'{r:.2f}' for r in rs)} (median {statistics.median(rs):.3f})"

    print(f"this / other, steady frames/s per round: {ratios('fps')}")
    print(f"this / other, workers' CPU a frame per round: {ratios('workers')}")
    print(f"this / other, batch process's CPU a frame per round: {ratios('batch')}")


if __name__ == "__main__":
    main()
