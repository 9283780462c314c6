"""Typed settings checked in one place: dataclass fields that carry their unit, description
and range, and one builder that converts and checks a plain mapping against them.

A settings class (the manipulator's parts in model.params, the control gains, a sweep's SPEC
file) declares each field with `field(unit, doc, lo, hi, ...)`; `build(cls, mapping, where)`
turns what a YAML file, a --set override or a ROS parameter gave into an instance, or raises
one ParameterError line naming the dotted key, the value and the limit. Every caller shares
these validators (types, finiteness, ranges, choices, unknown and missing keys), so a limit
written on a field holds wherever the value comes from. No rclpy, no numpy.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import typing

from . import inputs
from .errors import ParameterError, quote


def field(unit: str, doc: str, lo: float | None = None, hi: float | None = None, *,
          lo_open: bool = False, default=dataclasses.MISSING, choices: tuple | None = None,
          nonempty: bool = False):
    """A dataclass field with its unit ("-" for none), description, closed (or, lo_open,
    open) lower bound lo and closed upper bound hi; for a string or a tuple of strings the
    allowed values (choices); for a tuple, nonempty refuses (). The bounds apply to each
    element of a tuple. The metadata keys (unit, doc, lo, hi, lo_open, choices, nonempty) are
    what parameter descriptors and docs read."""
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open,
            "choices": choices, "nonempty": nonempty}
    return dataclasses.field(default=default, metadata=meta)


def _g(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def check_range(value, lo=None, hi=None, *, lo_open: bool = False, unit: str = "-",
                what: str) -> None:
    """ParameterError "{what} UNIT is out of range: must be > lo UNIT" unless lo <= value
    (lo < value with lo_open) and value <= hi; what names the value (e.g. "link.length =
    0.0"). Bounds print with :g."""
    unit = "" if unit in ("-", "") else f" {unit}"
    if lo is not None and (value < lo or (lo_open and value == lo)):
        rel = ">" if lo_open else ">="
        raise ParameterError(f"{what}{unit} is out of range: must be {rel} {_g(lo)}{unit}")
    if hi is not None and value > hi:
        raise ParameterError(f"{what}{unit} is out of range: must be <= {_g(hi)}{unit}")


def number(value, key: str) -> float:
    """A finite float from a number (or a numeric string: YAML 1.1 reads 70e9, without an
    exponent sign, as one); ParameterError naming key otherwise."""
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key}: expected a number, got {quote(value)}")
    if not math.isfinite(value):
        raise ParameterError(f"{key}: expected a finite number, got {quote(value)}")
    return float(value)


def _scalar(tp, value, key: str):
    expected = {int: "an integer", bool: "true or false", str: "a string"}[tp]
    if not isinstance(value, tp) or (tp is int and isinstance(value, bool)):
        raise ParameterError(f"{key}: expected {expected}, got {quote(value)}")
    return value


