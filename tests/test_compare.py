"""glshade.compare on constructed pairs whose answers are known: each figure of the
Comparison against its definition (computed here, by hand, on the same arrays), SSIM
against scikit-image called directly."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from skimage.metrics import structural_similarity

import glshade
from glshade.compare import heatmap

M, N = 24, 32


def image(color, mask=None, depth=None) -> glshade.Image:
    color = np.asarray(color, dtype=np.float32)
    mask = np.ones(color.shape[:2], bool) if mask is None else mask
    depth = np.where(mask, 2.0, 0.0).astype(np.float32) if depth is None else depth
    return glshade.Image(color=color, mask=mask, depth=depth.astype(np.float32))


def base_pair():
    """Colours on a 1/256 grid (exact in float32), b = a + a known difference."""
    rng = np.random.default_rng(7)
    a = rng.integers(0, 200, (M, N, 3)) / 256.0
    delta = np.zeros((M, N, 3))
    delta[3, 4, 1] = 40 / 256.0  # the largest difference, in green
    delta[10, 20, 0] = -8 / 256.0
    delta[5:9, 5:9, 2] = 2 / 256.0
    return a, a + delta, delta


def test_colour_figures_are_their_definitions():
    a, b, delta = base_pair()
    c = glshade.compare(image(a), image(b), tol=4 / 256.0)
    d = np.abs(delta)
    assert c.covered == M * N and c.coverage_mismatch == 0
    assert c.max_abs == 40 / 256.0  # the largest difference, not a mean of them
    assert c.mean_abs == pytest.approx(d.mean(), rel=1e-12)
    assert c.rmse == pytest.approx(np.sqrt((d**2).mean()), rel=1e-12)
    assert c.mean_abs < c.rmse < c.max_abs
    assert c.outliers == 2  # the two pixels differing by more than 4/256
    assert glshade.compare(image(a), image(b), tol=8 / 256.0).outliers == 1  # above, not at
    ua = np.rint(np.clip(a, 0, 1) * 255).astype(int)
    ub = np.rint(np.clip(b, 0, 1) * 255).astype(int)
    assert c.max_lsb == np.abs(ua - ub).max() == 40
    mse = ((ua - ub) ** 2).mean()
    assert c.psnr == pytest.approx(10 * np.log10(255.0**2 / mse), rel=1e-9)
    assert c.depth_max_rel == 0.0


def test_figures_cover_only_pixels_both_renders_cover():
    a, b, _ = base_pair()
    mask_a = np.ones((M, N), bool)
    mask_b = mask_a.copy()
    mask_b[3, 4] = False  # the largest difference is outside b's coverage
    mask_b[0, :5] = False
    mask_a[M - 1, :3] = False
    c = glshade.compare(image(a, mask_a), image(b, mask_b))
    both = mask_a & mask_b
    d = np.abs(b - a)[both]
    assert c.covered == M * N  # covered by either: no pixel is left out by both
    assert c.coverage_mismatch == 6 + 3
    assert c.coverage_mismatch_share == pytest.approx(9 / (M * N))
    assert "9 (1.1719% of covered)" in c.table()
    assert c.max_abs == 8 / 256.0
    assert c.mean_abs == pytest.approx(d.mean(), rel=1e-12)


def test_depth_difference_is_relative_to_the_second_image():
    a, _, _ = base_pair()
    depth_a = np.full((M, N), 4.0)
    depth_b = depth_a.copy()
    depth_b[2, 2] = 5.0  # |4 - 5| / 5
    depth_a[7, 7] = 4.1  # |4.1 - 4| / 4, smaller
    c = glshade.compare(image(a, depth=depth_a), image(a, depth=depth_b))
    assert c.depth_max_rel == pytest.approx(0.2, rel=1e-6)
    assert c.max_abs == 0.0 and c.psnr == float("inf") and c.ssim == 1.0
    near_a, near_b = np.full((M, N), 0.25), np.full((M, N), 0.25)
    near_b[1, 1] = 0.5  # depths below 1: still relative to b's depth
    c = glshade.compare(image(a, depth=near_a), image(a, depth=near_b))
    assert c.depth_max_rel == pytest.approx(0.5, rel=1e-6)


def test_ssim_is_over_all_three_channels():
    """SSIM as scikit-image computes it on the 8-bit images, channel by channel; a pair that
    differs in green and blue only is not a perfect match."""
    rng = np.random.default_rng(3)
    a = rng.integers(0, 256, (M, N, 3)) / 255.0
    b = a.copy()
    b[..., 1] = rng.integers(0, 256, (M, N)) / 255.0  # green replaced by noise
    b[..., 2] = a[..., 2] * 0.5
    c = glshade.compare(image(a), image(b))
    ua, ub = image(a).to_uint8(), image(b).to_uint8()
    want = structural_similarity(ua, ub, channel_axis=2, data_range=255)
    per_channel = [structural_similarity(ua[..., k], ub[..., k], data_range=255) for k in range(3)]
    assert c.ssim == pytest.approx(want, rel=1e-12)
    assert c.ssim == pytest.approx(np.mean(per_channel), rel=1e-12)
    assert per_channel[0] == 1.0 and c.ssim < 0.7


def test_small_images_and_mismatched_shapes():
    a = image(np.zeros((4, 5, 3)))
    c = glshade.compare(a, a)
    assert np.isnan(c.ssim) and c.psnr == float("inf") and c.covered == 20
    seven = image(np.full((7, 9, 3), 0.5))  # the smallest SSIM window fits
    assert glshade.compare(seven, seven).ssim == 1.0
    assert np.isnan(glshade.compare(image(np.zeros((6, 9, 3))), image(np.zeros((6, 9, 3)))).ssim)
    with pytest.raises(ValueError, match="b: shape"):
        glshade.compare(a, image(np.zeros((5, 4, 3))))
    empty = image(np.zeros((8, 8, 3)), mask=np.zeros((8, 8), bool))
    c = glshade.compare(empty, empty)
    assert (c.covered, c.max_abs, c.mean_abs, c.rmse, c.max_lsb, c.outliers) == (0, 0, 0, 0, 0, 0)
    assert c.coverage_mismatch_share == 0.0 and c.depth_max_rel == 0.0


def test_psnr_when_every_pixel_differs_and_the_default_tolerance():
    a = np.full((M, N, 3), 100 / 255.0)
    c = glshade.compare(image(a), image(a + 1 / 255.0))  # 1 LSB everywhere: MSE 1
    assert c.psnr == pytest.approx(20 * np.log10(255.0), rel=1e-9)
    assert c.tol == 1e-4 and c.outliers == M * N  # 1/255 > 1e-4 at every pixel
    c = glshade.compare(image(a), image(a + 5e-5))
    assert c.outliers == 0 and c.psnr == float("inf")


def test_the_table_shows_every_figure():
    a, b, _ = base_pair()
    c = glshade.compare(image(a), image(b))
    rows = [
        ("pixels covered (either)", "768"),
        ("coverage mismatches", "0 (0.0000% of covered)"),
        ("max |difference|", "0.156"),
        ("mean |difference|", f"{c.mean_abs:.3g}"),
        ("RMSE", f"{c.rmse:.3g}"),
        ("pixels above 0.0001", "18"),
        ("8-bit max difference", "40 LSB"),
        ("depth max relative diff.", "0"),
        ("PSNR (8-bit range)", f"{c.psnr:.2f} dB"),
        ("SSIM", f"{c.ssim:.6f}"),
    ]
    assert c.table() == "\n".join(f"{k:<24}  {v}" for k, v in rows)  # 24: the longest label


def test_heatmap_scales_the_largest_difference_and_marks_coverage():
    a, b, _ = base_pair()
    mask_b = np.ones((M, N), bool)
    mask_b[0, 0] = False
    b[0, 0] = a[0, 0] + 0.5  # a difference where only one covers: not part of the scale
    h = heatmap(image(a), image(b, mask_b))
    assert h.dtype == np.uint8 and h.shape == (M, N, 3)
    assert tuple(h[3, 4]) == (255, 255, 0)  # the largest difference: yellow
    assert tuple(h[0, 0]) == (0, 255, 255)  # a coverage mismatch: cyan
    assert tuple(h[1, 1]) == (0, 0, 0)  # no difference: black
    assert tuple(h[10, 20]) == (102, 0, 0)  # 8/40 of the top: 2 * 0.2 red
    half = heatmap(image(a), image(b), scale=80 / 256.0)
    assert tuple(half[3, 4]) == (255, 0, 0)  # half the scale: full red, no green


def test_without_scikit_image_ssim_is_reported_unavailable(monkeypatch):
    """The base install has no scikit-image (the compare extra): every other figure, PSNR
    included, is still computed, and the report names the extra."""
    for name in ("skimage", "skimage.metrics"):
        monkeypatch.setitem(sys.modules, name, None)  # import raises ImportError
    a, b = image(np.full((16, 16, 3), 0.25)), image(np.full((16, 16, 3), 0.25 + 2 / 255))
    c = glshade.compare(a, b)
    assert c.ssim is None and c.max_lsb == 2
    assert c.psnr == pytest.approx(10 * np.log10(255.0**2 / 4.0), rel=1e-12)
    assert "SSIM" in c.table() and "pip install 'glshade[compare]'" in c.table()
