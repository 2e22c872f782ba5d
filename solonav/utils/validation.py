"""Validation helpers that name the offending field and value in their error messages."""

from __future__ import annotations

import dataclasses
import math
import types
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


MAX_LEARNING_RATE = 1.0


def check_learning_rate(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ConfigError unless it is an Adam learning rate in (0, 1]: Adam moves
    every weight by about the learning rate at every step, so a larger one only runs away (``--lr 1e6`` would
    otherwise save weights of 1e7 without a word)."""
    rate = check_positive(name, value)
    if rate > MAX_LEARNING_RATE:
        raise ConfigError(f"{name} must be at most {MAX_LEARNING_RATE:g} (Adam moves every weight by about the "
                          f"learning rate at each step), got {value!r}")
    return rate


def check_in(name: str, value: Any, allowed: Iterable[Any]) -> Any:
    """Return ``value`` if it is one of ``allowed``, else raise ConfigError listing the choices."""
    allowed = list(allowed)
    if value not in allowed:
        raise ConfigError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def _number(name: str, value: Any) -> float:
    """``value`` as a float: an int, a float or a number written as text ('25e-2', '1_000', '0x10', '.inf', the
    spellings YAML 1.2 reads as numbers but PyYAML's YAML 1.1 leaves as strings); NaN, bools and anything else
    raise ConfigError naming ``name``."""
    number: float | None = None
    if isinstance(value, int | float) and not isinstance(value, bool):
        try:
            number = float(value)
        except OverflowError:  # an int beyond the float range
            number = math.copysign(math.inf, value)
    elif isinstance(value, str):
        text = value.strip().lower()
        text = {".inf": "inf", "+.inf": "inf", "-.inf": "-inf", ".nan": "nan"}.get(text, text)
        try:
            number = float(text)
        except ValueError:
            try:
                number = float(int(text, 0))  # 0x10, 0o17, 0b101
            except (ValueError, OverflowError):
                pass
    if number is None or math.isnan(number):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    return number


def _integer(name: str, value: Any) -> int:
    """``value`` as an int: an int, or a number of any spelling (:func:`_number`) with no fractional part."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, str):
        try:
            return int(value.strip(), 0)  # '10', '1_000', '0x10'
        except ValueError:
            pass
    try:
        number = _number(name, value)
    except ConfigError:
        raise ConfigError(f"{name} must be an integer, got {value!r}") from None
    if not number.is_integer():
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    return int(number)


def _boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return value


def _string(name: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{name} must be a string, got {value!r}")
    return value


_SCALARS = {bool: _boolean, float: _number, int: _integer, str: _string}  # a field's type -> its converter


def _convert_tuple(name: str, args: tuple, value: Any) -> tuple:
    """``value`` as ``tuple[args]``: from a list or tuple, of a fixed length or (``tuple[T, ...]``) any."""
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{name} must be a list, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        args = (args[0],) * len(value)
    elif not args:
        return tuple(value)
    elif len(args) != len(value):
        raise ConfigError(f"{name} must be a list of {len(args)} items, got {value!r}")
    return tuple(_convert(f"{name}[{i}]", h, v) for i, (h, v) in enumerate(zip(args, value, strict=True)))


def _convert(name: str, hint: Any, value: Any) -> Any:
    """``value`` (parsed YAML or JSON) as the type annotation ``hint`` of the field ``name`` asks for: numbers from
    any spelling, tuples from lists, nested dataclasses from mappings; a value of the wrong kind raises ConfigError
    naming the field. Annotations it does not know (unions of several types, Any) pass the value through."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        kinds = [a for a in args if a is not type(None)]
        return _convert(name, kinds[0], value) if len(kinds) == 1 else value
    if dataclasses.is_dataclass(hint):
        if value is not None and not isinstance(value, Mapping):
            raise ConfigError(f"{name} must be a mapping of {hint.__name__} fields, got {value!r}")
        return config_from_dict(hint, value, prefix=f"{name}.")  # type: ignore[arg-type]
    if hint in _SCALARS:
        return _SCALARS[hint](name, value)
    if origin is tuple:
        return _convert_tuple(name, args, value)
    return value


def config_from_dict(cls: type[T], data: Mapping[str, Any] | None, *, prefix: str = "") -> T:
    """Build the dataclass ``cls`` from a mapping (e.g. parsed YAML), recursing into nested dataclasses.

    Each value is converted to its field's annotated type first: a float field takes an int, a float or a number
    written as text (PyYAML reads ``1e-6`` and ``25e-2`` as strings), an int field an integral number, a nested
    dataclass a mapping (or nothing, for its defaults); a value of the wrong kind (a bool or a word for a number, a
    scalar or a list for a section, NaN) raises ConfigError naming the field. Unknown keys are refused with a
    message naming them, so a typo in a config file is never silently ignored.
    """
    if data is not None and not isinstance(data, Mapping):
        raise ConfigError(f"{prefix.rstrip('.') or cls.__name__} must be a mapping of {cls.__name__} fields, "
                          f"got {data!r}")
    data = dict(data or {})
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(str(k) for k in set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown field(s) {', '.join(prefix + k for k in unknown)} for {cls.__name__}; "
                          f"known: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    kwargs = {key: _convert(prefix + key, hints.get(key, Any), value) for key, value in data.items()}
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
