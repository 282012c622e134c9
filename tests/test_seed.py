"""The seed preset reproduces the independent implementation's eight duck renders."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image as PILImage

REF_THRESHOLD = 0.8  # the background is white; the duck's pixels and JPEG ringing stay apart


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
@pytest.mark.parametrize("terms", ["ambient", "diffuse", "specular", "all"])
def test_seed_preset_matches_the_reference_renders(renderer, duck, shared, shading, terms):
    ref = np.asarray(PILImage.open(shared / "reference" / "seed-duck" / f"{shading}_{terms}.jpg"))
    ref = ref.astype(np.float64) / 255.0
    image = renderer.render(duck, shading=shading, terms=terms, preset="seed")
    assert image.shape == (1200, 1200)
    ours = image.to_uint8().astype(np.float64) / 255.0
    mad = np.abs(ours - ref).mean()
    ref_mask = ref.min(axis=2) < REF_THRESHOLD
    iou = (ref_mask & image.mask).sum() / (ref_mask | image.mask).sum()
    assert mad <= 0.01, mad
    assert iou >= 0.99, iou


def test_seed_preset_differs_from_standard_where_it_should(renderer, duck):
    seed = renderer.render(duck, shading="phong", preset="seed")
    standard = renderer.render(duck, shading="phong")
    # one pixel up and left, and lit at centroids: not the same image
    assert (seed.mask != standard.mask).sum() > 1000
    shifted = standard.mask[1:, 1:]
    assert (seed.mask[:-1, :-1] != shifted).sum() < (seed.mask != standard.mask).sum() / 3
