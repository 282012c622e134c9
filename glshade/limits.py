"""Untrusted inputs: budgets checked before anything is allocated, and confinement of the
files that assets and manifests name.

Assets come from other people (downloaded model sets, uploads behind a service). A file
they name (an MTL's ``map_Kd``, a glTF ``uri``, a manifest's ``mesh``) must resolve, after
symlinks, inside the folder of the file that names it, or inside a folder the user
allowed; anything else is refused before it is opened. ``data:`` URIs are allowed, every
other scheme (``http:``, ``file:``, ...) is refused by name. Sizes are read from headers
(PLY, binary STL, OFF, OBJ line counts, glTF JSON, image headers) and checked against
``Limits`` before a loader allocates for them.
"""

from __future__ import annotations

import base64
import dataclasses
import io
import json
import os
import re
import stat
import struct
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

__all__ = [
    "Limits",
    "DEFAULT_LIMITS",
    "RefusedInput",
    "confine",
    "check_mesh_file",
    "check_image_file",
    "IMAGE_FORMATS",
    "open_image",
    "AssetBudget",
    "check_input_file",
]

#: The only image decoders glshade runs on data: Pillow's PNG and JPEG plugins. Pillow's
#: full plugin set includes formats that run external programs (EPS runs Ghostscript) or
#: parse far more than a texture needs, so no input is ever opened with it.
IMAGE_FORMATS: tuple[str, ...] = ("PNG", "JPEG")
_IMAGE_SIGNATURES = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff")  # PNG, JPEG (SOI + a marker)

_SCHEME = re.compile(r"^([a-zA-Z][a-zA-Z0-9+.-]*):")


class RefusedInput(ValueError):
    """An asset refused before it was read: a budget exceeded, or a file it names that
    lies outside where it may be read from."""


@dataclass(frozen=True)
class Limits:
    """Budgets for one asset; exceeding one is a ValueError naming it and its option.

    Parameters
    ----------
    max_texture_pixels : int
        Width x height of one image, from its header (64 megapixels).
    max_asset_texture_pixels : int
        Width x height of all the images one asset names, together, from their headers
        (128 megapixels). Loading an image peaks near 15 bytes a pixel (its 8-bit texels
        and their float32 copy; 1 GB resident for 64 megapixels, measured), and the float32
        texels (12 bytes a pixel) stay, so the default holds an asset's textures to 1.5 GB.
    max_vertices, max_faces : int
        Of one mesh, from the file's header or counts.
    max_bytes : int
        Bytes of one asset and every file it names, together.
    max_depth : int
        Nesting of a glTF's JSON and of its node hierarchy.
    max_json_bytes : int
        A glTF's JSON text (parsing takes some 20 times its size).
    max_references : int
        File names one asset gives, with repeats, over its files together (an OBJ's
        ``mtllib`` names, its MTL files' maps, a glTF's buffers and images): each costs a
        path resolution and a header read, in glshade and again in trimesh (about 1 ms),
        so 20,000 repeats of one name in a 300 kB MTL took 25 s.
    allow : tuple of pathlib.Path
        Folders besides the asset's own from which named files may be read.

    Examples
    --------
    >>> Limits(max_faces=10).check("max_faces", 12, "duck.obj: faces")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    glshade.limits.RefusedInput: duck.obj: faces: 12 exceeds the limit max_faces=10 (...)
    """

    max_texture_pixels: int = 64 * 2**20
    max_asset_texture_pixels: int = 128 * 2**20
    max_vertices: int = 2**25
    max_faces: int = 2**25
    max_bytes: int = 2**30
    max_depth: int = 64
    max_json_bytes: int = 2**23
    max_references: int = 4096
    allow: tuple[Path, ...] = field(default_factory=tuple)

    def check(self, name: str, value: int, what: str) -> None:
        """Raise when ``value`` exceeds the limit ``name`` (a field of this class).

        Parameters
        ----------
        name : str
            A budget, e.g. ``"max_faces"``.
        value : int
            What the asset asks for.
        what : str
            What the value is, for the message (``"duck.ply: header 'element face'"``).

        Raises
        ------
        RefusedInput
            ``value`` is past the limit; the message names it and the option raising it.
        """
        limit = getattr(self, name)
        if value > limit:
            raise RefusedInput(
                f"{what}: {value:,} exceeds the limit {name}={limit:,} "
                f"(raise it with glshade.limits.Limits({name}=...))"
            )

    def allowing(self, *folders: str | os.PathLike[str]) -> Limits:
        """The same limits with more allowed folders.

        Parameters
        ----------
        *folders : str or os.PathLike
            Resolved (symlinks followed) and added to ``allow``.

        Returns
        -------
        Limits
        """
        extra = tuple(Path(f).resolve() for f in folders)
        return dataclasses.replace(self, allow=self.allow + extra)


