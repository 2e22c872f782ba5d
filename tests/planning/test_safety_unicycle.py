"""The safety check for a unicycle (turns searched over the reachable set), and the holonomic check unchanged."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from solonav.planning import SafetyConfig, safe_command
from solonav.planning.safety import reachable_commands, unicycle_paths
from solonav.sim import ActionVW, ActionXY, RobotConfig, World, WorldConfig
from solonav.sim.obstacles import ObstacleSet
from solonav.sim.robot import RobotMotion, apply_command
from solonav.sim.scenarios import Scene
from solonav.utils.validation import ConfigError

FETCH = RobotConfig.fetch()
DT = 0.25


def scene(humans=(), goals=None, start=(0.0, -4.0), goal=(0.0, 4.0)):
    humans = np.array(humans, dtype=float).reshape(-1, 2)
    goals = humans.copy() if goals is None else np.array(goals, dtype=float).reshape(-1, 2)
    return Scene("t", 0, np.array(start), np.array(goal), math.pi / 2, humans, goals, 0.3, 1.0,
                 obstacles=ObstacleSet(()))


def moving(obs, v: float, w: float = 0.0):
    """The observation with the robot already driving at (v, w) along its heading."""
    h = obs.robot.heading
    obs.robot = dataclasses.replace(obs.robot, v=v, w=w, velocity=v * np.array([math.cos(h), math.sin(h)]))
    return obs


def oncoming(visible: bool = False):
    """A Fetch-like robot at (0, -4) driving north at 1 m/s; a person 3 m ahead (0.1 m to the side) walks south
    at 1 m/s toward a goal behind the robot."""
    world = World(WorldConfig(robot=RobotConfig.fetch(visible), time_limit=8.0))
    world.reset(scene(humans=[(0.1, -1.0)], goals=[(0.1, -9.0)]))
    world.human_vel = np.array([[0.0, -1.0]])
    world.motion = RobotMotion(np.array([0.0, 1.0]), math.pi / 2, 1.0, 0.0)
    return world, moving(world.observe(), 1.0)


def test_a_unicycle_turns_away_from_someone_walking_at_it_instead_of_only_braking():
    _, obs = oncoming()
    report = safe_command(ActionVW(1.0, 0.0), obs, DT, robot_config=FETCH)
    # Closing at 2 m/s from a 2.4 m gap: braking (1 m/s^2, 0.5 m to stop) cannot keep 0.2 m; turning can.
    assert report.reason == "adjusted" and report.gap >= SafetyConfig().margin
    assert report.command.v > 0.5 and abs(report.command.w) > 0.3
    # The person is 0.1 m to the robot's right (east): the check turns left, away from them.
    assert report.command.w > 0


def test_in_closed_loop_the_turning_check_avoids_a_person_the_braking_one_hits():
    # The person does not see the robot (invisible) and walks straight through its start.
    outcomes = {}
    for turning in (True, False):
        world, obs = oncoming()
        while not world.done:
            if turning:
                command = safe_command(ActionVW(1.0, 0.0), obs, DT, robot_config=FETCH).command
            else:
                command = ActionVW(0.0, 0.0)  # what braking as hard as the limits allow gives at best
            result = world.step(command)
            obs = result.observation
            if result.event.value == "collision":
                break
        outcomes[turning] = result.event.value
    assert outcomes[False] == "collision" and outcomes[True] != "collision"


def test_reachable_commands_follow_the_acceleration_and_speed_limits():
    _, obs = oncoming()
    config = SafetyConfig()
    # Hand-worked: 1.0 m/s^2 and 3.0 rad/s^2 over 0.25 s allow 0.25 m/s and 0.75 rad/s of change.
    (v_lo, v_hi), (w_lo, w_hi) = reachable_commands(moving(obs, 0.5, 1.5).robot, FETCH, DT, config)
    assert (v_lo, v_hi) == pytest.approx((0.25, 0.75)) and (w_lo, w_hi) == pytest.approx((0.75, 1.7))
    (v_lo, v_hi), (w_lo, w_hi) = reachable_commands(moving(obs, 0.9, -0.2).robot, FETCH, DT, config)
    assert (v_lo, v_hi) == pytest.approx((0.65, 1.0)) and (w_lo, w_hi) == pytest.approx((-0.95, 0.55))
    # No limits but v_pref: any forward speed, and turns of up to max_turn in one step.
    free = RobotConfig(kinematics="unicycle")
    (v_lo, v_hi), (w_lo, w_hi) = reachable_commands(moving(obs, 0.5).robot, free, DT, config)
    assert (v_lo, v_hi) == (0.0, 1.0) and (w_lo, w_hi) == pytest.approx((-math.pi / DT, math.pi / DT))


@pytest.mark.parametrize(("v", "w"), [(1.0, 0.0), (0.4, 1.2), (0.0, -0.5)])
def test_every_changed_command_is_reachable_from_the_robot_s_current_motion(v, w):
    _, obs = oncoming()
    obs = moving(obs, v, w)
    report = safe_command(ActionVW(1.0, -1.7), obs, DT, robot_config=FETCH)
    assert report.reason in ("adjusted", "stop")
    assert max(0.0, v - 0.25) - 1e-9 <= report.command.v <= min(1.0, v + 0.25) + 1e-9
    assert max(-1.7, w - 0.75) - 1e-9 <= report.command.w <= min(1.7, w + 0.75) + 1e-9
    # The simulator executes it unchanged.
    executed = apply_command(FETCH, report.command, obs.robot.heading,
                             RobotMotion(obs.robot.velocity, obs.robot.heading, v, w), DT)
    assert (executed.v, executed.w) == pytest.approx(tuple(report.command))


def test_a_clear_unicycle_command_passes_unchanged():
    world = World(WorldConfig(robot=FETCH))
    obs = world.reset(scene(humans=[(6.0, 6.0)], goals=[(6.0, 9.0)]))
    for command in (ActionVW(1.0, 0.0), ActionVW(0.3, 1.7)):  # beyond what one step from rest reaches: kept as is
        report = safe_command(command, obs, DT, robot_config=FETCH)
        assert report.reason == "clear" and report.command == command


def test_braking_is_as_hard_as_the_limits_allow_when_nothing_helps():
    # Inside a ring of standing people 1.0 m away (gap 0.4 m), driving at 0.6 m/s: every candidate keeps at least
    # 0.35 m/s for 4 s (over 1 m) and meets the ring; braking (0.35, then 0.1 m/s, then stopped) covers under
    # 0.15 m and keeps 0.25 m. So the check brakes: 0.6 - 1.0 m/s^2 * 0.25 s = 0.35 m/s, keeping the turn rate.
    world = World(WorldConfig(robot=FETCH))
    ring = [(math.cos(a), -4.0 + math.sin(a)) for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    world.reset(scene(humans=ring))
    obs = moving(world.observe(), 0.6, 0.2)
    report = safe_command(ActionVW(1.0, 0.2), obs, DT, robot_config=FETCH)
    assert report.reason == "stop" and tuple(report.command) == pytest.approx((0.35, 0.2))
    assert report.gap >= SafetyConfig().margin


@pytest.mark.parametrize("then", ["arc", "straighten", "brake"])
def test_rollouts_follow_the_simulator_step_by_step(then):
    # Sampled once per step, each rollout is the simulator applying the command, then (v, w) kept ("arc"),
    # (v, 0) ("straighten") or (0, 0) ("brake") under the Fetch limits.
    v0, w0, heading = 0.8, 1.2, 0.3
    times = DT * np.arange(1, 9)
    path = unicycle_paths(np.array([1.0, 2.0]), heading, np.array([v0]), np.array([w0]), DT, times, then, FETCH)[0]
    after = {"arc": ActionVW(v0, w0), "straighten": ActionVW(v0, 0.0), "brake": ActionVW(0.0, 0.0)}[then]
    position, motion = np.array([1.0, 2.0]), RobotMotion(np.zeros(2), heading, v0, w0)
    expected = []
    for k in range(len(times)):
        motion = apply_command(FETCH, ActionVW(v0, w0) if k == 0 else after, motion.heading, motion, DT)
        position = position + motion.velocity * DT
        expected.append(position)
    np.testing.assert_allclose(path, np.array(expected), atol=1e-12)


# The previous implementation's answers (commit 7132c0f) on three scenes: the holonomic search is unchanged.
@pytest.mark.parametrize(("name", "expected"), [
    ("head-on", ("adjusted", -0.49999999999999983, 0.8660254037844387, 0.21114067363874828)),  # 30 deg left
    ("behind", ("adjusted", 0.0, 1.0, 0.39999999999999997)),  # full speed ahead, away from the person
    ("two", ("adjusted", 0.9294228634059949, 0.19019237886466828, 0.284834864135912)),
])
def test_the_holonomic_check_gives_the_same_commands_as_before(name, expected):
    humans, goals, vel, command = {
        "head-on": ([(0.3, -2.0)], [(0.3, -8.0)], [[0.0, -1.0]], ActionXY(0.0, 1.0)),
        "behind": ([(0.0, -5.0)], [(0.0, 8.0)], [[0.0, 1.0]], ActionXY(0.0, 0.2)),
        "two": ([(1.0, -3.0), (-0.8, -2.5)], [(-3, -3), (3, -2.5)], [[-0.8, 0.0], [0.7, -0.3]], ActionXY(0.3, 0.9)),
    }[name]
    world = World(WorldConfig())
    world.reset(scene(humans=humans, goals=goals))
    world.human_vel = np.array(vel)
    report = safe_command(command, world.observe(), DT)
    assert (report.reason, report.command.vx, report.command.vy, report.gap) == expected


@pytest.mark.parametrize(("field", "value"), [("unicycle_rollout", "spiral"), ("unicycle_speed_steps", 1),
                                              ("unicycle_turn_rate_steps", 2.5), ("unicycle_buffer", -0.1)])
def test_bad_unicycle_settings_are_refused_by_name(field, value):
    with pytest.raises(ConfigError, match=f"safety.{field}"):
        SafetyConfig(**{field: value})


def test_without_acceleration_limits_braking_stops_at_once():
    # Hand-worked: 1 m/s east for the first 0.25 s step, then stopped; no NaN from an infinite limit.
    free = RobotConfig(kinematics="unicycle")
    times = DT * np.arange(1, 5)
    path = unicycle_paths(np.zeros(2), 0.0, np.array([1.0]), np.array([0.0]), DT, times, "brake", free)[0]
    np.testing.assert_allclose(path, [[0.25, 0.0]] * 4, atol=1e-12)
