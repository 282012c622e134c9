"""The one result type both renderers return, and atomic image writing."""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import re
import shutil
import stat
import struct
import tempfile
import threading
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "Image",
    "OutputError",
    "append_bytes",
    "atomic_write",
    "encode_png",
    "id_windows",
    "mask_box",
    "to_uint8",
    "write_bytes",
    "write_png",
    "write_text",
    "written_together",
]


def to_uint8(color: np.ndarray) -> np.ndarray:
    """Quantise a float colour image to 8 bits: ``round(clamp(color, 0, 1) * 255)``, no gamma.

    Parameters
    ----------
    color : (M, N, 3) or any shape, float
        Linear colour, any range; values outside [0, 1] are clamped.

    Returns
    -------
    numpy.ndarray
        The same shape, uint8.

    Examples
    --------
    >>> to_uint8(np.array([-0.5, 0.0, 0.5, 1.0, 1.07]))
    array([  0,   0, 128, 255, 255], dtype=uint8)
    """
    # the same three steps in one scratch array, rounded straight into the result: a
    # fresh array a step costs more than the arithmetic (0.48 against 9.5 ms at 480 x 640)
    scratch = np.asarray(np.clip(color, 0.0, 1.0))
    np.multiply(scratch, 255.0, out=scratch)
    pixels = np.empty(scratch.shape, dtype=np.uint8)
    np.rint(scratch, out=pixels, casting="unsafe")
    return pixels if pixels.ndim else pixels[()]


@dataclass(frozen=True, eq=False)
class Image:
    """A rendered image, row 0 at the top; both renderers return one.

    Every array a renderer returns is C-contiguous, so ``torch.from_numpy`` and DLPack
    (``np.from_dlpack``, ``torch.from_dlpack``) take it with no copy.

    ``np.asarray(image)`` is ``color`` as float32, (M, N, 3). In a notebook the image
    shows itself as its 8-bit PNG.

    Parameters
    ----------
    color : (M, N, 3) float32
        Linear colour, unclamped: the Phong sum ka Ia + kd ... + ks ... can exceed 1
        where lights add up (1.0685 on the duck, Phong shading); background pixels
        hold bC. Use ``to_float()`` for the clamped [0, 1] image that scikit-image
        expects, ``to_uint8()`` for 8 bits.
    mask : (M, N) bool
        True where a triangle covers the pixel centre.
    depth : (M, N) float32
        Camera-space z (distance along the viewing axis) of covered pixels, 0 on the
        background.
    info : dict
        What was rendered (options, backend, timings), for reports.
    object_id : (M, N) int32 or None
        Index of the object seen, in the scene's object list, -1 on the background;
        None unless asked for (``outputs=("object_id",)``).
    normals : (M, N, 3) float32 or None
        The unit world-space normal that shading used, zero on the background; None
        unless asked for (``outputs=("normals",)``).
    """

    color: np.ndarray
    mask: np.ndarray
    depth: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)
    object_id: np.ndarray | None = None
    normals: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """(M, N): rows (height) and columns (width)."""
        rows, cols = self.mask.shape
        return rows, cols

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> np.ndarray:
        """The NumPy array protocol: ``color`` as (M, N, 3) float32 (or ``dtype``)."""
        if copy is False and dtype not in (None, np.float32, np.dtype(np.float32)):
            raise ValueError("copy: False needs no conversion, but dtype asks for one")
        out = np.asarray(self.color, dtype=np.float32 if dtype is None else dtype)
        return out.copy() if copy and out is self.color else out

    def __repr__(self) -> str:
        """A short text (Jupyter shows the PNG; a console or a log this): the size, the
        pixels covered, the colour's range and the extra outputs, never the arrays."""
        rows, cols = self.shape
        covered = self.color[self.mask]
        span = f", colour {covered.min():.3g} to {covered.max():.3g}" if covered.size else ""
        extras = [n for n in ("object_id", "normals") if getattr(self, n) is not None]
        more = f", with {' and '.join(extras)}" if extras else ""
        return (
            f"<glshade.Image: {rows} x {cols}, {int(self.mask.sum())} pixels covered{span}{more}>"
        )

    def _repr_png_(self) -> bytes:
        """PNG bytes of ``to_uint8()``, for IPython and Jupyter."""
        return encode_png(self.to_uint8())

    def to_float(self) -> np.ndarray:
        """The colour clamped to [0, 1], float32: scikit-image's float image convention.

        Returns
        -------
        numpy.ndarray
            (M, N, 3) float32 in [0, 1]; ``skimage.img_as_ubyte`` of it equals
            ``to_uint8()``.
        """
        return np.clip(self.color, 0.0, 1.0).astype(np.float32, copy=False)

    def to_uint8(self) -> np.ndarray:
        """The 8-bit image, ``round(clamp(color, 0, 1) * 255)``, no gamma.

        Returns
        -------
        numpy.ndarray
            (M, N, 3) uint8, rows top to bottom: what ``PIL.Image.fromarray`` takes as
            an "RGB" image and ``save`` writes.
        """
        return to_uint8(self.color)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the 8-bit colour image as PNG, atomically.

        Parameters
        ----------
        path : str or os.PathLike
            The PNG file; its folder is made when missing.

        Returns
        -------
        pathlib.Path
            ``path``.
        """
        return write_png(path, self.to_uint8())


def fsync_wanted() -> bool:
    """Whether glshade's writes are fsynced: yes unless ``GLSHADE_FSYNC=0`` is in the
    environment (read at each write), which leaves it to the operating system.

    Returns
    -------
    bool
    """
    return os.environ.get("GLSHADE_FSYNC", "1") != "0"


class OutputError(OSError):
    """A file glshade was asked to write could not be written; the message names the path
    as it was given (never a temporary file), and ``errno`` is the system's."""


