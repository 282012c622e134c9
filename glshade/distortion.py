"""Lens distortion for both renderers (SPEC section 16), in float64 NumPy.

A camera with OpenCV's distortion coefficients is rendered as a pinhole camera with the
same focal lengths over a larger image (a margin that holds every pixel the distorted
view sees), then remapped per output pixel centre: the centre's undistorted point
(``glshade.camera.undistort``, the iterative inverse ``cv2.undistortPoints`` uses) gives
the place in that render to read. Coverage, depth, object index and normals take the
nearest pixel there, never a blend; colour is bilinear between the four nearest pixel
centres. The map is computed once per camera, here, for the GL renderer and the CPU
reference alike, so the two stay in parity.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .camera import Camera, undistort
from .image import Image
from .scene import Scene

MAX_GROWTH = 4.0  # the undistorted render may be at most this many times wider or higher


@dataclass(frozen=True, eq=False)
class DistortionMap:
    """Where each pixel of a distorted camera's image reads the undistorted render.

    Attributes
    ----------
    camera : Camera
        The undistorted pinhole camera rendered: the distorted one's pose and focal
        lengths, its principal point moved by the margin, no ``dist``.
    col, row : (M, N) float64
        The output pixel centre's undistorted position in that render, in OpenCV's pixel
        convention (the first pixel's centre at 0).
    valid : (M, N) bool
        Where the inverse converged (``undistort``); elsewhere the output is background.
    """

    camera: Camera
    col: np.ndarray
    row: np.ndarray
    valid: np.ndarray


_MAPS: weakref.WeakKeyDictionary[Camera, DistortionMap] = weakref.WeakKeyDictionary()


def distortion_map(camera: Camera) -> DistortionMap:
    """The remap of a distorted camera (SPEC section 16), computed once per camera.

    Parameters
    ----------
    camera : Camera
        With ``dist``.

    Returns
    -------
    DistortionMap

    Raises
    ------
    ValueError
        Naming ``dist``: the camera has none, no pixel centre has an undistorted point,
        or the undistorted view would need an image more than MAX_GROWTH times the
        output's width or height.

    Examples
    --------
    >>> K = np.array([[100.0, 0, 31.5], [0, 100.0, 23.5], [0, 0, 1]])
    >>> cam = Camera.from_opencv(K, np.eye(3), (0, 0, 4), 48, 64, dist=(-0.2, 0, 0, 0, 0))
    >>> m = distortion_map(cam)
    >>> (m.camera.rows, m.camera.cols), bool(m.valid.all())
    ((50, 68), True)
    """
    if camera.dist is None:
        raise ValueError("dist: the camera has no lens distortion")
    cached = _MAPS.get(camera)
    if cached is not None:
        return cached
    rows, cols = camera.rows, camera.cols
    cx, cy = camera.cx - 0.5, camera.cy - 0.5  # OpenCV's principal point (SPEC section 11)
    v, u = np.mgrid[0:rows, 0:cols].astype(np.float64)  # output centres, OpenCV's pixels
    x, y, valid = undistort((u - cx) / camera.fx, (v - cy) / camera.fy, camera.dist)
    if not valid.any():
        raise ValueError(f"dist: no pixel centre has an undistorted point for {camera.dist}")
    col, row = camera.fx * x + cx, camera.fy * y + cy
    # the render's first and last pixel: every valid centre's four bilinear neighbours
    c0, c1 = math.floor(col[valid].min()), math.ceil(col[valid].max())
    r0, r1 = math.floor(row[valid].min()), math.ceil(row[valid].max())
    width, height = max(c1 - c0, 1) + 1, max(r1 - r0, 1) + 1  # two a side, for bilinear
    if width > MAX_GROWTH * cols or height > MAX_GROWTH * rows:
        raise ValueError(
            f"dist: the undistorted view needs {height} x {width} pixels, more than "
            f"{MAX_GROWTH:g} times the image's {rows} x {cols}; the distortion is too strong "
            "at the image's corners"
        )
    render = replace(
        camera, cx=camera.cx - c0, cy=camera.cy - r0, rows=height, cols=width, dist=None
    )
    out = DistortionMap(
        render,
        np.where(valid, col - c0, 0.0),
        np.where(valid, row - r0, 0.0),
        valid,
    )
    _MAPS[camera] = out
    return out


def sample_nearest(a: np.ndarray, dmap: DistortionMap, fill: Any) -> np.ndarray:
    """(M, N, ...) the values of the undistorted render's (H, W, ...) array ``a`` at the
    pixel whose centre is nearest each output pixel's point (ties to the right and below),
    ``fill`` where the inverse did not converge.

    Parameters
    ----------
    a : (H, W, ...) array
        Of the size of ``dmap.camera``.
    dmap : DistortionMap
    fill : scalar
        The background's value.

    Returns
    -------
    numpy.ndarray
        (M, N, ...), ``a``'s dtype.
    """
    h, w = dmap.camera.rows, dmap.camera.cols
    col = np.clip(np.floor(dmap.col + 0.5).astype(np.int64), 0, w - 1)
    row = np.clip(np.floor(dmap.row + 0.5).astype(np.int64), 0, h - 1)
    out = np.asarray(a)[row, col]
    out[~dmap.valid] = fill
    return out


def remap(image: Image, dmap: DistortionMap, background: np.ndarray) -> Image:
    """The distorted image from the undistorted render (SPEC section 16).

    Parameters
    ----------
    image : Image
        The render of ``dmap.camera``.
    dmap : DistortionMap
    background : (3,) float
        The scene's background colour, for pixels whose inverse did not converge.

    Returns
    -------
    Image
        The distorted camera's size: colour bilinear; mask, depth, object_id and normals
        from the nearest pixel; ``info`` as the render's, with ``"distortion"`` added
        (the render's size and the count of pixels without an undistorted point).
    """
    h, w = dmap.camera.rows, dmap.camera.cols
    valid = dmap.valid
    c0 = np.clip(np.floor(dmap.col).astype(np.int64), 0, w - 2)
    r0 = np.clip(np.floor(dmap.row).astype(np.int64), 0, h - 2)
    fc = (dmap.col - c0)[..., None]
    fr = (dmap.row - r0)[..., None]
    src = image.color.astype(np.float64)
    top = src[r0, c0] * (1.0 - fc) + src[r0, c0 + 1] * fc
    bottom = src[r0 + 1, c0] * (1.0 - fc) + src[r0 + 1, c0 + 1] * fc
    color = (top * (1.0 - fr) + bottom * fr).astype(np.float32)
    color[~valid] = np.asarray(background, dtype=np.float32)
    info = dict(image.info)
    info["distortion"] = {"render_size": (h, w), "unconverged": int((~valid).sum())}
    return Image(
        color=color,
        mask=sample_nearest(image.mask, dmap, False),
        depth=sample_nearest(image.depth, dmap, 0.0),
        info=info,
        object_id=None if image.object_id is None else sample_nearest(image.object_id, dmap, -1),
        normals=None if image.normals is None else sample_nearest(image.normals, dmap, 0.0),
    )


def render_distorted(render: Callable[..., Image], scene: Scene, **kwargs: Any) -> Image:
    """Render a scene whose camera has ``dist`` through a renderer's ``render``: the
    undistorted camera at its margin, then ``remap`` (SPEC section 16).

    Parameters
    ----------
    render : callable
        A back end's ``render(scene, **kwargs)``.
    scene : Scene
        Its camera has ``dist``.
    **kwargs
        Passed to ``render``.

    Returns
    -------
    Image
    """
    dmap = distortion_map(scene.camera)
    return remap(render(scene.replace(camera=dmap.camera), **kwargs), dmap, scene.bC)