DEFAULT_LIMITS = Limits()


def confine(asset: str | os.PathLike[str], reference: str, limits: Limits = DEFAULT_LIMITS) -> Path:
    """The file a reference inside an asset names, confined to where it may be read.

    Parameters
    ----------
    asset : path
        The file holding the reference (an OBJ, MTL, glTF, manifest).
    reference : str
        The path or URI it names, relative to the asset's folder.
    limits : Limits
        ``limits.allow`` lists the other folders that may be read.

    Returns
    -------
    Path
        The resolved path (symlinks followed), inside the asset's folder or an allowed one:
        a regular file, or nothing yet (the caller says it is not found).

    Raises
    ------
    RefusedInput
        Naming the asset, the reference and the resolved path when it lies outside, or
        the scheme of a URI other than ``data:`` (which the caller decodes itself); a
        name with a NUL byte or past ``NAME_MAX`` or ``PATH_MAX`` bytes, a symlink loop,
        or something that is not a regular file (a FIFO, which would block its reader
        forever, a device such as /dev/zero, a directory, a socket).
    """
    asset = Path(asset)
    match = _SCHEME.match(reference)
    if match and len(match.group(1)) > 1:  # one letter: a Windows drive, not a scheme
        scheme = match.group(1).lower()
        raise RefusedInput(
            f"{asset.name}: refers to {reference[:80]!r}: {scheme}: URIs are not read "
            "(only files beside the asset and data: URIs)"
        )
    if "\x00" in reference:  # os.path would raise a bare ValueError naming nothing
        raise RefusedInput(f"{asset.name}: refers to {reference[:80]!r}: a name with a NUL byte")
    encoded = os.fsencode(reference)
    if len(encoded) > PATH_MAX or any(len(part) > NAME_MAX for part in encoded.split(b"/")):
        raise RefusedInput(
            f"{asset.name}: refers to {reference[:80]!r}... ({len(encoded):,} bytes): a name "
            f"longer than {NAME_MAX} bytes or a path longer than {PATH_MAX}"
        )
    try:
        resolved = (asset.resolve().parent / reference).resolve()
    except (RuntimeError, OSError) as exc:  # a symlink loop (RuntimeError before 3.13)
        raise RefusedInput(
            f"{asset.name}: refers to {reference!r}, which cannot be resolved ({exc})"
        ) from None
    roots = [asset.resolve().parent, *limits.allow]
    if not any(resolved.is_relative_to(root) for root in roots):
        raise RefusedInput(
            f"{asset.name}: refers to {reference!r}, which resolves to {resolved}, outside "
            f"the asset's folder (allow a folder with --allow-path)"
        )
    try:
        mode = resolved.stat().st_mode
    except (FileNotFoundError, NotADirectoryError):
        return resolved  # not there: the caller names what is missing
    except OSError as exc:  # a symlink loop, a name too long, no permission
        raise RefusedInput(
            f"{asset.name}: refers to {reference!r}, which cannot be read ({exc.strerror})"
        ) from None
    if not stat.S_ISREG(mode):
        raise RefusedInput(
            f"{asset.name}: refers to {reference!r}, which resolves to {resolved}, "
            f"{_file_kind(mode)}, not a regular file"
        )
    return resolved


#: Bounds on the names a reference may hold (Linux's): one component, and the whole.
NAME_MAX, PATH_MAX = 255, 4096


