"""Geometry helpers, obstacles and the resilient social distance, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from solonav.sim.geometry import point_segment_distance, points_in_polygon, segment_segment_distance
from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.social import (
    SocialDistanceConfig,
    crowd_density,
    resilient_social_distance,
    social_distance_from_density,
)
from solonav.utils.validation import ConfigError


def test_point_segment_distance_cases():
    a, b = np.array([0.0, 0.0]), np.array([2.0, 0.0])
    pts = np.array([[1.0, 1.0], [-1.0, 0.0], [3.0, 4.0], [1.0, 0.0]])
    np.testing.assert_allclose(point_segment_distance(pts, a, b), [1.0, 1.0, np.hypot(1, 4), 0.0])
    assert point_segment_distance(np.array([1.0, 1.0]), a, a) == pytest.approx(np.sqrt(2))  # degenerate


def test_segment_segment_distance_crossing_and_parallel():
    assert segment_segment_distance(np.array([-1.0, 0]), np.array([1.0, 0]), np.array([0, -1.0]),
                                    np.array([0, 1.0])) == 0.0
    assert segment_segment_distance(np.array([0.0, 0]), np.array([1.0, 0]), np.array([0, 2.0]),
                                    np.array([1, 2.0])) == pytest.approx(2.0)


def test_points_in_polygon_square():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    inside = points_in_polygon(np.array([[0.5, 0.5], [1.5, 0.5], [-0.1, 0.9]]), square)
    np.testing.assert_array_equal(inside, [True, False, False])


def test_obstacle_set_distances_and_swept_clearance():
    obstacles = ObstacleSet((CircleObstacle((3.0, 0.0), 1.0), PolygonObstacle.rectangle((0.0, 2.9), 2.0, 2.0)))
    np.testing.assert_allclose(obstacles.distance_to_points(np.array([[0.0, 0.0], [0.0, 3.0]])), [1.9, 0.0])
    # A disc of radius 0.3 sweeping from (0, 0) to (1.5, 0) comes within 0.5 - 0.3 = 0.2 of the circle.
    assert obstacles.swept_disc_clearance(np.zeros(2), np.array([1.5, 0.0]), 0.3) == pytest.approx(0.2)
    nearest, dist = obstacles.nearest_points(np.array([[0.0, 0.0]]))
    np.testing.assert_allclose(nearest, [[0.0, 1.9]])
    np.testing.assert_allclose(dist, [1.9])


def test_social_distance_values_by_hand():
    # rho = 1: 1.577 / 0.1176 ** 0.215 - 0.967 = 1.5308...
    d = social_distance_from_density(np.array([1.0, 2.0, 4.0]), SocialDistanceConfig(d_min=0.0, d_max=10.0))
    np.testing.assert_allclose(d, [1.577 / 0.1176**0.215 - 0.967, 1.577 / 1.1176**0.215 - 0.967,
                                   1.577 / 3.1176**0.215 - 0.967])
    assert d[0] == pytest.approx(1.5308, abs=1e-3)
    clamped = social_distance_from_density(np.array([1.0, 50.0]), SocialDistanceConfig(d_min=0.2, d_max=1.0))
    np.testing.assert_allclose(clamped, [1.0, 0.2])


def test_crowd_density_counts_robot_and_neighbours_within_2_m():
    people = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]])
    np.testing.assert_array_equal(crowd_density(people, np.array([[0.0, 1.5]])), [3, 3, 1])


@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=1, max_size=20))
def test_social_distance_is_finite_and_in_range_for_any_crowd(points):
    config = SocialDistanceConfig()
    d = resilient_social_distance(np.array(points), np.zeros((1, 2)), config)
    assert np.all(np.isfinite(d)) and np.all((d >= config.d_min) & (d <= config.d_max))


def test_social_distance_refuses_bad_density():
    with pytest.raises(ConfigError, match="rho"):
        social_distance_from_density(0.5)
    with pytest.raises(ConfigError, match="social.d_min"):
        SocialDistanceConfig(d_min=3.0, d_max=2.0)
