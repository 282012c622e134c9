"""The seed presets: ``seed`` is the seed's own program, exactly (its 16-bit images, both
renderers); ``seed-approx`` reproduces the independent implementation's eight JPEGs."""

from __future__ import annotations

import weakref

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade.gl import seed as seed_gl
from glshade.reference import ambiguous_pixels, render_reference
from glshade.reference.seedscan import mround, seed_scan
from glshade.seed import prepare_seed
from glshade.testing import assert_parity

from .corpus import corpus

REF_THRESHOLD = 0.8  # the background is white; the duck's pixels and JPEG ringing stay apart
SHADINGS = ("gouraud", "phong")
TERMS = ("ambient", "diffuse", "specular", "all")

# Mean absolute difference on [0, 1] over the duck's own pixels (covered in both images),
# measured on llvmpipe; the bound is 1.2 times that. Face normals in place of vertex
# normals roughly double it on every image but "ambient" (measured 0.0060 to 0.0152).
MEASURED_MAD = {
    ("gouraud", "ambient"): 0.00574,
    ("gouraud", "diffuse"): 0.00312,
    ("gouraud", "specular"): 0.00302,
    ("gouraud", "all"): 0.00755,
    ("phong", "ambient"): 0.00574,
    ("phong", "diffuse"): 0.00312,
    ("phong", "specular"): 0.00327,
    ("phong", "all"): 0.00783,
}
MEASURED_IOU = 0.9928  # silhouette IoU, every image

# The program's images (value / 65535 = its float clamped to [0, 1]): measured IoU 1.0 and
# every covered pixel within 7.9e-6 (16-bit quantisation) on all eight, both renderers
EXACT_IOU = 0.9995
EXACT_WITHIN = 0.999  # share of the pixels both cover within 1/255, every channel
# The duck's span ends on a tie (exact crossing on x.5), those whose float64 sum is off
# x.5 and those the program rounds otherwise than the exact rule (measured)
DUCK_TIES = {"tie_ends": 18380, "tie_ends_off_half": 3582, "tie_ends_rounded_otherwise": 1768}


def program_image(reference_dir, shading, terms):
    cv2 = pytest.importorskip("cv2")  # Pillow reads 16-bit RGB PNGs as 8-bit
    path = reference_dir / "seed-duck-exact" / f"{shading}_{terms}.png"
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert raw is not None and raw.dtype == np.uint16 and raw.shape == (1200, 1200, 3)
    return raw[:, :, ::-1].astype(np.float64) / 65535.0  # BGR to RGB


@pytest.fixture(params=["gl", "reference"])
def seed_render(request):
    if request.param == "gl":
        renderer = request.getfixturevalue("renderer")
        return renderer.render
    return render_reference


@pytest.mark.parametrize("shading", SHADINGS)
@pytest.mark.parametrize("terms", TERMS)
def test_seed_preset_is_the_programs_own_image(seed_render, duck, reference_dir, shading, terms):
    ref = program_image(reference_dir, shading, terms)
    image = seed_render(duck, shading=shading, terms=terms, preset="seed")
    ref_mask = np.any(ref != duck.bC, axis=2)  # the program's background is exactly bC
    both = ref_mask & image.mask
    assert both.sum() > 190_000
    iou = both.sum() / (ref_mask | image.mask).sum()
    ours = np.clip(image.color.astype(np.float64), 0.0, 1.0)  # as the PNG holds it
    d = np.abs(ours - ref).max(axis=2)[both]
    assert iou >= EXACT_IOU, iou
    assert (d <= 1 / 255).mean() >= EXACT_WITHIN, (d <= 1 / 255).mean()
    assert d.max() < 2e-5, d.max()  # measured 7.9e-6: the PNG's quantisation


