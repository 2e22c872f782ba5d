"""Package names imported on first use: nothing loads until a name is asked for, an unknown name is an
AttributeError naming the package."""

from __future__ import annotations

import subprocess
import sys

import pytest

from solonav.utils.lazy import lazy_exports


def test_a_name_loads_its_module_on_first_use_and_is_kept():
    code = ("import sys, solonav.sim as sim; assert 'solonav.sim.world' not in sys.modules; "
            "world = sim.World; assert 'solonav.sim.world' in sys.modules; assert vars(sim)['World'] is world")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_exports_and_refusal():
    namespace = {"__name__": "pkg"}
    getattr_, dir_, all_ = lazy_exports(namespace, {"Fraction": "fractions", "sqrt": "math"})
    assert all_ == ["Fraction", "sqrt"] and set(all_) <= set(dir_())
    assert getattr_("sqrt")(9.0) == 3.0 and "sqrt" in namespace
    with pytest.raises(AttributeError, match="module 'pkg' has no attribute 'cos'"):
        getattr_("cos")