def atomic_write(path: str | os.PathLike[str], write: Any, suffix: str = "") -> Path:
    """Call ``write(tmp_path)`` for a temporary file beside ``path``, then rename it into place.

    A failure or interruption leaves no partial file at ``path``; the file gets the usual
    mode (0666 less the umask: the temporary file is made so). The file is fsynced before
    the rename and its folder after, so that a power loss leaves the old file or the whole
    new one, never a torn or empty one under the new name (about 2 ms a 0.8 MB PNG here;
    ``GLSHADE_FSYNC=0`` in the environment leaves it to the operating system). Inside
    ``written_together()`` the rename waits for the block's end, where all its files are
    renamed in order. Only a regular file (or a new one) is replaced so: a device, FIFO or
    socket at ``path`` (``/dev/null``, a pipe another program reads) is written to as it
    is, the whole file in one stream once it is complete, because renaming over it would
    replace the device node itself (as root) and a reader of the FIFO would never see the
    data. This is every glshade writer's one way to write a file.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder is made when missing.
    write : callable
        Takes the temporary file's path (a str) and writes the whole file there.
    suffix : str
        The temporary file's suffix (default: ``path``'s), for writers that add one.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        ``path`` is a directory (naming it).
    OutputError
        The file could not be written (no permission, a read-only or full file system, a
        socket, ...), naming ``path`` and the reason.
    """
    return _write_file(Path(path), write, suffix)


def _write_file(path: Path, content: Any, suffix: str = "") -> Path:
    """atomic_write's work, ``content`` the file's bytes or a function writing it."""
    group: list[_Staged] | None = getattr(_GROUP, "files", None)
    staged = _stage(path, content, suffix)
    if group is None:
        _commit([staged])
    else:
        group.append(staged)
    return staged.path


class _Staged:
    """A file written to its temporary name and not yet renamed into place; ``durable``:
    fsynced (GLSHADE_FSYNC as it was written), so its folder is fsynced too."""

    __slots__ = ("direct", "durable", "path", "tmp")

    def __init__(self, path: Path, tmp: str, direct: bool, durable: bool) -> None:
        self.path, self.tmp, self.direct, self.durable = path, tmp, direct, durable


_GROUP = threading.local()  # .files: the staged files of this thread's written_together
_DIRECTORY = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)
_NAME_CHARS = "abcdefghijklmnopqrstuvwxyz0123456789_"  # mkstemp's alphabet (_TEMPORARY)
_BYTES = (bytes, bytearray, memoryview)  # a file's content written as it is


