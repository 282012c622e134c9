"""The CPU reference renderer (NumPy float64): clip, rasterise, interpolate, shade."""

from .render import ambiguous_pixels, render_reference

__all__ = ["ambiguous_pixels", "render_reference"]
