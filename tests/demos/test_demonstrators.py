"""Scripted demonstrators: valid commands in both kinematics, reproducible noise, distinct and ranked manners."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.demos.collect import episode_stats
from solonav.demos.orca_demonstrator import ORCADemonstrator, ORCADemoParams
from solonav.demos.presets import DEMONSTRATORS, describe_demonstrators, make_demonstrator
from solonav.demos.reactive import ReactiveParams
from solonav.demos.social_force_demonstrator import SocialForceDemoParams
from solonav.sim.recording import record_episode
from solonav.sim.robot import ActionVW, ActionXY, RobotConfig
from solonav.sim.scenarios import Scene, make_scene
from solonav.sim.sensors import TrackerConfig
from solonav.sim.world import World, WorldConfig
from solonav.utils.registry import Registry
from solonav.utils.validation import ConfigError

NAMES = sorted(DEMONSTRATORS)


def _world(kinematics: str = "holonomic", **kwargs) -> World:
    robot = RobotConfig(visible=True) if kinematics == "holonomic" else RobotConfig.fetch(visible=True)
    return World(WorldConfig(robot=robot, **kwargs))


class Checked:
    """Wraps a policy and checks every command it gives."""

    def __init__(self, policy, expected: type, v_pref: float) -> None:
        self.policy, self.expected, self.v_pref = policy, expected, v_pref
        self.name = policy.name
        self.commands: list = []

    def reset(self, info) -> None:
        self.policy.reset(info)

    def act(self, observation):
        command = self.policy.act(observation)
        assert isinstance(command, self.expected)
        assert all(math.isfinite(c) for c in command)
        if self.expected is ActionXY:
            assert math.hypot(*command) <= self.v_pref + 1e-9
        else:
            assert 0.0 <= command.v <= self.v_pref + 1e-9
        self.commands.append(tuple(command))
        return command


def _run(name: str, index: int = 0, *, split: str = "val", world: World | None = None, seed: int = 0,
         episode_seed: int | None = None, **overrides):
    world = world or _world()
    demonstrator = make_demonstrator(name, seed, **overrides)
    scene = make_scene("circle_crossing", split, index)
    demonstrator.set_episode_seed(scene.seed if episode_seed is None else episode_seed)
    return record_episode(world, demonstrator, scene, episode_id="t", demonstrator=demonstrator.describe(),
                          scenario="circle_crossing", split=split, index=index)


@pytest.mark.parametrize("kinematics", ["holonomic", "unicycle"])
@pytest.mark.parametrize("name", NAMES)
def test_each_demonstrator_runs_an_episode_with_valid_commands(name, kinematics):
    world = _world(kinematics)
    expected = ActionXY if kinematics == "holonomic" else ActionVW
    policy = Checked(make_demonstrator(name, seed=3), expected, world.robot_config.v_pref)
    scene = make_scene("circle_crossing", "val", 1)
    record = record_episode(world, policy, scene, episode_id="t", demonstrator={"name": name},
                            scenario="circle_crossing", split="val", index=1)
    assert record.meta["outcome"] in ("success", "collision", "timeout")
    assert len(policy.commands) == record.n_steps > 0
    assert np.all(np.isfinite(record.commands))
    np.testing.assert_array_equal(record.commands, np.array(policy.commands))


def test_presets_are_described_and_cover_the_brief():
    descriptions = describe_demonstrators()
    assert {"careful", "normal", "timid", "hurried", "reckless", "sf_polite", "sf_pushy", "noisy"} <= set(NAMES)
    assert all(descriptions[n] and "\n" not in descriptions[n] for n in NAMES)
    meta = make_demonstrator("careful", seed=5).describe()
    assert meta["name"] == "careful" and meta["seed"] == 5 and meta["params"]["safety_space"] == 0.3


def test_demonstrators_are_one_registry_with_descriptions_as_info():
    from solonav.demos import DEMONSTRATORS as EXPORTED
    from solonav.demos.presets import Preset, builtin_names

    assert EXPORTED is DEMONSTRATORS and isinstance(DEMONSTRATORS, Registry)
    assert describe_demonstrators() == {n: DEMONSTRATORS.info(n)["description"] for n in NAMES}
    # Table III records the built-ins in their listed order, not sorted.
    assert builtin_names() == ("careful", "normal", "timid", "hurried", "reckless", "sf_polite", "sf_pushy", "noisy")
    with pytest.raises(ConfigError, match="unknown demonstrator 'nobody'; known: careful, hurried, noisy"):
        make_demonstrator("nobody")
    # A new demonstrator: one class (here an existing one) and one registration.
    DEMONSTRATORS.register("cautious", Preset("cautious", ORCADemonstrator, ORCADemoParams(safety_space=0.5)),
                           description="ORCA with a half-metre margin")
    try:
        made = make_demonstrator("cautious", seed=2)
        assert isinstance(made, ORCADemonstrator) and made.describe()["params"]["safety_space"] == 0.5
        assert describe_demonstrators()["cautious"] == "ORCA with a half-metre margin"
        assert builtin_names()[-1] == "noisy"  # registering does not change the built-ins
    finally:
        DEMONSTRATORS.unregister("cautious")


def test_route_graph_never_cuts_a_corner():
    """Route searches planning.graph's grid graph without corner cutting: a diagonal between two blocked cells is
    no edge, while the global planner's graph (corner cutting) keeps it."""
    from solonav.planning.graph import grid_graph

    free = np.array([[True, False], [False, True]])
    assert grid_graph(free, 0.1).nnz == 1 and grid_graph(free, 0.1, cut_corners=False).nnz == 0
    free = np.ones((2, 2), bool)
    assert grid_graph(free, 0.1).nnz == grid_graph(free, 0.1, cut_corners=False).nnz == 6


