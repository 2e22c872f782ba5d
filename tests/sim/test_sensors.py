"""LiDAR and people tracker, against hand-worked geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.sensors import Lidar, LidarConfig, PeopleTracker, TrackerConfig, ray_cast
from solonav.utils.validation import ConfigError

EMPTY = ObstacleSet()


def beam(scan, angle):
    return scan.ranges[np.argmin(np.abs((scan.angles - angle + math.pi) % (2 * math.pi) - math.pi))]


def test_wall_at_1_5_m_ahead():
    wall = PolygonObstacle.rectangle((1.5 + 0.05, 0.0), 0.1, 10.0)  # front face at x = 1.5
    scan = Lidar(LidarConfig(beams=360)).scan(np.zeros(2), 0.0, np.zeros((0, 2)), np.zeros(0), ObstacleSet((wall,)))
    assert beam(scan, 0.0) == pytest.approx(1.5)
    # A beam at 30 degrees meets the plane x = 1.5 at 1.5 / cos(30 deg).
    assert beam(scan, math.radians(30)) == pytest.approx(1.5 / math.cos(math.radians(30)))
    assert math.isinf(beam(scan, math.pi))  # nothing behind: REP 117 +inf


def test_person_ahead_and_heading_rotates_the_scan():
    people = np.array([[0.0, 2.0]])
    scan = Lidar().scan(np.zeros(2), math.pi / 2, people, np.array([0.3]), EMPTY)
    assert beam(scan, 0.0) == pytest.approx(1.7)  # robot faces +y: the person is straight ahead
    # Tangent beams graze the disc: at angle asin(0.3/2) the ray just touches it.
    assert math.isfinite(beam(scan, math.asin(0.3 / 2) - 0.01))


def test_ray_cast_disc_and_segment_closed_forms():
    dirs = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    ranges = ray_cast(np.zeros(2), dirs, np.array([[3.0, 0.0]]), np.array([1.0]), np.array([[-2.0, -1.0]]),
                      np.array([[-2.0, 1.0]]))
    np.testing.assert_allclose(ranges, [2.0, np.inf, 2.0])


def test_origin_inside_obstacle_reads_zero_then_range_min():
    scan = Lidar(LidarConfig(range_min=0.05)).scan(np.zeros(2), 0.0, np.zeros((0, 2)), np.zeros(0),
                                                   ObstacleSet((CircleObstacle((0.0, 0.0), 1.0),)))
    assert np.all(scan.ranges == 0.05)


def test_range_max_fov_and_noise_reproducible():
    cfg = LidarConfig(beams=91, fov=math.pi / 2, range_max=3.0, noise_std=0.01)
    wall = ObstacleSet((PolygonObstacle.rectangle((5.0, 0.0), 0.1, 10.0),))
    scan = Lidar(cfg).scan(np.zeros(2), 0.0, np.zeros((0, 2)), np.zeros(0), wall, np.random.default_rng(0))
    assert np.all(np.isinf(scan.ranges))  # the wall at 5 m is beyond range_max
    assert scan.angles[0] == pytest.approx(-math.pi / 4) and scan.angles[-1] == pytest.approx(math.pi / 4)
    near = ObstacleSet((PolygonObstacle.rectangle((2.05, 0.0), 0.1, 10.0),))
    a = Lidar(cfg).scan(np.zeros(2), 0.0, np.zeros((0, 2)), np.zeros(0), near, np.random.default_rng(1))
    b = Lidar(cfg).scan(np.zeros(2), 0.0, np.zeros((0, 2)), np.zeros(0), near, np.random.default_rng(1))
    np.testing.assert_array_equal(a.ranges, b.ranges)
    assert 0 < np.std(a.ranges / (2.0 / np.cos(a.angles)) - 1) < 0.05


def test_dropouts_read_nan():
    cfg = LidarConfig(dropout_prob=0.5)
    scan = Lidar(cfg).scan(np.zeros(2), 0.0, np.array([[1.0, 0.0]]), np.array([0.3]), EMPTY,
                           np.random.default_rng(0))
    assert 100 < np.isnan(scan.ranges).sum() < 260


def test_tracker_range_fov_noise_and_dropout():
    people = np.array([[1.0, 0.0], [-1.0, 0.0], [20.0, 0.0]])
    vel = np.array([[0.5, 0.0], [0.0, 0.5], [1.0, 1.0]])
    ids = np.array([7, 8, 9])
    tracks = PeopleTracker(TrackerConfig(range=8.0)).track(np.zeros(2), 0.0, people, vel, ids)
    np.testing.assert_array_equal(tracks.ids, [7, 8])
    np.testing.assert_array_equal(tracks.velocities, vel[:2])
    front = PeopleTracker(TrackerConfig(fov=math.pi)).track(np.zeros(2), 0.0, people, vel, ids)
    np.testing.assert_array_equal(front.ids, [7])
    noisy = PeopleTracker(TrackerConfig(position_noise=0.1)).track(np.zeros(2), 0.0, people, vel, ids,
                                                                  np.random.default_rng(0))
    assert not np.allclose(noisy.positions, people[:2]) and np.allclose(noisy.positions, people[:2], atol=0.5)
    many = np.random.default_rng(0).uniform(-3, 3, (1000, 2))
    dropped = PeopleTracker(TrackerConfig(dropout_prob=0.3)).track(np.zeros(2), 0.0, many, many, np.arange(1000),
                                                                   np.random.default_rng(0))
    assert 600 < len(dropped) < 800


def test_observation_sensors_are_deterministic_per_step():
    from solonav.sim.robot import ActionXY
    from solonav.sim.scenarios import make_scene
    from solonav.sim.world import World, WorldConfig

    config = WorldConfig(lidar=LidarConfig(noise_std=0.02), tracker=TrackerConfig(position_noise=0.05))
    runs = []
    for _ in range(2):
        world = World(config)
        world.reset(make_scene("circle_crossing", "test", 3))
        obs = world.step(ActionXY(0.0, 1.0)).observation
        runs.append((obs.scan.ranges, obs.people.positions))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


@pytest.mark.parametrize(("field", "kwargs"), [("lidar.beams", {"beams": 0}), ("lidar.fov", {"fov": 7.0}),
                                               ("lidar.range_min", {"range_min": 20.0}),
                                               ("lidar.dropout_prob", {"dropout_prob": 1.0})])
def test_lidar_config_errors(field, kwargs):
    with pytest.raises(ConfigError, match=field):
        LidarConfig(**kwargs)
