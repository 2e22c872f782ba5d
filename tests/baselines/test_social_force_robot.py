"""The social force robot: goal seeking, avoiding a person and a pillar, stopping, kinematics, benchmark floor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.baselines.social_force_robot import ROBOT_PARAMS, SocialForceRobot
from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.policies import policy_class, policy_factory
from solonav.sim.forces import SocialForceParams
from solonav.sim.obstacles import CircleObstacle, ObstacleSet
from solonav.sim.policy import RobotPolicy
from solonav.sim.robot import ActionVW, ActionXY, RobotConfig
from solonav.sim.scenarios import Scene, make_scene
from solonav.sim.world import EpisodeInfo, Event, HumanStates, RobotState, World, WorldConfig
from solonav.utils.validation import ConfigError


def _run(policy: SocialForceRobot, scene: Scene, config: WorldConfig | None = None, *,
         known_map: bool = False) -> tuple[Event, np.ndarray, World]:
    """Drive ``policy`` through ``scene``; the final event, the robot's positions and the world."""
    world = World(config)
    observation = world.reset(scene)
    policy.reset(world.episode_info(known_map))
    result = None
    while result is None or not result.done:
        result = world.step(policy.act(observation))
        observation = result.observation
    return result.event, world.trajectory().robot_pos, world


def _standing_human_scene(x: float = 0.0) -> Scene:
    """The robot from (0, -4) to (0, 4) and one person standing (goal = start) at (x, 0)."""
    return Scene("standing", 0, np.array([0.0, -4.0]), np.array([0.0, 4.0]), math.pi / 2, np.array([[x, 0.0]]),
                 np.array([[x, 0.0]]), 0.3, 1.0)


def _observation(position, goal, velocity=(0.0, 0.0), humans=(), human_vel=None,
                 kinematics: str = "holonomic"):
    humans = np.asarray(humans, dtype=float).reshape(-1, 2)
    human_vel = np.zeros_like(humans) if human_vel is None else np.asarray(human_vel, dtype=float)
    robot = RobotState(np.asarray(position, float), np.asarray(velocity, float), math.pi / 2, np.asarray(goal, float),
                       0.3, 1.0, kinematics)
    return type("Obs", (), {"robot": robot, "humans": HumanStates(np.arange(len(humans)), humans, human_vel,
                                                                      np.full(len(humans), 0.3))})()


def test_protocol_and_registration():
    policy = SocialForceRobot()
    assert isinstance(policy, RobotPolicy)
    assert policy.name == "social-force"
    assert policy_class("social-force") is SocialForceRobot
    assert policy.params == ROBOT_PARAMS and policy.params.social_factor == 25.0
    assert SocialForceRobot(social_factor=7.0).params.social_factor == 7.0
    assert SocialForceRobot(SocialForceParams()).params == SocialForceParams()  # the plain PedSim agent


def test_invalid_options_are_refused_by_name():
    with pytest.raises(ConfigError, match="social_factor"):
        SocialForceRobot(social_factor=-1.0)
    with pytest.raises(ConfigError, match="relaxaton_time"):
        SocialForceRobot(relaxaton_time=0.5)
    with pytest.raises(ConfigError, match="SocialForceParams"):
        SocialForceRobot(params={"social_factor": 5.0})
    with pytest.raises(ConfigError, match="time_step"):
        SocialForceRobot().reset(EpisodeInfo(0.0, RobotConfig()))
    policy = SocialForceRobot()
    policy.reset(EpisodeInfo(0.25, RobotConfig()))
    with pytest.raises(ConfigError, match="observation.humans.positions"):
        policy.act(_observation((0.0, -4.0), (0.0, 4.0), humans=[[np.nan, 0.0]]))


def test_act_before_reset_raises():
    with pytest.raises(RuntimeError, match="before reset"):
        SocialForceRobot().act(_observation((0.0, -4.0), (0.0, 4.0)))


def test_without_humans_it_drives_straight_to_the_goal():
    scene = make_scene("circle_crossing", "test", 0, human_num=0)
    event, path, world = _run(SocialForceRobot(), scene)
    assert event is Event.SUCCESS
    assert np.abs(path[:, 0]).max() < 1e-9  # never leaves the straight line
    assert np.linalg.norm(path[-1] - scene.robot_goal) < 0.3
    # Relaxes toward v_pref (tau = 0.5 s): 8 m in well under 10 s, at most v_pref.
    speeds = np.linalg.norm(np.diff(path, axis=0), axis=1) / world.time_step
    assert speeds.max() <= 1.0 + 1e-9 and speeds[5:-3].min() > 0.9
    assert world.time < 10.0


