"""The SoLo local planner, its controller and its safety check."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from solonav.features import FeatureStack, LocalGrid
from solonav.irl import RewardNet
from solonav.planning import PID, Controller, PIDGains, SafetyConfig, SoloPlanner, safe_command
from solonav.planning.local_planner import solo_dirl_policy, solo_policy
from solonav.sim import ActionVW, ActionXY, RobotConfig, World, WorldConfig
from solonav.sim.obstacles import ObstacleSet, PolygonObstacle
from solonav.sim.scenarios import Scene
from solonav.utils.validation import ConfigError


def scene(humans=(), goals=None, obstacles=(), start=(0.0, -4.0), goal=(0.0, 4.0)):
    humans = np.array(humans, dtype=float).reshape(-1, 2)
    goals = humans.copy() if goals is None else np.array(goals, dtype=float).reshape(-1, 2)
    return Scene("t", 0, np.array(start), np.array(goal), math.pi / 2, humans, goals, 0.3, 1.0,
                 obstacles=ObstacleSet(tuple(obstacles)))


def observe(world_config=None, **kw):
    world = World(world_config or WorldConfig())
    return world, world.reset(scene(**kw))


# --- safety ----------------------------------------------------------------------------------------------
def test_safety_check_refuses_driving_into_an_oncoming_person():
    world, obs = observe(humans=[(0.0, -3.0)], goals=[(0.0, -8.0)])
    world.human_vel = np.array([[0.0, -1.0]])  # walking straight at the robot
    obs = world.observe()
    forward = ActionXY(0.0, 1.0)
    report = safe_command(forward, obs, 0.25)
    assert report.reason in ("adjusted", "stop")
    assert report.command != forward
    # Whatever it does instead keeps more distance over the next second than driving forward would.
    assert report.command.vy < 0.5
    off = safe_command(forward, obs, 0.25, SafetyConfig(enabled=False))
    assert off.command == forward and off.reason == "off"


def test_safety_check_stops_before_a_wall_and_leaves_a_clear_road_alone():
    wall = PolygonObstacle.rectangle((0.0, -3.4), 4.0, 0.2)  # 0.3 m in front of the robot's disc
    _, obs = observe(obstacles=[wall])
    report = safe_command(ActionXY(0.0, 1.0), obs, 0.25)
    # The wall is 0.2 m away: within the 0.5 s static look-ahead the robot may close at most 0.15 m of it.
    assert report.reason in ("adjusted", "stop") and report.command.vy * 0.5 <= 0.15 + 1e-9
    _, clear = observe()
    assert safe_command(ActionXY(0.0, 1.0), clear, 0.25).reason == "clear"


def test_unicycle_safety_slows_or_stops():
    world, obs = observe(WorldConfig(robot=RobotConfig.fetch()), humans=[(0.0, -3.2)])
    report = safe_command(ActionVW(1.0, 0.0), obs, 0.25)
    assert report.command.v < 1.0


def test_safety_check_in_closed_loop_avoids_a_person_standing_in_the_way():
    # Drive straight at a standing person with the safety check on: no collision.
    world = World(WorldConfig(robot=RobotConfig(visible=True), time_limit=12.0))
    obs = world.reset(scene(humans=[(0.0, -1.0)]))
    while not world.done:
        command = safe_command(ActionXY(0.0, 1.0), obs, 0.25).command
        result = world.step(command)
        obs = result.observation
        assert result.event.value != "collision"


# --- controller ------------------------------------------------------------------------------------------
def test_pid_terms_and_integral_clamp():
    pid = PID(PIDGains(kp=2.0, ki=1.0, kd=0.5, integral_limit=1.0), dim=1)
    assert pid(np.array([1.0]), 0.5)[0] == pytest.approx(2.0 + 0.5)  # P + I (integral 0.5), no D on the first call
    assert pid(np.array([1.0]), 0.5)[0] == pytest.approx(2.0 + 1.0)  # integral 1.0, error unchanged
    assert pid(np.array([1.0]), 0.5)[0] == pytest.approx(2.0 + 1.0)  # integral clamped at 1.0
    # Error drops to 0: P 0, I stays clamped at 1.0, D = 0.5 * (0 - 1) / 0.5 = -1.
    assert pid(np.array([0.0]), 0.5)[0] == pytest.approx(0.0 + 1.0 - 1.0)


def test_holonomic_controller_saturates_at_v_pref_and_points_at_the_target():
    _, obs = observe()
    command = Controller().command(obs.robot, np.array([3.0, -4.0]), RobotConfig(), 0.25)
    assert np.hypot(command.vx, command.vy) == pytest.approx(1.0)
    assert command.vx > 0.99 and abs(command.vy) < 1e-9


def test_unicycle_controller_turns_before_driving():
    world, obs = observe(WorldConfig(robot=RobotConfig.fetch()))
    command = Controller().command(obs.robot, obs.robot.position + np.array([-2.0, -1.0]), RobotConfig.fetch(), 0.25)
    assert command.v == 0.0 and command.w > 0  # target behind-left: turn left on the spot
    ahead = Controller().command(obs.robot, obs.robot.position + np.array([0.0, 2.0]), RobotConfig.fetch(), 0.25)
    assert ahead.v > 0.9 and abs(ahead.w) < 1e-9


# --- planner ---------------------------------------------------------------------------------------------
def test_shipped_models_load_and_reach_the_goal_on_an_empty_scene():
    for make in (solo_policy, solo_dirl_policy):
        planner = make()
        world = World()
        obs = world.reset(scene())
        planner.reset(world.episode_info())
        while not world.done:
            obs = world.step(planner.act(obs)).observation
        assert world.trajectory().events[-1].value == "success"
        assert world.time < 10.0  # 8 m at 1 m/s plus a little


def test_planner_runs_on_a_fine_grid_with_any_model_of_that_grid():
    torch.manual_seed(0)
    spec = FeatureStack(LocalGrid(31, 31, 0.1)).spec
    planner = SoloPlanner(RewardNet(), spec)
    world = World()
    obs = world.reset(scene(humans=[(1.0, -2.0)]))
    planner.reset(world.episode_info())
    for _ in range(5):
        command = planner.act(obs)
        assert np.all(np.isfinite(command))
        obs = world.step(command).observation
    assert planner.last.features.shape == (6, 31, 31)


def test_planner_refuses_a_mismatched_model_and_acting_before_reset(tmp_path):
    from solonav.irl.train import save_reward_model

    save_reward_model(tmp_path / "m.pt", RewardNet(), FeatureStack(LocalGrid(5, 5, 0.6)).spec)
    planner = SoloPlanner.from_file(tmp_path / "m.pt")
    assert planner.grid == LocalGrid(5, 5, 0.6)
    with pytest.raises(RuntimeError, match="before reset"):
        planner.act(observe()[1])
    with pytest.raises(ConfigError, match="does not exist"):
        SoloPlanner.from_file(tmp_path / "missing.pt")
    with pytest.raises(ConfigError, match="channels"):
        SoloPlanner(RewardNet(), FeatureStack(LocalGrid(3, 3, 1.0), []).spec)


def test_learned_trajectory_prediction_feeds_the_feature_layer():
    from solonav.planning.local_planner import TrackPredictor

    planner = solo_policy(learned_prediction=True)
    assert isinstance(planner.predictor, TrackPredictor)
    world = World(WorldConfig(robot=RobotConfig(visible=True)))
    from solonav.sim.scenarios import make_scene

    obs = world.reset(make_scene("circle_crossing", "test", 0))
    planner.reset(world.episode_info())
    for _ in range(12):
        obs = world.step(planner.act(obs)).observation
    layer = planner.last.features[4]
    assert np.all(np.isfinite(layer)) and layer.min() < 0  # someone's predicted path crosses the grid
