"""TOML configuration parsed once into frozen dataclasses.

Every configurable field is declared with :func:`param`, which records its unit, range, allowed
choices and a one-line description.  :func:`from_mapping` turns a parsed TOML table into the
dataclass and fails with :class:`ConfigError` naming the dotted key of the first unknown key,
wrong type or out-of-range value.  ``docs/scenario.md`` is generated from the same metadata
(see :func:`describe`), so the documentation cannot drift from the code.
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is unknown, missing, mistyped or out of range."""


def param(
    default: Any = dataclasses.MISSING,
    *,
    unit: str = "",
    doc: str,
    lo: float | None = None,
    hi: float | None = None,
    choices: tuple[str, ...] | None = None,
    source: str = "",
) -> Any:
    """Declare a dataclass field with its unit, inclusive range ``[lo, hi]`` and description."""
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "choices": choices, "source": source}
    if isinstance(default, list | dict):
        raise TypeError("use a tuple default, dataclass fields must be immutable")
    if dataclasses.is_dataclass(default):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, naming the file in the error when it is missing or malformed."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: no such file") from exc
    except IsADirectoryError as exc:
        raise ConfigError(f"{path}: is a directory, not a TOML file") from exc
    except PermissionError as exc:
        raise ConfigError(f"{path}: cannot be read (permission denied)") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc


def from_mapping(cls: type[T], data: Mapping[str, Any], path: str = "") -> T:
    """Build dataclass ``cls`` from a TOML table; ``path`` prefixes key names in errors."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path or cls.__name__}: expected a table, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        known = ", ".join(sorted(fields))
        raise ConfigError(f"{_key(path, unknown[0])}: unknown key (known keys: {known})")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, f in fields.items():
        key = _key(path, name)
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], key, f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key}: required key is missing")
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{path or cls.__name__}: {exc}") from exc


def _key(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _convert(hint: Any, value: Any, key: str, meta: Mapping[str, Any]) -> Any:
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, key)
    if origin is tuple:
        return _convert_tuple(typing.get_args(hint), value, key, meta)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        return None if value is None else _convert(args[0], value, key, meta)
    return _convert_scalar(hint, value, key, meta)


def _convert_tuple(args: tuple[Any, ...], value: Any, key: str, meta: Mapping[str, Any]) -> tuple:
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{key}: expected an array, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(args[0], v, f"{key}[{i}]", meta) for i, v in enumerate(value))
    if len(value) != len(args):
        raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
    pairs = enumerate(zip(args, value, strict=True))
    return tuple(_convert(a, v, f"{key}[{i}]", meta) for i, (a, v) in pairs)


def _convert_scalar(hint: Any, value: Any, key: str, meta: Mapping[str, Any]) -> Any:
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        value = float(value)
    elif hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
    elif hint is bool and not isinstance(value, bool):
        raise ConfigError(f"{key}: expected true or false, got {value!r}")
    elif hint is str and not isinstance(value, str):
        raise ConfigError(f"{key}: expected a string, got {value!r}")
    _check_range(value, key, meta)
    return value


def _check_range(value: Any, key: str, meta: Mapping[str, Any]) -> None:
    unit = f" {meta.get('unit')}" if meta.get("unit") else ""
    lo, hi, choices = meta.get("lo"), meta.get("hi"), meta.get("choices")
    lo = -float("inf") if lo is None else lo
    hi = float("inf") if hi is None else hi
    if choices is not None and value not in choices:
        raise ConfigError(f"{key} = {value!r}: not one of {', '.join(choices)}")
    if isinstance(value, int | float) and not isinstance(value, bool):
        if value != value:  # NaN
            raise ConfigError(f"{key}: NaN is not a value")
        if not lo <= value <= hi:
            raise ConfigError(f"{key} = {value}{unit}: out of range [{lo:g}, {hi:g}]{unit}")


def describe(cls: type, path: str = "") -> Iterator[dict[str, Any]]:
    """Yield one row per leaf key of ``cls``: key, unit, default, range and description."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = _key(path, f.name)
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            yield from describe(hint, key)
            continue
        default = f.default
        if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        yield {"key": key, "default": default, **f.metadata}
