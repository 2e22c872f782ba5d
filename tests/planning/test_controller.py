"""The controller's commands stay within the robot's limits, so the simulator executes them unchanged."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from solonav.planning import Controller
from solonav.sim import ActionVW, ActionXY, RobotConfig, World, WorldConfig
from solonav.sim.obstacles import ObstacleSet
from solonav.sim.robot import RobotMotion, apply_command
from solonav.sim.scenarios import Scene

DT = 0.25


def robot_state(config: RobotConfig, v: float = 0.0, w: float = 0.0, velocity=(0.0, 0.0)):
    """The robot at (0, -4) facing north (heading pi/2), moving at (v, w) (unicycle) or ``velocity`` (holonomic)."""
    world = World(WorldConfig(robot=config))
    obs = world.reset(Scene("t", 0, np.array([0.0, -4.0]), np.array([0.0, 4.0]), math.pi / 2, np.zeros((0, 2)),
                            np.zeros((0, 2)), 0.3, 1.0, obstacles=ObstacleSet(())))
    if config.kinematics == "unicycle":
        velocity = (0.0, v)
    return dataclasses.replace(obs.robot, v=v, w=w, velocity=np.array(velocity, dtype=float))


def test_a_unicycle_from_rest_accelerates_within_its_limits():
    fetch = RobotConfig.fetch()
    ahead = Controller().command(robot_state(fetch), np.array([0.0, -2.0]), fetch, DT)
    assert tuple(ahead) == pytest.approx((0.25, 0.0))  # 1.0 m/s^2 over 0.25 s
    # Target to the left (90 degrees): the heading PID asks 2.5 * pi/2 = 3.9 rad/s; the turn rate may grow by
    # 3.0 rad/s^2 * 0.25 s = 0.75 rad/s, and cos(90 deg) = 0 leaves no forward speed.
    left = Controller().command(robot_state(fetch), np.array([-2.0, -4.0]), fetch, DT)
    assert tuple(left) == pytest.approx((0.0, 0.75))


def test_a_turning_unicycle_cannot_reverse_its_turn_in_one_step():
    fetch = RobotConfig.fetch()
    state = robot_state(fetch, v=1.0, w=1.5)
    right = Controller().command(state, np.array([2.0, -4.0]), fetch, DT)  # target to the right: w wants -1.7
    assert right.w == pytest.approx(1.5 - 0.75) and right.v == pytest.approx(0.75)  # cos(-90 deg) = 0: brake
    # Without acceleration limits only the speed and turn-rate caps apply.
    free = RobotConfig(kinematics="unicycle", max_angular_speed=1.7)
    assert tuple(Controller().command(state, np.array([2.0, -4.0]), free, DT)) == pytest.approx((0.0, -1.7))


def test_a_holonomic_command_is_unchanged_without_limits_and_capped_with_them():
    # Without an acceleration limit: the PID's velocity capped at v_pref, as before (kp 1.5 * 8 m >> 1 m/s).
    free = Controller().command(robot_state(RobotConfig()), np.array([0.0, 4.0]), RobotConfig(), DT)
    assert tuple(free) == (0.0, 1.0)
    limited = RobotConfig(max_linear_accel=2.0)
    state = robot_state(limited, velocity=(0.6, 0.0))
    # Wanted (0, 1); from (0.6, 0) the change is (-0.6, 1) (1.166 m/s), capped at 2.0 * 0.25 = 0.5 m/s.
    command = Controller().command(state, np.array([0.0, 4.0]), limited, DT)
    delta = np.array([-0.6, 1.0]) * 0.5 / math.hypot(0.6, 1.0)
    assert tuple(command) == pytest.approx((0.6 + delta[0], delta[1]))


@pytest.mark.parametrize("kinematics", ["unicycle", "holonomic"])
def test_the_simulator_executes_the_controllers_commands_unchanged(kinematics):
    config = RobotConfig.fetch() if kinematics == "unicycle" else RobotConfig(max_linear_accel=1.0)
    rng = np.random.default_rng(0)
    controller = Controller()
    for _ in range(50):
        v, w = rng.uniform(0.0, 1.0), rng.uniform(-1.7, 1.7)
        velocity = rng.uniform(-0.7, 0.7, 2)
        state = robot_state(config, v=v, w=w, velocity=velocity)
        command = controller.command(state, rng.uniform(-5, 5, 2), config, DT)
        prev = RobotMotion(state.velocity, state.heading, state.v, state.w)
        executed = apply_command(config, command, state.heading, prev, DT)
        if isinstance(command, ActionVW):
            assert (executed.v, executed.w) == pytest.approx(tuple(command), abs=1e-12)
        else:
            assert isinstance(command, ActionXY)
            np.testing.assert_allclose(executed.velocity, tuple(command), atol=1e-12)
