"""The room and hall scenes: reproducible layouts, clear starts and goals, a way through, clear failures."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.robot import ActionXY
from solonav.sim.scenarios import SCENARIOS, ScenarioError, Scene, make_scene
from solonav.sim.scenes import hall, passage_exists, room
from solonav.sim.world import HumanConfig, World, WorldConfig
from solonav.utils.validation import ConfigError


def describe(scene: Scene) -> tuple:
    """Everything a scene holds, comparable with ==."""
    obstacles = tuple((type(o).__name__, o.label, getattr(o, "vertices", None), getattr(o, "center", None),
                       getattr(o, "radius", None)) for o in scene.obstacles.obstacles)
    queue = None if scene.queue is None else scene.queue.tolist()
    return (scene.robot_start.tolist(), scene.robot_goal.tolist(), scene.human_starts.tolist(),
            scene.human_goals.tolist(), scene.human_radii.tolist(), scene.human_v_pref.tolist(), obstacles,
            scene.groups, queue, sorted(scene.extras.items()), scene.goal_region)


def labels(scene: Scene) -> list[str]:
    return [o.label for o in scene.obstacles.obstacles]


def pairwise(points: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return d + np.eye(len(points)) * 1e9


@pytest.mark.parametrize("name", ["room", "hall"])
def test_scenes_are_registered_reproducible_and_vary_with_the_seed(name):
    make_scene(name)
    assert name in SCENARIOS
    a, b = make_scene(name, "test", 3), make_scene(name, "test", 3)
    assert describe(a) == describe(b)
    c = make_scene(name, "test", 4)
    assert not np.allclose(a.human_starts, c.human_starts)
    assert describe(a)[6] != describe(c)[6]  # furniture moves too
    assert a.seed == 1003 and a.name == name


def check_people(scene: Scene, robot_radius: float = 0.3) -> None:
    r = scene.human_radii
    for points in (scene.human_starts, scene.human_goals):
        assert np.all(scene.obstacles.distance_to_points(points) >= r + 0.2 - 1e-9)
    starts = np.vstack([scene.robot_start, scene.human_starts])
    radii = np.concatenate([[robot_radius], r])
    assert np.all(pairwise(starts) >= radii[:, None] + radii[None] + 0.2 - 1e-9)


def test_room_layout_over_many_seeds():
    for index in range(10):
        scene = make_scene("room", "train", index)
        assert scene.n_humans == 5
        assert labels(scene).count("wall") == 4 and labels(scene).count("chair") == 4
        assert labels(scene).count("table") + labels(scene).count("round_table") == 2
        assert np.all(np.abs(scene.human_starts) < 5.0) and np.all(np.abs(scene.human_goals) < 5.0)
        ends = np.array([scene.robot_start, scene.robot_goal])
        np.testing.assert_allclose(ends, [[0.0, -4.0], [0.0, 4.0]])
        assert np.all(scene.obstacles.distance_to_points(ends) > 0.3 + 0.5)  # furniture keeps off both
        assert passage_exists(scene.obstacles, scene.robot_start, scene.robot_goal, 0.3, (-5, 5, -5, 5))
        check_people(scene)
        goals = pairwise(np.vstack([scene.robot_goal, scene.human_goals]))
        assert np.all(goals >= 0.8 - 1e-9)
        assert scene.goal_region.kind == "points"
        points = np.array(scene.goal_region.params)
        assert len(points) >= 10 and np.all(scene.obstacles.distance_to_points(points) >= 0.6 - 1e-9)


def test_room_options():
    bare = make_scene("room", "test", 0, n_chairs=0, n_tables=0, human_num=0)
    assert labels(bare) == ["wall"] * 4 and bare.human_starts.shape == (0, 2)
    busy = make_scene("room", "test", 0, n_chairs=8, n_tables=3, human_num=10)
    assert labels(busy).count("chair") == 8 and busy.n_humans == 10
    check_people(busy)
    kinds = {label for i in range(10) for label in labels(make_scene("room", "test", i))}
    assert {"table", "round_table"} <= kinds  # both kinds of table turn up


def test_passage_check_on_hand_built_rooms():
    walls = [PolygonObstacle.rectangle((0, 5.1), 10.4, 0.2), PolygonObstacle.rectangle((0, -5.1), 10.4, 0.2),
             PolygonObstacle.rectangle((5.1, 0), 0.2, 10.4), PolygonObstacle.rectangle((-5.1, 0), 0.2, 10.4)]
    start, goal, bounds = np.array([0.0, -4.0]), np.array([0.0, 4.0]), (-5, 5, -5, 5)

    def barrier(gap: float) -> ObstacleSet:
        # A wall across the room at y = 0 with a gap of ``gap`` metres at x in [3, 3 + gap].
        left = PolygonObstacle.rectangle(((-5 + 3) / 2, 0.0), 8.0, 0.2)
        right_start = 3 + gap
        right = PolygonObstacle.rectangle(((right_start + 5) / 2, 0.0), 5 - right_start, 0.2)
        return ObstacleSet(tuple(walls + [left, right]))

    assert passage_exists(ObstacleSet(tuple(walls)), start, goal, 0.3, bounds)
    assert passage_exists(barrier(1.0), start, goal, 0.3, bounds)
    assert not passage_exists(barrier(0.5), start, goal, 0.3, bounds)  # narrower than the robot
    full = ObstacleSet(tuple(walls + [PolygonObstacle.rectangle((0.0, 0.0), 10.0, 0.2)]))
    assert not passage_exists(full, start, goal, 0.3, bounds)
    on_goal = ObstacleSet(tuple(walls + [CircleObstacle((0.0, 4.0), 0.2)]))
    assert not passage_exists(on_goal, start, goal, 0.3, bounds)


def test_hall_layout():
    scene = make_scene("hall", "train", 0)
    assert scene.n_humans == 30 and scene.extras["human_policy"] == "social_force"
    names = labels(scene)
    assert names.count("wall") == 4 and names.count("counter") == 1 and names.count("pillar") == 4
    assert names.count("table") + names.count("round_table") == 4
    np.testing.assert_allclose([scene.robot_start, scene.robot_goal], [[0.0, -10.0], [0.0, 10.0]])
    ends = np.array([scene.robot_start, scene.robot_goal])
    assert np.all(scene.obstacles.distance_to_points(ends) > 1.0)
    assert passage_exists(scene.obstacles, scene.robot_start, scene.robot_goal, 0.3, (-15, 15, -15, 15), 0.25)
    check_people(scene)
    assert np.all(np.abs(scene.human_starts) < 15.0) and np.all(np.abs(scene.human_goals) < 15.0)
    # The queue: six people standing at six slots 0.9 m apart in front of the counter, served every 8 s.
    assert scene.queue.shape == (6, 2)
    np.testing.assert_allclose(np.diff(scene.queue[:, 1]), -0.9)
    members = scene.extras["queue_members"]
    assert members == list(range(6))
    np.testing.assert_allclose(scene.human_starts[members], scene.queue)
    np.testing.assert_allclose(scene.human_goals[members], scene.queue)
    assert scene.extras["queue_service_time"] == 8.0
    exit_goal = np.array(scene.extras["queue_exit_goal"])
    assert scene.obstacles.distance_to_points(exit_goal[None])[0] > 1.0
    assert np.all(scene.obstacles.distance_to_points(scene.queue) >= 0.5)
    # Walking groups of two or three, side by side (0.8 m between neighbours), nobody in two of them.
    assert 1 <= len(scene.groups) <= 4
    grouped = [i for g in scene.groups for i in g]
    assert len(grouped) == len(set(grouped)) and not set(grouped) & set(members)
    for group in scene.groups:
        assert len(group) in (2, 3)
        np.testing.assert_allclose(np.linalg.norm(np.diff(scene.human_starts[group], axis=0), axis=1), 0.8)
    points = np.array(scene.goal_region.params)
    assert scene.goal_region.kind == "points" and len(points) >= 20
    assert np.all(scene.obstacles.distance_to_points(points) >= 0.8 - 1e-9)


def test_hall_options():
    few = make_scene("hall", "test", 0, human_num=4)
    assert few.n_humans == 4 and few.extras["queue_members"] == [0, 1, 2, 3] and few.groups == []
    many = make_scene("hall", "test", 0, human_num=100)
    assert many.n_humans == 100
    check_people(many)
    none = make_scene("hall", "test", 0, queue_len=0, n_groups=0, n_tables=0)
    assert none.queue is None and "queue_members" not in none.extras and none.groups == []
    assert labels(none).count("table") + labels(none).count("round_table") == 0
    assert make_scene("hall", "test", 0, service_time=3.5).extras["queue_service_time"] == 3.5


def test_bad_options_name_the_field():
    with pytest.raises(ConfigError, match=r"room\.human_num must be a non-negative integer, got -1"):
        make_scene("room", "test", 0, human_num=-1)
    with pytest.raises(ConfigError, match=r"room\.n_chairs .* got 1\.5"):
        room(0, n_chairs=1.5)
    with pytest.raises(ConfigError, match=r"room\.human_radius must be > 0"):
        room(0, human_radius=0)
    with pytest.raises(ConfigError, match=r"hall\.service_time must be > 0, got 0"):
        make_scene("hall", "test", 0, service_time=0)
    with pytest.raises(ConfigError, match=r"hall\.queue_len must be at most 12"):
        hall(0, queue_len=13)
    with pytest.raises(ConfigError, match=r"unknown scenario option\(s\) \['humans'\] for hall"):
        make_scene("hall", "test", 0, humans=3)


def test_overcrowded_scenes_fail_clearly_after_bounded_retries():
    with pytest.raises(ScenarioError, match=r"room \(seed 1000\): could not place human \d+ (start|goal) after 300"):
        make_scene("room", "test", 0, human_num=200, max_tries=300)
    with pytest.raises(ScenarioError, match=r"room \(seed 0\): could not place chair \d+ .*reduce n_chairs"):
        room(0, n_chairs=300, max_tries=200)
    with pytest.raises(ScenarioError, match=r"hall \(seed 0\): could not place table \d+ .*reduce n_tables"):
        hall(0, n_tables=200, max_tries=200)


@pytest.mark.parametrize(("name", "policy"), [("room", "orca"), ("room", "social_force"), ("hall", "orca")])
def test_scenes_run_in_the_world(name, policy):
    world = World(WorldConfig(humans=HumanConfig(policy=policy, new_goal_on_arrival=True)))
    world.reset(make_scene(name, "val", 1, human_num=8))
    for _ in range(40):
        if world.step(ActionXY(0.0, 0.0)).done:
            break
    assert np.all(np.isfinite(world.human_pos))
    assert np.all(world.obstacles.distance_to_points(world.human_pos) > 0.0)
