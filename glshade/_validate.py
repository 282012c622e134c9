"""Argument checks shared by the scene dataclasses: each names the argument it rejects."""

from __future__ import annotations

from typing import Any

import numpy as np


def frozen(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only (so renderers may cache by identity)."""
    a.flags.writeable = False
    return a


def as_float_array(value: Any, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Copy ``value`` into a read-only C-ordered float64 array of ``shape`` (None: any).

    Raises ValueError naming ``name`` for a wrong shape, a non-numeric value, NaN or Inf.
    """
    try:
        a = np.array(value, dtype=np.float64, order="C", copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers, got {type(value).__name__}") from exc
    if a.ndim != len(shape) or any(
        s is not None and s != d for s, d in zip(shape, a.shape, strict=True)
    ):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf")
    return frozen(a)


def as_scalar(value: Any, name: str) -> float:
    """One finite number, or a ValueError naming ``name``."""
    try:
        v = float(np.asarray(value, dtype=np.float64).reshape(()))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected one number, got {value!r}") from exc
    if not np.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v}")
    return v


def as_positive_int(v: Any, name: str) -> int:
    """A positive integer (a whole float or a one-element array is accepted)."""
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if isinstance(v, np.ndarray) and v.size == 1:
        v = v.reshape(()).item()
    if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
        raise ValueError(f"{name}: must be a positive integer, got {v!r}")
    return int(v)


def object_indices(indices: Any, n: int, name: str = "indices") -> list[int]:
    """``indices`` as a list of ints, each one of ``n`` objects; else ValueError naming
    ``name``."""
    out = []
    for k in indices:
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k < n:
            raise ValueError(f"{name}: {k!r} is not an object of this scene (it has {n})")
        out.append(int(k))
    return out


def is_rotation(a: np.ndarray, atol: float = 1e-6) -> bool:
    """True when the (3, 3) ``a`` is a rotation: orthonormal within ``atol``, det +1."""
    return bool(np.allclose(a @ a.T, np.eye(3), atol=atol) and np.linalg.det(a) > 0)


_CORNER_PICK = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool)


def box_corners(bounds: np.ndarray) -> np.ndarray:
    """(..., 8, 3) the corners of each box ``bounds`` = [min, max] (..., 2, 3)."""
    b = np.asarray(bounds, dtype=np.float64)
    return np.where(_CORNER_PICK, b[..., 1:2, :], b[..., 0:1, :])
