"""Image in other people's code: the NumPy array protocol, a notebook's PNG, and the float
and 8-bit forms that scikit-image and Pillow expect."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade.image import Image


def synthetic(rows=5, cols=7) -> Image:
    rng = np.random.default_rng(3)
    color = rng.uniform(-0.2, 1.2, (rows, cols, 3)).astype(np.float32)  # unclamped
    return Image(color, np.ones((rows, cols), bool), np.ones((rows, cols), np.float32))


def test_asarray_is_the_colour_as_float32():
    image = synthetic()
    a = np.asarray(image)
    assert a.shape == (5, 7, 3) and a.dtype == np.float32
    assert np.array_equal(a, image.color)
    assert np.asarray(image, dtype=np.float64).dtype == np.float64
    copied = np.array(image, copy=True)
    assert not np.shares_memory(copied, image.color)
    assert np.shares_memory(np.asarray(image), image.color)  # no copy unless asked
    with pytest.raises(ValueError, match="copy"):
        np.array(image, dtype=np.uint8, copy=False)


def test_repr_png_decodes_to_the_8_bit_image():
    image = synthetic()
    decoded = np.asarray(PILImage.open(io.BytesIO(image._repr_png_())))
    assert decoded.dtype == np.uint8 and np.array_equal(decoded, image.to_uint8())


def test_to_float_is_clamped_and_matches_pillow():
    image = synthetic(32, 48)
    assert image.color.max() > 1.0 and image.color.min() < 0.0
    f = image.to_float()
    assert f.dtype == np.float32 and f.min() >= 0.0 and f.max() <= 1.0
    pil = PILImage.fromarray(image.to_uint8())
    assert pil.mode == "RGB" and pil.size == (48, 32)  # Pillow: (width, height)


def test_to_float_matches_scikit_image():
    skimage = pytest.importorskip("skimage", reason="scikit-image is the compare extra")
    image = synthetic(32, 48)
    assert np.array_equal(skimage.img_as_ubyte(image.to_float()), image.to_uint8())  # rounding
    with pytest.raises(ValueError):
        skimage.img_as_ubyte(image.color)  # why to_float exists: colour is unclamped


def test_a_render_obeys_the_protocol(renderer):
    image = renderer.render(glshade.demo_scene(24, 40))
    assert np.asarray(image).shape == (24, 40, 3)
    decoded = np.asarray(PILImage.open(io.BytesIO(image._repr_png_())))
    assert np.array_equal(decoded, image.to_uint8())