def check_input_file(path: str | os.PathLike[str]) -> None:
    """The file a user asked to load: a regular file, or missing (the caller says so).

    Parameters
    ----------
    path : path

    Raises
    ------
    RefusedInput
        Naming the path when it cannot be looked at (a name too long, a symlink loop, no
        permission) or is not a regular file (a FIFO, a device, a directory).
    """
    shown = str(path) if len(str(path)) <= 160 else f"{str(path)[:160]}..."
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return
    except OSError as exc:
        raise RefusedInput(f"path: {shown}: cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        raise RefusedInput(f"path: {shown} is {_file_kind(mode)}, not a regular file")


def open_regular(path: str | os.PathLike[str]) -> BinaryIO:
    """Open a file for reading only if it is a regular file when it is opened.

    ``confine`` looked at the file by its name; between that and the read, something
    else could be put there. Opened without blocking (a FIFO put there does not wait
    for a writer) and checked on the open descriptor (``fstat``), it is what is read.

    Parameters
    ----------
    path : path

    Returns
    -------
    BinaryIO
        Open for reading (blocking reads, as any file).

    Raises
    ------
    RefusedInput
        It is not a regular file (naming what it is).
    OSError
        It cannot be opened.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise RefusedInput(f"{Path(path).name} is {_file_kind(mode)}, not a regular file")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(path: str | os.PathLike[str]) -> bytes:
    """The bytes of a file that is regular when it is opened (``open_regular``).

    Parameters
    ----------
    path : path

    Returns
    -------
    bytes
    """
    with open_regular(path) as fh:
        return fh.read()


def _file_kind(mode: int) -> str:
    """What a non-regular file is, for a message."""
    kinds = [
        (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"), (stat.S_ISDIR, "a directory"),
        (stat.S_ISSOCK, "a socket"),
    ]  # fmt: skip
    return next((name for test, name in kinds if test(mode)), "a special file")


def _depth(value: Any, limit: int) -> int:
    """Nesting depth of a JSON value, iteratively (no recursion limit to hit)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        v, d = stack.pop()
        deepest = max(deepest, d)
        if d > limit:
            return d
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            stack.extend((x, d + 1) for x in v)
    return deepest


def _glb_chunks(path: Path, data: bytes) -> tuple[bytes, bytes]:
    """(JSON text, binary chunk) of a GLB, or (data, b'') of a .gltf."""
    if data[:4] != b"glTF":
        return data, b""
    if len(data) < 20:
        raise RefusedInput(f"path: {path.name} is a truncated GLB")
    length, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON" or 20 + length > len(data):
        raise RefusedInput(f"path: {path.name} has no valid GLB JSON chunk")
    text, rest = data[20 : 20 + length], data[20 + length :]
    binary = b""
    if len(rest) >= 8:
        n, kind = struct.unpack_from("<I4s", rest, 0)
        if kind == b"BIN\x00":
            binary = rest[8 : 8 + n]
    return text, binary


def _node_depth(path: Path, nodes: list[Any]) -> int:
    """Depth of the node hierarchy, each node visited once; a cycle is refused."""
    children = [n.get("children", []) if isinstance(n, dict) else [] for n in nodes]
    depth = [0] * len(nodes)
    state = [0] * len(nodes)  # 0 new, 1 on the stack, 2 done
    for root in range(len(nodes)):
        if state[root]:
            continue
        stack = [(root, 0)]
        state[root] = 1
        while stack:
            i, k = stack[-1]
            kids = children[i]
            if k < len(kids):
                stack[-1] = (i, k + 1)
                c = kids[k]
                if not isinstance(c, int) or not 0 <= c < len(nodes):
                    raise RefusedInput(f"path: {path.name}: node {i} has a bad child {c!r}")
                if state[c] == 1:
                    raise RefusedInput(f"path: {path.name}: the node hierarchy has a cycle")
                if state[c] == 0:
                    state[c] = 1
                    stack.append((c, 0))
            else:
                stack.pop()
                state[i] = 2
                depth[i] = 1 + max((depth[c] for c in kids), default=0)
    return max(depth, default=0)


def open_image(source: str | os.PathLike[str] | BinaryIO, name: str | None = None) -> Any:
    """Open an image with the PNG and JPEG decoders only (``IMAGE_FORMATS``).

    Pillow reads the header here; pixels are decoded on ``load()``. A file of any other
    format, whatever its name says, is not an image to glshade. A JPEG must hold at least
    one byte for every 64 of its 8 x 8 blocks (``jpeg_least_bytes``): the bytes its
    header's pixels need, at least, to be coded; fewer is a header without its data,
    which the decoder would fill in (629 bytes claiming 8000 x 8000 pixels took 950 MB).

    Parameters
    ----------
    source : path or binary file object
        The image file, or its bytes (``io.BytesIO``).
    name : str, optional
        What to call it in errors (default: the file's name, else "image").

    Returns
    -------
    PIL.Image.Image
        Opened, not yet decoded.

    Raises
    ------
    RefusedInput
        A decompression bomb by Pillow's own measure; a JPEG of fewer bytes than its
        pixels need.
    OSError
        Not a PNG or JPEG file (``PIL.UnidentifiedImageError``), or unreadable.
    """
    from PIL import Image as PILImage

    given = getattr(source, "name", source)  # a path, a file's name or its descriptor
    shown = name or (Path(given).name if isinstance(given, (str, os.PathLike)) else "image")
    try:
        with warnings.catch_warnings():  # sizes are checked against glshade's own limits
            warnings.simplefilter("ignore", PILImage.DecompressionBombWarning)
            image = PILImage.open(source, formats=IMAGE_FORMATS)
    except PILImage.DecompressionBombError as exc:
        raise RefusedInput(f"{shown}: refused as a decompression bomb ({exc})") from exc
    if image.format == "JPEG":
        width, height = image.size
        least, held = jpeg_least_bytes(width, height), _source_bytes(source)
        if held < least:
            image.close()
            raise RefusedInput(
                f"{shown}: a JPEG of {width} x {height} pixels holds {held:,} bytes, fewer "
                f"than the {least:,} its pixels need at least (one byte for 64 blocks of "
                "8 x 8): a header without its image data"
            )
    return image


def jpeg_least_bytes(width: int, height: int) -> int:
    """The fewest bytes a JPEG of width x height pixels can hold: one bit for each 8 x 8
    block of its full-resolution component, which Huffman coding, baseline or
    progressive, spends at least on each block's DC term (a flat 8000 x 8000 image at
    quality 1, progressive and optimised, takes 375,283 bytes; this bound is 125,000).

    Parameters
    ----------
    width, height : int
        From the header.

    Returns
    -------
    int

    Examples
    --------
    >>> jpeg_least_bytes(8000, 8000)
    125000
    """
    return (-(-width // 8) * -(-height // 8)) // 8


def _source_bytes(source: str | os.PathLike[str] | BinaryIO) -> int:
    """The size of an image file, or of a file object's bytes (its place kept)."""
    if isinstance(source, (str, os.PathLike)):
        return os.stat(source).st_size
    at = source.tell()
    try:
        return source.seek(0, os.SEEK_END)
    finally:
        source.seek(at)


def is_image_data(data: bytes) -> bool:
    """Whether ``data`` starts with the signature of a format in ``IMAGE_FORMATS``.

    Parameters
    ----------
    data : bytes
        A file's first bytes.

    Returns
    -------
    bool
    """
    return data.startswith(_IMAGE_SIGNATURES)


class AssetBudget:
    """What one asset reads, all its files and images together.

    Every file it names counts once (by its resolved path) against ``max_bytes``, with
    the asset itself; every image's width x height, from its header, against
    ``max_texture_pixels`` and, summed over the asset's distinct images, against
    ``max_asset_texture_pixels``. Each is checked before the file is read or decoded.

    Parameters
    ----------
    asset : path
        The file being loaded (its size is counted at once).
    limits : Limits

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.NamedTemporaryFile(suffix=".obj") as f:
    ...     budget = AssetBudget(f.name, Limits(max_asset_texture_pixels=100))
    ...     budget.add_image("a.png", "a.png", 8, 8)
    ...     budget.add_image("b.png", "b.png", 8, 8)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    glshade.limits.RefusedInput: ...: 128 exceeds the limit max_asset_texture_pixels=100 (...)
    """

    def __init__(self, asset: str | os.PathLike[str], limits: Limits = DEFAULT_LIMITS) -> None:
        self.asset, self.limits = Path(asset), limits
        self.bytes = self.asset.stat().st_size
        self.pixels = 0
        self.references = 0
        self._files: set[Path] = {self.asset.resolve()}
        self._images: set[object] = set()
        limits.check("max_bytes", self.bytes, f"{self.asset.name}: file size")

    def add_references(self, count: int, where: str) -> None:
        """Count file names the asset gives (each, repeats too), before any is resolved.

        Parameters
        ----------
        count : int
            Names given at ``where``.
        where : str
            The file that gives them, for the message.

        Raises
        ------
        RefusedInput
            The asset's names together are past ``max_references``.
        """
        self.references += count
        self.limits.check(
            "max_references", self.references, f"{self.asset.name}: file names (at {where})"
        )

    def add_file(self, path: Path) -> int:
        """Count a file the asset names (once), before it is read.

        Parameters
        ----------
        path : pathlib.Path
            Resolved (``confine``'s result), an existing regular file.

        Returns
        -------
        int
            Its size in bytes.

        Raises
        ------
        RefusedInput
            The asset's files together are past ``max_bytes``.
        """
        size = path.stat().st_size
        if path not in self._files:
            self._files.add(path)
            self.bytes += size
            self.limits.check(
                "max_bytes", self.bytes, f"{self.asset.name}: bytes with the files it names "
                f"(at {path.name}, {size:,} bytes)"
            )  # fmt: skip
        return size

    def add_image(self, key: object, name: str, width: int, height: int) -> None:
        """Count an image's pixels (once per ``key``), from its header, before decoding.

        Parameters
        ----------
        key : hashable
            What identifies the image (its resolved path, or its place in the asset).
        name : str
            What to call it in the message.
        width, height : int
            From its header.

        Raises
        ------
        RefusedInput
            Past ``max_texture_pixels``, or the asset's images together past
            ``max_asset_texture_pixels``.
        """
        pixels = width * height
        self.limits.check("max_texture_pixels", pixels, f"{name}: {width} x {height} pixels")
        if key not in self._images:
            self._images.add(key)
            self.pixels += pixels
            self.limits.check(
                "max_asset_texture_pixels", self.pixels,
                f"{self.asset.name}: pixels of all its images (at {name}, {width} x {height})",
            )  # fmt: skip


def image_size(data: bytes | Path, name: str | None = None) -> tuple[int, int] | None:
    """An image's (width, height) from its header, or None when it is not a PNG or JPEG.

    Parameters
    ----------
    data : bytes or pathlib.Path
        The image's bytes, or its file: only the header is read (a PNG's first 33
        bytes; a JPEG's markers up to its frame header, which EXIF or ICC data can put
        past the first 64 kB).
    name : str, optional
        What to call it in errors (default: a file's name, else "image").

    Returns
    -------
    (int, int) or None
    """
    if name is None and isinstance(data, Path):
        name = data.name
    try:
        with io.BytesIO(data) if isinstance(data, bytes) else open_regular(data) as fh:
            with open_image(fh, name) as im:
                width, height = im.size
    except RefusedInput:
        raise
    except OSError:
        return None  # not a PNG or JPEG: the loader refuses it when it reads it as a texture
    return int(width), int(height)


def _image_header(name: str, data: bytes, budget: AssetBudget, key: object) -> None:
    """Check an embedded image's size from its header bytes."""
    size = image_size(data, name)
    if size is not None:
        budget.add_image(key, name, *size)


def gltf_uri_file(asset: Path, uri: str, limits: Limits) -> Path:
    """The file a glTF ``uri`` names: percent-decoded (as the loader reads it), then
    confined (``confine``).

    Parameters
    ----------
    asset : pathlib.Path
        The glTF file.
    uri : str
        Not a ``data:`` URI.
    limits : Limits

    Returns
    -------
    pathlib.Path
    """
    from urllib.parse import unquote

    return confine(asset, unquote(uri), limits)


#: An accessor without a bufferView is all zeros (glTF 2.0 3.6.2.3): it costs memory no
#: file bytes back, so glshade reads at most this many of its elements.
ZERO_ACCESSOR_MAX = 2**16

_COMPONENT_SIZE = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_TYPE_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def _whole(value: Any, what: str) -> int:
    """A glTF integer property: a non-negative JSON integer (not Infinity, 1e30 or -1)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise RefusedInput(f"{what}: {value!r} is not a non-negative integer")
    return value


def _check_gltf(path: Path, data: bytes, limits: Limits) -> None:
    text, binary = _glb_chunks(path, data)
    limits.check("max_json_bytes", len(text), f"{path.name}: JSON bytes")
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise RefusedInput(f"path: {path.name} holds no valid glTF JSON ({exc})") from exc
    if not isinstance(doc, dict):
        raise RefusedInput(f"path: {path.name} holds no glTF object")
    try:
        _check_gltf_doc(path, doc, binary, data[:4] == b"glTF", limits)
    except (TypeError, AttributeError, KeyError, IndexError, ValueError, OverflowError) as exc:
        if isinstance(exc, RefusedInput):
            raise
        raise RefusedInput(f"path: {path.name}: malformed glTF ({exc})") from exc


def _check_gltf_doc(
    path: Path, doc: dict[str, Any], binary: bytes, glb: bool, limits: Limits
) -> None:
    limits.check("max_depth", _depth(doc, limits.max_depth), f"{path.name}: JSON nesting")
    limits.check(
        "max_depth", _node_depth(path, list(doc.get("nodes", []))), f"{path.name}: node nesting"
    )
    budget = AssetBudget(path, limits)
    budget.add_references(len(doc.get("buffers", [])) + len(doc.get("images", [])), path.name)
    sizes: list[int | None] = []  # the bytes each buffer really holds (None: not found)
    held: list[bytes | Path | None] = []  # where they are: in memory, in a file
    for b, entry in enumerate(doc.get("buffers", [])):
        _whole(entry.get("byteLength", 0), f"{path.name}: buffers[{b}].byteLength")
        uri = entry.get("uri")
        if isinstance(uri, str) and uri.startswith("data:"):  # within max_json_bytes
            held.append(base64.b64decode(uri.split(",", 1)[1]) if "," in uri else b"")
        elif isinstance(uri, str):
            target = gltf_uri_file(path, uri, limits)
            held.append(target if target.is_file() else None)
        else:
            held.append(binary if glb and b == 0 else b"")
        source = held[-1]
        sizes.append(budget.add_file(source) if isinstance(source, Path) else _size_of(source))
    views = doc.get("bufferViews", [])
    for v, view in enumerate(views):
        what = f"{path.name}: bufferViews[{v}]"
        buffer = _whole(view["buffer"], f"{what}.buffer")
        end = _whole(view.get("byteOffset", 0), f"{what}.byteOffset") + _whole(
            view["byteLength"], f"{what}.byteLength"
        )
        if "byteStride" in view and _whole(view["byteStride"], f"{what}.byteStride") == 0:
            raise RefusedInput(f"{what}.byteStride: 0 is not a stride")
        holds = sizes[buffer]
        if holds is not None and end > holds:
            raise RefusedInput(
                f"{what}: ends at byte {end:,}, past the {holds:,} bytes buffers[{buffer}] holds"
            )
    for a, accessor in enumerate(doc.get("accessors", [])):
        _check_accessor(path, a, accessor, views, limits)
    for k, image in enumerate(doc.get("images", [])):
        name = f"{path.name}: images[{k}]"
        uri = image.get("uri")
        if isinstance(uri, str) and uri.startswith("data:"):  # within max_json_bytes
            data = uri.split(",", 1)[1] if "," in uri else ""
            _image_header(name, base64.b64decode(data + "=" * (-len(data) % 4)), budget, k)
        elif isinstance(uri, str):
            target = gltf_uri_file(path, uri, limits)
            if target.is_file():
                budget.add_file(target)
                size = image_size(target)
                if size is None:
                    raise RefusedInput(f"{name}: {target.name} is not a PNG or JPEG image")
                budget.add_image(target, target.name, *size)
        elif "bufferView" in image:
            view = views[_whole(image["bufferView"], f"{name}.bufferView")]
            source = held[view["buffer"]]
            start, length = int(view.get("byteOffset", 0)), int(view["byteLength"])
            embedded = _read_range(source, start, min(length, 1 << 16))
            if is_image_data(embedded) and image_size(embedded) is None:
                embedded = _read_range(source, start, length)  # a JPEG's markers run long
            _image_header(name, embedded, budget, k)


def _size_of(source: bytes | None) -> int | None:
    return None if source is None else len(source)


def _read_range(source: bytes | Path | None, start: int, length: int) -> bytes:
    """Bytes [start, start + length) of a buffer in memory or in a file."""
    if source is None:
        return b""
    if isinstance(source, bytes):
        return source[start : start + length]
    with open_regular(source) as fh:
        fh.seek(start)
        return fh.read(length)


def _check_accessor(
    path: Path, index: int, accessor: dict[str, Any], views: list[Any], limits: Limits
) -> None:
    """An accessor's elements lie inside its bufferView, or are few zeros (no bufferView)."""
    what = f"{path.name}: accessors[{index}]"
    count = _whole(accessor["count"], f"{what}.count")
    limits.check("max_vertices", count, f"{path.name}: an accessor's count")
    if "sparse" in accessor:
        return  # the loader refuses sparse accessors before it allocates
    if "bufferView" not in accessor:
        if count > ZERO_ACCESSOR_MAX:
            raise RefusedInput(
                f"{what}: {count:,} elements and no bufferView (all zeros, no data behind "
                f"them): glshade reads at most {ZERO_ACCESSOR_MAX:,}"
            )
        return
    view = views[_whole(accessor["bufferView"], f"{what}.bufferView")]
    size = _COMPONENT_SIZE[accessor["componentType"]]
    item = size * _TYPE_WIDTH[accessor["type"]]
    stride = view.get("byteStride") or item
    if stride < item:
        raise RefusedInput(f"{what}: byteStride {stride} is less than its element's {item} bytes")
    offset = _whole(accessor.get("byteOffset", 0), f"{what}.byteOffset")
    end = offset + stride * (count - 1) + item if count else 0
    if end > view["byteLength"]:
        raise RefusedInput(
            f"{what}: {count:,} elements of {item} bytes need {end:,} bytes, past its "
            f"bufferView's {view['byteLength']:,}"
        )


def _check_ply(path: Path, data: bytes, limits: Limits) -> None:
    end = data.find(b"end_header")
    if end < 0:
        return  # not a PLY header we can read: the loader reports it
    for line in data[:end].decode("ascii", "replace").splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "element" and parts[2].isdigit():
            name = {"vertex": "max_vertices", "face": "max_faces"}.get(parts[1])
            if name:
                limits.check(name, int(parts[2]), f"{path.name}: header 'element {parts[1]}'")


def _check_stl(path: Path, data: bytes, limits: Limits) -> None:
    if len(data) >= 84 and not data[:5].lower().startswith(b"solid"):
        (count,) = struct.unpack_from("<I", data, 80)
        limits.check("max_faces", count, f"{path.name}: header triangle count")
    else:
        limits.check("max_faces", data.count(b"facet normal"), f"{path.name}: facets")


def _check_off(path: Path, data: bytes, limits: Limits) -> None:
    lines = [ln for ln in data[:4096].decode("ascii", "replace").splitlines() if ln.strip()]
    words = " ".join(lines[:2]).replace("OFF", " ").split()
    if len(words) >= 2 and words[0].isdigit() and words[1].isdigit():
        limits.check("max_vertices", int(words[0]), f"{path.name}: header vertex count")
        limits.check("max_faces", int(words[1]), f"{path.name}: header face count")


def _check_obj(path: Path, data: bytes, limits: Limits) -> None:
    data = b"\n" + data
    limits.check("max_vertices", data.count(b"\nv "), f"{path.name}: 'v' lines")
    triangles = sum(
        max(len(m.group(1).split()) - 2, 0) for m in re.finditer(rb"\nf[ \t]+([^\n]*)", data)
    )  # a polygon of k corners is k - 2 triangles
    limits.check("max_faces", triangles, f"{path.name}: triangles of its 'f' lines")
    libraries = list(re.finditer(rb"^[ \t]*mtllib[ \t]+(.+?)[ \t]*$", data, re.MULTILINE))
    limits.check("max_references", len(libraries), f"{path.name}: mtllib lines")
    for match in libraries:
        confine(path, match.group(1).decode("utf-8", "replace"), limits)


_CHECKS = {
    ".ply": _check_ply,
    ".stl": _check_stl,
    ".off": _check_off,
    ".obj": _check_obj,
    ".glb": _check_gltf,
    ".gltf": _check_gltf,
}


def check_mesh_file(path: str | os.PathLike[str], limits: Limits = DEFAULT_LIMITS) -> None:
    """Check a mesh file before a loader reads it.

    Parameters
    ----------
    path : path
        An OBJ, PLY, STL, OFF, GLB or glTF file; others (archives included) are refused.
    limits : Limits

    Raises
    ------
    RefusedInput
        Naming the limit, the value and the option that raises it, or the file a
        reference in it names outside its folder.
    """
    path = Path(path)
    check = _CHECKS.get(path.suffix.lower())
    if check is None:
        raise RefusedInput(
            f"path: {path.name}: not a mesh format glshade reads "
            f"({', '.join(s.lstrip('.') for s in _CHECKS)})"
        )
    limits.check("max_bytes", path.stat().st_size, f"{path.name}: file size")
    with open(path, "rb") as fh:
        check(path, fh.read(), limits)


def check_counts(name: str, vertices: int, faces: int, limits: Limits = DEFAULT_LIMITS) -> None:
    """The backstop after loading: the counts a loader produced.

    Parameters
    ----------
    name : str
        The file, for the message.
    vertices, faces : int
        What was loaded, all objects together.
    limits : Limits

    Raises
    ------
    RefusedInput
        Past ``max_vertices`` or ``max_faces``.
    """
    limits.check("max_vertices", vertices, f"{name}: vertices loaded")
    limits.check("max_faces", faces, f"{name}: faces loaded")


def check_image_file(
    path: str | os.PathLike[str], limits: Limits = DEFAULT_LIMITS
) -> tuple[int, int]:
    """Check an image's width x height from its header; nothing is decoded.

    Parameters
    ----------
    path : path
    limits : Limits

    Returns
    -------
    (int, int)
        Its width and height.

    Raises
    ------
    RefusedInput
        Past ``max_texture_pixels`` or ``max_bytes``, or a decompression bomb by Pillow's
        own measure.
    ValueError
        Not a PNG or JPEG file (the only images glshade decodes).
    """
    path = Path(path)
    limits.check("max_bytes", path.stat().st_size, f"{path.name}: file size")
    size = image_size(path)  # reads the header only
    if size is None:
        raise ValueError(f"path: {path.name} is not a PNG or JPEG image")
    width, height = size
    limits.check("max_texture_pixels", width * height, f"{path.name}: {width} x {height} pixels")
    return size


def trimesh_resolver(
    asset: str | os.PathLike[str],
    limits: Limits = DEFAULT_LIMITS,
    text: Iterable[str | os.PathLike[str]] = (),
    budget: AssetBudget | None = None,
    rewrite: Callable[[bytes], bytes] | None = None,
) -> Any:
    """A trimesh resolver for the files an asset names (MTL libraries, textures) that
    confines them (``confine``), counts their bytes and their images' pixels against
    ``limits`` (``AssetBudget``), and hands trimesh only PNG and JPEG images (header
    checked) and the text files in ``text``: trimesh decodes the images it is given with
    Pillow's full plugin set, so any other file is refused before trimesh sees it.
    trimesh swallows a resolver's errors for textures (it warns and drops them), so each
    refusal is also kept in ``refused``: the caller raises the first after loading
    (``raise_refused``).

    Parameters
    ----------
    asset : str or os.PathLike
        The file being loaded; named files resolve relative to its folder.
    limits : Limits
    text : iterable of paths
        Files that are not images and may be handed over as they are: an OBJ's MTL
        libraries, which glshade has confined and read itself.
    budget : AssetBudget, optional
        What the asset has read so far (a new one by default); a file counted there
        already is not counted again.
    rewrite : callable, optional
        What trimesh is handed of each file of ``text``: ``rewrite(its bytes)``.

    Returns
    -------
    trimesh.resolvers.FilePathResolver
        Its ``get(name)`` raises RefusedInput for a file refused; ``raise_refused()``
        raises the first refusal again.
    """
    from trimesh.resolvers import FilePathResolver

    source = Path(asset)
    texts = {Path(t).resolve() for t in text}
    spent = budget if budget is not None else AssetBudget(source, limits)

    class ConfinedResolver(FilePathResolver):
        def __init__(self) -> None:
            super().__init__(str(source))
            self.budget = spent
            self.refused: list[RefusedInput] = []

        def get(self, name: str) -> bytes:
            try:
                target = confine(source, name, limits)
                self.budget.add_file(target)
                data = read_regular(target)
                size = image_size(data) if is_image_data(data) else None  # headers only
                if size is not None:
                    self.budget.add_image(target, target.name, *size)
                elif target not in texts:
                    raise RefusedInput(
                        f"{name}: not a PNG or JPEG image (glshade decodes no other format)"
                    )
                elif rewrite is not None:
                    data = rewrite(data)
            except RefusedInput as exc:
                self.refused.append(exc)
                raise
            return data

        def raise_refused(self) -> None:
            if self.refused:
                raise self.refused[0]

    return ConfinedResolver()
