"""docs/playground.html: built from shaders/ (no drift), and in headless Chromium's WebGL2
its canvas matches glshade's render of the same scene within 2 LSB on covered pixels and
its program's source is the one glshade.gl.program assembles for that scene; the editor's
functions are compiled beside glshade's, with their difference and their compile errors
on the editor's lines; every query-string value is checked."""

from __future__ import annotations

import base64
import html
import json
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

from glshade.gl.program import assemble_mapped, program_defines, shader_files  # noqa: E402
from glshade.prepare import output_defines  # noqa: E402
from glshade.scene import make_options  # noqa: E402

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


def page_dom(chromium: str, tmp_path: Path, **params) -> str:
    url = PAGE.as_uri() + "?" + urllib.parse.urlencode(params)
    r = subprocess.run(
        [chromium, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", url],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "<body>" in r.stdout, r.stderr[-400:]
    return r.stdout


def page_text(dom: str, element: str) -> str:
    m = re.search(rf'id="{element}"[^>]*>([^<]*)<', dom)
    assert m, f"no element {element}"
    return html.unescape(m.group(1))


def dom_pixels(dom: str) -> np.ndarray:
    m = re.search(r'<pre id="pixels">([^<]+)</pre>', dom)
    assert m, f"the page drew nothing: {dom[-400:]}"
    size = build_playground.SIZE
    return np.frombuffer(base64.b64decode(m.group(1)), np.uint8).reshape(size, size, 4)[..., :3]


def page_pixels(chromium: str, tmp_path: Path, **params) -> np.ndarray:
    return dom_pixels(page_dom(chromium, tmp_path, **params))


def glshade_sources(scene, **options) -> list[str]:
    """The vertex and fragment GLSL (ES) that glshade.gl.program assembles for this scene
    and these options, as the GPU renderer chooses its defines (Renderer.program_for)."""
    opts = make_options(**options)
    n_point, n_directional, n_spot = scene.light_counts
    defines = program_defines(opts, n_point, False, n_directional, n_spot)
    defines.update(output_defines(opts.outputs))
    return [assemble_mapped(name, defines, es=True)[0] for name in shader_files(opts)]


def assert_same_source(dom: str, scene, **options) -> None:
    names = shader_files(make_options(**options))
    page = json.loads(page_text(dom, "source"))
    for name, got, expected in zip(names, page, glshade_sources(scene, **options), strict=True):
        assert got == expected, f"{name}: the page's program is not glshade's"


OPTIONS = {
    "gouraud": {},
    "phong": {},
    "flat": {},
    "phong_blinn_attenuated": {"reflection": "blinn", "attenuation": "quadratic"},
}


@pytest.mark.parametrize("case", list(OPTIONS))
def test_webgl_matches_glshade(renderer, chromium, tmp_path, case):
    values = dict(ka=0.25, kd=0.8, ks=0.6, n=30, lx=-2.5, ly=-3.0, lz=2.0)  # on slider steps
    shading = case.split("_")[0]
    extra = OPTIONS[case]
    dom = page_dom(chromium, tmp_path, shading=shading, **values, **extra)
    px = dom_pixels(dom)
    scene = build_playground.playground_scene(
        values["ka"],
        values["kd"],
        values["ks"],
        values["n"],
        np.array([values["lx"], values["ly"], values["lz"]]),
    )
    kwargs: dict = {"reflection": extra.get("reflection", "phong")}
    if "attenuation" in extra:
        kwargs.update(attenuation="quadratic", attenuation_coeffs=build_playground.QUADRATIC)
    image = renderer.render(scene, shading=shading, **kwargs)
    assert_same_source(dom, scene, shading=shading, **kwargs)
    background = np.rint(scene.bC * 255).astype(int)
    page_mask = np.any(px.astype(int) != background, axis=2)
    assert image.mask.sum() > 5000
    assert (page_mask != image.mask).sum() <= 0.002 * image.mask.sum()
    both = image.mask & page_mask
    ours = image.to_uint8().astype(int)
    diff = np.abs(px.astype(int) - ours).max(axis=2)
    if shading == "flat":
        # flat faces differ a lot from their neighbours, so a pixel centre on a shared
        # edge that SwiftShader gives to the other triangle shows; it must be rare and
        # hold a neighbour's colour
        off = both & (diff > 2)
        assert off.sum() <= 0.003 * both.sum()
        padded = np.pad(ours, ((1, 1), (1, 1), (0, 0)), mode="edge")
        for r, c in np.argwhere(off):
            near = np.abs(padded[r : r + 3, c : c + 3] - px[r, c].astype(int)).max(axis=2)
            assert near.min() <= 2, (r, c)
        both &= ~off
    assert diff[both].max() <= 2
    other = page_pixels(chromium, tmp_path, shading=shading, **dict(values, ks=0.0), **extra)
    assert np.abs(other.astype(int) - px.astype(int)).max() > 20  # the sliders matter


def test_the_editor_against_glshade(chromium, tmp_path):
    """The shipped functions differ by 0 LSB, a mutant by more; a syntax error names the
    editor's line."""
    from glshade.gl.program import _read
    from glshade.mistakes import MISTAKES

    dom = page_dom(chromium, tmp_path)
    assert page_text(dom, "maxlsb") == "0" and page_text(dom, "errors") == ""
    mutant = next(m for m in MISTAKES if m.name == "reflection_sign").glsl()
    dom = page_dom(chromium, tmp_path, glsl=mutant)
    assert int(page_text(dom, "maxlsb")) > 20 and page_text(dom, "errors") == ""
    lines = _read("lighting.glsl").split("\n")
    k = next(i for i, line in enumerate(lines, 1) if "return ka * Ia;" in line)
    lines[k - 1] = "    return ka * Ia +* ;"
    dom = page_dom(chromium, tmp_path, glsl="\n".join(lines))
    errors = page_text(dom, "errors")
    assert f"lighting.glsl:{k}:" in errors, errors


def test_query_values_are_checked(chromium, tmp_path):
    dom = page_dom(chromium, tmp_path, shading="bogus", n="-3", ka="x", terms="shiny", foo="1")
    notes = page_text(dom, "notes")
    for expected in ("shading=bogus", "n=-3", "ka=x", "terms=shiny", "foo: unknown"):
        assert expected in notes, notes
    assert re.search(r'<pre id="pixels">[^<]+</pre>', dom), "the page still draws"
    assert page_text(dom, "errors") == ""