@contextlib.contextmanager
def written_together() -> Iterator[None]:
    """Every ``atomic_write`` in the block (this thread's) writes and fsyncs its file, and
    the renames wait for the block's end: there the files are renamed into place in the
    order written, the other files' folders fsynced (each once) before the last file's
    rename and the last file's folder after it. So the last file written is in place only
    when all the others are (a BOP frame's rgb image, written last), and a frame of ten
    files in four folders pays four folder fsyncs, not ten (a frame in one folder, two).
    An exception in the block renames none of its files and leaves no temporary file; a
    block inside another is part of it, and an exception out of it drops its own files.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     with written_together():
    ...         _ = write_text(f"{folder}/a.txt", "a")
    ...         _ = write_text(f"{folder}/b.txt", "b")
    ...         there = sorted(os.listdir(folder))  # written, not yet in place
    ...     [is_temporary_name(name) for name in there], sorted(os.listdir(folder))
    ([True, True], ['a.txt', 'b.txt'])
    """
    outer: list[_Staged] | None = getattr(_GROUP, "files", None)
    if outer is not None:  # part of the outer block
        start = len(outer)
        try:
            yield
        except BaseException:
            _discard(outer[start:])
            del outer[start:]
            raise
        return
    files: list[_Staged] = []
    _GROUP.files = files
    try:
        yield
    except BaseException:
        _GROUP.files = None
        _discard(files)
        raise
    _GROUP.files = None
    _commit(files)


def _stage(path: Path, content: Any, suffix: str) -> _Staged:
    """Write ``path``'s file under a new temporary name (fsynced unless GLSHADE_FSYNC=0):
    ``content`` its bytes (written through the descriptor the name was made with) or a
    function that writes the file at the temporary path."""
    if path.is_symlink():  # write what it names: a rename would replace the link itself
        path = Path(os.path.realpath(path))
    try:
        mode: int | None = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        mode = None
    except OSError as exc:
        raise _output_error(path, exc) from None
    if mode is not None and stat.S_ISDIR(mode):
        raise ValueError(f"{path}: is a directory; give the name of a file to write")
    direct = mode is not None and not stat.S_ISREG(mode)
    durable = not direct and fsync_wanted()
    raw = isinstance(content, _BYTES)
    tmp = None
    try:
        if not direct:
            _make_folder(path.parent, durable)
        # a device's folder (/dev) is no place for it: the system's temporary folder,
        # where the file is the process's alone (0600) while it waits to be copied
        folder = tempfile.gettempdir() if direct else str(path.parent)
        tmp, fd = _temporary(folder, f".{path.name}.", suffix or path.suffix, private=direct)
        try:
            if raw:
                with memoryview(content) as left:
                    while len(left):
                        left = left[os.write(fd, left) :]
                if durable:  # the bytes on disk before the name points at them
                    os.fsync(fd)
        finally:
            os.close(fd)
        if not raw:
            content(tmp)
            if durable:
                _fsync(tmp, os.O_RDONLY)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _output_error(path, exc) from exc
        raise
    return _Staged(path, tmp, direct, durable)


def _make_folder(folder: Path, durable: bool) -> None:
    """Make ``folder`` and its missing parents; when ``durable``, fsync the folder above
    each one made, so that a power loss keeps the new folders' names as well as the files
    renamed into them (a folder there already costs one stat)."""
    if folder.is_dir():
        return
    made = []
    up = folder
    while not up.exists() and up != up.parent:
        made.append(up)
        up = up.parent
    folder.mkdir(parents=True, exist_ok=True)
    for new in reversed(made) if durable else ():
        _fsync(new.parent, _DIRECTORY)


