"""Optional dependencies: a command that needs an extra checks for it before any work."""

from __future__ import annotations

import importlib.util

__all__ = ["MissingExtraError", "require_extra"]


class MissingExtraError(ImportError):
    """A command needs an optional dependency that is not installed; the message says
    which extra installs it."""


def require_extra(module: str, extra: str, command: str) -> None:
    """Raise MissingExtraError unless ``module`` can be imported.

    Parameters
    ----------
    module : str
        The top-level module the command imports, e.g. ``"matplotlib"``.
    extra : str
        The glshade extra that installs it, e.g. ``"bench"``.
    command : str
        What needs it, for the message, e.g. ``"glshade bench"``.

    Raises
    ------
    MissingExtraError
        When ``module`` is not installed.

    Examples
    --------
    >>> require_extra("numpy", "test", "this example")
    >>> require_extra("no_such_module_x", "bench", "glshade bench")
    Traceback (most recent call last):
    ...
    glshade.extras.MissingExtraError: glshade bench needs no_such_module_x, which is not installed: pip install 'glshade[bench]'
    """  # noqa: E501
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a module set to None in sys.modules, or broken
        found = False
    if not found:
        raise MissingExtraError(
            f"{command} needs {module}, which is not installed: pip install 'glshade[{extra}]'"
        )
