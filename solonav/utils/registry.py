"""The one extension idiom: a ``Registry`` of named entries (one class or factory plus one registration).

Policies, scenarios, demonstrators, feature layers and value networks each keep one registry. Built-in entries
may be given as ``"module:attribute"`` strings, resolved on first use, so a registry can list a heavy entry
(a policy that needs torch, a scene that needs the social-force crowd) without importing it, and nothing is
registered by an import's side effect::

    LAYERS = Registry("feature layer")
    LAYERS.register("goal_distance", GoalDistanceLayer)          # an object
    POLICIES.register("orca", "solonav.baselines.orca:ORCARobot",  # or a lazy reference, with metadata
                      options=("safety_space",))

    @LAYERS.register("my_layer")                                  # or as a decorator
    class MyLayer: ...

``registry["name"]`` (or ``get``) resolves an entry; an unknown name raises ``ConfigError`` naming the kind, the
name and the known names. ``info(name)`` is the metadata given at registration (e.g. the options a policy
takes, a one-line description).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from typing import Any, Generic, TypeVar

from solonav.utils.validation import ConfigError

T = TypeVar("T")


class Registry(Generic[T]):
    """Named entries of one kind, registered explicitly, resolved lazily, refused by name when unknown."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, T | str] = {}
        self._info: dict[str, dict[str, Any]] = {}

    def register(self, name: str, entry: T | str | None = None, *, replace: bool = False, **info: Any):
        """Register ``entry`` (an object, or a ``"module:attribute"`` reference) under ``name``; without an entry,
        return a decorator. A second registration of a name is refused unless ``replace``."""
        if entry is None:
            def decorate(obj: T) -> T:
                self.register(name, obj, replace=replace, **info)
                return obj

            return decorate
        if not isinstance(name, str) or not name:
            raise ConfigError(f"a {self.kind} name must be a non-empty string, got {name!r}")
        if isinstance(entry, str) and entry.count(":") != 1:
            raise ConfigError(f"{self.kind} {name!r}: a lazy entry is 'module:attribute', got {entry!r}")
        if name in self._entries and not replace:
            raise ConfigError(f"{self.kind} {name!r} is already registered (pass replace=True to override it)")
        self._entries[name] = entry
        self._info[name] = dict(info)
        return entry

    def unregister(self, name: str) -> None:
        self._check(name)
        del self._entries[name], self._info[name]

    def get(self, name: str) -> T:
        """The entry ``name``, importing it on first use if it was registered as ``"module:attribute"``."""
        self._check(name)
        entry = self._entries[name]
        if isinstance(entry, str):
            module, attr = entry.split(":")
            entry = getattr(importlib.import_module(module), attr)
            self._entries[name] = entry
        return entry

    def info(self, name: str) -> dict[str, Any]:
        """The metadata given when ``name`` was registered."""
        self._check(name)
        return dict(self._info[name])

    def names(self) -> list[str]:
        return sorted(self._entries)

    def _check(self, name: str) -> None:
        if name not in self._entries:
            raise ConfigError(f"unknown {self.kind} {name!r}; known: {', '.join(self.names()) or '(none)'}")

    def __getitem__(self, name: str) -> T:
        return self.get(name)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)

    def items(self) -> Iterator[tuple[str, T]]:
        return ((name, self.get(name)) for name in self.names())

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {self.names()})"


def build(registry: Registry[Callable[..., T]], name: str, **params: Any) -> T:
    """Call the entry ``name`` with ``params``: a registered class or factory, built by name."""
    return registry.get(name)(**params)
