"""Dotted scenario overrides: ``{"nail.deformation.lateral_mm": -3.0}`` applied to a Scenario.

Values are given as in a scenario file (degrees in ``_deg`` keys, arrays as lists) and checked
exactly as the scenario loader checks them: type, range and choices come from the fields'
``param`` metadata through :func:`models.config.from_mapping`, and a section's cross-field check
(``__post_init__``) runs on the section's real values.  A key that does not exist is a
:class:`ConfigError` that names it and lists the keys known at that level.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any

from models.config import ConfigError, from_mapping
from models.scenario import Scenario


def apply_overrides(scenario: Scenario, overrides: Mapping[str, Any], where: str = "") -> Scenario:
    """``scenario`` with each dotted key set to its value.

    ``where`` (e.g. ``"grid"``) leads the message of an error, which names the dotted key."""
    for key, value in overrides.items():
        try:
            scenario = _set(scenario, key.split("."), 0, value, key)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}" if where else str(exc)) from exc
    return scenario


def leaf_hint(key: str) -> Any:
    """The type hint of the scenario field at dotted ``key`` (``float``, ``str``, a tuple...)."""
    hint: Any = Scenario
    for depth, name in enumerate(key.split(".")):
        if not dataclasses.is_dataclass(hint):
            raise ConfigError(f"{key}: {_head(key, depth)} is a value, it has no sub-keys")
        hint = _hint(hint, key, depth, name)
    return hint


def _head(key: str, depth: int) -> str:
    return ".".join(key.split(".")[:depth])


def _hint(cls: type, key: str, depth: int, name: str) -> Any:
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    if name not in names:
        at = f" in {_head(key, depth)}" if depth else ""
        raise ConfigError(f"{key}: unknown key {name!r}{at} (known: {', '.join(names)})")
    return typing.get_type_hints(cls)[name]


def _set(obj: Any, names: list[str], depth: int, value: Any, key: str) -> Any:
    name = names[depth]
    hint = _hint(type(obj), key, depth, name)
    if depth + 1 < len(names):
        if not dataclasses.is_dataclass(hint):
            raise ConfigError(f"{key}: {_head(key, depth + 1)} is a value, it has no sub-keys")
        new = _set(getattr(obj, name), names, depth + 1, value, key)
    elif dataclasses.is_dataclass(hint):
        new = from_mapping(hint, value, key)  # a whole section, given as a table
    else:
        new = _checked(obj, name, value, key, depth)
    try:
        return dataclasses.replace(obj, **{name: new})
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{key} = {value!r}: {exc}") from exc


def _checked(obj: Any, name: str, value: Any, key: str, depth: int) -> Any:
    """``value`` converted and checked as field ``name`` of ``obj``'s section."""
    cls = type(obj)
    # The section's other plain fields keep their values, so a cross-field check sees the case.
    current = {
        f.name: getattr(obj, f.name)
        for f in dataclasses.fields(cls)
        if f.init and not dataclasses.is_dataclass(getattr(obj, f.name))
    }
    try:
        built = from_mapping(cls, {**current, name: value}, _head(key, depth))
    except ConfigError as exc:
        cause = exc.__cause__
        if isinstance(cause, ValueError | TypeError) and not isinstance(cause, ConfigError):
            raise ConfigError(f"{key} = {value!r}: {cause}") from exc  # the section's own check
        raise
    return getattr(built, name)
