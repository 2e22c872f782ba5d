"""The planner's objective: the same plan whatever constant the reward carries, and the goal always reached."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.irl.model import load_reward_model
from solonav.irl.reward_net import NumpyRewardFunction
from solonav.planning import SoloPlanner
from solonav.planning.local_planner import DEFAULT_MODELS, LocalPlannerConfig
from solonav.sim import World, WorldConfig
from solonav.sim.scenarios import make_scene


def drive(planner: SoloPlanner, steps: int = 40):
    """Targets and commands of the first ``steps`` steps of validation case 3 (five ORCA people)."""
    world = World(WorldConfig())
    obs = world.reset(make_scene("circle_crossing", "val", 3))
    planner.reset(world.episode_info())
    out = []
    for _ in range(steps):
        command = planner.act(obs)
        out.append((tuple(planner.last.plan.path), tuple(np.round(planner.last.target, 12)), command))
        result = world.step(command)
        if result.done:
            break
        obs = result.observation
    return out


@pytest.mark.parametrize("objective", ["exit", "horizon"])
@pytest.mark.parametrize("level", [-7.5, 0.3, 40.0])
def test_adding_a_constant_to_the_reward_map_leaves_the_closed_loop_unchanged(objective, level):
    net, record = load_reward_model(DEFAULT_MODELS["solo"])
    from solonav.features.stack import FeatureSpec

    spec = FeatureSpec.from_dict(record["feature_spec"])
    learned = NumpyRewardFunction(net)
    config = LocalPlannerConfig(objective=objective)
    base = drive(SoloPlanner(None, spec, config, reward_fn=learned))
    shifted = drive(SoloPlanner(None, spec, config, reward_fn=lambda f: learned(f) + level))
    assert shifted == base
    assert len(base) > 10


def test_the_exit_objective_reaches_the_goal_where_the_horizon_objective_sits_still():
    """A reward whose best cell is the robot's own: the old objective stays there until the time limit."""
    _, record = load_reward_model(DEFAULT_MODELS["solo"])
    from solonav.features.stack import FeatureSpec

    spec = FeatureSpec.from_dict(record["feature_spec"])

    def sticky(features: np.ndarray) -> np.ndarray:
        reward = np.zeros(features.shape[1:])
        reward[-1, reward.shape[1] // 2] = 1.0
        return reward

    outcomes = {}
    for objective in ("exit", "horizon"):
        world = World(WorldConfig(time_limit=15.0))
        obs = world.reset(make_scene("circle_crossing", "val", 0, human_num=0))
        planner = SoloPlanner(None, spec, LocalPlannerConfig(objective=objective), reward_fn=sticky)
        planner.reset(world.episode_info())
        done = False
        while not done:
            result = world.step(planner.act(obs))
            obs, done = result.observation, result.done
        outcomes[objective] = world.trajectory().events[-1].name
    assert outcomes == {"exit": "SUCCESS", "horizon": "TIMEOUT"}


def test_unknown_objective_is_refused_by_name():
    from solonav.utils.validation import ConfigError

    with pytest.raises(ConfigError, match="objective"):
        LocalPlannerConfig(objective="teleport")
    with pytest.raises(ConfigError, match="step_cost"):
        LocalPlannerConfig(step_cost=-1.0)
    assert math.isfinite(LocalPlannerConfig().step_cost)


def test_the_lookahead_is_a_distance_whatever_the_cell_size():
    """2 m ahead: 2 cells of 1 m (the shipped grid, as before), 20 of 0.1 m, 6 of 1/3 m."""
    import torch

    from solonav.features import FeatureStack, LocalGrid
    from solonav.irl import RewardNet
    from solonav.utils.validation import ConfigError

    torch.manual_seed(0)
    for rows, resolution, cells in ((3, 1.0, 2), (31, 0.1, 20), (9, 1 / 3, 6)):
        spec = FeatureStack(LocalGrid(rows, rows, resolution)).spec
        planner = SoloPlanner(RewardNet(), spec)
        assert planner.lookahead_cells == cells
    assert SoloPlanner(RewardNet(), spec, LocalPlannerConfig(lookahead=0.1)).lookahead_cells == 1
    with pytest.raises(ConfigError, match="lookahead"):
        LocalPlannerConfig(lookahead=0.0)
