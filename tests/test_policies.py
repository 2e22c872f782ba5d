"""The policy registry: every entry resolves, and the options each declares are keywords its constructor takes."""

from __future__ import annotations

import inspect

import pytest

from solonav.policies import POLICIES, policy_factory, policy_options
from solonav.utils.validation import ConfigError


@pytest.mark.parametrize("name", POLICIES.names())
def test_every_policy_resolves_and_takes_its_declared_options(name):
    factory = POLICIES.get(name)
    assert callable(factory)
    parameters = inspect.signature(factory).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    declared = {**POLICIES.info(name).get("options", {}), **POLICIES.info(name).get("setting", {})}
    for keyword in declared.values():
        assert keyword in parameters or takes_any, f"{name} declares {keyword!r} but does not take it"
    assert POLICIES.info(name).get("description")


def test_options_map_to_constructor_keywords():
    assert policy_options("orca", {"safety_space": 0.15, "model": None}) == {"safety_space": 0.15}
    assert policy_options("sarl", {"model": "w.pt", "lookahead": "oracle"}) == {"weights": "w.pt",
                                                                                "lookahead": "oracle"}
    assert policy_options("solo", {"model": "m.pt"}) == {"model": "m.pt"}


def test_the_setting_reaches_only_the_policies_that_take_it():
    """The value networks take the robot's visibility from the episode's setting (to load the weights trained in
    it); the others are not handed it."""
    assert policy_options("cadrl", {}, {"visible": True}) == {"visible": True}
    assert policy_options("sarl", {"model": "w.pt"}, {"visible": False}) == {"weights": "w.pt", "visible": False}
    assert policy_options("orca", {}, {"visible": True}) == {}
    assert policy_options("solo", {}, {"visible": None}) == {}


def test_an_undeclared_option_is_refused_naming_the_policies_that_take_it():
    with pytest.raises(ConfigError, match=r"--safety-space applies to the orca policies only, not 'solo'"):
        policy_options("solo", {"safety_space": 0.1})
    with pytest.raises(ConfigError, match="--lookahead applies to the cadrl, crowdnav-rl, lstm-rl, sarl policies only"):
        policy_options("orca", {"lookahead": "cv"})


def test_a_required_option_is_refused_when_missing():
    with pytest.raises(ConfigError, match="--model is required for crowdnav-rl"):
        policy_options("crowdnav-rl", {"model": None})


def test_an_unknown_policy_names_the_known_ones():
    with pytest.raises(ConfigError, match="unknown policy 'nope'; known: cadrl, crowdnav-rl"):
        policy_factory("nope")


def test_a_registered_policy_is_found_by_name():
    class Still:
        def reset(self, info):
            pass

        def act(self, observation):
            return None

    POLICIES.register("still-test", Still, description="stands still")
    try:
        assert isinstance(policy_factory("still-test")(), Still)
        with pytest.raises(ConfigError, match="already registered"):
            POLICIES.register("still-test", Still)
    finally:
        POLICIES.unregister("still-test")
    assert "still-test" not in POLICIES
