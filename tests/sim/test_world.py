"""World step semantics, checked on hand-built scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.robot import ActionVW, ActionXY, RobotConfig
from solonav.sim.scenarios import Scene, make_scene
from solonav.sim.world import Event, World, WorldConfig, scenario_world_config
from solonav.utils.validation import ConfigError


def scene(humans=(), goals=None, robot_start=(0.0, -4.0), robot_goal=(0.0, 4.0), obstacles=()):
    humans = np.array(humans, dtype=float).reshape(-1, 2)
    goals = humans.copy() if goals is None else np.array(goals, dtype=float).reshape(-1, 2)
    return Scene("test", 0, np.array(robot_start), np.array(robot_goal), math.pi / 2, humans, goals, 0.3, 1.0,
                 obstacles=ObstacleSet(tuple(obstacles)))


def test_straight_run_reaches_goal_at_crowdnav_time():
    world = World()
    world.reset(scene())
    steps = 0
    while True:
        result = world.step(ActionXY(0.0, 1.0))
        steps += 1
        if result.done:
            break
    # 8 m at 1 m/s; success once the end position is within 0.3 m of the goal: after 31 steps (7.75 m).
    assert result.event is Event.SUCCESS
    assert steps == 31
    assert world.time == pytest.approx(7.75)


def test_timeout_follows_crowdnav_rule():
    world = World(WorldConfig(time_limit=5.0))
    world.reset(scene())
    events = []
    while not world.done:
        events.append(world.step(ActionXY(0.0, 0.0)).event)
    # CrowdNav times out on the step that starts at time_limit - 1 = 4 s, i.e. the 17th step.
    assert events[-1] is Event.TIMEOUT
    assert len(events) == 17


def test_collision_is_detected_within_a_step():
    # A human standing 1.0 m ahead: a 0.25 s step at 1 m/s does not reach it, but a 4 m/s... is capped at
    # v_pref, so use a tunnelling case instead: the human walks through the robot's path between samples.
    world = World()
    world.reset(scene(humans=[(0.8, -4.0)], goals=[(-5.0, -4.0)]))
    world.human_vel = np.array([[-4.0, 0.0]])  # fast enough to cross the robot's disc within one step
    result = world.step(ActionXY(0.0, 0.0))
    # Start gap 0.2 m, end gap |0.8 - 1.0| - 0.6 < 0: the continuous check sees the contact.
    assert result.event is Event.COLLISION
    assert result.min_gap < 0


def test_discomfort_when_closer_than_0_2_m():
    world = World()
    world.reset(scene(humans=[(0.75, -4.0)]))  # gap 0.15 m, human standing at its goal
    result = world.step(ActionXY(0.0, 0.0))
    assert result.event is Event.DISCOMFORT
    assert result.min_gap == pytest.approx(0.15)


def test_obstacle_collision_is_continuous():
    wall = PolygonObstacle.rectangle((0.0, -3.0), 4.0, 0.1)
    world = World()
    world.reset(scene(obstacles=[wall]))
    events = [world.step(ActionXY(0.0, 1.0)).event for _ in range(3)]
    # Robot centre at -4 + 0.25 k; it touches the wall (y = -3.05) when y >= -3.35, i.e. during step 3.
    assert events == [Event.NOTHING, Event.NOTHING, Event.COLLISION]


def test_circle_obstacle_collision():
    world = World()
    world.reset(scene(obstacles=[CircleObstacle((0.0, -3.0), 0.3)]))
    events = []
    while not world.done:
        events.append(world.step(ActionXY(0.0, 1.0)).event)
    assert events[-1] is Event.COLLISION and len(events) == 2  # gap 0.4 m closes during the 2nd step


def test_invisible_robot_is_ignored_by_humans_visible_robot_is_avoided():
    def closest_approach(visible: bool) -> float:
        world = World(WorldConfig(robot=RobotConfig(visible=visible), time_limit=12.0))
        world.reset(scene(humans=[(0.1, 2.0)], goals=[(0.1, -8.0)]))
        while not world.done:
            world.step(ActionXY(0.0, 0.0))
        traj = world.trajectory()
        return float(np.linalg.norm(traj.human_pos[:, 0] - traj.robot_pos, axis=1).min())

    assert closest_approach(False) < 0.6  # walks straight through the standing robot's disc
    assert closest_approach(True) >= 0.6  # goes around it


def test_holonomic_speed_is_capped_at_v_pref():
    world = World()
    world.reset(scene())
    world.step(ActionXY(3.0, 4.0))
    assert np.linalg.norm(world.robot_vel) == pytest.approx(1.0)


def test_unicycle_turns_then_moves_and_respects_limits():
    config = WorldConfig(robot=RobotConfig.fetch())
    world = World(config)
    world.reset(scene())
    world.step(ActionVW(1.0, 10.0))
    # Acceleration limits: v <= 1.0 * 0.25, w <= 3.0 * 0.25 (and |w| <= 1.7).
    assert world.motion.v == pytest.approx(0.25)
    assert world.motion.w == pytest.approx(0.75)
    assert world.robot_heading == pytest.approx(math.pi / 2 + 0.75 * 0.25)
    np.testing.assert_allclose(world.robot_vel, 0.25 * np.array([math.cos(world.robot_heading),
                                                                  math.sin(world.robot_heading)]))
    for _ in range(10):
        world.step(ActionVW(5.0, -5.0))
    assert world.motion.v == pytest.approx(1.0)
    assert world.motion.w == pytest.approx(-1.7)


@pytest.mark.parametrize("command", [ActionXY(math.nan, 0.0), (0.0, math.inf), ("a", 0), (1.0,)])
def test_bad_commands_are_refused(command):
    world = World()
    world.reset(scene())
    with pytest.raises(ConfigError, match="command"):
        world.step(command)


def test_wrong_command_type_for_kinematics():
    world = World(WorldConfig(robot=RobotConfig.fetch()))
    world.reset(scene())
    with pytest.raises(ConfigError, match="unicycle robot takes ActionVW"):
        world.step(ActionXY(0.0, 1.0))


def test_step_after_done_and_before_reset():
    world = World()
    with pytest.raises(RuntimeError, match="before World.reset"):
        world.step(ActionXY(0.0, 0.0))
    world.reset(scene(robot_start=(0.0, 3.9)))
    assert world.step(ActionXY(0.0, 0.0)).event is Event.SUCCESS
    with pytest.raises(RuntimeError, match="after the episode ended"):
        world.step(ActionXY(0.0, 0.0))


def test_trajectory_records_every_agent():
    world = World()
    world.reset(make_scene("circle_crossing", "test", 0))
    for _ in range(5):
        world.step(ActionXY(0.0, 0.5))
    traj = world.trajectory()
    assert traj.human_pos.shape == (6, 5, 2)
    assert traj.commands.shape == (5, 2)
    np.testing.assert_allclose(traj.times, np.arange(6) * 0.25)
    np.testing.assert_allclose(np.diff(traj.human_pos, axis=0), traj.human_vel[1:] * 0.25)


def test_new_goal_on_arrival():
    from solonav.sim.world import HumanConfig

    world = World(WorldConfig(humans=HumanConfig(new_goal_on_arrival=True)))
    world.reset(make_scene("circle_crossing", "test", 0))
    first_goals = world.human_goal.copy()
    for _ in range(60):
        world.step(ActionXY(0.0, 0.0))
        if world.done:
            break
    assert not np.allclose(world.human_goal, first_goals)
    assert np.all(np.isfinite(world.human_goal))


@pytest.mark.parametrize(("field", "kwargs"), [("world.time_step", {"time_step": 0.0}),
                                               ("world.time_limit", {"time_limit": -1}),
                                               ("world.discomfort_dist", {"discomfort_dist": math.nan})])
def test_world_config_errors_name_the_field(field, kwargs):
    with pytest.raises(ConfigError, match=field):
        WorldConfig(**kwargs)


@pytest.mark.parametrize(("field", "kwargs"), [("robot.radius", {"radius": 0}),
                                               ("robot.kinematics", {"kinematics": "ackermann"}),
                                               ("robot.max_angular_speed", {"max_angular_speed": -1.0})])
def test_robot_config_errors_name_the_field(field, kwargs):
    with pytest.raises(ConfigError, match=field):
        RobotConfig(**kwargs)


@pytest.mark.parametrize("crowd", ["orca", "social_force"])
def test_peeking_at_the_humans_changes_nothing(crowd):
    """CrowdNav's query_env oracle: the peeked velocities are the ones the step then uses, and peeking every
    step leaves the episode exactly as it was."""
    from solonav.sim.world import HumanConfig

    def run(peek: bool):
        world = World(WorldConfig(humans=HumanConfig(policy=crowd)))
        world.reset(make_scene("circle_crossing", "test", 7))
        for _ in range(30):
            peeked = world.peek_human_velocities() if peek else None
            if world.step(ActionXY(0.2, 0.6)).done:
                break
            if peek:
                np.testing.assert_array_equal(peeked, world.human_vel)
        return world.trajectory()

    a, b = run(False), run(True)
    np.testing.assert_array_equal(a.human_pos, b.human_pos)


def test_scenario_world_config_gives_each_scene_its_crowd_and_enough_time():
    assert scenario_world_config("circle_crossing") == WorldConfig()  # CrowdNav's world, 25 s for an 8 m crossing
    hall = scenario_world_config("hall")
    # The hall's 20 m crossing: 2.5 x 20 m / 1 m/s + 5 s; its PedSim-like crowd keeps walking to new goals.
    assert hall.time_limit == pytest.approx(55.0)
    assert (hall.humans.policy, hall.humans.new_goal_on_arrival) == ("social_force", True)
    assert scenario_world_config("hall", time_limit=False).time_limit == WorldConfig().time_limit
    assert scenario_world_config("hall", human_policy="orca").humans.policy == "orca"
    slow = WorldConfig(robot=RobotConfig(v_pref=0.5))
    assert scenario_world_config("hall", slow).time_limit == pytest.approx(105.0)
    with pytest.raises(ConfigError, match="scenario"):
        scenario_world_config("moon")
