"""Texture sampling as the GL rasteriser does it (SPEC section 9), in NumPy float64.

Measured on Mesa 22.3's llvmpipe by scripts/measure_filtering.py for the float32 RGBA
textures glshade uploads: texel centres at ((i + 0.5)/width, (j + 0.5)/height), bilinear
weights with no quantisation to a sub-texel grid (they follow the coordinate to float32
precision; 8-bit textures instead round them to 1/256 texel and the result to 1/255),
repeat as the texel index
modulo the size, clamp to the edge texels. No mipmaps: one level, the same filter for
minification and magnification.
"""

from __future__ import annotations

import numpy as np

from ..scene import Texture

WEIGHT_BITS: int | None = None  # sub-texel weight precision: None = float (measured)


def wrap_index(i: np.ndarray, size: int, mode: str) -> np.ndarray:
    """Texel indices (any integers) to [0, size): repeat is modulo, clamp the edge.

    Parameters
    ----------
    i : numpy.ndarray
        Integer texel indices, any shape.
    size : int
        Texels along the axis.
    mode : str
        ``"repeat"``; anything else clamps.

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> wrap_index(np.array([-1, 0, 4]), 4, "repeat"), wrap_index(np.array([-1, 0, 4]), 4, "clamp")
    (array([3, 0, 0]), array([0, 0, 3]))
    """
    return np.mod(i, size) if mode == "repeat" else np.clip(i, 0, size - 1)


def texel_weights(
    coord: np.ndarray, size: int, bits: int | None = WEIGHT_BITS
) -> tuple[np.ndarray, np.ndarray]:
    """For a coordinate in [0, 1] units along an axis of ``size`` texels: the lower texel
    index i0 (unwrapped) and the weight of i0 + 1.

    Parameters
    ----------
    coord : numpy.ndarray
        Texture coordinates along the axis, any shape.
    size : int
        Texels along the axis.
    bits : int, optional
        Round the weight to a grid of 2^-bits texel, as llvmpipe's 8-bit filtering does
        (bits = 8, round to nearest); None: float weights.

    Returns
    -------
    i0 : numpy.ndarray
        int64, unwrapped (``wrap_index`` wraps it).
    w : numpy.ndarray
        float64 in [0, 1).

    Examples
    --------
    >>> texel_weights(np.array([0.5]), 4)
    (array([1]), array([0.5]))
    """
    x = coord * size - 0.5  # texel centres at (i + 0.5) / size
    i0 = np.floor(x)
    w = x - i0
    if bits is not None:
        w = np.rint(w * (1 << bits)) / (1 << bits)
    return i0.astype(np.int64), w


def sample(texture: Texture, uv: np.ndarray, bits: int | None = WEIGHT_BITS) -> np.ndarray:
    """(P, 3) float64 bilinear samples of ``texture`` at uv (P, 2), (0, 0) bottom-left.

    Parameters
    ----------
    texture : Texture
        Its texels and wrap modes (u, v).
    uv : (P, 2) float
        Texture coordinates.
    bits : int, optional
        The weights' sub-texel bits (``texel_weights``).

    Returns
    -------
    numpy.ndarray
        (P, 3) float64.

    Examples
    --------
    >>> black_white = Texture(np.array([[[0, 0, 0], [255, 255, 255]]], np.uint8))
    >>> sample(black_white, np.array([[0.5, 0.5], [0.25, 0.5]]))
    array([[0.5, 0.5, 0.5],
           [0. , 0. , 0. ]])
    """
    rows, cols = texture.size
    texels = texture.image.astype(np.float64)[::-1]  # row 0 = v's bottom, as GL stores it
    i0, wx = texel_weights(uv[:, 0], cols, bits)
    j0, wy = texel_weights(uv[:, 1], rows, bits)
    i = [wrap_index(i0 + k, cols, texture.wrap[0]) for k in (0, 1)]
    j = [wrap_index(j0 + k, rows, texture.wrap[1]) for k in (0, 1)]
    wx, wy = wx[:, None], wy[:, None]
    bottom = texels[j[0], i[0]] * (1.0 - wx) + texels[j[0], i[1]] * wx
    top = texels[j[1], i[0]] * (1.0 - wx) + texels[j[1], i[1]] * wx
    return bottom * (1.0 - wy) + top * wy
