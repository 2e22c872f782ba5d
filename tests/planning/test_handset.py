"""The hand-set linear cost (solonav.planning.handset) and its ``solo-handset`` policy."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from solonav.planning.handset import DEFAULT_WEIGHTS, SPEC_RECORD, LinearCost, handset_policy
from solonav.policies import policy_factory
from solonav.sim import RobotConfig, World, WorldConfig
from solonav.sim.scenarios import Scene
from solonav.utils.validation import ConfigError

CHANNELS = ("goal_distance", "free", "unknown", "occupied", "predicted_path", "social_distance")
WEIGHTS = [1.0, 0.0, 0.5, 2.0, -1.0, -4.0]


def test_the_reward_is_minus_the_weighted_sum_of_the_channels_worked_by_hand():
    phi = np.zeros((6, 1, 3), dtype=np.float32)
    # cell 0: far from the path, occupied, on a predicted path (-1) and in a social circle (-0.25)
    phi[:, 0, 0] = [1.0, 0.0, 0.0, 1.0, -1.0, -0.25]
    # cell 1: on the path and free: no cost
    phi[:, 0, 1] = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    # cell 2: half way, unknown, on two people's predicted paths (-2)
    phi[:, 0, 2] = [0.5, 0.0, 1.0, 0.0, -2.0, 0.0]
    reward = LinearCost(WEIGHTS, CHANNELS)(phi)
    # cost 0: 1*1 + 2*1 + (-1)(-1) + (-4)(-0.25) = 5; cost 2: 1*0.5 + 0.5*1 + (-1)(-2) = 3
    np.testing.assert_allclose(reward, [[-5.0, 0.0, -3.0]], atol=1e-6)
    by_name = LinearCost(dict(zip(CHANNELS, WEIGHTS, strict=True)), CHANNELS)
    np.testing.assert_array_equal(by_name(phi), reward)
    assert by_name.as_dict()["social_distance"] == -4.0


@pytest.mark.parametrize("weights", [WEIGHTS[:5], WEIGHTS + [1.0], [[1.0] * 6]])
def test_weights_of_the_wrong_length_are_refused_by_name(weights):
    with pytest.raises(ConfigError, match=r"handset\.weights.*one weight per channel \(6"):
        LinearCost(weights, CHANNELS)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_weights_are_refused_by_name(bad):
    with pytest.raises(ConfigError, match=r"handset\.weights must be finite"):
        LinearCost([1.0, 0.0, 0.5, bad, -1.0, -4.0], CHANNELS)
    with pytest.raises(ConfigError, match=r"handset\.weights must be numbers"):
        LinearCost([1.0, 0.0, "x", 2.0, -1.0, -4.0], CHANNELS)


def test_weights_by_name_must_name_every_channel_once():
    weights = dict(zip(CHANNELS, WEIGHTS, strict=True))
    with pytest.raises(ConfigError, match=r"handset\.weights.*unknown \['speed'\]"):
        LinearCost({**weights, "speed": 1.0}, CHANNELS)
    del weights["occupied"]
    with pytest.raises(ConfigError, match=r"missing \['occupied'\]"):
        LinearCost(weights, CHANNELS)


def test_features_of_another_channel_count_are_refused():
    with pytest.raises(ConfigError, match=r"features must be \(6, H, W\)"):
        LinearCost(WEIGHTS, CHANNELS)(np.zeros((5, 3, 3)))


def test_the_policy_uses_the_t_dirl_models_layers_and_the_default_weights():
    planner = policy_factory("solo-handset")()
    spec = json.loads(SPEC_RECORD.read_text())["feature_spec"]
    assert planner.stack.channels == tuple(c for _, channels in spec["layers"] for c in channels) == CHANNELS
    assert (planner.grid.rows, planner.grid.cols, planner.grid.resolution) == (spec["rows"], spec["cols"],
                                                                               spec["resolution"])
    assert planner.reward_fn.as_dict() == DEFAULT_WEIGHTS
    assert planner.name == "solo-handset" and planner.config.safety.enabled
    assert not policy_factory("solo-handset", safety=False)().config.safety.enabled
    with pytest.raises(ConfigError, match=r"handset\.weights"):
        handset_policy([1.0, 2.0])


def _drive(planner, humans=(), visible=True):
    humans = np.array(humans, dtype=float).reshape(-1, 2)
    scene = Scene("t", 0, np.array([0.0, -4.0]), np.array([0.0, 4.0]), math.pi / 2, humans, humans.copy(), 0.3,
                  1.0)
    world = World(WorldConfig(robot=RobotConfig(visible=visible), time_limit=15.0))
    obs = world.reset(scene)
    planner.reset(world.episode_info())
    separation = math.inf
    while not world.done:
        obs = world.step(planner.act(obs)).observation
        if len(humans):
            gaps = np.hypot(*(obs.humans.positions - obs.robot.position).T)
            separation = min(separation, float(gaps.min()))
    return world, separation


def test_the_policy_drives_to_the_goal_and_its_safety_check_stops_short_of_a_person_in_the_way():
    world, _ = _drive(policy_factory("solo-handset")())
    assert world.trajectory().events[-1].value == "success" and world.time < 10.0  # 8 m at 1 m/s, a little more
    # A person standing on the straight line who does not see the robot. The chosen weights price an occupied cell
    # below a detour (docs/studies/handset_cost.md), so without the check the robot walks into them; with it, not.
    world, _ = _drive(handset_policy(safety=False), humans=[(0.0, 0.0)], visible=False)
    assert world.trajectory().events[-1].value == "collision"
    world, separation = _drive(handset_policy(), humans=[(0.0, 0.0)], visible=False)
    assert world.trajectory().events[-1].value == "success" and separation > 0.6


def test_a_cost_on_obstacles_and_people_goes_around_a_person_in_the_way_without_the_safety_check():
    world, separation = _drive(handset_policy(WEIGHTS, safety=False), humans=[(0.0, 0.0)], visible=False)
    assert world.trajectory().events[-1].value == "success"
    assert separation > 0.7  # the two radii (0.3 + 0.3) and some room
    # The goal distance alone drives straight through them.
    world, _ = _drive(handset_policy([1.0, 0.0, 0.0, 0.0, 0.0, 0.0], safety=False), humans=[(0.0, 0.0)], visible=False)
    assert world.trajectory().events[-1].value == "collision"
