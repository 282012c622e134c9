"""Peak memory of JPEG textures at the per-image pixel limit (64 megapixels; issue 24).

Each case is an OBJ whose MTL names one JPEG as map_Kd, loaded with
``glshade.load_scene`` in a fresh process; prints what loading said and how far the
process's peak resident memory grew:

- a JPEG header claiming 8000 x 8000 pixels with no image data (some 630 bytes):
  refused from its header (``limits.jpeg_least_bytes``);
- a real 8000 x 8000 JPEG (flat grey, progressive, quality 1: the smallest coding),
  which loads: its cost is the pixel budget's (``limits.Limits``).

    python scripts/measure_jpeg_budget.py
"""

from __future__ import annotations

import io
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = """
import resource, sys, warnings
import glshade
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        glshade.load_scene(sys.argv[1])
    said = "loaded"
except ValueError as exc:
    said = f"{type(exc).__name__}: {exc}"
grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
print(f"{grown / 1024:.0f}\\t{said}")
"""

QUAD = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
QUAD += "mtllib quad.mtl\nusemtl m\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"


def jpegs() -> dict[str, bytes]:
    from PIL import Image

    small = io.BytesIO()
    Image.new("RGB", (16, 16), (200, 10, 10)).save(small, "JPEG")
    claim = bytearray(small.getvalue())
    struct.pack_into(">HH", claim, claim.find(b"\xff\xc0") + 5, 8000, 8000)
    real = io.BytesIO()
    Image.new("RGB", (8000, 8000), (128, 128, 128)).save(
        real, "JPEG", quality=1, progressive=True, optimize=True
    )
    return {"header alone, 8000 x 8000": bytes(claim), "real, 8000 x 8000": real.getvalue()}


def main() -> None:
    print("| JPEG | bytes | peak memory grown (MB) | load_scene says |")
    print("|---|---|---|---|")
    for label, data in jpegs().items():
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            (folder / "tex.jpg").write_bytes(data)
            (folder / "quad.mtl").write_text("newmtl m\nKd 1 1 1\nmap_Kd tex.jpg\n")
            (folder / "quad.obj").write_text(QUAD)
            out = subprocess.run(
                [sys.executable, "-c", CHILD, str(folder / "quad.obj")],
                capture_output=True, text=True, check=True,
            )  # fmt: skip
            grown, said = out.stdout.strip().split("\t", 1)
            print(f"| {label} | {len(data):,} | {grown} | {said[:110]} |")


if __name__ == "__main__":
    main()
