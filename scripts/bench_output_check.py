"""The cost of the batch's exact check that no two frames write one path
(``glshade.batch.manifest.check_outputs``), each size in a fresh process.

Two jobs of N/2 views each, in one folder, with patterns that differ (``o/a{view}`` and
``o/b{view}``: no path in common, so every path is hashed and none settled twice).
Prints, per total of output paths: the seconds the check takes and the peak resident
memory the check adds over the process after parsing (``ru_maxrss``).

    python scripts/bench_output_check.py [--paths 1000000 10000000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = """
import json, resource, sys, time
from glshade.batch.manifest import check_outputs, parse_job

n = int(sys.argv[1])
jobs = [
    parse_job({"id": k, "scene": "demo", "cameras": {"orbit": {"views": n // 2}},
               "output": "o/" + k + "{view}"}, i)
    for i, k in enumerate("ab")
]
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
check_outputs(jobs)
seconds = time.perf_counter() - t
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"paths": n, "seconds": seconds, "before_mb": before / 1024,
                  "added_mb": (after - before) / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paths", type=int, nargs="+", default=[1_000_000, 10_000_000])
    args = ap.parse_args()
    print("| output paths | check (s) | memory added (MB) | MB a million paths |")
    print("|---|---|---|---|")
    for n in args.paths:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(n)], capture_output=True, text=True, check=True
        )
        r = json.loads(out.stdout)
        print(
            f"| {n:,} | {r['seconds']:.1f} | {r['added_mb']:.0f} | "
            f"{r['added_mb'] / (n / 1e6):.1f} |"
        )


if __name__ == "__main__":
    main()
