"""The Voronoi roadmap planner: clearance, centre lines, shortest routes, errors, caching, coordinates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.planning.free_space import PlanningError
from solonav.planning.global_planner import VoronoiPlanner
from solonav.planning.map_files import load_map
from solonav.planning.maps import OccupancyMap, rasterize_obstacles
from solonav.planning.office import example_map_path
from solonav.planning.roadmap import RoadmapCache
from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.utils.validation import ConfigError

RES = 0.05


def box(x0: float, x1: float, y0: float, y1: float) -> PolygonObstacle:
    return PolygonObstacle(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def corridor_map() -> tuple[OccupancyMap, ObstacleSet]:
    """Two 2.5 m x 4 m rooms joined by a 5 m long, 1.2 m wide corridor along y = 2."""
    obstacles = ObstacleSet((box(2.5, 7.5, 0.0, 1.4), box(2.5, 7.5, 2.6, 4.0)))
    return rasterize_obstacles(obstacles, (0.0, 10.0, 0.0, 4.0), RES), obstacles


def two_door_map() -> tuple[OccupancyMap, ObstacleSet]:
    """A wall at x = 6 with a 0.8 m door low (y 1.5-2.3) and a 2 m door high (y 5-7)."""
    obstacles = ObstacleSet((box(5.9, 6.1, 0.0, 1.5), box(5.9, 6.1, 2.3, 5.0), box(5.9, 6.1, 7.0, 8.0)))
    return rasterize_obstacles(obstacles, (0.0, 12.0, 0.0, 8.0), RES), obstacles


def dense(path_vertices: np.ndarray, step: float = 0.01) -> np.ndarray:
    pts = [np.linspace(a, b, max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1))
           for a, b in zip(path_vertices[:-1], path_vertices[1:], strict=True)]
    return np.concatenate(pts)


def check_path(planner: VoronoiPlanner, path, start, goal, obstacles: ObstacleSet | None = None) -> None:
    r = planner.robot_radius
    np.testing.assert_allclose(path.waypoints[0], start)
    np.testing.assert_allclose(path.waypoints[-1], goal)
    gaps = np.linalg.norm(np.diff(path.waypoints, axis=0), axis=1)
    assert np.all(gaps <= planner.waypoint_spacing + 1e-9)
    assert path.length == pytest.approx(gaps.sum())
    pts = dense(path.vertices)
    # Every point of the path keeps the robot radius (segments are checked every half cell, so between checks it
    # may be up to a quarter cell less).
    assert planner.clearance(pts).min() >= r - RES / 4
    assert path.min_clearance >= r - 1e-9
    if obstacles is not None:  # and from the true geometry, up to the half cell the rasterising adds
        assert obstacles.distance_to_points(pts).min() >= r - RES / 2


def test_roadmap_keeps_the_corridor_centre_line():
    m, obstacles = corridor_map()
    planner = VoronoiPlanner(m, 0.3)
    start, goal = (1.0, 0.7), (9.0, 3.3)
    path = planner.plan(start, goal)
    check_path(planner, path, start, goal, obstacles)
    inside = path.waypoints[(path.waypoints[:, 0] > 3.0) & (path.waypoints[:, 0] < 7.0)]
    assert len(inside) >= 8  # about every 0.5 m along the corridor
    assert np.abs(inside[:, 1] - 2.0).max() <= 0.1  # on the centre line (within two cells)
    # The roadmap itself: its nodes inside the corridor are all on the centre line, clearance ~0.575 m.
    rm = planner.roadmap
    nodes = rm.nodes[(rm.nodes[:, 0] > 3.0) & (rm.nodes[:, 0] < 7.0)]
    assert len(nodes) and np.abs(nodes[:, 1] - 2.0).max() <= 0.03
    assert rm.clearance[(rm.nodes[:, 0] > 3.0) & (rm.nodes[:, 0] < 7.0)].min() == pytest.approx(0.55, abs=0.03)
    # Hand-check of the length: to the corridor mouth, 5 m along it, out to the goal; and a little more, as the
    # path leaves the corridor straight into the room until it has preferred_clearance (1 m) before turning.
    mouth = math.hypot(2.5 - 1.0, 2.0 - 0.7) + 5.0 + math.hypot(9.0 - 7.5, 3.3 - 2.0)
    assert mouth - 0.05 <= path.length <= mouth + 1.0
    assert planner.plan(goal, start).length == pytest.approx(path.length)  # symmetric
    np.testing.assert_allclose(planner.plan(goal, start).waypoints, path.waypoints[::-1])
    # With preferred_clearance = robot_radius smoothing only keeps the radius: the taut string, corners cut.
    taut = VoronoiPlanner(m, 0.3, preferred_clearance=0.3).plan(start, goal)
    check_path(planner, taut, start, goal, obstacles)
    assert 8.5 < taut.length < mouth


def test_shortest_of_two_routes_and_too_narrow_door():
    m, obstacles = two_door_map()
    start, goal = (1.0, 1.9), (11.0, 1.9)
    low = VoronoiPlanner(m, 0.3)  # the 0.8 m door leaves 0.4 m clearance: passable
    path = low.plan(start, goal)
    check_path(low, path, start, goal, obstacles)
    crossing = dense(path.vertices)
    crossing = crossing[np.argmin(np.abs(crossing[:, 0] - 6.0))]
    assert 1.5 < crossing[1] < 2.3 and path.length < 10.5
    high = VoronoiPlanner(m, 0.45)  # too wide for the low door: round through the high one
    path = high.plan(start, goal)
    check_path(high, path, start, goal, obstacles)
    crossing = dense(path.vertices)
    crossing = crossing[np.argmin(np.abs(crossing[:, 0] - 6.0))]
    assert 5.0 < crossing[1] < 7.0
    assert 2 * math.hypot(5.0, 6.0 - 1.9) - 0.1 < path.length < 14.5
    assert high.distance(start, goal) == pytest.approx(path.length)


def test_random_maps_paths_keep_clear():
    rng = np.random.default_rng(3)
    obstacles = []
    for _ in range(6):
        c = rng.uniform(1.0, 9.0, 2)
        obstacles.append(CircleObstacle(tuple(c), float(rng.uniform(0.3, 0.8))))
        obstacles.append(PolygonObstacle.rectangle(tuple(rng.uniform(1.0, 9.0, 2)), float(rng.uniform(0.4, 1.5)),
                                                   float(rng.uniform(0.4, 1.5)), float(rng.uniform(0, np.pi))))
    obstacles = ObstacleSet(tuple(obstacles))
    m = rasterize_obstacles(obstacles, (0.0, 10.0, 0.0, 10.0), RES)
    planner = VoronoiPlanner(m, 0.3, waypoint_spacing=0.4)
    candidates = rng.uniform(0.4, 9.6, (200, 2))
    candidates = candidates[planner.clearance(candidates) >= 0.35]
    planned = 0
    for a, b in zip(candidates[:12:2], candidates[1:12:2], strict=True):
        try:
            path = planner.plan(a, b)
        except PlanningError as exc:
            assert "unreachable" in str(exc)
            continue
        check_path(planner, path, a, b, obstacles)
        assert path.length >= np.linalg.norm(b - a) - 1e-9
        planned += 1
    assert planned >= 4


def test_unreachable_and_blocked_ends():
    wall = ObstacleSet((box(2.9, 3.1, 0.0, 4.0),))
    m = rasterize_obstacles(wall, (0.0, 6.0, 0.0, 4.0), RES)
    planner = VoronoiPlanner(m, 0.3)
    with pytest.raises(PlanningError, match=r"goal \(5.000, 2.000\) is unreachable from start \(1.000, 2.000\)"):
        planner.plan((1.0, 2.0), (5.0, 2.0))
    with pytest.raises(PlanningError, match=r"start \(3.000, 2.000\) is in an obstacle"):
        planner.plan((3.0, 2.0), (1.0, 2.0))
    with pytest.raises(PlanningError, match=r"goal \(2.700, 2.000\) is too close to an obstacle: clearance 0.1"):
        planner.plan((1.0, 2.0), (2.7, 2.0))
    with pytest.raises(PlanningError, match=r"start \(-1.000, 2.000\) is off the map"):
        planner.plan((-1.0, 2.0), (1.0, 2.0))
    with pytest.raises(PlanningError, match="unreachable"):
        planner.distance((1.0, 2.0), (5.0, 2.0))
    narrow = ObstacleSet((box(2.9, 3.1, 0.0, 1.75), box(2.9, 3.1, 2.25, 4.0)))  # a 0.5 m door
    planner = VoronoiPlanner(rasterize_obstacles(narrow, (0.0, 6.0, 0.0, 4.0), RES), 0.3)
    with pytest.raises(PlanningError, match="unreachable"):
        planner.plan((1.0, 2.0), (5.0, 2.0))
    assert VoronoiPlanner(planner.map, 0.15).plan((1.0, 2.0), (5.0, 2.0)).length < 4.3


def test_bad_arguments_are_named():
    m, _ = corridor_map()
    with pytest.raises(ConfigError, match="robot_radius must be > 0, got 0"):
        VoronoiPlanner(m, 0)
    with pytest.raises(ConfigError, match="waypoint_spacing must be > 0, got -1"):
        VoronoiPlanner(m, 0.3, waypoint_spacing=-1)
    with pytest.raises(ConfigError, match="needs an OccupancyMap, got str"):
        VoronoiPlanner("office.yaml", 0.3)
    planner = VoronoiPlanner(m, 0.3)
    with pytest.raises(ConfigError, match="start must be an \\(x, y\\) pair of numbers, got 'abc'"):
        planner.plan("abc", (1.0, 1.0))
    with pytest.raises(ConfigError, match=r"goal\[1\] must be finite, got nan"):
        planner.plan((1.0, 1.0), (1.0, float("nan")))
    with pytest.raises(ConfigError, match=r"goal must be an \(x, y\) pair, got"):
        planner.plan((1.0, 1.0), (1.0, 2.0, 3.0))


def test_roadmap_is_cached_and_trivial_plans():
    m, _ = corridor_map()
    cache = RoadmapCache(size=2)
    a, b = VoronoiPlanner(m, 0.3, cache=cache), VoronoiPlanner(m, 0.3, waypoint_spacing=0.2, cache=cache)
    assert a._space is b._space and a._roadmap is b._roadmap  # built once per map and radius
    copy = OccupancyMap(m.grid.copy(), m.resolution, m.origin)
    assert VoronoiPlanner(copy, 0.3, cache=cache)._space is a._space  # equal maps share it
    assert VoronoiPlanner(m, 0.25, cache=cache)._space is not a._space
    assert VoronoiPlanner(m, 0.3)._space is not a._space  # no cache: the planner builds its own
    VoronoiPlanner(m, 0.2, cache=cache)  # the least recently used (0.3) drops out
    assert len(cache) == 2 and VoronoiPlanner(m, 0.3, cache=cache)._space is not a._space
    cache.clear()
    assert len(cache) == 0
    with pytest.raises(ConfigError, match="RoadmapCache size must be a positive integer, got 0"):
        RoadmapCache(0)
    with pytest.raises(ConfigError, match="cache must be a RoadmapCache or None, got dict"):
        VoronoiPlanner(m, 0.3, cache={})
    rm = a.roadmap
    assert rm.n_components == 1 and len(rm.edges) == len(rm.lengths) and rm.total_length > 10
    assert rm.segments().shape == (len(rm.edges), 2, 2)
    same = a.plan((1.0, 1.0), (1.0, 1.0))
    assert same.length == 0.0 and len(same.waypoints) == 2
    near = a.plan((1.0, 1.0), (1.3, 1.0))  # in open space within the room: straight
    assert near.length == pytest.approx(0.3) and len(near.vertices) == 2
    d = a.distance_matrix([(1.0, 1.0), (9.0, 1.0), (1.0, 3.0)])
    assert d.shape == (3, 3) and np.allclose(d, d.T) and np.all(np.diag(d) == 0)
    assert d[0, 1] == pytest.approx(a.plan((1.0, 1.0), (9.0, 1.0)).length)


def test_grid_fallback_when_the_roadmap_cannot_be_reached(monkeypatch):
    m, obstacles = corridor_map()
    planner = VoronoiPlanner(m, 0.3)
    start, goal = (1.0, 0.7), (9.0, 3.3)
    via_roadmap = planner.plan(start, goal)
    monkeypatch.setattr(planner._roadmap, "candidates", lambda space, local, step: np.zeros(0, dtype=np.int64))
    path = planner.plan(start, goal)
    assert path.source == "grid" and via_roadmap.source == "roadmap"
    check_path(planner, path, start, goal, obstacles)
    assert path.length == pytest.approx(via_roadmap.length, rel=0.1)


def test_rotated_map_gives_the_rotated_path():
    m, _ = corridor_map()
    yaw, origin = math.pi / 3, np.array([5.0, -2.0])
    turned = OccupancyMap(m.grid, m.resolution, (origin[0], origin[1], yaw))
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    start, goal = np.array([1.0, 0.7]), np.array([9.0, 3.3])
    plain = VoronoiPlanner(m, 0.3).plan(start, goal)
    path = VoronoiPlanner(turned, 0.3).plan(origin + rot @ start, origin + rot @ goal)
    assert path.length == pytest.approx(plain.length, abs=1e-6)
    np.testing.assert_allclose(path.waypoints, plain.waypoints @ rot.T + origin, atol=1e-6)


def test_office_map_plans_and_goal_order():
    m = load_map(example_map_path("office"))
    planner = VoronoiPlanner(m, 0.3)
    assert planner.roadmap.n_components == 1
    start = (1.0, 1.0)
    goals = [(18.0, 1.0), (5.0, 13.5), (18.0, 12.8), (10.0, 1.0)]
    for g in goals:
        check_path(planner, planner.plan(start, g), start, g)
    order, total = planner.order_goals(start, goals)
    assert sorted(order) == [0, 1, 2, 3]
    seq = [start] + [goals[i] for i in order]
    assert total == pytest.approx(sum(planner.distance(a, b) for a, b in zip(seq[:-1], seq[1:], strict=True)))
    import itertools

    def travel(perm):
        seq = [start] + [goals[i] for i in perm]
        return sum(planner.distance(a, b) for a, b in zip(seq[:-1], seq[1:], strict=True))

    assert total == pytest.approx(min(travel(p) for p in itertools.permutations(range(4))))