@pytest.mark.parametrize("shading", SHADINGS)
def test_seed_preset_gpu_matches_the_reference(renderer, duck, shading):
    gl = renderer.render(duck, shading=shading, preset="seed")
    cpu = render_reference(duck, shading=shading, preset="seed")
    ambiguous = ambiguous_pixels(duck, preset="seed")
    assert 0 < ambiguous.sum() < 0.05 * cpu.mask.sum()  # measured 6152
    assert cpu.info["seed"] == DUCK_TIES
    off = ~ambiguous
    assert np.array_equal(gl.mask[off], cpu.mask[off])
    assert np.abs(gl.color - cpu.color).max(axis=2)[off].max() <= 1e-4
    assert np.abs(gl.depth - cpu.depth)[off].max() <= 1e-5 * cpu.depth.max()
    if gl.info["seed"]["fp64_ties"]:  # ties summed in double as the program does: all
        assert np.array_equal(gl.mask, cpu.mask)
        assert np.abs(gl.color - cpu.color).max() <= 1e-4


def test_seed_ties_by_the_exact_rule_stay_on_ambiguous_pixels(renderer, duck, monkeypatch):
    """Without doubles in GLSL the GPU rounds every tie up (the exact crossing's MATLAB
    round): it then differs from the program only on ambiguous pixels."""
    monkeypatch.setattr(seed_gl, "has_fp64", lambda ctx: False)
    monkeypatch.setattr(seed_gl, "_STATE", weakref.WeakKeyDictionary())
    gl = renderer.render(duck, shading="phong", preset="seed")
    assert gl.info["seed"]["fp64_ties"] is False
    cpu = render_reference(duck, shading="phong", preset="seed")
    ambiguous = ambiguous_pixels(duck, preset="seed")
    d = np.abs(gl.color - cpu.color).max(axis=2)
    differ = (gl.mask != cpu.mask) | (d > 1e-4)
    assert differ.any()  # the program's float sums do round some ties down
    assert not (differ & ~ambiguous).any()


def test_span_ends_off_ties_are_the_exact_crossings_rounded(duck):
    frame = prepare_seed(duck, glshade.RenderOptions(preset="seed"))
    spans = seed_scan(frame, frame.values[:, :, :0])
    a, b = mround(spans.x1), mround(spans.x2)
    assert np.array_equal(a[~spans.tie1], spans.exact1[~spans.tie1])
    assert np.array_equal(b[~spans.tie2], spans.exact2[~spans.tie2])


def test_matlab_round_is_half_away_from_zero():
    v = np.array([0.5, 1.5, 2.5, -0.5, -1.5, 0.49999999999999994, 2.4999999999999996])
    np.testing.assert_array_equal(mround(v), [1, 2, 3, -1, -2, 0, 2])


SCENES = corpus()


@pytest.mark.parametrize("name", ["icosphere2", "torus", "soup", "near_plane", "demo"])
@pytest.mark.parametrize("shading", SHADINGS)
def test_seed_preset_parity_over_the_corpus(renderer, name, shading):
    """Small non-square scenes, with flat, sliver and off-image triangles."""
    scene = SCENES[name]
    for terms in TERMS:
        c = assert_parity(scene, renderer=renderer, shading=shading, terms=terms, preset="seed")
        assert c.covered > 100


def degenerate_scene() -> glshade.Scene:
    """Triangles the program's special cases draw: flat top, flat bottom, one scanline,
    one pixel, coincident corners, a sliver, in a 24 x 32 image."""
    camera = glshade.Camera.from_intrinsics(
        40.0, 40.0, 16.0, 12.0, 24, 32, C=(0, 0, 0), K=(0, 0, 1), u=(0, 1, 0)
    )
    right, up, forward = camera.rotation
    tris = [
        [(2, 2), (9, 2), (5, 8)],  # one edge along a scanline (column) each way
        [(12, 8), (12, 2), (16, 5)],
        [(18, 3), (18, 9), (18, 6)],  # all on one column
        [(22, 4), (22, 4), (22, 4)],  # one pixel
        [(3, 14), (3, 14), (10, 20)],  # coincident corners
        [(14, 12), (30, 13), (15, 13)],  # a sliver
        [(20, 15), (29, 22), (24, 23)],
    ]
    v = []
    for t in tris:
        for col, row in t:  # at (col, row) + 0.25 in pixels: floor is unambiguous
            x, y = (col + 0.25 - 16.0) / 40.0, -(row + 0.25 - 12.0) / 40.0
            v.append(10.0 * (x * right + y * up + forward))
    v = np.array(v)
    f = np.arange(len(v)).reshape(-1, 3)
    c = np.linspace(0.2, 0.9, len(v))[:, None] * np.ones(3)
    mesh = glshade.Mesh(v, f, glshade.Material(0.5 * c, 0.7 * c, 0.9 * c, 3.0))
    return glshade.Scene(
        mesh=mesh, camera=camera, lights=[glshade.PointLight([5.0, 5.0, -20.0])], Ia=(0.5,) * 3
    )


