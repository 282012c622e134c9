"""The cost of fsyncing each batch output (``glshade.image.atomic_write``): a batch of
--frames frames of the seed duck at 512 x 512 (PNG), run with ``GLSHADE_FSYNC=1`` (the
default: each file fsynced before its rename, its folder after) and ``GLSHADE_FSYNC=0``
(left to the operating system), in turn and in alternating order, each run in a fresh
process writing into an emptied folder.

Prints per run the seconds and frames/s after start-up, then per setting the median
seconds of the whole batch and the cost of fsync in milliseconds a frame (the medians'
difference over --frames). Then the writes alone, where the batch's noise does not
reach: one of the batch's PNGs written --frames times with ``atomic_write`` into one
folder, in blocks of 100 alternating fsync on and off, and the median of the blocks'
milliseconds a write. Timings on a shared machine are noisy: compare within one run.

    python scripts/bench_fsync.py [--frames 1000] [--workers 2] [--rounds 3]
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
import time
from pathlib import Path

import glshade
from glshade.image import atomic_write

ONE_RUN = """
import json, sys
from glshade.batch import run_batch
s = run_batch(sys.argv[1], workers=int(sys.argv[2]), progress=False)
print(json.dumps({"done": s.done, "seconds": s.seconds, "fps": s.steady_fps}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    seconds: dict[str, list[float]] = {"1": [], "0": []}
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as tmp:
        manifest = Path(tmp) / "duck.jsonl"
        job = {
            "id": "duck",
            "mat": str(shutil.copy(glshade.data.DUCK_MAT, tmp)),  # beside the manifest
            "size": [512, 512],
            "cameras": {"orbit": {"views": args.frames}},
            "output": str(Path(tmp) / "out" / "{view:05d}"),
            "formats": ["png"],
        }
        manifest.write_text(json.dumps(job) + "\n")
        for k in range(args.rounds):
            for fsync in ("1", "0") if k % 2 == 0 else ("0", "1"):
                shutil.rmtree(Path(tmp) / "out", ignore_errors=True)
                for f in Path(tmp).glob("duck.jsonl.results*"):
                    f.unlink()
                env = {**os.environ, "GLSHADE_FSYNC": fsync}
                cmd = [sys.executable, "-c", ONE_RUN, str(manifest), str(args.workers)]
                out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
                r = json.loads(out.stdout.strip().splitlines()[-1])
                assert r["done"] == args.frames, out.stderr
                seconds[fsync].append(r["seconds"])
                print(
                    f"round {k} fsync {'on ' if fsync == '1' else 'off'}: {r['done']} frames in "
                    f"{r['seconds']:6.2f} s, {r['fps']:6.1f} frames/s after start-up"
                )
        pngs = sorted((Path(tmp) / "out").glob("*.png"))
        size = sum(p.stat().st_size for p in pngs)
        writes = writes_alone(pngs[len(pngs) // 2].read_bytes(), Path(tmp) / "w", args.frames)
    on, off = statistics.median(seconds["1"]), statistics.median(seconds["0"])
    print(
        f"median of {args.rounds}: fsync on {on:.2f} s, off {off:.2f} s "
        f"({on / off:.2f}x); fsync costs {1e3 * (on - off) / args.frames:+.2f} ms a frame "
        f"({size / args.frames / 2**20:.2f} MiB a PNG)"
    )
    w_on, w_off = (statistics.median(writes[k]) for k in ("1", "0"))
    print(
        f"writes alone, median of {len(writes['1'])} blocks of 100: fsync on {w_on:.2f} ms, "
        f"off {w_off:.2f} ms a write; fsync costs {w_on - w_off:+.2f} ms a frame, "
        f"{(w_on - w_off) * args.frames / 1e3:.1f} s over {args.frames:,} frames"
    )


def writes_alone(data: bytes, folder: Path, frames: int) -> dict[str, list[float]]:
    """Milliseconds a write of ``data`` by atomic_write, per block of 100, per setting."""
    folder.mkdir()
    ms: dict[str, list[float]] = {"1": [], "0": []}
    for k in range(max(1, frames // 100)):
        for fsync in ("1", "0") if k % 2 == 0 else ("0", "1"):
            os.environ["GLSHADE_FSYNC"] = fsync  # atomic_write reads it at each call
            t = time.perf_counter()
            for i in range(100):
                atomic_write(
                    folder / f"{fsync}-{k}-{i}.png", lambda tmp: Path(tmp).write_bytes(data)
                )
            ms[fsync].append((time.perf_counter() - t) * 10)
    os.environ.pop("GLSHADE_FSYNC")
    return ms


if __name__ == "__main__":
    main()
