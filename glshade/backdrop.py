"""Image backgrounds: a PNG or JPEG behind a scene's objects, exact at every pixel.

The renderer clears to one colour, the scene's ``bC``. To put an image behind the
objects, ``over`` renders the scene and takes each pixel's background share from the
frame itself:

- one sample: a pixel is the object's colour where it is covered (the pixel centre,
  as ``Image.mask``), the image's elsewhere;
- MSAA: the frame is rendered over black and over white; their difference is each
  pixel's uncovered share ``1 - a`` (the resolve averages the samples, so over black it
  is ``a C`` and over white ``a C + (1 - a)``), and the image is added in that share:
  ``a C + (1 - a) B``, the edges blended with the image as a camera would see them.

Images are read with the PNG and JPEG decoders only (``glshade.limits.open_image``),
their size checked against the limits first, and scaled to cover the frame (the middle
kept, the sides that overflow cropped).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .limits import DEFAULT_LIMITS, Limits, check_image_file, open_image
from .scene import Scene

__all__ = ["load_background", "over"]


def load_background(
    path: str | os.PathLike[str], rows: int, cols: int, limits: Limits = DEFAULT_LIMITS
) -> np.ndarray:
    """A PNG or JPEG image as a frame's background: scaled (bilinear) to cover ``rows``
    x ``cols``, centred, cropped, as float32 RGB in [0, 1] (its bytes / 255, so a pixel
    of the image is that byte again in the 8-bit frame).

    Parameters
    ----------
    path : path
        A PNG or JPEG file.
    rows, cols : int
        The frame's size.
    limits : Limits
        Its file size and pixel count are checked against these before it is decoded.

    Returns
    -------
    (rows, cols, 3) float32

    Raises
    ------
    ValueError
        Not a PNG or JPEG file, or past the limits (naming the file).
    """
    from PIL import Image as PILImage

    width, height = check_image_file(path, limits)
    with open_image(path) as image:
        rgb = image.convert("RGB")
    scale = max(cols / width, rows / height)
    size = (max(cols, round(width * scale)), max(rows, round(height * scale)))
    if size != (width, height):
        rgb = rgb.resize(size, PILImage.Resampling.BILINEAR)
    left, top = (size[0] - cols) // 2, (size[1] - rows) // 2
    pixels = np.asarray(rgb.crop((left, top, left + cols, top + rows)), dtype=np.float32)
    return pixels / np.float32(255.0)


def over(
    renderer: Any, scene: Scene, background: np.ndarray, centres: Any = None, **options: Any
) -> np.ndarray:
    """The scene's colour over an image background (the module's docstring says how).

    Parameters
    ----------
    renderer : Renderer
        Anything with ``render(scene, **options)`` returning an Image.
    scene : Scene
    background : (M, N, 3) float
        The image, at the scene camera's size (``load_background``).
    centres : Image, optional
        A one-sample render of ``scene`` with these options already made (its colour
        and mask are used instead of rendering again); ignored under MSAA.
    **options
        RenderOptions fields (``samples`` among them).

    Returns
    -------
    (M, N, 3) float32
        Linear colour, unclamped where the objects are.

    Raises
    ------
    ValueError
        A background of another size than the camera's.
    """
    rows, cols = scene.camera.rows, scene.camera.cols
    if background.shape != (rows, cols, 3):
        raise ValueError(f"background: expected ({rows}, {cols}, 3), got {background.shape}")
    if options.get("samples", 1) == 1:
        image = centres if centres is not None else renderer.render(scene, **options)
        return np.where(image.mask[..., None], image.color, background.astype(np.float32))
    black = renderer.render(scene.replace(bC=(0.0, 0.0, 0.0)), **options).color
    white = renderer.render(scene.replace(bC=(1.0, 1.0, 1.0)), **options).color
    uncovered = np.clip((white - black).mean(axis=2, keepdims=True), 0.0, 1.0)
    return (black + uncovered * background).astype(np.float32)
