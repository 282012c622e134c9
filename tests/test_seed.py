"""The seed preset reproduces the independent implementation's eight duck renders."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image as PILImage

REF_THRESHOLD = 0.8  # the background is white; the duck's pixels and JPEG ringing stay apart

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


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
@pytest.mark.parametrize("terms", ["ambient", "diffuse", "specular", "all"])
def test_seed_preset_matches_the_reference_renders(renderer, duck, reference_dir, shading, terms):
    ref = np.asarray(PILImage.open(reference_dir / "seed-duck" / f"{shading}_{terms}.jpg"))
    ref = ref.astype(np.float64) / 255.0
    image = renderer.render(duck, shading=shading, terms=terms, preset="seed")
    assert image.shape == (1200, 1200)
    ours = image.to_uint8().astype(np.float64) / 255.0
    ref_mask = ref.min(axis=2) < REF_THRESHOLD
    duck_pixels = ref_mask & image.mask
    assert duck_pixels.sum() > 190_000
    mad = np.abs(ours - ref)[duck_pixels].mean()
    iou = duck_pixels.sum() / (ref_mask | image.mask).sum()
    assert mad <= 1.2 * MEASURED_MAD[shading, terms], mad
    assert iou >= MEASURED_IOU - 0.0005, iou


def test_seed_preset_differs_from_standard_where_it_should(renderer, duck):
    seed = renderer.render(duck, shading="phong", preset="seed")
    standard = renderer.render(duck, shading="phong")
    # one pixel up and left, and lit at centroids: not the same image
    assert (seed.mask != standard.mask).sum() > 1000
    shifted = standard.mask[1:, 1:]
    assert (seed.mask[:-1, :-1] != shifted).sum() < (seed.mask != standard.mask).sum() / 3
