"""Strict validation of nested dataclass configurations (the one scenario schema, checked on load).

A configuration section is a frozen dataclass whose fields carry type hints and, optionally,
``field(metadata={"min": ..., "max": ..., "doc": ...})``. :func:`build` turns a plain mapping (from YAML
and ``--set key=value``) into that dataclass and refuses, with one message naming the field:

* unknown keys, wrong types (bool is not a number, a string is not a list), non-finite numbers,
* numbers outside ``min``/``max``, a value outside a ``Literal[...]``, a list of the wrong length;
* integers beyond 64 bits and numbers too large for a float (a 400-digit ``--set`` value), which the ROS messages
  and numpy could not carry anyway.

Every message is one line of bounded length, and the offending value is quoted through :func:`short_repr`
(bounded depth, items and characters): a YAML alias bomb of a few hundred bytes is a structure with billions of
leaves when printed in full (issue 12: 2.3 GB of error message).

Why hand-written: the rules are few, the messages must name the dotted field, and the dataclasses are
also the typed objects the pure cores take (no second model of the same schema).
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
import types
import typing
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal, TypeVar, cast, get_args, get_origin, get_type_hints

if TYPE_CHECKING:
    from collections.abc import Callable

    from _typeshed import DataclassInstance

T = TypeVar("T")

MESSAGE_CHARS = 1000
"""The longest error message (the field name and what is wrong with it; a quoted value is cut before this)."""
INT_LIMIT = 2**63 - 1
"""The largest magnitude of an integer key (int64: what a ROS message field and a numpy seed take)."""

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 6, 6, 6
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 80, 80, 40


def short_repr(value: Any) -> str:
    """``repr(value)`` cut to a few levels, items and characters (never expands a huge or self-similar value)."""
    try:
        return _REPR.repr(value)
    except Exception:  # an int too long to print, a broken __repr__
        return f"<{type(value).__name__}>"


def one_line(text: str, limit: int = MESSAGE_CHARS) -> str:
    """``text`` on one line (whitespace runs collapsed), at most ``limit`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


class ConfigError(ValueError):
    """A configuration value is refused; ``field`` is the dotted name of the offending key.

    The message is one line of at most :data:`MESSAGE_CHARS` characters (a field name that is itself huge, or a
    multi-line parser message, cannot flood the terminal)."""

    def __init__(self, field: str, message: str) -> None:
        field = one_line(field, 120)
        super().__init__(one_line(f"{field}: {message}" if field else message))
        self.field = field


def _join(path: str, key: str | int) -> str:
    return f"{path}[{key}]" if isinstance(key, int) else (f"{path}.{key}" if path else str(key))


def _number(value: Any, path: str, kind: type) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(path, f"expected a {kind.__name__}, got {type(value).__name__} {short_repr(value)}")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise ConfigError(path, f"expected an integer, got {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(path, f"must be a finite number, got {value!r}")
        if abs(int(value)) > INT_LIMIT:
            raise ConfigError(path, f"integer out of range (at most ±{INT_LIMIT}), got {short_repr(value)}")
        return int(value)
    try:
        value = float(value)
    except OverflowError:  # an int with hundreds of digits
        raise ConfigError(path, f"number too large for a float, got {short_repr(value)}") from None
    if not math.isfinite(value):
        raise ConfigError(path, f"must be a finite number, got {value!r}")
    return value


def _convert(tp: Any, value: Any, path: str) -> Any:
    origin = get_origin(tp)
    if tp is Any:
        return value
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(path, f"expected a mapping, got {type(value).__name__} {short_repr(value)}")
        return build(cast("type[DataclassInstance]", tp), value, path)  # a dataclass type, not an instance
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise ConfigError(path, f"must be one of {', '.join(map(repr, choices))}, got {short_repr(value)}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, path)
            except ConfigError as exc:
                errors.append(str(exc).split(": ", 1)[-1])
        raise ConfigError(path, " or ".join(errors))
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(path, f"expected a list, got {type(value).__name__} {short_repr(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, _join(path, i)) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(path, f"expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, _join(path, i)) for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(path, f"expected true or false, got {short_repr(value)}")
        return value
    if tp in (int, float):
        return _number(value, path, tp)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(path, f"expected a string, got {type(value).__name__} {short_repr(value)}")
        return value
    raise TypeError(f"schema type {tp!r} at {path} is not supported")  # a bug in a section, not input


def _check_bounds(f: dataclasses.Field, value: Any, path: str) -> None:
    lo, hi = f.metadata.get("min"), f.metadata.get("max")
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if lo is not None and v < lo:
                raise ConfigError(path, f"must be ≥ {lo}, got {v!r}")
            if hi is not None and v > hi:
                raise ConfigError(path, f"must be ≤ {hi}, got {v!r}")


def build(cls: type[T], data: Mapping[str, Any] | None, path: str = "") -> T:
    """Validate ``data`` against dataclass ``cls`` (missing keys take their defaults)."""
    data = dict(data or {})
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cast("type[DataclassInstance]", cls)) if f.init}
    unknown = sorted((k for k in data if k not in fields), key=str)  # keys may be numbers in YAML: key=str
    if unknown:
        raise ConfigError(_join(path, short_repr(unknown[0]) if not isinstance(unknown[0], str) else unknown[0]),
                          f"unknown key (known: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, f in fields.items():
        if name not in data:
            continue
        sub = _join(path, name)
        value = _convert(hints[name], data[name], sub)
        _check_bounds(f, value, sub)
        kwargs[name] = value
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if callable(check):
        check(path)
    return obj


def to_dict(obj: Any) -> Any:
    """Plain, YAML/JSON-ready mapping of a (nested) configuration dataclass."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def set_dotted(data: dict, dotted: str, value: Any) -> None:
    """Apply one ``--set a.b.c=value`` override to a nested mapping."""
    keys = dotted.split(".")
    if not all(keys):
        raise ConfigError(dotted, "empty key in dotted name")
    node = data
    for i, key in enumerate(keys[:-1]):
        child = node.setdefault(key, {})
        if not isinstance(child, dict):
            raise ConfigError(".".join(keys[: i + 1]), "is not a section, cannot set a key inside it")
        node = child
    node[keys[-1]] = value


def field_docs(cls: type) -> list[tuple[str, str, Any]]:
    """(dotted name, doc, default) for every leaf field, for the README's scenario reference."""
    rows: list[tuple[str, str, Any]] = []
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            rows += [(f"{f.name}.{n}", d, v) for n, d, v in field_docs(cast(type, tp))]  # a type hint: a class
        else:
            # no default: the field has a default_factory (every section field has one or the other)
            default = (f.default if f.default is not dataclasses.MISSING
                       else cast("Callable[[], Any]", f.default_factory)())
            rows.append((f.name, f.metadata.get("doc", ""), to_dict(default)))
    return rows