@pytest.mark.parametrize("name", ["noisy", "timid", "sf_polite"])
def test_same_seed_same_episode(name):
    a, b = _run(name, 2, seed=7), _run(name, 2, seed=7)
    np.testing.assert_array_equal(a.commands, b.commands)
    np.testing.assert_array_equal(a.human_pos, b.human_pos)


def test_noise_depends_on_the_seeds_and_resets_reproduce_episodes():
    base = _run("noisy", 2, seed=7)
    assert not np.array_equal(base.commands, _run("noisy", 2, seed=8).commands)
    assert not np.array_equal(base.commands, _run("noisy", 2, seed=7, episode_seed=99).commands)
    # Without an explicit episode seed, the k-th reset of a demonstrator always draws the same stream.
    scene = make_scene("circle_crossing", "val", 2)
    runs = []
    for _ in range(2):
        demonstrator = make_demonstrator("noisy", seed=7)
        episodes = [record_episode(_world(), demonstrator, scene, episode_id="t", demonstrator={}, scenario="c",
                                   split="val", index=2).commands for _ in range(2)]
        assert not np.array_equal(episodes[0], episodes[1])
        runs.append(episodes)
    for first, second in zip(runs[0], runs[1], strict=True):
        np.testing.assert_array_equal(first, second)


def test_different_demonstrators_drive_differently():
    paths = {name: _run(name, 3).robot_pos for name in NAMES}
    for i, a in enumerate(NAMES):
        for b in NAMES[i + 1:]:
            pa, pb = paths[a], paths[b]
            k = min(len(pa), len(pb))
            assert len(pa) != len(pb) or not np.allclose(pa[:k], pb[:k]), (a, b)


def test_reckless_disturbs_people_more_than_careful():
    careful = [episode_stats(_run("careful", i)) for i in range(8)]
    reckless = [episode_stats(_run("reckless", i)) for i in range(8)]
    c = np.array([s["nearby_dv"] for s in careful])
    r = np.array([s["nearby_dv"] for s in reckless])
    assert r.mean() > 1.3 * c.mean()
    assert (r > c).sum() >= 6
    assert np.mean([s["min_separation"] for s in reckless]) < np.mean([s["min_separation"] for s in careful]) - 0.2
    assert np.mean([s["time"] for s in reckless]) < np.mean([s["time"] for s in careful])


def _head_on_world() -> tuple[World, Scene]:
    scene = Scene("head_on", 0, np.array([0.0, -4.0]), np.array([0.0, 4.0]), math.pi / 2,
                  np.array([[0.0, 0.0]]), np.array([[0.0, -8.0]]), 0.3, 1.0)
    return _world(), scene


