"""A small, defensive reader of MATLAB level-5 .mat files: numeric matrices only.

scipy.io.loadmat crashes the interpreter (a segmentation fault, seen in the property
tests) on some corrupted files; this reader checks every length against the bytes it
has, bounds decompression, and raises ValueError on anything it does not understand.
It reads what the seed's scenes hold: real numeric arrays (double, single, integers),
zlib-compressed or not, either byte order. Other variables (cells, structs, strings,
sparse) are skipped.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

MAX_BYTES = 1 << 30  # decompressed size of one variable: bounds memory against zip bombs

_NUMERIC = {  # miTYPE -> dtype
    1: "i1",
    2: "u1",
    3: "i2",
    4: "u2",
    5: "i4",
    6: "u4",
    7: "f4",
    9: "f8",
    12: "i8",
    13: "u8",
}
_MI_MATRIX, _MI_COMPRESSED = 14, 15
_NUMERIC_CLASSES = set(range(6, 16))  # mxDOUBLE_CLASS .. mxUINT64_CLASS


class _Reader:
    def __init__(self, data: bytes, order: str, where: str) -> None:
        self.data, self.order, self.where = data, order, where
        self.pos = 0

    def fail(self, what: str) -> ValueError:
        return ValueError(f"path: {self.where}: {what} at byte {self.pos}")

    def element(self) -> tuple[int, bytes]:
        """The next data element's (type, payload), small-element format included."""
        if self.pos + 8 > len(self.data):
            raise self.fail("truncated element tag")
        first, second = struct.unpack_from(self.order + "II", self.data, self.pos)
        if first >> 16:  # small element: 2-byte size, 2-byte type, 4 bytes of data
            kind, size = first & 0xFFFF, first >> 16
            if size > 4:
                raise self.fail("bad small element")
            payload = self.data[self.pos + 4 : self.pos + 4 + size]
            self.pos += 8
            return kind, payload
        kind, size = first, second
        start = self.pos + 8
        if size > len(self.data) - start:
            raise self.fail(f"element of {size} bytes runs past the end")
        self.pos = start + size + (0 if kind == _MI_COMPRESSED else (-size) % 8)
        return kind, self.data[start : start + size]


def _matrix(payload: bytes, order: str, where: str) -> tuple[str, np.ndarray | None]:
    """(name, array) of a miMATRIX payload; array None for a non-numeric variable."""
    r = _Reader(payload, order, where)
    kind, flags = r.element()
    if kind != 6 or len(flags) < 8:
        raise r.fail("bad array flags")
    cls = flags[0] if order == "<" else flags[3]
    complex_ = bool((flags[1] if order == "<" else flags[2]) & 0x08)
    kind, dims_raw = r.element()
    if kind != 5 or len(dims_raw) % 4 or not dims_raw:
        raise r.fail("bad dimensions")
    dims = np.frombuffer(dims_raw, dtype=order + "i4")
    if np.any(dims < 0):
        raise r.fail("negative dimension")
    kind, name_raw = r.element()
    name = name_raw.decode("ascii", errors="replace").rstrip("\x00")
    if cls not in _NUMERIC_CLASSES or complex_:
        return name, None
    kind, real = r.element()
    if kind not in _NUMERIC:
        raise r.fail(f"data type {kind} in numeric variable {name!r}")
    values = np.frombuffer(real, dtype=order + _NUMERIC[kind])
    count = int(np.prod(dims.astype(np.int64)))
    if values.size != count:
        raise r.fail(f"variable {name!r} holds {values.size} values for shape {tuple(dims)}")
    return name, values.reshape(tuple(int(d) for d in dims), order="F").astype(
        values.dtype.newbyteorder("=")
    )


def read_mat(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read the numeric variables of a MATLAB level-5 .mat file.

    Parameters
    ----------
    path : str or os.PathLike
        The file; zlib-compressed variables and either byte order are read.

    Returns
    -------
    dict of str to numpy.ndarray
        Each real numeric variable by name, shaped as MATLAB shaped it (at least 2-D,
        column-major order undone), in its stored dtype and native byte order. Cells,
        structs, strings and sparse matrices are skipped.

    Raises
    ------
    ValueError
        On anything not understood: a short or corrupted file, a length past the data, a
        variable decompressing past ``MAX_BYTES``, an HDF5 (v7.3) file.
    """
    where = os.path.basename(os.fspath(path))
    with open(path, "rb") as fh:
        data = fh.read()
    if len(data) < 128:
        raise ValueError(f"path: {where}: too short for a MATLAB 5 file ({len(data)} bytes)")
    if data.startswith(b"\x89HDF") or data[512:516] == b"\x89HDF":
        raise ValueError(f"path: {where}: MATLAB v7.3 (HDF5) files are not supported")
    indicator = data[126:128]
    if indicator == b"IM":
        order = "<"
    elif indicator == b"MI":
        order = ">"
    else:
        raise ValueError(f"path: {where}: not a MATLAB 5 .mat file (no endian indicator)")
    out: dict[str, np.ndarray] = {}
    r = _Reader(data, order, where)
    r.pos = 128
    while r.pos < len(data):
        kind, payload = r.element()
        if kind == _MI_COMPRESSED:
            inflater = zlib.decompressobj()
            try:
                payload = inflater.decompress(payload, MAX_BYTES)
            except zlib.error as exc:
                raise r.fail(f"corrupt compressed data ({exc})") from exc
            if inflater.unconsumed_tail:
                raise r.fail(f"a variable larger than {MAX_BYTES} bytes")
            inner = _Reader(payload, order, where)
            kind, payload = inner.element()
        if kind != _MI_MATRIX:
            continue
        name, array = _matrix(payload, order, where)
        if array is not None:
            out[name] = array
    return out
