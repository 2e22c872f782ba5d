"""A leg that stalls before a blocked door plans its global path again round the people near the robot."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.planning.global_planner import VoronoiPlanner
from solonav.planning.local_planner import solo_policy
from solonav.planning.maps import OCCUPIED, OccupancyMap
from solonav.planning.navigate import (
    RecoveryConfig,
    StallWatch,
    drive_leg,
    map_obstacles,
    map_with_people,
    route_remaining,
)
from solonav.sim.robot import RobotConfig
from solonav.sim.scenarios import Scene
from solonav.sim.world import HumanConfig, World, WorldConfig
from solonav.utils.validation import ConfigError

RES = 0.05


def two_doors() -> OccupancyMap:
    """10 m x 6 m, outer walls, and a wall at x = 5 with a 1 m door at y in [0.5, 1.5] and one at [4.5, 5.5]."""
    grid = np.zeros((120, 200), dtype=bool)
    grid[:3], grid[-3:], grid[:, :3], grid[:, -3:] = True, True, True, True
    grid[:, 99:102] = True  # x in [4.95, 5.10)
    grid[10:30, 99:102] = False  # y in [0.5, 1.5)
    grid[90:110, 99:102] = False  # y in [4.5, 5.5)
    return OccupancyMap(grid, RES)


def test_route_remaining_by_hand():
    route = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]
    assert route_remaining(route, (0.5, 0.2)) == pytest.approx(1.5)  # nearest (0.5, 0): 0.5 + 1
    assert route_remaining(route, (1.3, 0.6)) == pytest.approx(0.4)  # nearest (1, 0.6)
    assert route_remaining(route, (-1.0, 0.0)) == pytest.approx(2.0)  # before the start: the whole route
    assert route_remaining(route, (1.0, 3.0)) == pytest.approx(0.0)  # past the end
    assert route_remaining([(2.0, 2.0)], (1.0, 2.0)) == pytest.approx(1.0)


def test_map_with_people_marks_exactly_the_cells_within_the_radius():
    base = two_doors()
    people = np.array([[2.02, 3.01], [7.5, 1.0]])
    marked = map_with_people(base, people, 0.4)
    rows, cols = np.indices(base.shape)
    centres = base.cell_to_world(np.stack([rows, cols], -1))
    within = (np.linalg.norm(centres[:, :, None, :] - people, axis=-1) <= 0.4).any(-1)
    np.testing.assert_array_equal(marked.grid == OCCUPIED, (base.grid == OCCUPIED) | within)
    assert within.sum() == pytest.approx(2 * np.pi * 0.4**2 / RES**2, rel=0.05)
    np.testing.assert_array_equal(map_with_people(base, np.zeros((0, 2)), 0.4).grid, base.grid)


def test_stall_watch_plans_again_only_after_the_stall_and_round_the_person():
    occupancy = two_doors()
    path = VoronoiPlanner(occupancy, 0.3).plan((3.0, 1.0), (7.0, 1.0))
    assert path.length < 4.5  # through the lower door
    watch = StallWatch(occupancy, 0.3, path, RecoveryConfig(stall_time=2.0))
    person = np.array([[5.5, 1.0]])  # just past the lower door
    here = np.array([4.4, 1.0])
    for t in np.arange(0.0, 1.6, 0.25):  # moving: progress, no new plan
        assert watch.check(t, np.array([3.0 + t, 1.0]), np.array([7.0, 1.0]), person) is None
    assert all(watch.check(t, here, np.array([7.0, 1.0]), person) is None for t in (2.0, 3.0, 3.25))
    again = watch.check(3.5, here, np.array([7.0, 1.0]), person)  # 2 s since the last progress, at 1.5 s
    assert again is not None and watch.replans == 1
    crossing = again.waypoints[np.argmin(np.abs(again.waypoints[:, 0] - 5.0))]
    assert crossing[1] > 4.0  # through the upper door
    assert again.length > path.length + 3.0
    # Nobody near: nothing to plan round; the clock restarts (no new plan before another stall_time).
    far = StallWatch(occupancy, 0.3, path, RecoveryConfig(stall_time=2.0))
    assert far.check(0.0, here, np.array([7.0, 1.0]), np.array([[8.0, 5.0]])) is None
    assert far.check(2.0, here, np.array([7.0, 1.0]), np.array([[8.0, 5.0]])) is None
    assert far.check(3.5, here, np.array([7.0, 1.0]), person) is None and far.replans == 0
    assert far.check(4.0, here, np.array([7.0, 1.0]), person) is not None


def _door_leg(recovery: RecoveryConfig | None):
    """The robot from (3, 1) to (7, 1) on two_doors(); a person stands just past the lower door (goal = where she
    stands; the robot is invisible to her, so she does not step aside): the short way is shut."""
    occupancy = two_doors()
    robot = RobotConfig(visible=False)
    path = VoronoiPlanner(occupancy, robot.radius).plan((3.0, 1.0), (7.0, 1.0))
    scene = Scene("doors", 0, np.array([3.0, 1.0]), np.array([7.0, 1.0]), 0.0, np.array([[5.5, 1.0]]),
                  np.array([[5.5, 1.0]]), 0.3, 1.0, obstacles=map_obstacles(occupancy), bounds=occupancy.bounds)
    world = World(WorldConfig(time_limit=35.0, robot=robot, humans=HumanConfig(policy="social_force")))
    watch = None if recovery is None else StallWatch(occupancy, robot.radius, path, recovery)
    return drive_leg(world, scene, solo_policy(), path, watch)


def test_a_person_standing_in_the_door_holds_the_robot_without_recovery_and_it_goes_round_with_it():
    stuck = _door_leg(None)
    assert stuck.outcome == "timeout" and not stuck.replans
    assert stuck.trajectory.robot_pos[:, 0].max() < 5.2  # never through the door
    leg = _door_leg(RecoveryConfig())
    assert leg.outcome == "success", leg.outcome
    assert len(leg.replans) == 1 and leg.replans[0].length > leg.global_path.length + 3.0
    at_wall = leg.trajectory.robot_pos[np.abs(leg.trajectory.robot_pos[:, 0] - 5.0) < 0.1]
    assert len(at_wall) and np.all(at_wall[:, 1] > 4.4)  # went through the upper door
    assert leg.min_separation > 0


def test_recovery_config_refuses_bad_values():
    with pytest.raises(ConfigError, match="recovery.stall_time"):
        RecoveryConfig(stall_time=0.0)
    with pytest.raises(ConfigError, match=r"recovery.max_replans must be a non-negative integer, got -1"):
        RecoveryConfig(max_replans=-1)


def test_office_seed_1_gets_through_the_door_a_person_stands_in():
    """The stall this recovery was made for: seed 1's last leg, room B to room C, where a pedestrian walking at a
    goal behind a wall stands pinned just past the 1 m door (13, 2); the robot goes round by the corridor."""
    from solonav.planning.map_files import load_map
    from solonav.planning.navigate import navigate
    from solonav.planning.office import example_map_path

    result = navigate(load_map(example_map_path()), (2.0, 7.0), [(17.5, 5.0), (3.75, 11.35), (10.5, 1.0)],
                      policy=solo_policy(), humans=4, seed=1)
    assert result.completed, result.summary()
    last = result.legs[-1]
    door = last.global_path.waypoints[np.argmin(np.abs(last.global_path.waypoints[:, 0] - 13.0))]
    assert abs(door[1] - 2.0) < 0.3  # first planned through the door between rooms B and C
    assert len(last.replans) == 1
    corridor = last.trajectory.robot_pos[:, 1] > 6.0
    assert corridor.any()  # and went round through the corridor
    assert np.linalg.norm(last.trajectory.robot_pos[-1] - (17.5, 5.0)) < 0.3


def test_routed_people_walk_round_the_wall_to_a_goal_behind_it():
    """A social-force person from (3, 1) to (7, 3) on two_doors(): the straight line meets the wall at y = 2,
    between the doors, so alone it stays pinned there; along the roadmap path it walks through the lower door."""
    from solonav.planning.crowd_routes import RoutedHumans
    from solonav.sim.social_force import SocialForceHumans

    occupancy = two_doors()
    scene = Scene("doors", 0, np.array([1.0, 5.0]), np.array([1.5, 5.0]), 0.0, np.array([[3.0, 1.0]]),
                  np.array([[7.0, 3.0]]), 0.3, 1.0, obstacles=map_obstacles(occupancy), bounds=occupancy.bounds)
    config = WorldConfig(time_limit=30.0, robot=RobotConfig(visible=False), humans=HumanConfig(policy="social_force"))
    ends = {}
    for routed in (False, True):
        crowd = RoutedHumans(SocialForceHumans(), VoronoiPlanner(occupancy, 0.3)) if routed else None
        world = World(config, human_policy=crowd)
        world.reset(scene)
        while world.time < 15.0 and np.isnan(world.human_reach_time[0]):
            world.step((0.0, 0.0))
        ends[routed] = (world.human_pos[0].copy(), world.human_reach_time[0])
    pinned, _ = ends[False]
    assert pinned[0] < 5.0 and np.isnan(ends[False][1])  # still on the start's side of the wall
    assert ends[True][1] < 9.0  # arrived: about 5.4 m of path at 1 m/s
    assert np.linalg.norm(ends[True][0] - (7.0, 3.0)) < 0.3
