"""A strict reader of nested manifest values into frozen dataclasses.

Each schema node is a dataclass whose field annotations say what a key holds: ``int``,
``float`` (booleans refused for both), ``str``, ``Literal[...]``, ``tuple[float, float,
float]``, ``list[X]``, a nested dataclass, ``X | None`` or a union told apart by the JSON
kind of the value (a list, an object, a string, a number; of two members of one kind, the
first that reads the value). A key not in the dataclass is
rejected with its full path and the nearest valid name; a wrong type is named by path.
Adding a key to the manifest is adding one field to one dataclass.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import sys
import types
import typing
from typing import Any, Literal, Union, get_args, get_origin

REQUIRED = dataclasses.MISSING


def unknown_key(path: str, key: str, valid: list[str]) -> ValueError:
    """The error for a key a schema node does not have, with the nearest valid name.

    Parameters
    ----------
    path : str
        Where the node is (``""`` at the top, ``"camera.intrinsics"``).
    key : str
        The unknown key.
    valid : list of str
        The node's keys.

    Returns
    -------
    ValueError
        ``path.key: unknown key; did you mean ...?``, or the valid keys when none is
        close; to raise.

    Examples
    --------
    >>> unknown_key("camera", "fov", ["C", "K", "u"])
    ValueError('camera.fov: unknown key; valid keys: C, K, u')
    """
    near = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    hint = f"did you mean {near[0]!r}?" if near else f"valid keys: {', '.join(valid)}"
    return ValueError(f"{_join(path, key)}: unknown key; {hint}")


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints(cls)``, once per class: it evaluates each annotation's
    text, and read once per job it took 94% of a 20,000-job manifest's parse (found by
    scripts/fuzz_inputs.py)."""
    return typing.get_type_hints(cls)


def read(cls: type, value: Any, path: str) -> Any:
    """An instance of dataclass ``cls`` read from the mapping ``value``.

    Parameters
    ----------
    cls : type
        A schema dataclass (its field annotations say what each key holds).
    value : Any
        The parsed JSON or TOML: a dict.
    path : str
        Where ``value`` is in the job, for errors (``""`` at the top).

    Returns
    -------
    object
        A ``cls``, each value converted (``convert``).

    Raises
    ------
    ValueError
        Naming the path of the first thing wrong: not an object, an unknown key (with the
        nearest valid one), a missing required key, a wrong type, or the dataclass's own
        check.
    TypeError
        An annotation the schema does not support (a bug in the schema, not the job).

    Examples
    --------
    >>> from glshade.batch.manifest import Intrinsics
    >>> read(Intrinsics, {"fx": 500, "fy": 500, "cx": 320, "cy": 240}, "intrinsics")
    Intrinsics(fx=500.0, fy=500.0, cx=320.0, cy=240.0)
    >>> read(Intrinsics, {"fx": 500, "fy": 500, "cx": 320, "cyy": 240}, "camera.intrinsics")
    Traceback (most recent call last):
    ...
    ValueError: camera.intrinsics.cyy: unknown key; did you mean 'cy'?
    """
    if not isinstance(value, dict):
        raise ValueError(f"{path}: expected an object, got {_kind(value)} ({value!r})")
    hints = _type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in value:
        if key not in fields:
            raise unknown_key(path, str(key), list(fields))
    kwargs = {}
    for name, f in fields.items():
        if name in value:
            kwargs[name] = convert(hints[name], value[name], _join(path, name))
        elif f.default is REQUIRED and f.default_factory is REQUIRED:
            raise ValueError(f"{_join(path, name)}: missing")
    try:
        return cls(**kwargs)
    except ValueError as exc:  # a dataclass's own check names the field; add the path
        text = str(exc)  # "name: ..." is a field's, ": ..." the object's own
        raise ValueError(
            f"{path}{'' if text.startswith(':') else '.'}{text}" if path else text.lstrip(": ")
        ) from None


