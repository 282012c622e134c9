"""The seed's labelled figure of eight images, shared by ``glshade demo`` and the guide."""

from __future__ import annotations

from typing import Any

import numpy as np

from .image import Image

__all__ = ["FIGURE_SHADINGS", "FIGURE_TERMS", "figure_grid"]

FIGURE_TERMS = ("ambient", "diffuse", "specular", "all")
FIGURE_SHADINGS = ("gouraud", "phong")


def figure_grid(images: dict[tuple[str, str], Image], cell: int = 320) -> np.ndarray:
    """The seed's figure: rows Gouraud, Phong; columns ambient, diffuse, specular, all.

    Parameters
    ----------
    images : dict
        ``(shading, term) -> Image`` for every shading of ``FIGURE_SHADINGS`` and term
        of ``FIGURE_TERMS``.
    cell : int
        Width and height of a cell in pixels; each image is shrunk to fit, under a label.

    Returns
    -------
    numpy.ndarray
        (2 (cell + 28), 4 cell, 3) uint8, rows top to bottom.
    """
    from PIL import Image as PILImage
    from PIL import ImageDraw, ImageFont

    label_h = 28
    grid = PILImage.new("RGB", (cell * 4, (cell + label_h) * 2), "white")
    draw = ImageDraw.Draw(grid)
    try:
        font: Any = ImageFont.load_default(size=18)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    for i, shading in enumerate(FIGURE_SHADINGS):
        for j, term in enumerate(FIGURE_TERMS):
            img = PILImage.fromarray(images[shading, term].to_uint8())
            img.thumbnail((cell, cell), PILImage.Resampling.LANCZOS)
            x, y = j * cell, i * (cell + label_h)
            grid.paste(img, (x + (cell - img.width) // 2, y + label_h))
            draw.text((x + 8, y + 4), f"{shading} / {term}", fill="black", font=font)
    return np.asarray(grid)
