"""The three-layer stack on the shipped office map."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solonav.cli.main import main
from solonav.planning.local_planner import solo_policy
from solonav.planning.map_files import load_map
from solonav.planning.navigate import map_obstacles, navigate
from solonav.planning.office import example_map_path


@pytest.fixture(scope="module")
def office():
    return load_map(example_map_path())


def test_map_obstacles_cover_exactly_the_occupied_cells(office):
    obstacles = map_obstacles(office)
    mask = office.obstacle_mask()
    rows, cols = np.nonzero(mask)
    centres = office.cell_to_world(np.stack([rows, cols], 1)[::97])
    assert np.all(obstacles.distance_to_points(centres) == 0.0)
    free = office.cell_to_world(np.argwhere(office.distance_field() > 0.2)[::97])
    assert np.all(obstacles.distance_to_points(free) > 0.1)
    assert len(obstacles) < mask.sum() / 20  # merged into rectangles, not one per cell


def test_multi_goal_run_visits_the_goals_in_the_planned_order(office):
    goals = [(17.5, 5.0), (3.75, 11.35), (10.5, 1.0)]
    result = navigate(office, (2.0, 7.0), goals, policy=solo_policy(), humans=4, seed=0)
    assert result.completed, result.summary()
    assert sorted(result.order) == [0, 1, 2]
    # The tour start -> 1 -> 2 -> 0 is the shortest of the six orders on this map.
    assert result.order == [1, 2, 0]
    for leg in result.legs:
        assert np.linalg.norm(leg.trajectory.robot_pos[-1] - leg.goal) < 0.3
        assert leg.min_separation > 0


def test_navigate_command_and_its_errors(tmp_path, capsys):
    out = tmp_path / "nav.png"
    code = main(["navigate", "--goals", "3.75,11.35", "10.5,1.0", "--humans", "2", "--out", str(out)])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["completed"] and out.stat().st_size > 10_000
    assert main(["navigate", "--goals", "5.0,10.3", "--humans", "0", "--out", ""]) == 2
    assert "goal (5.000, 10.300) is in an obstacle" in capsys.readouterr().err


def _sequential_free_points(occupancy_map, count, clearance, rng, avoid, spacing):
    """The plain rule free_points must follow: draw free cells one at a time, keep those spacing clear of all."""
    cells = np.argwhere(occupancy_map.distance_field() >= clearance)
    taken, chosen = [np.asarray(p, float) for p in avoid], []
    for _ in range(50 * count):
        p = occupancy_map.cell_to_world(cells[rng.integers(len(cells))])
        if all(np.linalg.norm(p - q) >= spacing for q in taken):
            chosen.append(p)
            taken.append(p)
            if len(chosen) == count:
                break
    return np.array(chosen)


def test_free_points_keeps_the_sequential_draws_and_refuses_more_than_the_map_holds(office):
    from solonav.planning.navigate import free_points
    from solonav.utils.validation import ConfigError

    avoid = np.array([[2.0, 7.0], [17.5, 5.0]])
    for count in (1, 7, 40):
        got = free_points(office, count, 0.5, np.random.default_rng(5), avoid=avoid, spacing=0.8)
        want = _sequential_free_points(office, count, 0.5, np.random.default_rng(5), avoid, 0.8)
        np.testing.assert_array_equal(got, want)  # the same people as before, seed for seed
    with pytest.raises(ConfigError, match=r"cannot place 600 people 0.8 m apart: the map's free space with 0.5 m "
                                          r"clearance holds at most \d+$"):
        free_points(office, 600, 0.5, np.random.default_rng(0), spacing=0.8)


def test_free_points_is_linear_in_the_count():
    import time

    from solonav.planning.maps import OccupancyMap
    from solonav.planning.navigate import free_points

    grid = np.zeros((500, 500), dtype=np.int8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 100  # a 250 m square hall
    hall = OccupancyMap(grid, 0.5)
    t0 = time.perf_counter()
    points = free_points(hall, 40_000, 0.5, np.random.default_rng(0), spacing=0.8)
    assert time.perf_counter() - t0 < 20  # the quadratic placement took minutes
    assert points.shape == (40_000, 2)
    # every pair at least 0.8 m apart
    from scipy.spatial import cKDTree

    assert not cKDTree(points).query_pairs(0.8 - 1e-9)


def test_navigate_refuses_more_pedestrians_than_the_map_holds_at_once(capsys):
    import time

    t0 = time.perf_counter()
    assert main(["navigate", "--humans", "100000", "--out", ""]) == 2
    assert time.perf_counter() - t0 < 30
    err = capsys.readouterr().err
    assert err.startswith("solonav navigate: error: cannot place 400000 points (a start, a goal and 2 more goals for "
                          "each of 100000 pedestrians) 0.8 m apart") and err.count("\n") == 1