def _temporary(folder: str, prefix: str, suffix: str, private: bool) -> tuple[str, int]:
    """Make a new empty file PREFIX + 8 random characters + SUFFIX in ``folder`` (as
    ``tempfile.mkstemp`` names them, from ``os.urandom``: Python's ``random`` is the
    caller's, its state untouched), with the usual mode, 0666 less the umask, which the
    system applies as it makes it (no chmod, and no reading of the umask, which would
    change it for the process's other threads for a moment); 0600 when ``private``.
    Returns its path and a descriptor open for writing, the caller's to close."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        name = "".join(_NAME_CHARS[b % len(_NAME_CHARS)] for b in os.urandom(8))
        path = os.path.join(folder, prefix + name + suffix)
        try:
            return path, os.open(path, flags, 0o600 if private else 0o666)
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary name", folder)


def _commit(files: list[_Staged]) -> None:
    """Rename staged files into place in order; the folders of the durable ones fsynced,
    the others' (each once) before the last file's rename and the last's after it. An
    error names the file being renamed, or one whose folder could not be fsynced."""
    folders: dict[Path, Path] = {}  # a durable file's folder: the file (for an error)

    def sync_folders() -> None:
        for folder, path in folders.items():
            try:
                _fsync(folder, _DIRECTORY)
            except OSError as exc:
                raise _output_error(path, exc) from exc
        folders.clear()

    try:
        for k, staged in enumerate(files):
            if k == len(files) - 1:
                sync_folders()  # the others' names first
            path = staged.path
            try:
                if staged.direct:
                    with open(staged.tmp, "rb") as src, open(path, "wb") as dst:
                        shutil.copyfileobj(src, dst)
                    continue
                os.replace(staged.tmp, path)
            except OSError as exc:
                raise _output_error(path, exc) from exc
            if staged.durable:
                folders[path.parent] = path
        sync_folders()  # and the last's
    finally:
        _discard(files)


def append_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Append ``data`` to a file with one write(2) on an O_APPEND descriptor (so that the
    lines of concurrent writers never interleave), made with its folder when missing; as
    durable as ``atomic_write``'s files: fsynced, with a new file's and new folders'
    names, unless ``GLSHADE_FSYNC=0``.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    data : bytes

    Raises
    ------
    OSError
        The file cannot be opened or written, or the write was short (ENOSPC).
    """
    durable = fsync_wanted()
    folder = Path(os.path.dirname(os.fspath(path)) or ".")
    _make_folder(folder, durable)
    new = durable and not os.path.exists(path)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        if os.write(fd, data) != len(data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        if durable:
            os.fsync(fd)
    finally:
        os.close(fd)
    if new:  # its name too
        _fsync(folder, _DIRECTORY)


def _discard(files: list[_Staged]) -> None:
    """Remove the temporary files still there (those not renamed into place), each as
    far as it can be: one that cannot be removed hides no error and stops no other."""
    for staged in files:
        with contextlib.suppress(OSError):
            os.unlink(staged.tmp)


# atomic_write's temporary file of NAME.EXT: ".NAME.EXT." + mkstemp's 8 random characters
# (its alphabet: a-z, 0-9, _) + ".EXT"
_TEMPORARY = re.compile(r"\.(?P<name>.+(?P<ext>\.[^./]+))\.[a-z0-9_]{8}(?P=ext)")


def is_temporary_name(name: str) -> bool:
    """Whether a file name is that of a temporary file ``atomic_write`` makes (and leaves
    behind when its process is killed between making it and renaming it into place).

    Parameters
    ----------
    name : str
        A file's name (no folder).

    Returns
    -------
    bool

    Examples
    --------
    >>> is_temporary_name(".00007.png.k2_9zq0a.png"), is_temporary_name(".00007.png")
    (True, False)
    >>> is_temporary_name(".7.depth.npy.ab12cd34.npy"), is_temporary_name(".7.png.ab12cd34.npy")
    (True, False)
    """
    return _TEMPORARY.fullmatch(name) is not None


def _fsync(path: str | Path, flags: int) -> None:
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _output_error(path: Path, exc: OSError) -> OutputError:
    error = OutputError(f"{path}: could not be written ({exc.strerror or exc})")
    error.errno = exc.errno
    return error


def encode_png(
    pixels: np.ndarray,
    level: int = 6,
    *,
    canvas: tuple[int, int] | None = None,
    at: tuple[int, int] = (0, 0),
) -> bytes:
    """Encode pixels as PNG bytes, 8 or 16 bits, grey or RGB.

    Every row uses PNG's Sub filter and zlib's run-length strategy: on rendered images
    (flat background, smooth shading) that is smaller and about 2.7 times faster than
    Pillow's adaptive filtering at its level 1 (measured on the duck at 512 x 512).
    Runs of rows that are all zero (a black background, a mask's or a depth image's
    rows that miss every object) are not compressed again: their deflate blocks are
    made once per row length and run length and spliced in (``_deflate``), so an
    image costs zlib's time for its other rows only.

    Parameters
    ----------
    pixels : (M, N) or (M, N, 3) uint8 or uint16
        Rows top to bottom.
    level : int
        zlib's compression level, 0 to 9.
    canvas : (int, int), optional
        The image's (M, N) when ``pixels`` is only a window of it, the image zero
        elsewhere (a mask inside its box): only the window's rows are filtered and
        compressed, and the PNG is that of the whole image.
    at : (int, int)
        The window's first column and row in ``canvas``.

    Returns
    -------
    bytes
        The PNG file.

    Raises
    ------
    ValueError
        For another dtype or shape, or a window that ``canvas`` does not hold at ``at``
        (naming ``at``).

    Examples
    --------
    >>> png = encode_png(np.zeros((2, 3, 3), np.uint8))
    >>> png[1:4], int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    (b'PNG', 3, 2)
    """
    if pixels.dtype not in (np.uint8, np.uint16) or pixels.ndim not in (2, 3):
        raise ValueError(
            f"pixels: expected (M, N[, 3]) uint8 or uint16, got {pixels.dtype} {pixels.shape}"
        )
    if pixels.ndim == 3 and pixels.shape[2] != 3:
        raise ValueError(f"pixels: expected 3 channels, got {pixels.shape[2]}")
    h, w = pixels.shape[:2]
    rows, cols = (h, w) if canvas is None else (int(canvas[0]), int(canvas[1]))
    x, y = int(at[0]), int(at[1])
    if w > cols or h > rows:
        raise ValueError(f"canvas: {rows} x {cols} is smaller than the {h} x {w} pixels")
    if not (0 <= x and 0 <= y and x + w <= cols and y + h <= rows):
        raise ValueError(
            f"at: a {h} x {w} window at column {x}, row {y} does not fit canvas {rows} x {cols}"
        )
    channels = 1 if pixels.ndim == 2 else 3
    depth = 8 * pixels.dtype.itemsize
    data = np.ascontiguousarray(pixels, dtype=">u2" if depth == 16 else np.uint8)
    bpp = channels * pixels.dtype.itemsize
    line = data.view(np.uint8).reshape(h, w * bpp)
    if (w, x) != (cols, 0):  # the window's rows, whole
        line, window = np.zeros((h, cols * bpp), dtype=np.uint8), line
        line[:, x * bpp : (x + w) * bpp] = window
    raw = np.empty((h, 1 + line.shape[1]), dtype=np.uint8)
    raw[:, 0] = 1  # Sub: each byte minus the byte one pixel to its left, modulo 256
    raw[:, 1 : 1 + bpp] = line[:, :bpp]
    np.subtract(line[:, bpp:], line[:, :-bpp], out=raw[:, 1 + bpp :])

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body).to_bytes(4, "big")
        return len(body).to_bytes(4, "big") + kind + body + crc

    color_type = 0 if channels == 1 else 2
    header = struct.pack(">IIBBBBB", cols, rows, depth, color_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", _deflate(raw, level, y, rows - y - h))
        + chunk(b"IEND", b"")
    )


