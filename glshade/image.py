"""The one result type both renderers return, and atomic image writing."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Image", "to_uint8", "write_png", "atomic_write"]


def to_uint8(color: np.ndarray) -> np.ndarray:
    """SPEC section 4: round(clamp(colour, 0, 1) * 255), no gamma."""
    return np.rint(np.clip(color, 0.0, 1.0) * 255.0).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class Image:
    """A rendered image, row 0 at the top.

    color: (M, N, 3) float32, unclamped; background pixels hold bC.
    mask: (M, N) bool, True where a triangle covers the pixel centre.
    depth: (M, N) float32 camera-space z of covered pixels, 0 on the background.
    info: what was rendered (options, backend, timings) for reports.
    """

    color: np.ndarray
    mask: np.ndarray
    depth: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.mask.shape
        return rows, cols

    def to_uint8(self) -> np.ndarray:
        """(M, N, 3) uint8, SPEC section 4's 8-bit output."""
        return to_uint8(self.color)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the 8-bit colour image as PNG, atomically."""
        return write_png(path, self.to_uint8())


def atomic_write(path: str | os.PathLike[str], write: Any, suffix: str = "") -> Path:
    """Call write(tmp_path) for a temporary file beside ``path``, then rename it into place.

    A failure or interruption leaves no partial file at ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=suffix or path.suffix, dir=path.parent
    )
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_png(path: str | os.PathLike[str], pixels: np.ndarray) -> Path:
    """Write (M, N, 3) or (M, N) uint8 pixels as PNG, atomically."""
    from PIL import Image as PILImage

    pixels = np.ascontiguousarray(pixels)
    if pixels.dtype != np.uint8:
        raise ValueError(f"pixels: expected uint8, got {pixels.dtype}")
    return atomic_write(path, lambda tmp: PILImage.fromarray(pixels).save(tmp, format="PNG"))
