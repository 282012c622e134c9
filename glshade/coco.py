"""Instance annotations in the COCO format (cocodataset.org, "Data format": object
detection), for detection and segmentation training.

Each frame's objects become annotations of its image: ``segmentation`` the object's
visible pixels (of the pixel centres: ``Image.object_id == k``) as compressed RLE,
``bbox`` ``[x, y, width, height]`` of those pixels, ``area`` their count, ``iscrowd``
0 (RLE masks of single instances; pycocotools reads them so), ``category_id`` the
object's obj_id. The RLE is written here exactly as the COCO API's ``maskUtils.encode``
writes it (runs over the mask in column-major order, first a run of 0s, each count
coded in the API's 6-bit characters), so no COCO package is needed to write a dataset;
the tests decode it with pycocotools.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .image import id_windows, mask_box, write_text

__all__ = ["rle", "window_rle", "frame_annotations", "dataset"]


def rle(mask: np.ndarray) -> dict[str, Any]:
    """A binary mask as COCO's compressed RLE.

    Parameters
    ----------
    mask : (M, N) bool

    Returns
    -------
    dict
        ``{"size": [M, N], "counts": str}``.

    Examples
    --------
    >>> rle(np.array([[0, 1], [1, 1]], bool))  # column-major: one 0, then three 1s
    {'size': [2, 2], 'counts': '13'}
    """
    m = np.asarray(mask, bool)
    x, y, w, h = mask_box(m)
    window = m[y : y + h, x : x + w] if w > 0 else m[:0, :0]
    return window_rle(window, (x, y), m.shape)


def window_rle(window: np.ndarray, at: tuple[int, int], shape: tuple[int, ...]) -> dict[str, Any]:
    """COCO's compressed RLE of an (M, N) mask that is False outside a window, from the
    window alone (``rle`` of the whole mask, without making it).

    Parameters
    ----------
    window : (h, w) bool
        The mask inside the window; (0, 0) for an empty mask.
    at : (int, int)
        The window's first column and row in the mask (x, y).
    shape : (int, int)
        The mask's (M, N).

    Returns
    -------
    dict
        ``{"size": [M, N], "counts": str}``.

    Examples
    --------
    >>> window_rle(np.array([[1, 1]], bool), (1, 1), (2, 3))  # runs 3 0s, 1, 1 0, 1
    {'size': [2, 3], 'counts': '3110'}
    """
    rows, cols = int(shape[0]), int(shape[1])
    counts = _window_counts(np.asarray(window, bool), int(at[0]), int(at[1]), rows, cols)
    return {"size": [rows, cols], "counts": _encode(counts)}


def _window_counts(window: np.ndarray, x: int, y: int, rows: int, cols: int) -> np.ndarray:
    """The run lengths of the whole mask in column-major order, first a run of 0s
    (pycocotools'), from the window at (x, y): the window's columns in order, each
    between one 0 standing for the rows above it and one for those below (where there
    are any), after one 0 standing for the columns left of it and before one for those
    right of it; a run is the sum of the weights (pixels stood for) of its elements."""
    h, w = window.shape
    if h == 0 or w == 0:
        return np.array([rows * cols], dtype=np.int64)
    above, below = y, rows - y - h
    pad = np.zeros((h + (above > 0) + (below > 0), w), dtype=bool)
    pad[int(above > 0) : int(above > 0) + h] = window
    weights = np.ones(len(pad), dtype=np.int64)
    if above:
        weights[0] = above
    if below:
        weights[-1] = below
    values = np.concatenate([[False], pad.ravel(order="F"), [False]])
    weight = np.concatenate([[x * rows], np.tile(weights, w), [(cols - x - w) * rows]])
    edges = np.flatnonzero(values[1:] != values[:-1]) + 1
    ends = np.cumsum(weight)[np.concatenate([edges, [len(values)]]) - 1]
    counts = np.diff(ends, prepend=0)
    if counts[-1] == 0:  # the last column reaches the mask's end: no 0s after it
        counts = counts[:-1]
    return counts


def _encode(counts: np.ndarray) -> str:
    """COCO's string of run lengths (pycocotools' rleToString), all runs at once: each
    run from the third on as its difference from the run two before, in groups of 5
    bits, low first, each a character 48 + the group (+ 32 where another group
    follows); a value ends once the rest is its sign extension (0, or -1 with the
    group's sign bit 0x10 set)."""
    x = np.asarray(counts, dtype=np.int64).copy()
    x[3:] -= counts[1:-2]
    chars = np.zeros((len(x), 13), dtype=np.uint8)  # 13 groups hold any int64
    length = np.zeros(len(x), dtype=np.int64)
    going = np.ones(len(x), dtype=bool)
    for group in range(chars.shape[1]):
        if not going.any():
            break
        c = x & 0x1F
        x >>= 5
        more = np.where(c & 0x10, x != -1, x != 0)
        chars[going, group] = (c + 48 + 0x20 * more)[going]
        length += going
        going &= more
    used = np.arange(chars.shape[1]) < length[:, None]
    return chars[used].tobytes().decode("ascii")


def frame_annotations(object_id: np.ndarray, obj_ids: Sequence[int]) -> list[dict[str, Any]]:
    """The annotations of one frame's visible objects (an object it does not show has
    none), without their ``id`` and ``image_id`` (``dataset`` numbers them).

    Parameters
    ----------
    object_id : (M, N) int
        The frame's object ids (``Image.object_id``: the index into the scene's
        objects, -1 on the background), of the pixel centres.
    obj_ids : sequence of int
        Per scene object: its category (BOP obj_id).

    Returns
    -------
    list of dict
        ``category_id``, ``segmentation`` (RLE), ``area``, ``bbox``, ``iscrowd`` 0 and
        ``object`` (the index into the scene's objects), in object order.
    """
    out = []
    windows = id_windows(object_id, len(obj_ids))
    for k, (category, (box, window)) in enumerate(zip(obj_ids, windows, strict=True)):
        area = int(np.count_nonzero(window))
        if area:
            out.append(
                {
                    "object": k,
                    "category_id": int(category),
                    "segmentation": window_rle(window, (box[0], box[1]), object_id.shape),
                    "area": area,
                    "bbox": box,
                    "iscrowd": 0,
                }
            )
    return out


def dataset(images: dict[int, dict[str, Any]], categories: dict[int, str]) -> dict[str, Any]:
    """A COCO dataset of frames: images, their annotations numbered in image order, and
    the categories.

    Parameters
    ----------
    images : dict
        Image id -> ``{"file_name", "width", "height", "annotations"}`` (the frame's
        ``frame_annotations``).
    categories : dict
        Category id -> name.

    Returns
    -------
    dict
        ``images``, ``annotations`` (each with ``id`` from 1 and ``image_id``),
        ``categories`` (``id``, ``name``, ``supercategory``), ``info``.
    """
    records: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    for image_id in sorted(images):
        image = images[image_id]
        records.append({k: image[k] for k in ("file_name", "width", "height")} | {"id": image_id})
        for a in image["annotations"]:
            annotations.append({"id": len(annotations) + 1, "image_id": image_id, **a})
    return {
        "info": {"description": "rendered by glshade"},
        "images": records,
        "annotations": annotations,
        "categories": [
            {"id": c, "name": categories[c], "supercategory": "object"} for c in sorted(categories)
        ],
    }


def write(path: str | os.PathLike[str], data: dict[str, Any]) -> Path:
    """Write a COCO dataset's JSON file, atomically.

    Parameters
    ----------
    path : path
    data : dict
        ``dataset``'s.

    Returns
    -------
    pathlib.Path
    """
    text = json.dumps(data) + "\n"
    return write_text(path, text)
