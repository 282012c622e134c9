"""docs/playground.html: built from shaders/ (no drift), and in headless Chromium's WebGL2
its canvas matches glshade's render of the same scene within 2 LSB on covered pixels and
its program's source is the one glshade.gl.program assembles for that scene, for a point
light (the default), the sun and a spot light; the editor's functions are compiled beside
glshade's, with their difference and their compile errors on the editor's lines; every
query-string value is checked, and the spot's cone sliders keep 0 <= inner <= outer.
Driven through the DevTools protocol (tests/devtools.py), with keys typed: a syntax error
marks its editor line and empties the difference panel, an edit survives a reload and
reset restores glshade's functions, a share link round-trips, the check view runs
glshade check's cases, its glshade images glshade's renders, and the shadow filter
control offers glshade's kernel widths and redraws with the one chosen."""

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

import glshade

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import build_playground  # noqa: E402

from glshade.gl.program import assemble_mapped, program_key, shader_files  # noqa: E402
from glshade.prepare import prepare_frame  # noqa: E402
from glshade.scene import SHADOW_KERNELS, make_options  # noqa: E402
from glshade.shadows import tile_count  # noqa: E402

from .devtools import Browser  # noqa: E402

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
    if exe is None:  # a missing browser is a failure, as a missing EGL is
        pytest.fail("chromium is missing: scripts/setup.sh --tests installs it")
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
    and these options, with program_key's defines as the GPU renderer asks for them
    (Renderer.program_for)."""
    opts = make_options(**options)
    key = program_key(opts, scene.light_counts, shadow_tiles=tile_count(scene, opts))
    return [assemble_mapped(name, dict(key.defines), es=True)[0] for name in key.files]


def assert_same_source(dom: str, scene, **options) -> None:
    names = shader_files(make_options(**options))
    page = json.loads(page_text(dom, "source"))
    for name, got, expected in zip(names, page, glshade_sources(scene, **options), strict=True):
        assert got == expected, f"{name}: the page's program is not glshade's"


BLINN_ATTENUATED = {"reflection": "blinn", "attenuation": "quadratic"}
OPTIONS = {
    "gouraud": {},
    "phong": {},
    "flat": {},
    "phong_blinn_attenuated": BLINN_ATTENUATED,
    **{
        f"{shading}_{light}": {"light": light}
        for light in ("directional", "spot")
        for shading in ("gouraud", "phong", "flat")
    },
    # the sun is not attenuated (SPEC section 13): the page's quadratic is ignored, as glshade's is
    "phong_directional_blinn_attenuated": {"light": "directional", **BLINN_ATTENUATED},
    "gouraud_spot_blinn_attenuated": {"light": "spot", **BLINN_ATTENUATED},
}
POSITION = {"lx": -2.5, "ly": -3.0, "lz": 2.0}  # on slider steps
DIRECTION = {"dx": 0.25, "dy": 0.3, "dz": -0.2}  # from POSITION at the sphere; not unit
LIGHT_VALUES = {
    "point": POSITION,
    "directional": DIRECTION,
    "spot": {**POSITION, **DIRECTION, "inner": 5.0, "outer": 10.0},  # the sphere: 13 deg
}
OTHER = {"point": {"ks": 0.0}, "directional": {"dx": -0.25}, "spot": {"outer": 7.0}}


def depth_edges(image) -> np.ndarray:
    """(M, N) bool: pixels of glshade's image whose 3 x 3 neighbourhood holds a depth step
    of more than 5% (a silhouette: against the background, or the sphere's against the
    floor behind it)."""
    z = np.where(image.mask, image.depth, 0.0)
    padded = np.pad(z, 1, mode="edge")
    near = np.stack(
        [padded[r : r + z.shape[0], c : c + z.shape[1]] for r in range(3) for c in range(3)]
    )
    return near.max(axis=0) - near.min(axis=0) > 0.05 * np.abs(z)


def assert_matches(px: np.ndarray, image, background, tap: np.ndarray | None = None) -> None:
    """The page's pixels against glshade's render: coverage within 0.2% of the covered
    pixels, and within 2 LSB where both cover, but for a rare pixel (0.3% at most) that
    the two rasterisers give to another surface: on a silhouette (a pixel centre on a
    triangle's edge that SwiftShader gives to the other side), or one that holds a
    neighbour's colour in glshade's image (flat faces' shared edges, a shadow's edge where
    a texel's depth ties its bias), or, with ``tap`` ((M, N, 3): one filter tap's share of
    the light's term in 8-bit units), one that differs by a whole number of taps within
    2 LSB (a shadow's soft edge, where the two rasterisers' depth passes cover a caster's
    edge texel differently: measured within 0.9 LSB of 1 to 10 taps)."""
    px = px.astype(int)
    ours = image.to_uint8().astype(int)
    page_mask = np.any(px != np.rint(np.asarray(background) * 255), axis=2)
    assert (page_mask != image.mask).sum() <= 0.002 * image.mask.sum()
    both = image.mask & page_mask
    assert both.sum() > 0.99 * image.mask.sum()
    off = both & (np.abs(px - ours).max(axis=2) > 2)
    assert off.sum() <= 0.003 * both.sum(), off.sum()
    padded = np.pad(ours, ((1, 1), (1, 1), (0, 0)), mode="edge")
    for r, c in np.argwhere(off & ~depth_edges(image)):
        near = np.abs(padded[r : r + 3, c : c + 3] - px[r, c]).max(axis=2)
        if near.min() <= 2:
            continue
        assert tap is not None, (r, c)
        t, d = tap[r, c], px[r, c] - ours[r, c]
        taps = round(float(d @ t) / max(float(t @ t), 1e-12))  # the nearest whole number
        assert taps != 0 and np.abs(d - taps * t).max() <= 2, (r, c, taps)


def page_light(
    kind: str, v: dict
) -> glshade.PointLight | glshade.DirectionalLight | glshade.SpotLight:
    """The glshade light of the page's query values ``v`` for light=``kind``."""
    position = [v.get("lx"), v.get("ly"), v.get("lz")]
    direction = [v.get("dx"), v.get("dy"), v.get("dz")]
    color = (v.get("lr", 1.0), v.get("lg", 1.0), v.get("lb", 1.0))
    if kind == "point":
        return glshade.PointLight(position, color)
    if kind == "directional":
        return glshade.DirectionalLight(direction, color)
    return glshade.SpotLight(position, direction, v["inner"], v["outer"], color)


@pytest.mark.parametrize("case", list(OPTIONS))
def test_webgl_matches_glshade(renderer, chromium, tmp_path, case):
    shading = case.split("_")[0]
    extra = OPTIONS[case]
    light = extra.get("light", "point")
    values = dict(ka=0.25, kd=0.8, ks=0.6, n=30, **LIGHT_VALUES[light])  # on slider steps
    dom = page_dom(chromium, tmp_path, shading=shading, **values, **extra)
    px = dom_pixels(dom)
    assert page_text(dom, "notes") == "" and page_text(dom, "errors") == ""
    assert page_text(dom, "maxlsb") == "0"  # the editor holds glshade's own functions
    scene = build_playground.playground_scene(
        values["ka"], values["kd"], values["ks"], values["n"], page_light(light, values)
    )
    kwargs: dict = {"reflection": extra.get("reflection", "phong")}
    if "attenuation" in extra:
        kwargs.update(attenuation="quadratic", attenuation_coeffs=build_playground.QUADRATIC)
    image = renderer.render(scene, shading=shading, **kwargs)
    assert_same_source(dom, scene, shading=shading, **kwargs)
    if light != "point":  # the case shows its light type: a point light there looks otherwise
        point = scene.replace(lights=[page_light("point", POSITION)])
        as_point = renderer.render(point, shading=shading, **kwargs).to_uint8().astype(int)
        assert np.abs(as_point - image.to_uint8()).max() > 20
    assert image.mask.sum() > 5000
    assert_matches(px, image, scene.bC)
    other = page_pixels(chromium, tmp_path, shading=shading, **{**values, **OTHER[light]}, **extra)
    assert np.abs(other.astype(int) - px.astype(int)).max() > 20  # the sliders matter


def test_the_default_is_the_point_light(renderer, chromium, tmp_path):
    """No query: the demo scene's point light, Phong shading, and glshade's point-light
    program (no light caster's code in it) and pixels."""
    dom = page_dom(chromium, tmp_path)
    assert page_text(dom, "notes") == "" and page_text(dom, "errors") == ""
    d = build_playground.DEFAULTS
    scene = build_playground.playground_scene(d["ka"], d["kd"], d["ks"], d["n"])
    assert scene.light_counts == (1, 0, 0)
    assert_same_source(dom, scene, shading="phong")
    text = "\n".join(json.loads(page_text(dom, "source")))
    assert "#define NUM_LIGHTS 1" in text
    assert "LIGHT_CASTERS" not in text and "u_spot" not in text and "u_directional" not in text
    assert_matches(dom_pixels(dom), renderer.render(scene, shading="phong"), scene.bC)


def test_the_editor_against_glshade(chromium, tmp_path):
    """The shipped functions differ by 0 LSB, a mutant by more; a syntax error names the
    editor's line."""
    from glshade.glsl import read_shader as _read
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


def test_the_editor_with_light_casters(chromium, tmp_path):
    """The casters' functions in the editor: a cone factor that is always 1 differs from
    glshade's spot; a syntax error in the sun's loop names the editor's line."""
    from glshade.glsl import read_shader as _read

    text = _read("lighting.glsl")
    cone = "    return clamp((cos_theta - cos_cone.y) / band, 0.0, 1.0);"
    assert text.count(cone) == 1
    dom = page_dom(chromium, tmp_path, light="spot", glsl=text.replace(cone, "    return 1.0;"))
    assert int(page_text(dom, "maxlsb")) > 20 and page_text(dom, "errors") == ""
    lines = text.split("\n")
    k = next(i for i, line in enumerate(lines, 1) if "vec3 L = -u_directional_direction" in line)
    lines[k - 1] = "        vec3 L = -u_directional_direction[i] +* ;"
    dom = page_dom(chromium, tmp_path, light="directional", glsl="\n".join(lines))
    errors = page_text(dom, "errors")
    assert f"lighting.glsl:{k}:" in errors, errors


def test_query_values_are_checked(chromium, tmp_path):
    dom = page_dom(
        chromium,
        tmp_path,
        shading="bogus",
        n="-3",
        ka="x",
        terms="shiny",
        foo="1",
        light="moon",
        outer="90",
        dx="2",
        kernel="4",
    )
    notes = page_text(dom, "notes")
    for expected in (
        "shading=bogus",
        "n=-3",
        "ka=x",
        "terms=shiny",
        "foo: unknown",
        "light=moon",
        "outer=90: expected a number in [0, 90)",
        "dx=2",
        f"kernel=4: expected one of {', '.join(map(str, SHADOW_KERNELS))}",
    ):
        assert expected in notes, notes
    assert re.search(r'<pre id="pixels">[^<]+</pre>', dom), "the page still draws"
    assert page_text(dom, "errors") == ""
    # each value in range, but not a cone (inner > outer) nor a direction (zero): the
    # spot's defaults, as glshade.SpotLight would refuse them
    dom = page_dom(chromium, tmp_path, light="spot", inner=12, outer=8, dx=0, dy=0, dz=0)
    notes = page_text(dom, "notes")
    assert "inner=12 > outer=8" in notes and "dx, dy, dz = 0, 0, 0" in notes, notes
    assert page_text(dom, "errors") == ""
    assert np.array_equal(dom_pixels(dom), page_pixels(chromium, tmp_path, light="spot"))


CONTROLS = """<!doctype html><html><body><pre id="out"></pre><iframe id="page" src="@PAGE@">
</iframe><script>
const frame = document.getElementById("page");
frame.addEventListener("load", () => {
  const w = frame.contentWindow, d = w.document, $ = id => d.getElementById(id), out = {};
  const slide = (id, v) => { $(id).value = v; $(id).dispatchEvent(new w.Event("input")); };
  const pick = light => {
    const radio = d.querySelector(`input[name=light][value=${light}]`);
    radio.checked = true;
    radio.dispatchEvent(new w.Event("change"));
  };
  const seen = () => ({
    shown: Object.fromEntries(["at", "toward", "cone"].map(
      c => [c, [...d.querySelectorAll("label." + c)].map(e => !e.hidden)])),
    attenuation: !$("attenuation").disabled, status: $("status").textContent});
  const cone = () => ["inner", "outer"].map(
    id => [$(id).value, $(id).nextElementSibling.textContent]);
  out.spot = seen();
  const before = $("pixels").textContent;
  slide("inner", 20);
  out.inner20 = cone();
  out.redrawn = $("pixels").textContent !== before;
  slide("outer", 3);
  out.outer3 = cone();
  for (const id of ["dx", "dy", "dz"]) slide(id, 0);
  out.direction = ["dx", "dy", "dz"].map(id => Number($(id).value));
  out.errors = $("errors").textContent;
  for (const light of ["directional", "point"]) { pick(light); out[light] = seen(); }
  document.getElementById("out").textContent = JSON.stringify(out);
});
</script></body></html>"""


def test_the_light_controls(chromium, tmp_path):
    """In the page itself (an input event on each slider): each light type shows its inputs
    and no others, the sun has no attenuation; the cone sliders keep inner <= outer, the
    other one following, and the page redraws; the direction cannot become zero."""
    wrapper = tmp_path / "controls.html"
    wrapper.write_text(CONTROLS.replace("@PAGE@", PAGE.as_uri() + "?light=spot"))
    r = subprocess.run(
        [
            chromium,
            *FLAGS,
            "--allow-file-access-from-files",  # the wrapper reaches into the page's frame
            "--virtual-time-budget=30000",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--dump-dom",
            wrapper.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    out = json.loads(page_text(r.stdout, "out") or "null")
    assert out, r.stderr[-400:]
    assert out["spot"]["shown"] == {
        "at": [True] * 3,
        "toward": [True] * 3,
        "cone": [True] * 2,
    }
    assert out["spot"]["attenuation"] and out["spot"]["status"].startswith("spot light")
    assert out["inner20"] == [["20", "20"], ["20", "20"]] and out["redrawn"]
    assert out["outer3"] == [["3", "3"], ["3", "3"]]
    assert out["direction"] == [0, 0, build_playground.DIRECTION[2]]
    assert out["errors"] == ""
    sun, point = out["directional"], out["point"]
    assert sun["shown"] == {"at": [False] * 3, "toward": [True] * 3, "cone": [False] * 2}
    assert not sun["attenuation"] and sun["status"].startswith("directional light")
    assert point["shown"] == {"at": [True] * 3, "toward": [False] * 3, "cone": [False] * 2}
    assert point["attenuation"] and point["status"].startswith("point light")


# -- the editor driven through the DevTools protocol (tests/devtools.py): keys typed ------
def browser(chromium: str, profile: Path, url: str) -> Browser:
    """Chromium on ``url`` with the profile ``profile`` (its localStorage)."""
    return Browser(chromium, [*FLAGS, "--window-size=1600,1400"], profile, url)


def drawn(b: Browser) -> str:
    """Wait until the page has drawn (or failed to compile); the largest difference."""
    b.wait_for(
        "document.getElementById('pixels').textContent"
        " || document.getElementById('errors').textContent"
    )
    return str(b.evaluate("document.getElementById('maxlsb').textContent"))


def caret_after(b: Browser, text: str) -> None:
    """Focus the editor with the caret just after the first ``text`` in it."""
    at = b.evaluate(
        "(() => { const e = document.getElementById('editor'); e.focus(); "
        f"const i = e.value.indexOf({json.dumps(text)}); "
        f"if (i >= 0) e.setSelectionRange(i + {len(text)}, i + {len(text)}); return i; }})()"
    )
    assert at >= 0, text


def editor(b: Browser) -> str:
    return str(b.evaluate("document.getElementById('editor').value"))


def drawing(b: Browser) -> None:
    """Note the page's pixels, for ``changed``."""
    b.evaluate("window.__before = document.getElementById('pixels').textContent")


def changed(b: Browser) -> str:
    """Wait until the page has redrawn since ``drawing`` (after an edit and its
    debounce): the new difference."""
    b.wait_for(
        "document.getElementById('pixels').textContent !== window.__before "
        "|| document.getElementById('errors').textContent"
    )
    return drawn(b)


def assert_matches_glshade(shot: np.ndarray, image) -> None:
    """A screenshot of a canvas against glshade's render, as test_webgl_matches_glshade
    compares the page's pixels."""
    assert shot.shape == image.color.shape
    assert_matches(shot, image, glshade.demo_scene(8, 8).bC)


def default_render(renderer):
    d = build_playground.DEFAULTS
    return renderer.render(build_playground.playground_scene(d["ka"], d["kd"], d["ks"], d["n"]))


def test_a_typed_syntax_error_marks_its_line_and_clears_the_difference(
    renderer, chromium, tmp_path
):
    """A mutant's difference is shown; then a syntax error typed into the editor names its
    editor line, marks it in the gutter and over the text, and empties the difference
    panel and its figure (screenshots: the panel shows the page behind it)."""
    from glshade.mistakes import MISTAKES

    mutant = next(m for m in MISTAKES if m.name == "reflection_sign").glsl()
    url = PAGE.as_uri() + "?" + urllib.parse.urlencode({"glsl": mutant})
    with browser(chromium, tmp_path / "profile", url) as b:
        assert int(drawn(b)) > 20
        shown = b.screenshot("#difference")
        assert (shown[..., 0] > 200).any() and (shown.max(axis=2) == 0).any()  # red on black
        assert_matches_glshade(b.screenshot("#reference"), default_render(renderer))
        drawing(b)
        caret_after(b, "return ka * Ia")
        b.type_text(" +")
        b.press("*", "Digit8", 56, text="*")  # shift-8 on a US keyboard
        assert changed(b) == "\u2013"
        k = next(i for i, line in enumerate(editor(b).split("\n"), 1) if "ka * Ia +*" in line)
        errors = b.evaluate("document.getElementById('errors').textContent")
        assert f"lighting.glsl:{k}:" in errors, errors
        marked = b.evaluate(
            "[...document.querySelectorAll('#gutter span.error')].map(s => s.textContent)"
        )
        assert marked == [str(k)]
        assert b.evaluate("document.getElementById('editor-box').dataset.errorLines") == str(k)
        band = b.evaluate(
            "(() => { const m = document.querySelector('#marks div').getBoundingClientRect(), "
            "g = document.querySelectorAll('#gutter span')[" + str(k - 1) + "]"
            ".getBoundingClientRect(); return [m.top, g.top, m.height]; })()"
        )
        assert abs(band[0] - band[1]) < 1 and band[2] > 0  # the band is on line k's row
        assert b.evaluate("document.getElementById('pixels').textContent") == ""
        shot = b.screenshot("#difference")
        assert (shot == shot[0, 0]).all() and (shot[0, 0] == 255).all()  # empty: the page
        yours = b.screenshot("#yours")
        assert (yours == yours[0, 0]).all()  # one grey: no image of yours
        b.press("Backspace", "Backspace", 8)  # the error typed away: the difference is back
        b.press("Backspace", "Backspace", 8)
        b.wait_for("document.getElementById('pixels').textContent")
        assert (
            int(drawn(b)) > 20 and b.evaluate("document.getElementById('errors').textContent") == ""
        )
        assert b.evaluate("document.querySelectorAll('#gutter span.error').length") == 0


def test_an_edit_survives_a_reload_and_reset_restores_glshades(renderer, chromium, tmp_path):
    from glshade.glsl import read_shader as _read

    shipped = _read("lighting.glsl")
    with browser(chromium, tmp_path / "profile", PAGE.as_uri()) as b:
        assert drawn(b) == "0" and editor(b) == shipped
        drawing(b)
        caret_after(b, "return ka * Ia")  # ambient_light's
        b.type_text(" * 0.25")
        assert int(changed(b)) > 5
        edited = editor(b)
        assert edited != shipped and "ka * Ia * 0.25;" in edited
        b.reload()
        assert editor(b) == edited and int(drawn(b)) > 5
        b.evaluate("document.getElementById('reset').click()")
        b.wait_for("document.getElementById('maxlsb').textContent === '0'")
        assert editor(b) == shipped
        assert b.evaluate("localStorage.getItem('glshade.playground.lighting')") is None
        b.reload()
        assert editor(b) == shipped and drawn(b) == "0"
        assert_matches_glshade(b.screenshot("#yours"), default_render(renderer))


def test_a_share_link_round_trips(chromium, tmp_path):
    """The link holds the editor's text as base64url of UTF-8 in #src=; it opens with that
    text in a fresh browser, and beats the edit a browser keeps; a bad one is noted."""
    with browser(chromium, tmp_path / "a", PAGE.as_uri()) as b:
        drawn(b)
        caret_after(b, "return ka * Ia")
        b.type_text(" * 0.5 /* \u00e9t\u00e9 */")  # not ASCII: UTF-8 in the link
        b.evaluate("document.getElementById('share').click()")
        link = b.evaluate("document.getElementById('share-link').value")
        shared = editor(b)
        fragment = urllib.parse.urlsplit(link).fragment
        assert fragment.startswith("src=") and re.fullmatch(r"src=[A-Za-z0-9_-]+", fragment)
        raw = fragment[4:]
        assert base64.urlsafe_b64decode(raw + "=" * (-len(raw) % 4)).decode() == shared
        caret_after(b, "return ka * Ia")
        b.type_text(" * 0.75")  # kept in this browser's localStorage
        b.wait_for("localStorage.getItem('glshade.playground.lighting')?.includes('* 0.75')")
        b.navigate(PAGE.as_uri())
        assert "* 0.75" in editor(b)
        drawing(b)
        b.evaluate(f"location.href = {json.dumps(link)}")  # the same page: a hashchange
        b.wait_for(f"document.getElementById('editor').value === {json.dumps(shared)}")
        assert int(changed(b)) > 5
        b.reload()  # opened with a fragment: it beats localStorage
        assert editor(b) == shared and int(drawn(b)) > 5
    with browser(chromium, tmp_path / "b", link) as b:
        assert editor(b) == shared
    with browser(chromium, tmp_path / "c", PAGE.as_uri() + "#src=%%%") as b:
        assert "#src=: expected base64url" in b.evaluate(
            "document.getElementById('notes').textContent"
        )
        assert editor(b) == glshade.glsl.read_shader("lighting.glsl")


def check_view(b: Browser) -> dict:
    b.evaluate("document.getElementById('run-check').click()")
    return b.evaluate(
        "Object.fromEntries([...document.querySelectorAll('#check-table tbody tr')].map(r => ["
        "r.dataset.case, {pass: r.dataset.pass === '1', "
        "cells: [...r.cells].map(c => c.textContent), "
        "reference: [...r.cells[3].firstChild.getContext('2d').getImageData(0, 0, "
        "r.cells[3].firstChild.width, r.cells[3].firstChild.height).data]}]))"
    )


def test_the_check_view_runs_glshade_checks_cases(renderer, chromium, tmp_path):
    """The check view's cases are glshade.check.corpus's (all of them run here); each one's
    glshade image is glshade's render of that case; the shipped functions pass every case,
    and a known mistake fails some, of each light type it breaks."""
    from glshade import check
    from glshade.mistakes import MISTAKES

    corpus = check.corpus()
    with browser(chromium, tmp_path / "profile", PAGE.as_uri()) as b:
        drawn(b)
        assert b.evaluate("document.getElementById('check-skipped').textContent") == ""
        rows = check_view(b)
        assert list(rows) == [key for key, _, _ in corpus]
        assert all(r["pass"] and r["cells"][4] == "0" for r in rows.values()), rows
        summary = b.evaluate("document.getElementById('check-summary').textContent")
        assert summary == f"{len(corpus)} of {len(corpus)} cases pass"
        for key, scene, options in corpus:
            image = renderer.render(scene, options)
            size = (scene.camera.rows, scene.camera.cols, 4)
            px = np.array(rows[key]["reference"], np.uint8).reshape(size)[..., :3].astype(int)
            page_mask = np.any(px != np.rint(np.asarray(scene.bC) * 255), axis=2)
            both = image.mask & page_mask
            assert (page_mask != image.mask).sum() <= 2 + 0.01 * image.mask.sum(), key
            close = np.abs(px - image.to_uint8()).max(axis=2) <= 2
            assert close[both].mean() >= 0.98, key  # flat's shared edges: as above
    from glshade.glsl import read_shader as _read

    cone = "    return clamp((cos_theta - cos_cone.y) / band, 0.0, 1.0);"
    mutants = {  # each with the light types whose cases it fails
        "point": next(m for m in MISTAKES if m.name == "reflection_sign").glsl(),
        "spot": _read("lighting.glsl").replace(cone, "    return 1.0;"),
    }
    for kind, mutant in mutants.items():
        url = PAGE.as_uri() + "?" + urllib.parse.urlencode({"glsl": mutant})
        with browser(chromium, tmp_path / kind, url) as b:
            drawn(b)
            rows = check_view(b)
        failed = [key for key, r in rows.items() if not r["pass"]]
        assert failed and {check.light_type(key) for key in failed} == {kind}, failed
        assert all(int(rows[key]["cells"][5]) > 0 for key in failed)


SHADOW_CASES = {  # the page's light types with shadows on, each at a map size of the page's
    # and a filter width (shadow_kernel) of glshade's
    "directional": {"light": "directional", **DIRECTION, "map": 1024, "kernel": 1},
    "spot": {"light": "spot", **LIGHT_VALUES["spot"], "outer": 30.0, "map": 512, "kernel": 5},
    "point": {**POSITION, "map": 256, "kernel": 3},
}


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
@pytest.mark.parametrize("kind", list(SHADOW_CASES))
def test_shadows_match_glshades_shadow_maps(renderer, chromium, tmp_path, kind, shading):
    """shadows=map at a map size and a filter width: the page's tiles are
    glshade.shadows.shadow_maps' (its texel matrices, relative to the object), its program
    is glshade's, and its canvas matches glshade's render with shadows="map" as the
    unshadowed one does (a soft edge's pixel may differ by whole filter taps); the floor
    holds a shadow (the image differs from shadows off)."""
    values = {**SHADOW_CASES[kind]}
    size, kernel = values.pop("map"), values.pop("kernel")
    light = values.pop("light", "point")
    dom = page_dom(chromium, tmp_path, shading=shading, shadows="map", map=size, light=light,
                   kernel=kernel, ka=0.25, kd=0.8, ks=0.6, n=30, **values)  # fmt: skip
    assert page_text(dom, "notes") == "" and page_text(dom, "errors") == ""
    scene = build_playground.playground_scene(0.25, 0.8, 0.6, 30, page_light(light, values))
    kwargs = {"shading": shading, "shadows": "map", "shadow_map_size": size,
              "shadow_kernel": kernel}  # fmt: skip
    assert_same_source(dom, scene, **kwargs)
    frame = prepare_frame(scene, make_options(**kwargs))
    assert frame.shadows is not None
    expected = [t.relative(frame.items[0].centre)[1] for t in frame.shadows.tiles]
    tiles = np.array(json.loads(page_text(dom, "tiles")))
    assert tiles.shape == (len(expected), 4, 4)
    np.testing.assert_allclose(tiles, expected, rtol=1e-9, atol=1e-9 * size)
    image = renderer.render(scene, **kwargs)
    unshadowed = renderer.render(scene, shading=shading).to_uint8().astype(int)
    ours = image.to_uint8().astype(int)
    assert np.abs(ours - unshadowed).max() > 40  # a shadow on the floor
    unlit = renderer.render(scene, shading=shading, terms="ambient").to_uint8().astype(int)
    tap = (unshadowed - unlit) / kernel**2  # one filter tap's share of the light's term
    assert_matches(dom_pixels(dom), image, scene.bC, tap)


def test_the_check_view_runs_a_shadow_case(renderer, chromium, tmp_path, monkeypatch):
    """A case of CASES with shadows="map" (as glshade check's shadow cases are) and two
    objects, one posed, runs in the check view, through the page's depth pass and
    shadow.glsl's lookup, with the uniforms glshade's binding gives: its glshade image is
    glshade's shadowed render."""
    from glshade import check

    def sun_on_floor():  # the page's sphere and floor, as two objects, the sphere posed
        scene = build_playground.playground_scene(
            0.25, 0.8, 0.6, 30, glshade.DirectionalLight((0.3, 0.6, -0.75))
        )
        mesh = scene.mesh
        sphere = glshade.Mesh(mesh.vertices, mesh.faces[:-2], mesh.material)
        floor = glshade.Mesh(mesh.vertices, mesh.faces[-2:], glshade.Material())
        pose = np.eye(4)
        pose[:3, 3] = (0.0, 0.0, 0.25)  # lifted off the floor: a gap under it
        objects = [glshade.Object(sphere, pose), glshade.Object(floor)]
        return scene.replace(mesh=None, objects=objects, camera=check._camera((0.5, -4.0, 2.5)))

    assert len(sun_on_floor().items) == 2
    options = {"shadows": "map", "shadow_map_size": 256}
    monkeypatch.setitem(check.CASES, "sun_shadow", (sun_on_floor, options))
    monkeypatch.setitem(check.LIGHT_TYPES, "sun_shadow", "sun")
    page = tmp_path / "playground.html"
    page.write_text(build_playground.build())
    with browser(chromium, tmp_path / "profile", page.as_uri()) as b:
        drawn(b)
        rows = check_view(b)
    for key, scene, opts in check.corpus(["sun_shadow"]):
        assert rows[key]["pass"] and rows[key]["cells"][1] == "sun", rows[key]["cells"]
        image = renderer.render(scene, opts)
        plain = renderer.render(scene, shading=opts.shading).to_uint8().astype(int)
        if opts.shading == "phong":  # per pixel: the floor's shadow (flat lights the floor's
            # two faces at their centroids, Gouraud at its four corners, all in the sun)
            assert np.abs(image.to_uint8().astype(int) - plain).max() > 40
        size = (scene.camera.rows, scene.camera.cols, 4)
        px = np.array(rows[key]["reference"], np.uint8).reshape(size)[..., :3].astype(int)
        close = np.abs(px - image.to_uint8()).max(axis=2) <= 2
        assert close[image.mask].mean() >= 0.97, key


def test_the_shadows_switch_and_the_map_size(chromium, tmp_path):
    """In the page: the switch draws the light's shadow (on the floor) and off restores the
    unshadowed image; the map size control rebuilds the tiles at that size."""
    url = PAGE.as_uri() + "?light=directional"
    with browser(chromium, tmp_path / "profile", url) as b:
        drawn(b)
        plain = b.evaluate("document.getElementById('pixels').textContent")
        assert b.evaluate("document.getElementById('tiles').textContent") == ""
        assert b.evaluate("document.getElementById('mapsize').value") == str(
            glshade.RenderOptions().shadow_map_size
        )
        drawing(b)
        b.evaluate("document.getElementById('shadows').click()")
        assert changed(b) == "0"  # glshade's functions, shadowed as glshade shadows
        tiles = json.loads(b.evaluate("document.getElementById('tiles').textContent"))
        shadowed = b.evaluate("document.getElementById('pixels').textContent")
        drawing(b)
        b.evaluate(
            "(() => { const s = document.getElementById('mapsize'); s.value = '256'; "
            "s.dispatchEvent(new Event('change')); })()"
        )
        assert changed(b) == "0"
        small = json.loads(b.evaluate("document.getElementById('tiles').textContent"))
        ratio = np.array(small)[0][:2] / np.array(tiles)[0][:2]  # texel rows scale with size
        np.testing.assert_allclose(ratio[np.isfinite(ratio)], 256 / 1024, rtol=1e-9)
        assert b.evaluate("document.getElementById('pixels').textContent") != shadowed
        b.evaluate("document.getElementById('shadows').click()")
        b.wait_for(f"document.getElementById('pixels').textContent === {json.dumps(plain)}")
        assert b.evaluate("document.getElementById('tiles').textContent") == ""


def test_the_shadow_filter_control(chromium, tmp_path):
    """In the page: the filter control offers glshade's kernel widths
    (glshade.scene.SHADOW_KERNELS, which RenderOptions.shadow_kernel accepts), starts at
    RenderOptions' default, and a wider kernel redraws the shadow (softer: the image
    changes) with glshade's program for that kernel, its functions still 0 LSB from
    glshade's."""
    url = PAGE.as_uri() + "?light=directional&shadows=map"
    select = "document.getElementById('kernel')"
    with browser(chromium, tmp_path / "profile", url) as b:
        assert drawn(b) == "0"
        offered = b.evaluate(f"[...{select}.options].map(o => o.value)")
        assert offered == [str(k) for k in SHADOW_KERNELS]
        default = glshade.RenderOptions(shadows="map").shadow_kernel
        assert b.evaluate(f"{select}.value") == str(default)
        source = json.loads(b.evaluate("document.getElementById('source').textContent"))
        assert f"#define SHADOW_KERNEL {default}\n" in source[1]
        hard = b.evaluate("document.getElementById('pixels').textContent")
        wide = max(SHADOW_KERNELS)
        drawing(b)
        b.evaluate(
            f"(() => {{ const s = {select}; s.value = '{wide}'; "
            "s.dispatchEvent(new Event('change')); })()"
        )
        assert changed(b) == "0"  # glshade's functions, filtered as glshade filters
        source = json.loads(b.evaluate("document.getElementById('source').textContent"))
        assert f"#define SHADOW_KERNEL {wide}\n" in source[1]
        soft = b.evaluate("document.getElementById('pixels').textContent")
        assert soft != hard
        px = [np.frombuffer(base64.b64decode(t), np.uint8).astype(int) for t in (hard, soft)]
        assert np.abs(px[1] - px[0]).max() > 20  # the shadow's edge, softened
