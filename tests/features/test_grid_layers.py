"""Local grid geometry and the four feature layers, on hand-worked cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solonav.features import (
    ArrivalConflictLayer,
    FeatureInput,
    FeatureSpec,
    FeatureStack,
    GoalDistanceLayer,
    GridPose,
    LocalGrid,
    ObstacleLayer,
    PredictionLayer,
    SocialDistanceLayer,
    bresenham_cells,
    inputs_from_observation,
)
from solonav.utils.validation import ConfigError

ORIGIN = GridPose(0.0, 0.0, 0.0)  # grid facing +x: local frame == world frame
GRID3 = LocalGrid(3, 3, 1.0)


def inputs(**kw) -> FeatureInput:
    kw.setdefault("pose", ORIGIN)
    kw.setdefault("robot_heading", 0.0)
    kw.setdefault("waypoints", np.array([[2.0, 0.0]]))
    return FeatureInput(**kw)


# --- grid ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("grid", [LocalGrid(3, 3, 1.0), LocalGrid(3, 3, 0.6), LocalGrid(31, 31, 0.1),
                                  LocalGrid(64, 64, 0.05), LocalGrid(5, 8, 0.25), LocalGrid(5, 3, 1.0, behind=2),
                                  LocalGrid(61, 61, 0.1, behind=30)])
def test_cell_world_round_trip(grid):
    pose = GridPose(1.5, -2.0, 0.7)
    cells = np.stack(np.meshgrid(np.arange(grid.rows), np.arange(grid.cols), indexing="ij"), -1).reshape(-1, 2)
    np.testing.assert_array_equal(grid.world_to_cell(grid.cell_to_world(cells, pose), pose), cells)
    rng = np.random.default_rng(0)
    local = rng.uniform(-0.49, 0.49, (len(cells), 2)) * grid.resolution + grid.cell_to_local(cells)
    np.testing.assert_array_equal(grid.world_to_cell(pose.to_world(local), pose), cells)
    np.testing.assert_allclose(pose.to_local(pose.to_world(local)), local, atol=1e-12)


def test_robot_cell_and_cell_centres_by_hand():
    assert GRID3.robot_cell == (2, 1) and GRID3.robot_state == 7
    centers = GRID3.cell_centers_local()
    np.testing.assert_allclose(centers[2, 1], [0.0, 0.0])
    np.testing.assert_allclose(centers[0, 0], [2.0, 1.0])  # far row, left column
    np.testing.assert_allclose(centers[1, 2], [1.0, -1.0])
    # Facing +y (yaw pi/2) the far-left cell is at world (-1, 2).
    np.testing.assert_allclose(GRID3.cell_centers_world(GridPose(0, 0, math.pi / 2))[0, 0], [-1.0, 2.0], atol=1e-12)


def test_a_grid_with_rows_behind_the_robot_by_hand():
    grid = LocalGrid(3, 3, 1.0, behind=1)  # the robot in the middle cell
    assert grid.robot_cell == (1, 1) and grid.robot_state == 4
    centers = grid.cell_centers_local()
    np.testing.assert_allclose(centers[1, 1], [0.0, 0.0])
    np.testing.assert_allclose(centers[0, 0], [1.0, 1.0])  # ahead, left
    np.testing.assert_allclose(centers[2, 2], [-1.0, -1.0])  # behind, right
    assert grid.extent() == pytest.approx(math.hypot(1.5, 1.5))
    np.testing.assert_array_equal(grid.local_to_cell(np.array([[-0.9, 0.0], [0.0, 0.0], [1.2, -0.6]])),
                                  [[2, 1], [1, 1], [0, 2]])
    assert LocalGrid(3, 3, 1.0, behind=0) == GRID3


def test_bad_grid_config():
    for behind in (3, -1, True, 0.5):
        with pytest.raises(ConfigError, match=r"grid.behind must be an integer from 0 to rows - 1 = 2, got"):
            LocalGrid(3, 3, 1.0, behind=behind)
    with pytest.raises(ConfigError, match="grid.rows"):
        LocalGrid(0, 3, 1.0)
    with pytest.raises(ConfigError, match="grid.resolution"):
        LocalGrid(3, 3, -1.0)
    with pytest.raises(ConfigError, match="pose.yaw"):
        GridPose(0.0, 0.0, math.nan)


# --- goal distance ---------------------------------------------------------------------------------------
def test_goal_distance_straight_ahead_by_hand():
    phi = GoalDistanceLayer().compute(GRID3, inputs(waypoints=np.array([[2.0, 0.0]])))[0]
    d = np.array([[1, 0, 1], [math.sqrt(2), 1, math.sqrt(2)], [math.sqrt(5), 2, math.sqrt(5)]])
    np.testing.assert_allclose(phi, (d - d.min()) / (d.max() - d.min()), atol=1e-6)
    assert phi[0, 1] == 0.0 and phi[2, 0] == pytest.approx(1.0)


def test_goal_distance_nearest_of_several_waypoints_and_far_goal():
    far = GoalDistanceLayer().compute(GRID3, inputs(waypoints=np.array([[1e6, 0.0]])))[0]
    # A goal 1000 km ahead: the map is a row gradient, far row nearest.
    np.testing.assert_allclose(far, [[0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1]], atol=1e-5)
    both = GoalDistanceLayer().compute(GRID3, inputs(waypoints=np.array([[2.0, 1.0], [2.0, -1.0]])))[0]
    assert both[0, 0] == 0.0 and both[0, 2] == 0.0
    behind = GoalDistanceLayer().compute(GRID3, inputs(waypoints=np.array([[-5.0, 0.0]])))[0]
    assert behind[2, 1] == 0.0 and behind[0, 0] == pytest.approx(1.0)


def test_goal_distance_needs_a_waypoint():
    with pytest.raises(ConfigError, match="waypoints"):
        GoalDistanceLayer().compute(GRID3, inputs(waypoints=np.zeros((0, 2))))


# --- obstacles (Bresenham) -------------------------------------------------------------------------------
def classic_bresenham(r0: int, c0: int, r1: int, c1: int) -> list[tuple[int, int]]:
    """The textbook integer algorithm (first octant, D > 0 steps), mapped to every octant by symmetry."""
    dr, dc = r1 - r0, c1 - c0
    sr, sc = (1 if dr >= 0 else -1), (1 if dc >= 0 else -1)
    adr, adc = abs(dr), abs(dc)
    swap = adr > adc
    major, minor = (adr, adc) if swap else (adc, adr)
    cells, m, d = [], 0, 2 * minor - major
    for k in range(major + 1):
        cells.append((r0 + sr * k, c0 + sc * m) if swap else (r0 + sr * m, c0 + sc * k))
        if d > 0:
            m += 1
            d -= 2 * major
        d += 2 * minor
    return cells


def test_vectorised_bresenham_equals_the_integer_algorithm():
    ends = np.array([(r, c) for r in range(-12, 13) for c in range(-12, 13)])
    cells, valid = bresenham_cells((0, 0), ends)
    for b, (r, c) in enumerate(ends):
        assert [tuple(x) for x in cells[b][valid[b]]] == classic_bresenham(0, 0, int(r), int(c)), (r, c)


def scan_against_wall(x: float, beams: int = 360):
    angles = -math.pi + np.arange(beams) * 2 * math.pi / beams
    with np.errstate(divide="ignore"):
        ranges = np.where(np.cos(angles) > 1e-9, x / np.cos(angles), np.inf)
    return ranges, angles


def test_wall_at_1_2_m_by_hand():
    ranges, angles = scan_against_wall(1.2)
    phi = ObstacleLayer().compute(GRID3, inputs(scan_ranges=ranges, scan_angles=angles, scan_range_max=10.0))
    free, unknown, occupied = phi
    np.testing.assert_array_equal(occupied, [[0, 0, 0], [1, 1, 1], [0, 0, 0]])
    np.testing.assert_array_equal(free, [[0, 0, 0], [0, 0, 0], [1, 1, 1]])
    np.testing.assert_array_equal(unknown, [[1, 1, 1], [0, 0, 0], [0, 0, 0]])


def test_single_beam_hit_and_no_return():
    hit = ObstacleLayer().compute(GRID3, inputs(scan_ranges=np.array([2.0]), scan_angles=np.array([0.0]),
                                                scan_range_max=10.0))
    np.testing.assert_array_equal(hit[2], [[0, 1, 0], [0, 0, 0], [0, 0, 0]])  # occupied where it ends
    np.testing.assert_array_equal(hit[0], [[0, 0, 0], [0, 1, 0], [0, 1, 0]])  # free on the way
    miss = ObstacleLayer().compute(GRID3, inputs(scan_ranges=np.array([np.inf]), scan_angles=np.array([0.0]),
                                                 scan_range_max=10.0))
    np.testing.assert_array_equal(miss[0][:, 1], [1, 1, 1])  # no return: free through the grid
    assert miss[2].sum() == 0


def test_scan_angles_follow_the_robot_heading_relative_to_the_grid():
    # The robot faces +y while the grid faces +x: a beam at -90 degrees (robot frame) points along the grid.
    phi = ObstacleLayer().compute(GRID3, inputs(robot_heading=math.pi / 2, scan_ranges=np.array([2.0]),
                                                scan_angles=np.array([-math.pi / 2]), scan_range_max=10.0))
    assert phi[2, 0, 1] == 1.0


def test_empty_and_invalid_scans_give_all_unknown_except_robot_cell():
    for ranges in (np.zeros(0), np.array([np.nan, np.nan]), np.array([-1.0, np.nan])):
        angles = np.linspace(0, 1, len(ranges))
        phi = ObstacleLayer().compute(GRID3, inputs(scan_ranges=ranges, scan_angles=angles, scan_range_max=10.0))
        np.testing.assert_array_equal(phi[1], np.ones((3, 3)))


# --- predicted trajectories ------------------------------------------------------------------------------
def test_prediction_crossing_two_cells_by_hand():
    layer = PredictionLayer()
    gamma = layer.settings.gamma
    # A person in the far-right cell walking left (+y) at 1 m/s: cells (0,2) t=0, (0,1) t=1, (0,0) t=2.
    phi = layer.compute(GRID3, inputs(people=np.array([[2.0, -1.0]]), people_velocities=np.array([[0.0, 1.0]])))[0]
    np.testing.assert_allclose(phi, [[-gamma**2, -gamma, -1.0], [0, 0, 0], [0, 0, 0]], atol=1e-6)


def test_prediction_from_predictor_paths_and_two_people_add():
    layer = PredictionLayer()
    g = layer.settings.gamma
    preds = np.array([[[1.0, 0.0], [0.0, 0.0]], [[1.0, 0.0], [1.0, 0.0]]])  # both pass through cell (1, 1)
    phi = layer.compute(GRID3, inputs(people=np.array([[2.0, 0.0], [1.0, 1.0]]), people_velocities=np.zeros((2, 2)),
                                      predictions=preds))[0]
    # Person 1: (0,1) t=0, (1,1) t=1, (2,1) t=2. Person 2: (1,0) t=0, (1,1) t=1, then stays.
    np.testing.assert_allclose(phi, [[0, -1, 0], [-1, -2 * g, 0], [0, -g**2, 0]], atol=1e-6)


def test_prediction_layer_clips_and_ignores_people_off_grid():
    layer = PredictionLayer()
    many = np.zeros((10, 2)) + [1.0, 0.0]
    phi = layer.compute(GRID3, inputs(people=many, people_velocities=np.zeros((10, 2))))[0]
    assert phi[1, 1] == -layer.settings.clip
    far = layer.compute(GRID3, inputs(people=np.array([[50.0, 50.0]]), people_velocities=np.ones((1, 2))))
    assert np.all(far == 0)


# --- social distance -------------------------------------------------------------------------------------
def test_person_straight_ahead_social_layer_by_hand():
    layer = SocialDistanceLayer()
    # One person 1 m ahead; the robot is within 2 m, so rho = 2 and d_s = 1.577 / 1.1176^0.215 - 0.967 = 0.573.
    d_s = 1.577 / 1.1176**0.215 - 0.967
    phi = layer.compute(GRID3, inputs(people=np.array([[1.0, 0.0]]), people_velocities=np.zeros((1, 2))))[0]
    np.testing.assert_allclose(phi, [[0, 0, 0], [0, -0.25, 0], [0, 0, 0]], atol=1e-6)
    fine = LocalGrid(31, 31, 0.1)
    phi = layer.compute(fine, inputs(people=np.array([[1.0, 0.0]]), people_velocities=np.zeros((1, 2))))[0]
    row = fine.rows - 1 - 13  # cell centre x = 1.3: 0.3 m beyond the person
    col = fine.cols // 2
    assert phi[row, col] == pytest.approx(0.25 * (0.3**0.2 - d_s**0.2) / d_s**0.2, abs=1e-6)
    assert phi[fine.rows - 1 - 17, col] == 0.0  # 0.7 m away: outside d_s


def test_lone_person_far_from_robot_has_a_larger_circle_and_overlaps_take_the_minimum():
    layer = SocialDistanceLayer()
    far = layer.social_distances(inputs(people=np.array([[5.0, 0.0]]), people_velocities=np.zeros((1, 2))))
    assert far[0] == pytest.approx(1.577 / 0.1176**0.215 - 0.967)
    two = layer.compute(GRID3, inputs(people=np.array([[1.0, 0.0], [1.0, 0.0]]), people_velocities=np.zeros((2, 2))))
    assert two.min() == pytest.approx(-0.25)  # overlapping circles: the strongest value, not the sum


def test_person_on_top_of_the_robot_is_finite():
    phi = FeatureStack(GRID3).compute(inputs(people=np.zeros((3, 2)), people_velocities=np.zeros((3, 2))))
    assert np.all(np.isfinite(phi))


# --- stack and spec --------------------------------------------------------------------------------------
def _arrival(people, velocities) -> np.ndarray:
    return ArrivalConflictLayer().compute(GRID3, inputs(people=np.array(people, float),
                                                        people_velocities=np.array(velocities, float)))[0]


def test_arrival_conflict_of_a_standing_person_by_hand():
    # A person standing at (2, 0), radii 0.6 together, reach 0.5: the cell they stand in is -1; the cells 1 m from
    # them (gap 0.4 m) -(1 - 0.4 / 0.5) = -0.2; the robot's row (2.24 m and more away) 0.
    np.testing.assert_allclose(_arrival([[2.0, 0.0]], [[0.0, 0.0]]),
                               [[-0.2, -1.0, -0.2], [0.0, -0.2, 0.0], [0.0, 0.0, 0.0]], atol=1e-6)


def test_arrival_conflict_says_when_a_person_crosses():
    """Two people on the same line x = 1 m, walking left at 1 m/s, 2 m apart. The robot reaches the centre cell
    (1, 0) in 1 s, in the window [0.5, 1.5] s: the one starting at y = -1 is then at y = -0.5 .. 0.5, right there
    (-1); the one starting at y = -3 is at -2.5 .. -1.5, 1.5 m off (0). The predicted-trajectory layer marks the
    cell for both."""
    near, far = _arrival([[1.0, -1.0]], [[0.0, 1.0]]), _arrival([[1.0, -3.0]], [[0.0, 1.0]])
    assert near[1, 1] == -1.0 and far[1, 1] == 0.0
    # Cell (1, 0), centre (1, 1): reached in sqrt(2) s; the near one is then at y = -0.09 .. 0.91, 0.09 m short.
    assert near[1, 0] == -1.0
    # Cell (1, 2), centre (1, -1): the near one has left, 0.91 m up at the window's start: gap 0.31 m.
    assert near[1, 2] == pytest.approx(-(1 - (1 - 1 + math.sqrt(2) - 0.5 - 0.6) / 0.5), abs=1e-5)
    # The far one reaches (1, -1) as the robot does (window 0.91 .. 1.91 s: y = -2.09 .. -1.09).
    assert far[1, 2] == -1.0
    path = PredictionLayer().compute(GRID3, inputs(people=np.array([[1.0, -3.0]]), people_velocities=np.array(
        [[0.0, 1.0]])))[0]
    assert path[1, 1] < 0  # its path crosses the centre cell, whenever the robot gets there


def test_arrival_conflict_parameters_are_checked_and_recorded():
    layer = ArrivalConflictLayer(speed=0.5, window=0.0, radius=0.0, reach=1.0)
    assert ArrivalConflictLayer.from_config(layer.config()).config() == layer.config()
    with pytest.raises(ConfigError, match="arrival_conflict.speed must be > 0, got 0"):
        ArrivalConflictLayer(speed=0)
    with pytest.raises(ConfigError, match="unknown parameter"):
        ArrivalConflictLayer.from_config({"horizon": 3})
    assert np.all(_arrival(np.zeros((0, 2)), np.zeros((0, 2))) == 0)


def test_stack_order_and_spec_compatibility():
    stack = FeatureStack(GRID3)
    assert stack.channels == ("goal_distance", "free", "unknown", "occupied", "predicted_path", "social_distance")
    spec = stack.spec
    assert FeatureSpec.from_dict(spec.to_dict()) == spec
    spec.check_compatible(FeatureSpec.from_dict(spec.to_dict()))
    with pytest.raises(ConfigError, match="grid 31x31 vs 3x3"):
        spec.check_compatible(FeatureStack(LocalGrid(31, 31, 0.1)).spec)
    with pytest.raises(ConfigError, match="channels"):
        spec.check_compatible(FeatureStack(GRID3, [GoalDistanceLayer()]).spec)
    # Rows behind the robot are recorded (only when there are any, so the paper's grid reads as before) and checked.
    assert "behind" not in spec.to_dict()
    around = FeatureStack(LocalGrid(3, 3, 1.0, behind=1)).spec
    assert around.to_dict()["behind"] == 1 and FeatureSpec.from_dict(around.to_dict()).grid.robot_cell == (1, 1)
    with pytest.raises(ConfigError, match="rows behind the robot 1 vs 0"):
        spec.check_compatible(around)
    with pytest.raises(ConfigError, match="behind must be a whole number of rows, got 'x'"):
        FeatureSpec.from_dict({**around.to_dict(), "behind": "x"})


def test_inputs_from_a_simulator_observation():
    from solonav.sim import ActionXY, World, make_scene

    world = World()
    obs = world.reset(make_scene("circle_crossing", "test", 0))
    for _ in range(8):
        obs = world.step(ActionXY(0.0, 1.0)).observation
    phi = FeatureStack(LocalGrid(31, 31, 0.1)).compute(inputs_from_observation(obs))
    assert phi.shape == (6, 31, 31) and phi.dtype == np.float32
    np.testing.assert_allclose(phi[1:4].sum(0), 1.0)


def test_bad_feature_inputs_are_refused():
    with pytest.raises(ConfigError, match="people must be finite"):
        inputs(people=np.array([[np.nan, 0.0]]), people_velocities=np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="people_velocities"):
        inputs(people=np.zeros((2, 2)), people_velocities=np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="predictions"):
        inputs(people=np.zeros((1, 2)), people_velocities=np.zeros((1, 2)), predictions=np.zeros((2, 3, 2)))
    with pytest.raises(ConfigError, match="ranges but"):
        inputs(scan_ranges=np.ones(3), scan_angles=np.ones(2))


# --- property tests: any input gives finite features in range --------------------------------------------
coords = st.floats(-50, 50, allow_nan=False)
ranges = st.one_of(st.floats(0, 30), st.just(math.inf), st.just(math.nan), st.floats(-5, 0))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(people=st.lists(st.tuples(coords, coords, st.floats(-3, 3), st.floats(-3, 3)), max_size=12),
       scan=st.lists(st.tuples(ranges, st.floats(-math.pi, math.pi)), max_size=60),
       waypoint=st.tuples(st.floats(-1e5, 1e5), st.floats(-1e5, 1e5)), yaw=st.floats(-10, 10),
       heading=st.floats(-10, 10), shape=st.sampled_from([(3, 3, 1.0), (3, 3, 0.6), (9, 7, 0.25)]))
def test_every_layer_is_finite_and_in_range_for_any_input(people, scan, waypoint, yaw, heading, shape):
    grid = LocalGrid(*shape)
    p = np.array([x[:2] for x in people]).reshape(-1, 2)
    v = np.array([x[2:] for x in people]).reshape(-1, 2)
    r = np.array([s[0] for s in scan])
    a = np.array([s[1] for s in scan])
    feats = FeatureStack(grid).compute(FeatureInput(GridPose(0.3, -0.2, yaw), heading, np.array([waypoint]), r, a,
                                                    10.0, p, v))
    assert np.all(np.isfinite(feats))
    assert feats[0].min() >= 0 and feats[0].max() <= 1
    np.testing.assert_array_equal(feats[1:4].sum(0), 1.0)
    assert feats[4].min() >= -3.0 and feats[4].max() <= 0
    assert feats[5].min() >= -0.25 and feats[5].max() <= 0
    arrival = ArrivalConflictLayer().compute(grid, FeatureInput(GridPose(0.3, -0.2, yaw), heading,
                                                                np.array([waypoint]), people=p, people_velocities=v))
    assert np.all(np.isfinite(arrival)) and arrival.min() >= -1 and arrival.max() <= 0


def test_obstacle_layer_and_safety_check_take_the_same_returns_of_a_scan():
    from solonav.sim.sensors import valid_returns

    ranges = np.array([0.0, 0.02, 0.05, 1.0, 10.0, 12.0, np.inf, -np.inf, np.nan, -1.0])
    np.testing.assert_array_equal(valid_returns(ranges, 0.05, 10.0),
                                  [0, 0, 1, 1, 1, 0, 0, 0, 0, 0])  # +inf is no return, not a return
    # A scan of zeros below range_min (a scanner's "no reading") marks nothing occupied at the robot's cell.
    angles = np.linspace(-math.pi, math.pi, 8, endpoint=False)
    phi = ObstacleLayer().compute(GRID3, inputs(scan_ranges=np.zeros(8), scan_angles=angles, scan_range_min=0.05,
                                                scan_range_max=10.0))
    assert phi[2].sum() == 0 and phi[1].sum() == 9  # nothing occupied, nothing known
    # Readings beyond range_max are invalid too: skipped, where +inf frees the beam's cells.
    beyond = ObstacleLayer().compute(GRID3, inputs(scan_ranges=np.array([12.0]), scan_angles=np.array([0.0]),
                                                   scan_range_max=10.0))
    assert beyond[0].sum() == 0 and beyond[2].sum() == 0


@pytest.mark.parametrize("heading", [math.nan, math.inf])
def test_a_robot_heading_that_is_not_finite_is_refused_by_name(heading):
    with pytest.raises(ConfigError, match="robot_heading must be finite"):
        inputs(robot_heading=heading, scan_ranges=np.array([2.0]), scan_angles=np.array([0.0]))
