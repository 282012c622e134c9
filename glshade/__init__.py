"""glshade: Phong lighting, Gouraud and Phong shading, rendered headlessly in GLSL.

Both renderers, the GPU's (``glshade.render``) and the CPU reference's
(``glshade.render_reference``), implement one rendering contract, ``docs/spec.md`` in the
repository and the sdist. Throughout the package, "SPEC section N" means section N of
docs/spec.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Unpack

from . import backends, camera, data, lighting, normals
from ._version import __version__ as __version__
from .compare import Comparison, compare
from .compose import default_lights, from_pyrender, load_scene, make_scene
from .demo import demo_scene
from .image import Image
from .loaders import UnrenderedWarning, load_mat, load_mesh
from .model import ShadingModel
from .normals import vertex_normals
from .notebook import probe, show
from .reference import render_reference
from .scene import (
    Camera,
    DirectionalLight,
    Material,
    Mesh,
    Object,
    PointLight,
    RenderKwargs,
    RenderOptions,
    Scene,
    SpotLight,
    Texture,
)

if TYPE_CHECKING:  # loaded on first use, so that "import glshade" does not load moderngl
    from .gl import GLContextError, Renderer


def __getattr__(name: str) -> Any:
    if name in ("Renderer", "GLContextError"):
        from . import gl

        return getattr(gl, name)
    raise AttributeError(f"module 'glshade' has no attribute {name!r}")


__all__ = [
    "Camera",
    "Comparison",
    "DirectionalLight",
    "GLContextError",
    "Image",
    "Material",
    "Mesh",
    "Object",
    "PointLight",
    "RenderKwargs",
    "RenderOptions",
    "Renderer",
    "Scene",
    "ShadingModel",
    "SpotLight",
    "Texture",
    "UnrenderedWarning",
    "backends",
    "camera",
    "compare",
    "data",
    "default_lights",
    "demo_scene",
    "from_pyrender",
    "lighting",
    "load_mat",
    "load_mesh",
    "load_scene",
    "make_scene",
    "normals",
    "probe",
    "render",
    "render_reference",
    "show",
    "vertex_normals",
]


def render(
    scene: Scene,
    options: RenderOptions | None = None,
    *,
    model: ShadingModel | None = None,
    **kwargs: Unpack[RenderKwargs],
) -> Image:
    """Render ``scene`` on the GPU with a process-wide Renderer made on first use.

    Parameters
    ----------
    scene : Scene
        Mesh, camera, lights, ambient light and background, world space.
    options : RenderOptions, optional
        How to render; default ``RenderOptions()`` (Phong shading, all terms).
    model : ShadingModel, optional
        The user's GLSL lighting in place of glshade's.
    **kwargs
        RenderOptions fields that override ``options``: shading, terms, preset,
        attenuation, ... (typed as ``RenderKwargs``: mypy names a misspelt one).

    Returns
    -------
    Image
        (M, N) pixels, row 0 at the top: ``color`` (M, N, 3) float32 unclamped, ``mask``,
        ``depth``.

    Raises
    ------
    ValueError
        For a bad option (the message names it).
    GLContextError
        When no OpenGL context can be made; ``glshade doctor`` says what to install.

    Examples
    --------
    >>> image = render(demo_scene(24, 32), shading="gouraud")
    >>> image.shape, image.color.dtype.name, bool(image.mask.any())
    ((24, 32), 'float32', True)
    """
    return backends.shared_backend("gl").render(scene, options, model=model, **kwargs)
