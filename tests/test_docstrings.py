"""Every public callable of glshade has a numpydoc docstring that names its parameters.

Public: a function or class, or a method of such a class, whose name has no leading
underscore, found in ``glshade.__all__`` or in a module of the package whose dotted name
has no part with a leading underscore, and defined in such a module (names imported from
other packages, or from glshade's private modules, are checked where they are defined, or
not at all). A callable whose signature has parameters other than self/cls needs a
numpydoc ``Parameters`` section (``Parameters`` over a line of dashes) whose entries name
every one of them; ``*args`` and ``**kwargs`` are named as such. For a class, the class
docstring or its own ``__init__``'s may hold the section, and a dataclass or NamedTuple may
document its fields in an ``Attributes`` section instead (the signature such a class makes
up as its ``__doc__`` when it has none is no docstring). A class whose constructor is not
glshade's (an exception's, a Protocol's) needs a docstring only.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re
from collections.abc import Callable, Iterator
from types import ModuleType
from typing import Any

import glshade

# Kept tiny: each entry says why it needs no Parameters section.
EXEMPT: dict[str, str] = {}

_SECTION = re.compile(r"^(\w[\w ]*)\n-{3,}\s*$", re.M)


def _private(module_name: str) -> bool:
    return any(part.startswith("_") for part in module_name.split("."))


def public_modules() -> Iterator[ModuleType]:
    yield glshade
    for info in pkgutil.walk_packages(glshade.__path__, "glshade."):
        if not _private(info.name):
            yield importlib.import_module(info.name)


def _ours(obj: Any) -> bool:
    module = getattr(obj, "__module__", None) or ""
    return (module == "glshade" or module.startswith("glshade.")) and not _private(module)


def public_callables() -> dict[str, Any]:
    """Qualified name -> function, class or method, each once."""
    found: dict[str, Any] = {}
    tops: list[Any] = []
    for module in public_modules():
        names = list(getattr(module, "__all__", [])) if module is glshade else []
        names += [n for n in vars(module) if not n.startswith("_")]
        for name in names:
            obj = getattr(module, name, None)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and _ours(obj):
                tops.append(obj)
    for obj in tops:
        found.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
        if not inspect.isclass(obj):
            continue
        for name, attr in vars(obj).items():
            if name.startswith("_"):
                continue
            function = attr.__func__ if isinstance(attr, classmethod | staticmethod) else attr
            if inspect.isfunction(function):
                found.setdefault(f"{obj.__module__}.{obj.__qualname__}.{name}", function)
    return found


def sections(doc: str) -> dict[str, str]:
    """A cleaned docstring's numpydoc sections: heading -> body."""
    heads = list(_SECTION.finditer(doc))
    return {
        m[1]: doc[m.end() : heads[k + 1].start() if k + 1 < len(heads) else len(doc)]
        for k, m in enumerate(heads)
    }


def documented_names(body: str) -> set[str]:
    """The names a Parameters (or Attributes) section's entries give: ``a, b : float``."""
    names: set[str] = set()
    for line in body.split("\n"):
        if line and not line[0].isspace():
            for name in line.split(" : ")[0].split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _record(obj: Any) -> bool:
    """A dataclass or a NamedTuple: its fields may be documented as Attributes."""
    return inspect.isclass(obj) and (
        dataclasses.is_dataclass(obj) or (issubclass(obj, tuple) and hasattr(obj, "_fields"))
    )


def parameters(obj: Any) -> list[str]:
    """The parameters a caller gives: self/cls left out; a NamedTuple's fields; none for
    a class whose constructor is not glshade's (an exception's ``*args``)."""
    if inspect.isclass(obj) and issubclass(obj, tuple) and hasattr(obj, "_fields"):
        return list(obj._fields)
    if inspect.isclass(obj):
        owner = next(c for c in obj.__mro__ if "__init__" in vars(c) or "__new__" in vars(c))
        made = vars(owner).get("__init__", vars(owner).get("__new__"))
        if not _ours(made):  # object's, Exception's, typing.Protocol's
            return []
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [p for p in signature.parameters if p not in ("self", "cls")]


def own_doc(obj: Any) -> str:
    """The docstring written for ``obj``: a class's own (not the signature a dataclass or
    NamedTuple makes up when it has none); a method's may be its base's (inspect.getdoc)."""
    if not inspect.isclass(obj):
        return inspect.getdoc(obj) or ""
    doc = inspect.cleandoc(obj.__doc__ or "")
    return "" if _record(obj) and doc.startswith(f"{obj.__name__}(") else doc


def problems(name: str, obj: Any) -> list[str]:
    """What ``obj``'s docstring lacks, one line each (empty: nothing)."""
    doc = own_doc(obj)
    if not doc.strip():
        return [f"{name}: no docstring"]
    wanted = parameters(obj)
    if not wanted or name in EXEMPT:
        return []
    given: set[str] = set()
    found_section = False
    docs = [doc]
    if inspect.isclass(obj):
        init: Callable[..., Any] | None = vars(obj).get("__init__")
        if init is not None and init.__doc__:
            docs.append(inspect.cleandoc(init.__doc__))
    for text in docs:
        heads = sections(text)
        keys = ["Parameters"]
        if _record(obj):
            keys.append("Attributes")
        for key in keys:
            if key in heads:
                found_section = True
                given |= documented_names(heads[key])
    if not found_section:
        return [f"{name}: no Parameters section for {', '.join(wanted)}"]
    missing = [p for p in wanted if p not in given]
    return [f"{name}: Parameters does not name {', '.join(missing)}"] if missing else []


def test_the_walk_finds_the_api():
    found = public_callables()
    for name in (
        "glshade.render",
        "glshade.gl.renderer.Renderer.render",
        "glshade.batch.run.run_batch",
        "glshade.model.ShadingModel.from_file",
        "glshade.compose.load_scene",
    ):
        assert name in found, name
    assert not any("._validate." in n for n in found)  # a private module's helpers
    assert len(found) > 200


def test_the_checker_bites():
    def bare(x: int) -> int:
        return x

    def partial(x: int, *rest: int, scale: float = 1.0) -> float:
        """Sum.

        Parameters
        ----------
        x, scale : float
            Numbers.
        """
        return x * scale

    def whole(x: int, **options: Any) -> int:
        """Identity.

        Parameters
        ----------
        x : int
        **options
            Ignored.
        """
        return x

    @dataclasses.dataclass
    class Record:
        size: int

    @dataclasses.dataclass
    class Sized:
        """A size.

        Attributes
        ----------
        size : int
        """

        size: int

    assert problems("bare", bare) == ["bare: no docstring"]
    assert problems("Record", Record) == ["Record: no docstring"]  # not its made-up one
    assert problems("Sized", Sized) == []
    assert problems("partial", partial) == ["partial: Parameters does not name rest"]
    assert problems("whole", whole) == []


def test_every_public_callable_documents_its_parameters():
    offenders = [p for name, obj in public_callables().items() for p in problems(name, obj)]
    assert not offenders, f"{len(offenders)} without numpydoc docs:\n" + "\n".join(offenders)


def test_the_exemptions_are_still_needed():
    found = public_callables()
    for name in EXEMPT:
        assert name in found, f"{name} is exempt but no longer public"