def test_timid_slows_and_stops_for_an_approaching_person_careful_does_not():
    speeds = {}
    for name in ("timid", "careful"):
        world, scene = _head_on_world()
        demonstrator = make_demonstrator(name, hesitate_prob=0.0) if name == "timid" else make_demonstrator(name)
        observation = world.reset(scene)
        demonstrator.reset(world.episode_info())
        trace = []
        while not world.done:
            command = demonstrator.act(observation)
            gap = np.linalg.norm(observation.humans.positions[0] - observation.robot.position) - 0.6
            trace.append((gap, math.hypot(*command)))
            observation = world.step(command).observation
        speeds[name] = np.array(trace)
    timid, careful = speeds["timid"], speeds["careful"]
    assert timid[timid[:, 0] < 0.8, 1].min() < 0.2  # crawls (dodging at most) as the person comes close
    assert careful[careful[:, 0] < 0.8, 1].min() > 0.5  # careful keeps going (around them)
    assert careful[careful[:, 0] < 1.0, 1].mean() > 2 * timid[timid[:, 0] < 1.0, 1].mean()


def test_demonstrators_can_use_the_tracker_instead_of_ground_truth():
    world = _world(tracker=TrackerConfig(range=3.0, position_noise=0.02))
    for name in ("normal", "reckless", "sf_pushy"):
        record = _run(name, 1, world=world, perception="people")
        assert np.all(np.isfinite(record.commands))


def test_act_before_reset_is_refused():
    world = _world()
    observation = world.reset(make_scene("circle_crossing", "val", 0))
    with pytest.raises(RuntimeError, match="before reset"):
        make_demonstrator("normal").act(observation)


@pytest.mark.parametrize(("build", "field"), [
    (lambda: ORCADemoParams(safety_space=-0.1), "demonstrator.safety_space"),
    (lambda: ORCADemoParams(time_horizon=0), "demonstrator.time_horizon"),
    (lambda: ORCADemoParams(slow_gap=0.5, stop_gap=0.5), "demonstrator.stop_gap"),
    (lambda: ORCADemoParams(hesitate_prob=1.5), "demonstrator.hesitate_prob"),
    (lambda: ORCADemoParams(speed=0.0), "demonstrator.speed"),
    (lambda: ORCADemoParams(noise_corr=1.0), "demonstrator.noise_corr"),
    (lambda: ORCADemoParams(noise_std=float("nan")), "demonstrator.noise_std"),
    (lambda: ORCADemoParams(perception="radar"), "demonstrator.perception"),
    (lambda: ReactiveParams(react_time=-1), "demonstrator.react_time"),
    (lambda: ReactiveParams(max_turn=200), "demonstrator.max_turn"),
    (lambda: SocialForceDemoParams(range_b=0), "demonstrator.range_b"),
    (lambda: SocialForceDemoParams(anisotropy=2), "demonstrator.anisotropy"),
    (lambda: make_demonstrator("nobody"), "demonstrator"),
    (lambda: make_demonstrator("careful", wings=2), "wings"),
    (lambda: make_demonstrator("careful", seed=-1), "demonstrator.seed"),
    (lambda: make_demonstrator("careful", safety_space="wide"), "demonstrator.safety_space"),
    (lambda: make_demonstrator("careful").set_episode_seed(-3), "episode_seed"),
])
def test_bad_parameters_name_the_field(build, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        build()


def _wall_scene() -> Scene:
    from solonav.sim.obstacles import ObstacleSet, PolygonObstacle

    wall = PolygonObstacle.rectangle((-1.0, 0.0), 6.0, 0.3)  # from x = -4 to x = 2, across the straight line
    return Scene("wall", 0, np.array([0.0, -3.0]), np.array([0.0, 3.0]), math.pi / 2, np.zeros((0, 2)),
                 np.zeros((0, 2)), 0.3, 1.0, obstacles=ObstacleSet((wall,)))


def test_with_the_static_map_demonstrators_route_around_obstacles():
    from solonav.demos.route import Route

    scene = _wall_scene()
    route = Route(scene.obstacles, scene.robot_start, scene.robot_goal, 0.3)
    assert route.target(scene.robot_start, 2.0)[0] > 0.3  # heads for the wall's open (right) end
    assert 6.0 < route.distance_to_goal(scene.robot_start) < 12.0
    for name in ("reckless", "normal", "sf_polite"):
        blind = _run_scene(make_demonstrator(name), scene)
        seeing = _run_scene(make_demonstrator(name), scene, known_map=True)
        assert seeing.meta["outcome"] == "success", name
        assert blind.meta["outcome"] != "success", name  # straight at the goal: into the wall or stuck at it


def _run_scene(policy, scene, known_map=False):
    return record_episode(World(WorldConfig()), policy, scene, episode_id="t", demonstrator={}, scenario="wall",
                          split="val", index=0, known_map=known_map)
