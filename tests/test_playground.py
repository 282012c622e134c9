"""docs/playground.html: built from shaders/ (no drift), and in headless Chromium's WebGL2
its canvas matches glshade's render of the same scene within 2 LSB on covered pixels."""

from __future__ import annotations

import base64
import os
import re
import shutil
import subprocess
import sys
import urllib.parse
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import build_playground  # noqa: E402

PAGE = ROOT / "docs" / "playground.html"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


@pytest.fixture(scope="module")
def chromium() -> str:
    exe = os.environ.get("GLSHADE_CHROMIUM") or shutil.which("chromium")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing: scripts/setup.sh --tests installs it")
        pytest.skip("chromium is not installed (scripts/setup.sh --tests installs it)")
    return exe


def test_the_page_is_built_from_the_current_shaders():
    assert PAGE.read_text() == build_playground.build(), (
        "docs/playground.html is stale: run python scripts/build_playground.py"
    )
    text = PAGE.read_text()
    assert "#version 300 es" in text and "vec3 specular_light(" in text


def page_pixels(chromium: str, tmp_path: Path, **params) -> np.ndarray:
    url = PAGE.as_uri() + "?" + urllib.parse.urlencode(params)
    r = subprocess.run(
        [chromium, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", url],
        capture_output=True,
        text=True,
        timeout=120,
    )
    m = re.search(r'<pre id="pixels">([^<]+)</pre>', r.stdout)
    assert m, f"the page drew nothing: {r.stdout[-400:]} {r.stderr[-400:]}"
    size = build_playground.SIZE
    return np.frombuffer(base64.b64decode(m.group(1)), np.uint8).reshape(size, size, 4)[..., :3]


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_webgl_matches_glshade(renderer, chromium, tmp_path, shading):
    values = dict(ka=0.25, kd=0.8, ks=0.6, n=30, lx=-2.5, ly=-3.0, lz=2.0)  # on slider steps
    px = page_pixels(chromium, tmp_path, shading=shading, **values)
    scene = build_playground.playground_scene(
        values["ka"],
        values["kd"],
        values["ks"],
        values["n"],
        np.array([values["lx"], values["ly"], values["lz"]]),
    )
    image = renderer.render(scene, shading=shading)
    background = np.rint(scene.bC * 255).astype(int)
    page_mask = np.any(px.astype(int) != background, axis=2)
    assert image.mask.sum() > 5000
    assert (page_mask != image.mask).sum() <= 0.002 * image.mask.sum()
    both = image.mask & page_mask
    diff = np.abs(px.astype(int) - image.to_uint8().astype(int)).max(axis=2)
    assert diff[both].max() <= 2
    other = page_pixels(chromium, tmp_path, shading=shading, **dict(values, ks=0.0))
    assert np.abs(other.astype(int) - px.astype(int)).max() > 20  # the sliders matter
