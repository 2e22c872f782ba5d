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


def test_safety_trigger_lets_a_far_conflict_pass_and_still_acts_on_a_near_one():
    # Someone 3.5 m ahead walks at the robot: the gap of driving forward falls below 0.2 m after about 1.35 s.
    world, _ = observe(humans=[(0.0, -0.5)], goals=[(0.0, -8.0)])
    world.human_vel = np.array([[0.0, -1.0]])
    obs = world.observe()
    forward = ActionXY(0.0, 1.0)
    assert safe_command(forward, obs, 0.25).reason != "clear"  # the whole 3 s horizon sees it
    assert safe_command(forward, obs, 0.25, SafetyConfig(trigger=3.0)).reason != "clear"
    lazy = safe_command(forward, obs, 0.25, SafetyConfig(trigger=1.0))
    assert lazy.reason == "clear" and lazy.command == forward
    assert safe_command(forward, obs, 0.25, SafetyConfig(trigger=1.5)).reason != "clear"
    with pytest.raises(ConfigError, match="safety.trigger"):
        SafetyConfig(trigger=4.0)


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
    assert ahead.v == pytest.approx(0.25) and abs(ahead.w) < 1e-9  # from rest: 1.0 m/s^2 over one 0.25 s step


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
    from solonav.irl.model import save_reward_model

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


def _recorded_tracks(steps: int = 40):
    """People tracks from a closed-loop circle-crossing run, with a short occlusion and a person leaving."""
    from types import SimpleNamespace

    from solonav.sim.scenarios import make_scene

    world = World(WorldConfig(robot=RobotConfig(visible=True)))
    planner = solo_policy()
    obs = world.reset(make_scene("circle_crossing", "val", 3))
    planner.reset(world.episode_info())
    record = []
    for k in range(steps):
        people = obs.people
        keep = np.ones(len(people.ids), bool)
        if 10 <= k < 13:
            keep &= people.ids != people.ids[1]  # occluded for 0.75 s (< max_age)
        if k >= 20:
            keep &= people.ids != people.ids[-1]  # gone for good
        record.append((obs.time, SimpleNamespace(ids=people.ids[keep].copy(), positions=people.positions[keep].copy(),
                                                 velocities=people.velocities[keep].copy())))
        result = world.step(planner.act(obs))
        if result.done:
            break
        obs = result.observation
    return record


def _reference_histories(record, upto: int, obs_len: int, dt: float, max_age: float):
    """The documented resampling, one person and one query time at a time, from every sample so far."""
    now = record[upto][0]
    samples: dict[int, list] = {}
    for time, tr in record[: upto + 1]:
        for i, p, v in zip(tr.ids.tolist(), tr.positions, tr.velocities, strict=True):
            samples.setdefault(int(i), []).append((time, p, v))
    out = {}
    for i, s in samples.items():
        if s[-1][0] < now - max_age - 1e-9:
            continue
        hist, mask = [], []
        for k in range(obs_len):
            q = now - (obs_len - 1 - k) * dt
            before = [x for x in s if x[0] <= q + 1e-9]
            after = [x for x in s if x[0] >= q - 1e-9]
            if before and after:
                (t0, p0, _), (t1, p1, _) = before[-1], after[0]
                w = 0.0 if t1 - t0 <= 1e-9 else (q - t0) / (t1 - t0)
                hist.append(p0 + w * (p1 - p0))
                mask.append(True)
            else:
                t0, p0, v0 = s[0] if not before else s[-1]
                hist.append(p0 + (q - t0) * np.where(np.isfinite(v0), v0, 0.0))
                mask.append(False)
        out[i] = (np.array(hist), np.array(mask))
    return out


def test_track_predictor_matches_a_reference_history_and_prediction():
    from solonav.planning.local_planner import TrackPredictor

    record = _recorded_tracks()
    fast = TrackPredictor()  # one torch thread while predicting
    plain = TrackPredictor(fast.predictor, threads=None)
    history = fast.history
    threads = torch.get_num_threads()
    for step, (time, tr) in enumerate(record):
        points = fast.predict_tracks(time, tr)
        assert torch.get_num_threads() == threads  # restored
        np.testing.assert_allclose(points, plain.predict_tracks(time, tr), rtol=0, atol=1e-6)
        ids, hist, mask = history.histories()
        ref = _reference_histories(record, step, history.obs_len, history.dt, history.max_age)
        assert sorted(ids.tolist()) == sorted(ref)
        for i, h, m in zip(ids.tolist(), hist, mask, strict=True):
            np.testing.assert_allclose(h, ref[i][0], rtol=0, atol=1e-9)
            np.testing.assert_array_equal(m, ref[i][1])
        # the network sees exactly those histories
        expected = fast.predictor.predict(hist, mask)
        order = [ids.tolist().index(i) for i in tr.ids.tolist()]
        np.testing.assert_allclose(points, expected[order], rtol=0, atol=1e-6)


def test_safety_check_outruns_someone_walking_up_from_behind():
    # The robot creeps towards its goal (the PID brakes) while a person walks up behind it at 1 m/s: every slowed
    # version of the command is caught, so the check must also consider full speed.
    world, obs = observe(humans=[(0.0, -5.0)], goals=[(0.0, 8.0)])
    world.human_vel = np.array([[0.0, 1.0]])
    obs = world.observe()
    slow = ActionXY(0.0, 0.2)
    report = safe_command(slow, obs, 0.25)
    assert report.reason == "adjusted" and report.gap >= SafetyConfig().margin
    assert math.hypot(report.command.vx, report.command.vy) == pytest.approx(obs.robot.v_pref)
    without = safe_command(slow, obs, 0.25, SafetyConfig(escape=False))
    assert without.gap < report.gap


def test_safety_check_leaves_the_planner_alone_away_from_people():
    _, obs = observe(humans=[(6.0, 6.0)], goals=[(6.0, 9.0)])
    assert safe_command(ActionXY(0.0, 1.0), obs, 0.25).reason == "clear"


@pytest.mark.parametrize(("field", "value"), [("heading", math.nan), ("position", np.array([0.0, math.nan])),
                                              ("goal", np.array([math.inf, 4.0])),
                                              ("velocity", np.array([math.nan, 0.0]))])
def test_a_nan_in_the_robot_state_is_refused_by_name(field, value):
    import dataclasses

    planner = solo_policy()
    world, obs = observe()
    planner.reset(world.episode_info())
    obs.robot = dataclasses.replace(obs.robot, **{field: value})
    with pytest.raises(ConfigError, match=f"robot.{field} must be finite"):
        planner.act(obs)


def test_the_safety_check_ignores_readings_below_range_min_as_rep_117_says():
    import dataclasses

    _, obs = observe()  # nothing near the robot
    obs.scan = dataclasses.replace(obs.scan, ranges=np.zeros_like(obs.scan.ranges))  # 0 everywhere: no readings
    assert safe_command(ActionXY(0.0, 1.0), obs, 0.25).reason == "clear"  # no obstacle at the robot's centre
    obs.scan = dataclasses.replace(obs.scan, ranges=np.full_like(obs.scan.ranges, obs.scan.range_min))
    assert safe_command(ActionXY(0.0, 1.0), obs, 0.25).reason == "stop"  # returns at range_min still count
