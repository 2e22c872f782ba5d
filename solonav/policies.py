"""Robot policies by name, for the command line, the benchmark and the ROS simulator bridge.

A policy is anything with ``reset(info)`` and ``act(observation) -> command`` (:class:`solonav.sim.policy.RobotPolicy`).
Each one is registered once in :data:`POLICIES` (lazily, as ``"module:attribute"``, so listing them imports no torch)
with the options it takes: a map from the option's name on the command line (``--safety-space`` is
``safety_space``; ``--no-safety`` gives ``safety`` = False) to the keyword its constructor takes, and the options it
cannot do without. A policy may also declare ``setting``: keywords it takes from the episode's setting rather than
from an option (the value networks take ``visible``, to load the weights trained with the robot seen or unseen).
The command line reads these declarations; nothing else knows which policy takes what.

A factory is a picklable ``functools.partial``, so worker processes build their own policy.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import Any

from solonav.sim.policy import RobotPolicy
from solonav.utils.registry import Registry
from solonav.utils.validation import ConfigError

POLICIES: Registry[Callable[..., RobotPolicy]] = Registry("policy")

_VALUE_OPTIONS = {"model": "weights", "lookahead": "lookahead"}
_VALUE_SETTING = {"visible": "visible"}
POLICIES.register("orca", "solonav.baselines.orca:ORCARobot", options={"safety_space": "safety_space"},
                  description="ORCA through RVO2, as CrowdNav's ORCA robot")
POLICIES.register("straight", "solonav.baselines.straight:StraightToGoal", description="straight at the goal")
POLICIES.register("social-force", "solonav.baselines.social_force_robot:SocialForceRobot",
                  description="a social-force robot among the people")
_SOLO_OPTIONS = {"model": "model", "safety": "safety", "objective": "objective"}
POLICIES.register("solo", "solonav.planning.local_planner:solo_policy", options=_SOLO_OPTIONS,
                  description="SoLo T-DIRL: the shipped T-MEDIRL reward model, or --model")
POLICIES.register("solo-dirl", "solonav.planning.local_planner:solo_dirl_policy", options=_SOLO_OPTIONS,
                  description="SoLo DIRL: the shipped MEDIRL reward model, or --model")
POLICIES.register("solo-handset", "solonav.planning.handset:handset_policy",
                  options={"safety": "safety", "objective": "objective"},
                  description="the SoLo planner on a hand-set linear cost of the T-DIRL model's layers")
POLICIES.register("crowdnav-rl", "solonav.baselines.crowdnav_rl:value_network_policy",
                  options=_VALUE_OPTIONS, required=("model",),
                  description="a CADRL / LSTM-RL / SARL value network from --model")
POLICIES.register("sarl", "solonav.baselines.crowdnav_rl:sarl_policy", options=_VALUE_OPTIONS,
                  setting=_VALUE_SETTING, description="SARL, the shipped weights")
POLICIES.register("lstm-rl", "solonav.baselines.crowdnav_rl:lstm_rl_policy", options=_VALUE_OPTIONS,
                  setting=_VALUE_SETTING, description="LSTM-RL, the shipped weights")
POLICIES.register("cadrl", "solonav.baselines.crowdnav_rl:cadrl_policy", options=_VALUE_OPTIONS,
                  setting=_VALUE_SETTING, description="CADRL, the shipped weights")


NEGATED_FLAGS = {"safety": "--no-safety"}
"""Options given on the command line by their negation (``--no-safety`` gives ``safety=False``)."""


def option_flag(option: str) -> str:
    """The command-line flag that gives ``option`` (``safety_space``: ``--safety-space``; ``safety``:
    ``--no-safety``), for messages."""
    return NEGATED_FLAGS.get(option, f"--{option.replace('_', '-')}")


def policy_class(name: str) -> Callable[..., RobotPolicy]:
    """The class or factory registered as ``name``."""
    return POLICIES.get(name)


def policy_options(name: str, given: Mapping[str, Any], setting: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The constructor keywords of policy ``name`` from the options ``given`` by their command-line names (None:
    not given), and from the episode's ``setting`` (e.g. ``{"visible": True}``) those the policy declares it
    takes. An option the policy does not declare, or a required one missing, is refused by name."""
    declared: dict[str, str] = POLICIES.info(name).get("options", {})
    options = {keyword: setting[key] for key, keyword in POLICIES.info(name).get("setting", {}).items()
               if setting is not None and setting.get(key) is not None}
    for option, value in given.items():
        if value is None:
            continue
        if option not in declared:
            takers = [p for p in POLICIES.names() if option in POLICIES.info(p).get("options", {})]
            raise ConfigError(f"{option_flag(option)} applies to the {', '.join(takers)} policies only, "
                              f"not {name!r}")
        options[declared[option]] = value
    for option in POLICIES.info(name).get("required", ()):
        if given.get(option) is None:
            raise ConfigError(f"{option_flag(option)} is required for {name} "
                              f"({POLICIES.info(name).get('description', name)})")
    return options


def policy_factory(name: str, **options) -> Callable[[], RobotPolicy]:
    """A picklable zero-argument constructor of the policy ``name`` with constructor ``options``."""
    return functools.partial(policy_class(name), **options)
