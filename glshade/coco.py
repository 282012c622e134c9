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

from .image import atomic_write, mask_box

__all__ = ["rle", "frame_annotations", "dataset"]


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
    flat = m.ravel(order="F")
    edges = np.flatnonzero(flat[1:] != flat[:-1]) + 1
    bounds = np.concatenate([[0], edges, [flat.size]])
    counts = np.diff(bounds)
    if flat.size and flat[0]:
        counts = np.concatenate([[0], counts])  # the first run is of 0s
    return {"size": [int(m.shape[0]), int(m.shape[1])], "counts": _encode(counts)}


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
    for k, category in enumerate(obj_ids):
        mask = object_id == k
        area = int(mask.sum())
        if area:
            out.append(
                {
                    "object": k,
                    "category_id": int(category),
                    "segmentation": rle(mask),
                    "area": area,
                    "bbox": mask_box(mask),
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
    return atomic_write(path, lambda p: Path(p).write_text(text))
