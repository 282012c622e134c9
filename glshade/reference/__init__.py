"""The CPU reference renderer (NumPy float64): clip, rasterise, interpolate, shade."""

from .render import ambiguous_pixels, as_rendered, render_reference

__all__ = ["ambiguous_pixels", "as_rendered", "render_reference"]