ZERO_RUN = 8  # rows: a run of at least this many all-zero rows is spliced, not compressed
_ADLER = 65521  # the modulus of zlib's Adler-32


def _deflate(raw: np.ndarray, level: int, above: int = 0, below: int = 0) -> bytes:
    """The zlib stream (RFC 1950) of ``raw``'s rows (PNG's filtered scanlines: the Sub
    filter byte 1, then the row's bytes), after ``above`` and before ``below`` rows of
    its length that are all zero after their filter byte, at zlib's ``level`` with its
    run-length strategy.

    Each run of at least ``ZERO_RUN`` rows whose bytes after the filter byte are all
    zero is written as deflate blocks made once for that row length and a power-of-two
    count of rows (``_zero_rows``), spliced where the run lies. Before each splice the
    rest is flushed with ``Z_FULL_FLUSH``, which aligns it to a byte and resets the
    compressor's window, so no later match refers back across the splice; the blocks
    themselves refer only within themselves. The Adler-32 check of the whole is
    zlib's over the compressed rows, carried across each run of zero rows by its
    closed form. The stream decodes to exactly ``raw``'s bytes."""
    rows, width = raw.shape
    zero = (raw[:, 1:].max(axis=1, initial=0) == 0) if rows else np.zeros(0, dtype=bool)
    edges = np.flatnonzero(np.diff(zero.astype(np.int8), prepend=0, append=0))
    runs = [(int(a), int(b)) for a, b in edges.reshape(-1, 2) if b - a >= ZERO_RUN]
    around = [(-above, 0)] if above else []  # the rows around raw's, in its numbering
    runs = around + runs + ([(rows, rows + below)] if below else [])
    deflate = zlib.compressobj(level, zlib.DEFLATED, -15, 9, zlib.Z_RLE)
    parts = [_zlib_header(level)]
    adler, done = 1, -above
    for start, stop in runs:
        if start > done:
            block = raw[done:start].tobytes()
            parts.append(deflate.compress(block))
            adler = zlib.adler32(block, adler)
        parts.append(deflate.flush(zlib.Z_FULL_FLUSH))
        count = stop - start
        parts += [
            _zero_rows(width, 1 << j, level) for j in range(count.bit_length()) if count >> j & 1
        ]
        adler = _adler_zero_rows(adler, width, count)
        done = stop
    if done < rows:
        block = raw[done:].tobytes()
        parts.append(deflate.compress(block))
        adler = zlib.adler32(block, adler)
    parts.append(deflate.flush(zlib.Z_FINISH))
    parts.append(adler.to_bytes(4, "big"))
    return b"".join(parts)


