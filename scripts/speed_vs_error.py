"""Speed against error: the full sweep of `glshade bench`, written to docs/bench/.

Shading {flat, gouraud, phong} x icosphere subdivision 0..7 x MSAA {1, 4, 8} x resolution
{256, 512, 1024} on the GPU, and the CPU reference at one sample, against the exact
sphere (see glshade/bench.py). Prints each row and the findings; writes
speed_vs_error.csv, speed_vs_error.md and the log-log plot speed_vs_error.png with the
Pareto fronts marked. MSAA counts past the context's GL_MAX_SAMPLES are left out (it is
4 on llvmpipe).

    python scripts/speed_vs_error.py [--out docs/bench] [--no-cpu]
"""

from __future__ import annotations

import sys
from pathlib import Path

from glshade.cli import main

if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "docs" / "bench"
    sys.exit(main(["bench", "--out", str(out), *sys.argv[1:]]))
