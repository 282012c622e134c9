"""The numbered teaching examples in scripts/ run headlessly and save their PNGs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"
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
