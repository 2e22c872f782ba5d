"""The three-layer stack on the shipped office map."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solonav.cli.main import main
from solonav.planning.local_planner import solo_policy
from solonav.planning.maps import example_map_path, load_map
from solonav.planning.navigate import map_obstacles, navigate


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