def test_a_person_standing_on_the_path_is_passed_with_a_gap():
    scene = _standing_human_scene()
    event, path, world = _run(SocialForceRobot(), scene)  # robot invisible: the person stays put
    assert event is Event.SUCCESS
    assert np.allclose(world.human_pos, [[0.0, 0.0]])
    gap = np.linalg.norm(path - [0.0, 0.0], axis=1).min() - 0.6
    assert gap > 0.0
    assert np.abs(path[:, 0]).max() > 0.3  # a lateral detour, not a stop
    # Without the social force it would drive straight through the person.
    event, _, _ = _run(SocialForceRobot(social_factor=0.0), scene)
    assert event is Event.COLLISION


def test_a_known_pillar_is_avoided_and_an_unknown_one_hit():
    pillar = ObstacleSet((CircleObstacle((0.1, 0.0), 0.3),))
    scene = Scene("pillar", 0, np.array([0.0, -4.0]), np.array([0.0, 4.0]), math.pi / 2, np.zeros((0, 2)),
                  np.zeros((0, 2)), 0.3, 1.0, obstacles=pillar)
    event, path, _ = _run(SocialForceRobot(), scene, known_map=True)
    assert event is Event.SUCCESS
    assert pillar.distance_to_points(path).min() > 0.3
    event, _, _ = _run(SocialForceRobot(), scene, known_map=False)
    assert event is Event.COLLISION


def test_it_stops_at_the_goal():
    policy = SocialForceRobot()
    policy.reset(EpisodeInfo(0.25, RobotConfig()))
    assert policy.act(_observation((0.0, 3.8), (0.0, 4.0), velocity=(0.0, 1.0))) == ActionXY(0.0, 0.0)
    moving = policy.act(_observation((0.0, 3.0), (0.0, 4.0), velocity=(0.0, 1.0)))
    assert moving.vy > 0.5 and abs(moving.vx) < 1e-12
    policy.reset(EpisodeInfo(0.25, RobotConfig.fetch()))
    assert policy.act(_observation((0.0, 3.8), (0.0, 4.0), kinematics="unicycle")) == ActionVW(0.0, 0.0)


def test_an_oncoming_person_pushes_it_aside_and_back():
    policy = SocialForceRobot()
    policy.reset(EpisodeInfo(0.25, RobotConfig()))
    alone = policy.velocity(_observation((0.0, 0.0), (0.0, 4.0), velocity=(0.0, 1.0)))
    near = policy.velocity(_observation((0.0, 0.0), (0.0, 4.0), velocity=(0.0, 1.0), humans=[[0.0, 1.5]],
                                        human_vel=[[0.0, -1.0]]))
    far = policy.velocity(_observation((0.0, 0.0), (0.0, 4.0), velocity=(0.0, 1.0), humans=[[0.0, 9.0]],
                                       human_vel=[[0.0, -1.0]]))  # beyond interaction_range
    assert np.allclose(alone, [0.0, 1.0]) and np.allclose(far, alone)
    assert near[1] < alone[1] - 0.1 and abs(near[0]) > 0.1  # slows and steps aside
    assert np.hypot(*near) <= 1.0 + 1e-12


def test_unicycle_robot_reaches_the_goal_around_a_person():
    config = WorldConfig(robot=RobotConfig.fetch())
    policy = SocialForceRobot()
    event, path, world = _run(policy, _standing_human_scene(0.05), config)
    assert event is Event.SUCCESS
    assert np.linalg.norm(path - [0.05, 0.0], axis=1).min() > 0.6
    assert np.ptp(world.trajectory().robot_heading) > 0.2  # it turned to go around
    command = policy.act(_observation((0.0, 0.0), (1.0, 1.0), kinematics="unicycle"))
    assert isinstance(command, ActionVW) and command.w < 0  # heading pi/2, goal at 45 degrees: turn right


def test_circle_crossing_visible_success_floor():
    # Measured on test cases 0-49, robot visible, ORCA humans: success 1.00, collision 0.00 (500 cases: see
    # docs/baselines.md). The floor leaves room for small numerical changes, not for a broken policy (PedSim's
    # plain factor 5 gets about 0.6 here).
    specs = [EpisodeSpec("circle_crossing", "test", i) for i in range(50)]
    config = WorldConfig(robot=RobotConfig(visible=True))
    results = run_episodes(policy_factory("social-force"), specs, config, workers=1)
    summary = aggregate([r.metrics for r in results])
    assert summary["success_rate"] >= 0.9
    assert summary["collision_rate"] <= 0.06

