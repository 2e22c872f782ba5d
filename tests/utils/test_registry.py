"""The one registry idiom: explicit registration, lazy 'module:attribute' entries, refusal by name."""

from __future__ import annotations

import sys

import pytest

from solonav.utils.registry import Registry, build
from solonav.utils.validation import ConfigError


def test_lazy_entries_import_on_first_use_only():
    reg = Registry("thing")
    reg.register("decimal", "decimal:Decimal", description="exact decimals")
    sys.modules.pop("decimal", None)
    assert "decimal" in reg and "decimal" not in sys.modules
    assert reg["decimal"]("1.5") * 2 == reg.get("decimal")("3.0")
    assert reg.info("decimal") == {"description": "exact decimals"}


def test_decorator_registration_and_build():
    reg = Registry("shape")

    @reg.register("square", sides=4)
    class Square:
        def __init__(self, size: float = 1.0) -> None:
            self.size = size

    assert reg.names() == ["square"] and list(reg) == ["square"] and len(reg) == 1
    assert build(reg, "square", size=2.0).size == 2.0
    assert reg.info("square")["sides"] == 4


def test_refusals_name_the_kind_the_name_and_the_known_names():
    reg = Registry("layer")
    reg.register("b", int)
    reg.register("a", float)
    with pytest.raises(ConfigError, match=r"unknown layer 'c'; known: a, b"):
        reg.get("c")
    with pytest.raises(ConfigError, match="layer 'a' is already registered"):
        reg.register("a", str)
    reg.register("a", str, replace=True)
    assert reg["a"] is str
    with pytest.raises(ConfigError, match="'module:attribute'"):
        reg.register("d", "no_colon_here")
    with pytest.raises(ConfigError, match="non-empty string"):
        reg.register("", int)
    reg.unregister("b")
    assert reg.names() == ["a"]