def _finite_float(value: Any, path: str) -> float:
    """A JSON or TOML number as a finite float, or a ValueError naming ``path``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{path}: expected a number, got {_kind(value)} ({value!r})")
    if isinstance(value, int) and not -sys.float_info.max <= value <= sys.float_info.max:
        raise ValueError(  # math.isfinite would raise OverflowError, naming nothing
            f"{path}: expected a finite number, got an integer of {value.bit_length()} bits"
        )
    if not math.isfinite(value):
        raise ValueError(f"{path}: expected a finite number, got {value!r}")
    return float(value)


def convert(tp: Any, value: Any, path: str) -> Any:
    """``value`` checked (and converted: lists to tuples, ints to floats) against ``tp``.

    Parameters
    ----------
    tp : type or typing form
        The annotation: ``int``, ``float``, ``str``, ``bool``, ``Literal[...]``,
        ``tuple[...]``, ``list[X]``, a schema dataclass, ``Any`` or a union of these.
    value : Any
        The parsed JSON or TOML value.
    path : str
        Where the value is, for errors.

    Returns
    -------
    Any
        The value as ``tp`` holds it (an integral float read as ``int``, a list as a
        tuple for ``tuple[...]``, a dict as the dataclass).

    Raises
    ------
    ValueError
        Naming ``path``: the wrong kind of value, a number that is not finite, a choice
        not in the Literal.
    TypeError
        An annotation the schema does not support.

    Examples
    --------
    >>> convert(tuple[float, float, float], [1, 2, 3], "ambient")
    (1.0, 2.0, 3.0)
    >>> convert(tuple[float, float, float], [1, 2], "ambient")
    Traceback (most recent call last):
    ...
    ValueError: ambient: expected 3 numbers, got [1, 2]
    """
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        members = get_args(tp)
        if value is None and type(None) in members:
            return None
        first: ValueError | None = None
        for member in members:  # the first member of the value's kind that reads it
            if member is not type(None) and _accepts(member, value):
                try:
                    return convert(member, value, path)
                except ValueError as exc:
                    first = first or exc
        if first is not None:
            raise first
        want = " or ".join(_describe(m) for m in members if m is not type(None))
        raise ValueError(f"{path}: expected {want}, got {_kind(value)} ({value!r})")
    if tp is Any:
        return value
    if origin is Literal:
        choices = get_args(tp)
        if isinstance(value, bool) or value not in choices:
            raise ValueError(f"{path}: choose from {', '.join(map(str, choices))}, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer() and abs(value) < 2**63:
                return int(value)  # 1e9 in JSON or TOML is a float
            raise ValueError(f"{path}: expected an integer, got {_kind(value)} ({value!r})")
        return value
    if tp is float:
        return _finite_float(value, path)
    if tp is str:
        if not isinstance(value, str):
            raise ValueError(f"{path}: expected a string, got {_kind(value)} ({value!r})")
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise ValueError(f"{path}: expected {len(args)} numbers, got {value!r}")
        return tuple(
            convert(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if origin is list:
        (item,) = get_args(tp)
        if not isinstance(value, list | tuple):
            raise ValueError(f"{path}: expected a list, got {_kind(value)} ({value!r})")
        return [convert(item, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if dataclasses.is_dataclass(tp):
        return read(tp, value, path)  # type: ignore[arg-type]
    raise TypeError(f"schema: unsupported annotation {tp!r} at {path}")


def _accepts(tp: Any, value: Any) -> bool:
    """Whether ``value``'s JSON kind is the one ``tp`` reads (to pick a union member)."""
    origin = get_origin(tp)
    if origin in (list, tuple):
        return isinstance(value, list | tuple)
    if dataclasses.is_dataclass(tp):
        return isinstance(value, dict)
    if origin is Literal or tp is str:
        return isinstance(value, str)
    if tp in (int, float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return tp is bool and isinstance(value, bool)


def _describe(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is list:
        return "a list"
    if origin is tuple:
        return f"{len(get_args(tp))} numbers"
    if dataclasses.is_dataclass(tp):
        return "an object"
    if origin is Literal:
        return "one of " + ", ".join(map(str, get_args(tp)))
    return {int: "an integer", float: "a number", str: "a string"}.get(tp, str(tp))
