"""glshade.image.encode_png against an independent decoder (this file's: chunk CRCs,
zlib's inflate, which checks the Adler-32, and PNG's Sub filter undone) and Pillow, on
images with runs of all-zero rows of every length and place (spliced from cached
deflate blocks) and rows between them that are not; and to_uint8 against its formula."""

from __future__ import annotations

import io
import zlib

import numpy as np
import pytest
from PIL import Image as PILImage

from glshade.image import ZERO_RUN, _deflate, encode_png, id_windows, mask_box, to_uint8


def decode(png: bytes) -> np.ndarray:
    """The pixels of a PNG encode_png wrote, read without glshade or Pillow."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", b""
    while pos < len(png):
        n = int.from_bytes(png[pos : pos + 4], "big")
        kind, body = png[pos + 4 : pos + 8], png[pos + 8 : pos + 8 + n]
        assert zlib.crc32(kind + body) == int.from_bytes(png[pos + 8 + n : pos + 12 + n], "big")
        header = body if kind == b"IHDR" else header
        idat += body if kind == b"IDAT" else b""
        pos += 12 + n
    cols, rows = int.from_bytes(header[:4], "big"), int.from_bytes(header[4:8], "big")
    depth, channels = header[8], 1 if header[9] == 0 else 3
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(rows, -1)
    assert (raw[:, 0] == 1).all()  # every row Sub-filtered
    bpp = channels * depth // 8
    pixels = raw[:, 1:].reshape(rows, cols, bpp).astype(np.int64).cumsum(axis=1) % 256
    line = pixels.astype(np.uint8).reshape(rows, -1)
    shape = (rows, cols) if channels == 1 else (rows, cols, 3)
    return line.view(">u2" if depth == 16 else np.uint8).reshape(shape)


def images():
    rng = np.random.default_rng(3)
    yield np.zeros((1, 1), np.uint8)
    yield np.zeros((300, 7), np.uint8)  # one run of zero rows: nothing compressed
    yield np.full((40, 9, 3), 255, np.uint8)  # no zero row
    for _ in range(80):
        rows, cols = (int(v) for v in rng.integers(1, 70, 2))
        dtype = np.uint16 if rng.random() < 0.4 else np.uint8
        shape = (rows, cols) if rng.random() < 0.5 else (rows, cols, 3)
        pixels = np.zeros(shape, dtype)
        for _ in range(rng.integers(0, 4)):  # bands of rows, the rest zero
            r0 = int(rng.integers(0, rows))
            r1 = int(rng.integers(r0, rows + 1))
            top = 3 if rng.random() < 0.5 else np.iinfo(dtype).max
            band = pixels[r0:r1]
            band[...] = rng.integers(0, top, size=band.shape, endpoint=True)
        yield pixels


@pytest.mark.parametrize("k", range(83))
@pytest.mark.parametrize("level", [0, 1, 6, 9])
def test_png_decodes_to_its_pixels(k, level):
    pixels = list(images())[k]
    png = encode_png(pixels, level)
    assert np.array_equal(decode(png), pixels)
    if pixels.dtype == np.uint8:  # Pillow reads 8-bit grey and RGB as they are
        assert np.array_equal(np.array(PILImage.open(io.BytesIO(png))), pixels)


@pytest.mark.parametrize("level", [0, 1, 6, 9])
def test_zero_rows_are_spliced_not_compressed_again(level):
    mask = np.zeros((480, 640), np.uint8)
    mask[170:280, 190:300] = 255
    raw = np.zeros((480, 641), np.uint8)
    raw[:, 0] = 1
    raw[:, 1:] = mask
    raw[:, 2:] -= mask[:, :-1]  # Sub, as encode_png filters
    whole = zlib.compressobj(level, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    plain = whole.compress(raw.tobytes()) + whole.flush()
    spliced = _deflate(raw, level)
    assert zlib.decompress(spliced) == raw.tobytes() == zlib.decompress(plain)
    assert spliced[:2] == plain[:2] and spliced[-4:] == plain[-4:]  # zlib's header, Adler-32
    assert len(spliced) <= len(plain) + 100  # a few bytes a splice (78 at 480 x 640)
    # short runs of zero rows are compressed with the rest
    short = raw[: 170 + ZERO_RUN - 1][-(ZERO_RUN - 1) - 5 :]
    assert zlib.decompress(_deflate(np.ascontiguousarray(short), level)) == short.tobytes()


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64])
def test_to_uint8_is_its_formula_in_one_scratch_array(dtype):
    rng = np.random.default_rng(5)
    color = rng.normal(0.5, 0.6, (37, 23, 3)).astype(dtype)
    ties = (np.arange(256) + 0.5) / 255  # x * 255 near k + 0.5: rint rounds half to even
    color.flat[:256] = ties.astype(dtype)
    color.flat[256:260] = [np.inf, -np.inf, -0.0, 1.0]
    want = np.rint(np.clip(color, 0.0, 1.0) * 255.0).astype(np.uint8)
    got = to_uint8(color)
    assert got.dtype == np.uint8 and got.flags.c_contiguous
    assert np.array_equal(got, want)
    assert np.array_equal(to_uint8(color[:, ::-2]), want[:, ::-2])  # a strided view
    assert to_uint8(dtype(0.5)) == np.uint8(128) and np.ndim(to_uint8(dtype(0.5))) == 0
    assert to_uint8([0.2, 0.7]).tolist() == [51, 178]


@pytest.mark.parametrize("k", range(83))
def test_a_window_on_a_zero_canvas_is_the_whole_image(k):
    pixels = list(images())[k]
    rng = np.random.default_rng(k)
    rows, cols = (
        pixels.shape[0] + int(rng.integers(0, 20)),
        pixels.shape[1] + int(rng.integers(0, 9)),
    )
    x, y = (
        int(rng.integers(0, cols - pixels.shape[1] + 1)),
        int(rng.integers(0, rows - pixels.shape[0] + 1)),
    )
    whole = np.zeros((rows, cols, *pixels.shape[2:]), pixels.dtype)
    whole[y : y + pixels.shape[0], x : x + pixels.shape[1]] = pixels
    png = encode_png(pixels, int(rng.choice([1, 6])), canvas=(rows, cols), at=(x, y))
    assert np.array_equal(decode(png), whole)
    empty = encode_png(pixels[:0, :0], canvas=(rows, cols))  # an empty mask: no window
    assert np.array_equal(decode(empty), np.zeros_like(whole))


def test_a_window_the_canvas_does_not_hold_is_refused():
    with pytest.raises(ValueError, match="at: a 2 x 3 window at column 2, row 0"):
        encode_png(np.zeros((2, 3), np.uint8), canvas=(4, 4), at=(2, 0))
    with pytest.raises(ValueError, match="at:"):
        encode_png(np.zeros((2, 3), np.uint8), at=(0, 1))  # no canvas: the window is all
    with pytest.raises(ValueError, match="canvas: 4 x 2 is smaller than the 2 x 3 pixels"):
        encode_png(np.zeros((2, 3), np.uint8), canvas=(4, 2))


@pytest.mark.parametrize("count", [3, 40])
def test_id_windows_are_each_objects_box_and_mask(count):
    """Both ways id_windows takes (a compare per object up to WINDOWS_BY_COMPARE, one
    pass over the pixels past it) give each object's mask_box and its mask in it: objects
    at the image's edges, ones that show nowhere, ids past count ignored."""
    rng = np.random.default_rng(count)
    ids = np.full((60, 80), -1, dtype=np.int32)
    for k in range(count + 5):  # the last five are past count
        r, c = rng.integers(-5, 60), rng.integers(-5, 80)
        ids[max(r, 0) : r + rng.integers(1, 15), max(c, 0) : c + rng.integers(1, 15)] = k
    ids[ids == 1] = -1  # object 1 shows nowhere
    windows = id_windows(ids, count)
    assert len(windows) == count and windows[1][0] == [-1, -1, -1, -1]
    assert (ids >= count).any() and sum(w.size > 0 for _, w in windows) > count // 2
    for k, (box, window) in enumerate(windows):
        mask = ids == k
        assert box == mask_box(mask)
        x, y, w, h = box
        if w < 0:
            assert window.size == 0 and not mask.any()
        else:
            np.testing.assert_array_equal(window, mask[y : y + h, x : x + w])
