"""Robot policies by name, for the command line and the benchmark runner.

A factory is a picklable ``functools.partial``, so worker processes build their own policy.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable

from solonav.sim.policy import RobotPolicy
from solonav.utils.validation import check_in

POLICIES: dict[str, str] = {
    "orca": "solonav.baselines.orca:ORCARobot",
    "straight": "solonav.baselines.straight:StraightToGoal",
    "social-force": "solonav.baselines.social_force_robot:SocialForceRobot",
    "solo": "solonav.planning.local_planner:solo_policy",
    "solo-dirl": "solonav.planning.local_planner:solo_dirl_policy",
    "crowdnav-rl": "solonav.baselines.crowdnav_rl:value_network_policy",  # CADRL / LSTM-RL / SARL; needs --model
    "sarl": "solonav.baselines.crowdnav_rl:sarl_policy",  # the shipped weights
    "lstm-rl": "solonav.baselines.crowdnav_rl:lstm_rl_policy",
    "cadrl": "solonav.baselines.crowdnav_rl:cadrl_policy",
}


def policy_class(name: str) -> type:
    check_in("policy", name, POLICIES)
    module, attr = POLICIES[name].split(":")
    return getattr(importlib.import_module(module), attr)


def policy_factory(name: str, **options) -> Callable[[], RobotPolicy]:
    """A picklable zero-argument constructor of the policy ``name`` with ``options``."""
    return functools.partial(policy_class(name), **options)
