"""The numbered teaching examples in scripts/ run headlessly and save their PNGs, and the
README's first Python example runs as written on a bare clone."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = ROOT / "scripts"
EXAMPLES = sorted(SCRIPTS.glob("[0-9][0-9]_*.py"))


def test_there_are_examples():
    assert [p.name[:2] for p in EXAMPLES] == [f"{k:02d}" for k in range(1, len(EXAMPLES) + 1)]
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_saves_a_png(tmp_path, script):
    r = subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    pngs = list(tmp_path.glob("*.png"))
    assert pngs, "the example saved no image"
    for png in pngs:
        img = np.asarray(PILImage.open(png))
        assert img.std() > 5, f"{png.name} is blank"
        assert str(png) in r.stdout


def python_blocks(markdown: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", markdown, re.S | re.M)


def test_the_readmes_first_python_example_runs_as_written(tmp_path):
    """In a fresh interpreter, in an empty folder: it needs only what ships with glshade."""
    first = python_blocks((ROOT / "README.md").read_text())[0]
    assert "glshade.data.duck()" in first  # the shipped scene, not a file the user lacks
    # the user's guide opens with the same example
    assert python_blocks((ROOT / "docs" / "usage.md").read_text())[0] == first
    (tmp_path / "example.py").write_text(first)
    r = subprocess.run(
        [sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    duck = np.asarray(PILImage.open(tmp_path / "duck.png"))
    assert duck.shape == (1200, 1200, 3) and duck.std() > 5
    views = sorted(tmp_path.glob("view*.png"))
    assert len(views) == 4
    for png in views:
        img = np.asarray(PILImage.open(png))
        assert img.shape == (256, 256, 3) and (img < 250).any(), f"{png.name}: no duck"
