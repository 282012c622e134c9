"""A user's program, type-checked with mypy --strict against the installed package
(tests/test_packaging.py, .ci/run) and run as CI's smoke test of the installed wheel."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import glshade


def main(out: Path) -> str:
    scene: glshade.Scene = glshade.demo_scene(48, 64)
    image: glshade.Image = glshade.render(scene, shading="phong", terms="all")
    color: np.ndarray = image.color
    assert np.asarray(image).shape == (48, 64, 3) and color.dtype == np.float32
    with glshade.Renderer() as renderer:
        gouraud = renderer.render(scene, glshade.RenderOptions(shading="gouraud"))
        backend: str = renderer.platform
    reference = glshade.render_reference(scene, shading="phong", terms="all")
    report: glshade.Comparison = glshade.compare(image, reference)
    assert report.coverage_mismatch <= 2 and report.max_lsb <= 1, report.table()
    saved: Path = gouraud.save(out / "gouraud.png")
    assert saved.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert image._repr_png_() != gouraud._repr_png_()
    return f"smoke test: {backend}, {report.covered} pixels covered, max LSB {report.max_lsb}"


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as folder:
        print(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(folder)))
