"""The renderers glshade has, by name: ``"gl"`` (GLSL on a headless OpenGL context) and
``"reference"`` (the CPU reference in NumPy, float64). Every place that makes a renderer
(the Python API, the CLI, the batch workers, the shader check, the benchmarks, the
doctor) goes through ``make_backend``, so a new back end is one ``register`` call and
one module. Nothing is imported until a back end is made: ``import glshade`` does not
load moderngl.

A back end renders a Scene to the same ``Image`` as every other (SPEC section 2's
pixels, section 4's colours), so parity is a comparison of two of them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol, Unpack

if TYPE_CHECKING:
    import numpy as np

    from .gl.renderer import Renderer
    from .image import Image
    from .scene import RenderKwargs, RenderOptions, Scene

__all__ = ["Backend", "register", "names", "make_backend", "make_gl", "shared_backend"]


class Backend(Protocol):
    """What a back end offers: the renderer's ``render``, ``render_uint8``, ``release``
    and ``limits``, and its registry ``name``."""

    name: str

    def render(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        model: Any = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> Image:
        """Render a scene (RenderOptions fields as keyword arguments).

        Parameters
        ----------
        scene : Scene
        options : RenderOptions, optional
        model : ShadingModel, optional
            The user's GLSL lighting in place of glshade's.
        **kwargs
            RenderOptions fields, typed (``glshade.scene.RenderKwargs``); a back end may
            take its own too (``out``, ``split``).

        Returns
        -------
        Image
        """
        ...

    def render_uint8(
        self, scene: Scene, options: RenderOptions | None = None, **kwargs: Unpack[RenderKwargs]
    ) -> np.ndarray:
        """Render a scene's colour as (M, N, 3) uint8: ``render(...).to_uint8()``.

        Parameters
        ----------
        scene : Scene
        options : RenderOptions, optional
        **kwargs
            RenderOptions fields.

        Returns
        -------
        numpy.ndarray
        """
        ...

    def release(self) -> None:
        """Free what the back end holds (a GL context, its buffers)."""
        ...

    def limits(self) -> dict[str, Any]:
        """The back end's limits: what a scene or option may not exceed on it.

        Returns
        -------
        dict of str to Any
        """
        ...


_FACTORIES: dict[str, Callable[..., Backend]] = {}
_SHARED: dict[str, Backend] = {}


def register(name: str, factory: Callable[..., Backend]) -> None:
    """Make a back end known by ``name``.

    Parameters
    ----------
    name : str
        What ``make_backend`` and the CLI's ``--backend`` call it.
    factory : callable
        Called with ``make_backend``'s keyword arguments; returns the back end.
    """
    _FACTORIES[name] = factory


def names() -> tuple[str, ...]:
    """The registered back ends, in the order they were registered.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> names()
    ('gl', 'reference')
    """
    return tuple(_FACTORIES)


def make_backend(name: str = "gl", **kwargs: Any) -> Backend:
    """A new back end.

    Parameters
    ----------
    name : str
        One of ``names()``.
    **kwargs
        The back end's own arguments: for ``"gl"``, ``Renderer``'s (``platform``,
        ``device_index``, ``reversed_z``); ``"reference"`` takes none.

    Returns
    -------
    Backend

    Raises
    ------
    ValueError
        An unknown name.
    GLContextError
        ``"gl"`` where no OpenGL context can be made.
    """
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f"backend: expected one of {', '.join(names())}, got {name!r}") from None
    return factory(**kwargs)


def make_gl(**kwargs: Any) -> Renderer:
    """``make_backend("gl", **kwargs)``, typed as the Renderer it is, for the code that
    needs the GL renderer's own methods (the shader check, the doctor, the benchmarks).

    Parameters
    ----------
    **kwargs
        ``Renderer``'s arguments (``platform``, ``device_index``, ``reversed_z``).

    Returns
    -------
    Renderer

    Raises
    ------
    GLContextError
        Where no OpenGL context can be made.
    """
    from .gl.renderer import Renderer

    renderer = make_backend("gl", **kwargs)
    assert isinstance(renderer, Renderer)
    return renderer


def shared_backend(name: str = "gl") -> Backend:
    """The process-wide back end of that name, made on first use (``glshade.render``'s).

    Parameters
    ----------
    name : str
        One of ``names()``.

    Returns
    -------
    Backend
    """
    if name not in _SHARED:
        _SHARED[name] = make_backend(name)
    return _SHARED[name]


def _gl(**kwargs: Any) -> Backend:
    from .gl.renderer import Renderer

    return Renderer(**kwargs)


def _reference(**kwargs: Any) -> Backend:
    from .reference.render import ReferenceRenderer

    return ReferenceRenderer(**kwargs)


register("gl", _gl)
register("reference", _reference)