@functools.lru_cache(maxsize=16)
def _zlib_header(level: int) -> bytes:
    """The two bytes zlib starts its stream with at ``level`` (and the run-length
    strategy), taken from zlib itself."""
    return zlib.compressobj(level, zlib.DEFLATED, 15, 9, zlib.Z_RLE).flush()[:2]


@functools.lru_cache(maxsize=256)
def _zero_rows(width: int, count: int, level: int) -> bytes:
    """Raw deflate blocks of ``count`` filtered rows of ``width`` bytes, each the Sub
    filter byte 1 and zeros, ending on a byte (``Z_FULL_FLUSH``) and not the last
    block."""
    row = b"\x01" + bytes(width - 1)
    deflate = zlib.compressobj(level, zlib.DEFLATED, -15, 9, zlib.Z_RLE)
    return deflate.compress(row * count) + deflate.flush(zlib.Z_FULL_FLUSH)


def _adler_zero_rows(adler: int, width: int, count: int) -> int:
    """Adler-32 ``adler`` carried over ``count`` rows of ``width`` bytes, each a 1 then
    zeros: byte i of n adds itself to A and (n - i) times itself to B."""
    a, b = adler & 0xFFFF, adler >> 16
    n = width * count
    b = (b + n * a + count * n - width * count * (count - 1) // 2) % _ADLER
    a = (a + count) % _ADLER
    return b << 16 | a


def write_png(path: str | os.PathLike[str], pixels: np.ndarray, level: int = 6) -> Path:
    """Write pixels as a PNG file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its folder is made when missing.
    pixels : (M, N) or (M, N, 3) uint8 or uint16
        Rows top to bottom.
    level : int
        zlib's compression level, 0 to 9.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        For another dtype or shape.
    """
    return write_bytes(path, encode_png(np.asarray(pixels), level))


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` as the whole file, atomically (``atomic_write``): every glshade
    writer of a finished binary file (PNG, PLY) calls this.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its folder is made when missing.
    data : bytes
        The whole file.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    raw = data if isinstance(data, _BYTES) else bytes(data)
    return _write_file(Path(path), raw)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` as a UTF-8 file, atomically (``atomic_write``): every glshade
    writer of a text file (reports, results, annotations, exercises) calls this.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its folder is made when missing.
    text : str
        The whole file.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     written = write_text(Path(folder) / "a" / "note.txt", "caf\u00e9")
    ...     written.read_bytes()
    b'caf\\xc3\\xa9'
    """
    return _write_file(Path(path), text.encode("utf-8"))


def mask_box(mask: np.ndarray) -> list[int]:
    """``[x, y, width, height]`` of a mask's pixels, from its rows' and columns' any (not
    every pixel's coordinates); ``[-1, -1, -1, -1]`` when it has none (BOP's and COCO's
    boxes).

    Parameters
    ----------
    mask : (M, N) bool

    Returns
    -------
    list of int

    Examples
    --------
    >>> mask_box(np.array([[0, 0, 0], [0, 1, 1]], dtype=bool))
    [1, 1, 2, 1]
    >>> mask_box(np.zeros((2, 2), dtype=bool))
    [-1, -1, -1, -1]
    """
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return [-1, -1, -1, -1]
    x, y = int(cols[0]), int(rows[0])
    return [x, y, int(cols[-1]) - x + 1, int(rows[-1]) - y + 1]


WINDOWS_BY_COMPARE = 16  # objects: up to this many, id_windows compares per object


def id_windows(object_id: np.ndarray, count: int) -> list[tuple[list[int], np.ndarray]]:
    """Each object's visible mask (``object_id == k``) as its box and the mask inside
    it, compared only inside the box of all covered pixels (``object_id >= 0``), never
    as a full-size array an object.

    Parameters
    ----------
    object_id : (M, N) int
        ``Image.object_id``: the index into the scene's objects, -1 on the background.
    count : int
        Objects: k = 0 .. count - 1.

    Returns
    -------
    list of (list of int, (h, w) bool)
        Per object: ``mask_box(object_id == k)`` and that mask's pixels inside the box
        (an empty array where the object shows nowhere).

    Examples
    --------
    >>> ids = np.array([[-1, 0, 0], [1, -1, 0]])
    >>> [(box, window.astype(int).tolist()) for box, window in id_windows(ids, 3)]
    [([1, 0, 2, 2], [[1, 1], [0, 1]]), ([0, 1, 1, 1], [[1]]), ([-1, -1, -1, -1], [])]
    """
    ids = np.asarray(object_id)
    x, y, w, h = mask_box(ids >= 0)
    crop = ids[y : y + h, x : x + w] if w > 0 else ids[:0, :0]
    none = ([-1, -1, -1, -1], np.zeros((0, 0), dtype=bool))
    out = []
    if count <= WINDOWS_BY_COMPARE:  # a compare of the covered box per object
        for k in range(count):
            mask = crop == k
            bx, by, bw, bh = mask_box(mask)
            window = mask[by : by + bh, bx : bx + bw]
            out.append(none if bw < 0 else ([x + bx, y + by, bw, bh], window))
        return out
    # more objects: every box from one pass over the covered pixels, then each mask
    # compared inside its own box only (1,000 objects of 20 x 20 at 480 x 640: 22 ms,
    # where a compare per object took 520 ms)
    at_row, at_col = np.nonzero((crop >= 0) & (crop < count))
    label = crop[at_row, at_col]
    top, left = np.full(count, h), np.full(count, w)
    bottom, right = np.full(count, -1), np.full(count, -1)
    np.minimum.at(top, label, at_row)
    np.maximum.at(bottom, label, at_row)
    np.minimum.at(left, label, at_col)
    np.maximum.at(right, label, at_col)
    for j, (r0, r1, c0, c1) in enumerate(zip(top, bottom, left, right, strict=True)):
        if r1 < 0:
            out.append(none)
        else:
            window = crop[r0 : r1 + 1, c0 : c1 + 1] == j
            out.append(([x + int(c0), y + int(r0), int(c1 - c0) + 1, int(r1 - r0) + 1], window))
    return out
