"""The GPU path: headless contexts, shader assembly and the Renderer."""

from .context import PLATFORMS, GLContextError, create_context
from .program import assemble, program_defines, shader_sources
from .renderer import Renderer

__all__ = [
    "PLATFORMS",
    "GLContextError",
    "Renderer",
    "assemble",
    "create_context",
    "program_defines",
    "shader_sources",
]
