"""Validation helpers that name the offending field and value in their error messages."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration or input value is invalid; the message names the field and the value."""


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ConfigError if it is not a finite number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return number


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, or raise ConfigError unless it is finite and > 0 (>= 0 with allow_zero)."""
    number = check_finite(name, value)
    if number < 0 or (number == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be {bound}, got {value!r}")
    return number


def check_in(name: str, value: Any, allowed: Iterable[Any]) -> Any:
    """Return ``value`` if it is one of ``allowed``, else raise ConfigError listing the choices."""
    allowed = list(allowed)
    if value not in allowed:
        raise ConfigError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def config_from_dict(cls: type[T], data: Mapping[str, Any] | None, *, prefix: str = "") -> T:
    """Build the dataclass ``cls`` from a mapping (e.g. parsed YAML), recursing into nested dataclasses.

    Unknown keys are refused with a message naming them, so a typo in a config file is never silently ignored.
    """
    data = dict(data or {})
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown field(s) {', '.join(prefix + k for k in unknown)} for {cls.__name__}; "
                          f"known: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for key, value in data.items():
        hint = hints.get(key)
        if dataclasses.is_dataclass(hint) and isinstance(value, Mapping):
            value = config_from_dict(hint, value, prefix=f"{prefix}{key}.")
        elif hint is float and value in ("inf", "-inf"):
            value = float(value)  # JSON has no infinity: a config written as JSON spells it as a string
        elif typing.get_origin(hint) is tuple and isinstance(value, list):
            value = tuple(value)
        kwargs[key] = value
    return cls(**kwargs)


def with_options(instance: T, what: str, options: Mapping[str, Any], context: str = "") -> T:
    """A copy of the dataclass ``instance`` with ``options`` applied, refusing unknown option names by name."""
    if not options:
        return instance
    known = sorted(f.name for f in dataclasses.fields(instance))  # type: ignore[arg-type]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ConfigError(f"unknown {what} option(s) {unknown}{context}; known: {known}")
    return dataclasses.replace(instance, **options)  # type: ignore[type-var]
