"""glshade.coco's RLE and boxes against pycocotools' own encoder, on masks of every kind
(empty, full, one pixel, noise, blocks, runs longer than a group of 5 bits holds)."""

from __future__ import annotations

import numpy as np
import pytest
from pycocotools import mask as coco_mask

from glshade import coco


def masks():
    rng = np.random.default_rng(7)
    yield np.zeros((5, 4), bool)
    yield np.ones((480, 640), bool)  # one run of 307,200: many 5-bit groups
    one = np.zeros((9, 7), bool)
    one[8, 6] = True  # the last pixel: a run of 0s, then one 1
    yield one
    yield ~one
    for _ in range(40):
        rows, cols = rng.integers(1, 90, 2)
        if rng.random() < 0.5:
            yield rng.random((rows, cols)) < rng.random()
        else:
            m = np.zeros((rows, cols), bool)
            r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
            m[r0 : rng.integers(r0, rows + 1), c0 : rng.integers(c0, cols + 1)] = True
            yield m


@pytest.mark.parametrize("k", range(44))
def test_rle_is_pycocotools_encoding(k):
    mask = list(masks())[k]
    want = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    got = coco.rle(mask)
    assert got["counts"] == want["counts"].decode("ascii")
    assert got["size"] == [int(v) for v in want["size"]]
    assert np.array_equal(coco_mask.decode({**got, "counts": got["counts"].encode()}), mask)


def test_annotations_boxes_and_areas_are_the_masks():
    ids = np.full((30, 40), -1, np.int32)
    ids[3:9, 5:25] = 0
    ids[10:30, 38:40] = 2
    ids[0, 0] = 2
    anns = coco.frame_annotations(ids, [11, 12, 13])
    assert [a["object"] for a in anns] == [0, 2]  # object 1 does not show: no annotation
    assert anns[0]["bbox"] == [5, 3, 20, 6] and anns[0]["area"] == 120
    assert anns[1]["bbox"] == [0, 0, 40, 30] and anns[1]["area"] == 41
    assert [a["category_id"] for a in anns] == [11, 13]


def id_images():
    """Object-id images whose objects touch every edge, span whole rows or columns, or
    are absent, with the background -1."""
    rng = np.random.default_rng(11)
    for _ in range(60):
        rows, cols = (int(v) for v in rng.integers(1, 40, 2))
        ids = np.full((rows, cols), -1, np.int32)
        for k in range(3):
            r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
            r1 = rows if rng.random() < 0.3 else rng.integers(r0, rows + 1)
            c1 = cols if rng.random() < 0.3 else rng.integers(c0, cols + 1)
            r0, c0 = (0 if rng.random() < 0.3 else r0), (0 if rng.random() < 0.3 else c0)
            block = ids[r0:r1, c0:c1]
            block[rng.random(block.shape) < rng.choice([0.5, 1.0])] = k
        yield ids


@pytest.mark.parametrize("k", range(60))
def test_annotations_from_windows_are_pycocotools_of_each_whole_mask(k):
    ids = list(id_images())[k]
    anns = {a["object"]: a for a in coco.frame_annotations(ids, [1, 2, 3])}
    for obj in range(3):
        mask = ids == obj
        if not mask.any():
            assert obj not in anns
            continue
        want = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
        got = anns[obj]["segmentation"]
        assert got["counts"] == want["counts"].decode("ascii")
        assert got == coco.rle(mask)
        assert anns[obj]["area"] == int(mask.sum())
        ys, xs = np.nonzero(mask)
        box = [int(xs.min()), int(ys.min()), int(np.ptp(xs)) + 1, int(np.ptp(ys)) + 1]
        assert anns[obj]["bbox"] == box
