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


@pytest.mark.parametrize("objective", ["exit", "horizon", "space_time"])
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


def _crossing_inputs():
    """The robot at the origin facing +x toward a waypoint 10 m ahead; two people 1 m ahead, 1.5 and 2.5 m to the
    left, crossing to the right at 1 m/s: on the 3 x 3 grid of 1 m cells they pass the row ahead over the next 4 s."""
    from solonav.features import FeatureInput
    from solonav.features.grid import GridPose

    return FeatureInput(GridPose(0.0, 0.0, 0.0), 0.0, np.array([[10.0, 0.0]]),
                        people=np.array([[1.0, 1.5], [1.0, 2.5]]), people_velocities=np.tile([0.0, -1.0], (2, 1)))


def _keep_off_people(features: np.ndarray) -> np.ndarray:
    """Far from the waypoint is bad; a person's predicted path (channel 4, -1 where they stand) is much worse."""
    return 10.0 * features[4] - features[0]


def _closest_approach(planner: SoloPlanner, inputs, path) -> float:
    """The smallest distance (m) from the path's cell centres, one per second, to the people at that second."""
    centres = inputs.pose.to_world(planner.grid.cell_to_local(np.array(path)))
    return min(float(np.linalg.norm(inputs.people + inputs.people_velocities * k - centre, axis=1).min())
               for k, centre in enumerate(centres))


def test_the_space_time_objective_waits_for_crossing_people_the_exit_objective_cannot():
    _, record = load_reward_model(DEFAULT_MODELS["solo"])
    from solonav.features.stack import FeatureSpec

    spec = FeatureSpec.from_dict(record["feature_spec"])
    inputs, waypoint = _crossing_inputs(), np.array([10.0, 0.0])
    planners = {objective: SoloPlanner(None, spec, LocalPlannerConfig(objective=objective), reward_fn=_keep_off_people)
                for objective in ("exit", "space_time")}
    plans = {objective: planner.plan(inputs, waypoint, speed=1.0)[2].path for objective, planner in planners.items()}
    space_time, exit_path = plans["space_time"], plans["exit"]
    assert space_time[:2] == [(2, 1), (2, 1)] and planners["space_time"].target_cell(space_time) == (2, 1)  # holds
    assert space_time[-1][0] == 0  # ... then leaves through the far edge, behind the people
    assert _closest_approach(planners["space_time"], inputs, space_time) > 1.0
    assert exit_path == [(2, 1), (1, 1), (0, 1)]  # time-free: straight into the row they are crossing
    assert _closest_approach(planners["exit"], inputs, exit_path) < 0.6


def test_space_time_inputs_move_people_at_their_velocity_and_refuse_learned_predictions():
    from solonav.utils.validation import ConfigError

    inputs = _crossing_inputs()
    ahead = inputs.advanced(2.0)
    np.testing.assert_allclose(ahead.people, [[1.0, -0.5], [1.0, 0.5]])
    np.testing.assert_allclose(inputs.people, [[1.0, 1.5], [1.0, 2.5]])  # the original is left alone
    with_predictions = _crossing_inputs()
    with_predictions.predictions = np.zeros((2, 3, 2))
    with pytest.raises(ConfigError, match="predictions"):
        with_predictions.advanced(1.0)
    _, record = load_reward_model(DEFAULT_MODELS["solo"])
    from solonav.features.stack import FeatureSpec

    with pytest.raises(ConfigError, match="space_time"):
        SoloPlanner(None, FeatureSpec.from_dict(record["feature_spec"]), LocalPlannerConfig(objective="space_time"),
                    reward_fn=_keep_off_people, predictor=object())
    with pytest.raises(ConfigError, match="time_horizon"):
        LocalPlannerConfig(time_horizon=0.0)


def test_eval_takes_the_objective_for_the_solo_policies_only(capsys):
    import json
    import re

    from solonav.cli.main import PLANNER_OBJECTIVES, main
    from solonav.planning.local_planner import OBJECTIVES

    assert PLANNER_OBJECTIVES == OBJECTIVES
    argv = ["eval", "--policy", "solo", "--split", "val", "--start", "3", "--episodes", "1", "--workers", "1", "--json"]
    figures = {}
    for objective in ("exit", "space_time"):
        assert main([*argv, "--objective", objective]) == 0
        figures[objective] = json.loads(capsys.readouterr().out)
        assert figures[objective]["objective"] == objective
    steps = len(drive(SoloPlanner.from_file(config=LocalPlannerConfig(objective="space_time")), steps=400))
    assert figures["space_time"]["nav_time"] == pytest.approx(steps * 0.25)  # the same episode as the planner's own
    assert figures["space_time"]["path_length"] != figures["exit"]["path_length"]
    assert main(["eval", "--policy", "orca", "--objective", "space_time", "--episodes", "1"]) == 2
    assert re.search(r"--objective applies to the solo, solo-dirl(, \S+)* policies only, not 'orca'",
                     capsys.readouterr().err)