def _convert(tp, value, key: str):
    origin = typing.get_origin(tp)
    if origin is typing.Union:  # Optional[X]: None or an X
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return None if value is None else _convert(args[0], value, key)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, key)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ParameterError(f"{key}: expected a list, got {quote(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ParameterError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is dict or origin is dict:
        if not isinstance(value, dict):
            raise ParameterError(f"{key}: expected a mapping, got {quote(value)}")
        return dict(value)
    if tp is float:
        return number(value, key)
    if tp in (int, bool, str):
        return _scalar(tp, value, key)
    raise TypeError(f"unsupported settings type {getattr(tp, '__name__', tp)}")  # a bug


def _check_field(f: dataclasses.Field, tp, value, key: str) -> None:
    """The field's range, choices and non-emptiness (metadata of `field`) on its value."""
    meta = f.metadata
    items = value if isinstance(value, tuple) else None
    if items is not None and meta.get("nonempty") and not items:
        optional = typing.get_origin(tp) is typing.Union
        raise ParameterError(f"{key}: at least one value is needed"
                             + (" (or null)" if optional else ""))
    named = [(key, value)] if items is None else [(f"{key}[{i}]", v) for i, v in enumerate(items)]
    for where, v in named:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            check_range(v, meta.get("lo"), meta.get("hi"), lo_open=meta.get("lo_open", False),
                        unit=meta.get("unit", "-"), what=f"{where} = {v}")
        choices = meta.get("choices")
        if choices and isinstance(v, str) and v not in choices:
            raise ParameterError(f"{where} = {quote(v)} is not one of: {', '.join(choices)}")


def build(cls, data, where: str = ""):
    """An instance of settings dataclass cls from a mapping: each value converted to its
    field's type and checked (field); unset keys take their defaults. where prefixes the keys
    in messages ("link" -> "link.length"). ParameterError, one line, on the first fault."""
    if not isinstance(data, dict):
        raise ParameterError(f"{where or cls.__name__.lower()}: expected a mapping, got "
                             f"{quote(data)}")
    hints = typing.get_type_hints(cls)
    fields = dataclasses.fields(cls)
    names = {f.name for f in fields}
    for key in data:
        if key not in names:
            dotted = f"{where}.{key}" if where else str(key)
            raise ParameterError(f"unknown key {quote(dotted)} (known: {', '.join(sorted(names))})")
    kwargs = {}
    for f in fields:
        key = f"{where}.{f.name}" if where else f.name
        if f.name not in data:
            if f.default is dataclasses.MISSING:
                raise ParameterError(f"missing key '{key}'")
            continue
        value = _convert(hints[f.name], data[f.name], key)
        _check_field(f, hints[f.name], value, key)
        kwargs[f.name] = value
    return cls(**kwargs)


def plain(value):
    """A settings instance (or any nested dataclass, tuple, dict) as plain dicts and lists,
    YAML and JSON ready."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def replace(settings, where: str, **changes):
    """settings with changes, each checked as build checks it (a live change is such a
    value); an unknown name is a ParameterError naming where.name."""
    names = {f.name for f in dataclasses.fields(settings)}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise ParameterError(f"unknown key {quote(f'{where}.{unknown[0]}')}")
    return build(type(settings), {**plain(settings), **changes}, where)


def lookup(cls, dotted: str) -> tuple[dataclasses.Field, object]:
    """The field of a dotted key of settings class cls ("link.diameter") and its type;
    ParameterError "unknown key" where cls has no such field."""
    tp, found = cls, None
    for part in dotted.split("."):
        fields = {f.name: f for f in dataclasses.fields(tp)} if dataclasses.is_dataclass(tp) \
            else {}
        if part not in fields:
            raise ParameterError(f"unknown key {quote(dotted)}")
        found, tp = fields[part], typing.get_type_hints(tp)[part]
    return found, tp


def parse_override(text: str) -> tuple[str, object]:
    """'link.diameter=0.006' -> ('link.diameter', 0.006); the value is parsed as YAML."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ParameterError(f"override '{text}': expected KEY=VALUE, e.g. link.diameter=0.006")
    return key.strip(), inputs.parse_yaml(raw, f"override {quote(text)}")


def apply_overrides(cls, data: dict, overrides: dict[str, object]) -> dict:
    """A copy of mapping data (for settings class cls) with each dotted key of overrides
    set; the key must name a field of cls (an optional section absent from data is added)."""
    data = copy.deepcopy(data)
    for dotted, value in overrides.items():
        if not isinstance(dotted, str):
            raise ParameterError(f"override key {quote(dotted)}: expected a dotted name, "
                                 f"e.g. link.diameter")
        try:
            lookup(cls, dotted)
        except ParameterError:
            raise ParameterError(f"unknown key {quote(dotted)} in override") from None
        *sections, last = dotted.split(".")
        node = data
        for depth, part in enumerate(sections):
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                inner = ".".join(sections[:depth + 1])
                raise ParameterError(f"override {quote(dotted)}: '{inner}' is {quote(node)} "
                                     f"in the file, not a mapping of its keys")
        node[last] = value
    return data
