"""The CPU reference renderer (NumPy float64): clip, rasterise, interpolate, shade."""

from .render import render_reference

__all__ = ["render_reference"]