@pytest.mark.parametrize("shading", SHADINGS)
def test_seed_preset_special_cases_agree(renderer, shading):
    scene = degenerate_scene()
    gl = renderer.render(scene, shading=shading, preset="seed")
    cpu = render_reference(scene, shading=shading, preset="seed")
    assert np.array_equal(gl.mask, cpu.mask)
    assert cpu.mask.sum() > 60
    assert cpu.mask[4 - 1, 22 - 1]  # the one-pixel triangle: X(x, y), 1-based
    assert np.abs(gl.color - cpu.color).max() <= 1e-4


def test_seed_preset_to_uint8_and_into_out(renderer, duck):
    small = duck.replace(camera=duck.camera.with_resolution(300, 300))
    image = renderer.render(small, preset="seed")
    pixels = renderer.render_uint8(small, preset="seed")
    assert np.array_equal(pixels, image.to_uint8())
    assert renderer.render_uint8(small, preset="seed", out=pixels) is not None
    gouraud = renderer.render(small, shading="gouraud", preset="seed")
    again = renderer.render(small, preset="seed", out=gouraud)
    assert again is gouraud and np.array_equal(again.color, image.color)
    assert np.array_equal(again.mask, image.mask)
    standard = renderer.render(small, out=again)  # and back to the standard pipeline
    assert np.array_equal(standard.color, renderer.render(small).color)


def test_seed_preset_refuses_what_the_program_lacks(duck, renderer):
    sun = duck.replace(lights=[glshade.DirectionalLight([0, 0, -1])])
    for render in (renderer.render, render_reference):
        with pytest.raises(ValueError, match="^lights: preset 'seed'"):
            render(sun, preset="seed")
    with pytest.raises(ValueError, match="^samples: preset 'seed'"):
        renderer.render(duck, preset="seed", samples=4)
    approx = renderer.render(
        sun.replace(camera=sun.camera.with_resolution(40, 40)), preset="seed-approx"
    )
    assert approx.mask.any()


@pytest.mark.parametrize("shading", SHADINGS)
@pytest.mark.parametrize("terms", TERMS)
def test_seed_approx_preset_matches_the_reference_renders(
    renderer, duck, reference_dir, shading, terms
):
    ref = np.asarray(PILImage.open(reference_dir / "seed-duck" / f"{shading}_{terms}.jpg"))
    ref = ref.astype(np.float64) / 255.0
    image = renderer.render(duck, shading=shading, terms=terms, preset="seed-approx")
    assert image.shape == (1200, 1200)
    ours = image.to_uint8().astype(np.float64) / 255.0
    ref_mask = ref.min(axis=2) < REF_THRESHOLD
    duck_pixels = ref_mask & image.mask
    assert duck_pixels.sum() > 190_000
    mad = np.abs(ours - ref)[duck_pixels].mean()
    iou = duck_pixels.sum() / (ref_mask | image.mask).sum()
    assert mad <= 1.2 * MEASURED_MAD[shading, terms], mad
    assert iou >= MEASURED_IOU - 0.0005, iou


def test_seed_approx_preset_differs_from_standard_where_it_should(renderer, duck):
    seed = renderer.render(duck, shading="phong", preset="seed-approx")
    standard = renderer.render(duck, shading="phong")
    # one pixel up and left, and lit at centroids: not the same image
    assert (seed.mask != standard.mask).sum() > 1000
    shifted = standard.mask[1:, 1:]
    assert (seed.mask[:-1, :-1] != shifted).sum() < (seed.mask != standard.mask).sum() / 3
