"""The ROS-agnostic core, without ROS: hand-worked scans (REP 117, laser mount), people, commands, the wall
guard, the reward map's OccupancyGrid layout, and the planner core's decisions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solonav.ros.core import (
    InputError,
    LaserMount,
    Odom,
    PeopleIds,
    RobotBody,
    command_from_twist,
    guard_twist,
    people_from_fields,
    quaternion_from_yaw,
    reward_grid,
    scan_from_fields,
    twist_from_command,
    yaw_from_quaternion,
)
from solonav.ros.planner_core import PlannerCore, PlannerParams
from solonav.sim.robot import ActionVW, ActionXY
from solonav.sim.sensors import LidarScan
from solonav.utils.validation import ConfigError


def test_scan_follows_rep_117():
    report = scan_from_fields([1.0, math.inf, math.nan, -math.inf, 0.01, 20.0], -0.5, 0.2, 0.05, 10.0, 0.5)
    r = report.scan.ranges
    assert r[0] == 1.0 and r[1] == math.inf  # a return; no return within range
    assert math.isnan(r[2]) and math.isnan(r[4]) and math.isnan(r[5])  # invalid: dropped
    assert r[3] == 0.05  # too close to measure: kept, at range_min
    assert (report.nan, report.too_close, report.out_of_range) == (1, 1, 2)
    assert np.allclose(report.scan.angles, [-0.5, -0.3, -0.1, 0.1, 0.3, 0.5])
    assert len(report.warnings()) == 3


@pytest.mark.parametrize(("ranges", "angle_max", "text"), [
    ([], 1.0, "no ranges"),
    ([1.0] * 5, 1.0, "5 ranges but its angles"),  # angle_min -1, increment 0.1: 21 beams
    ([math.nan] * 21, 1.0, "none of the scan's 21 ranges is usable"),
    ([50.0] * 21, 1.0, "none of the scan's 21 ranges is usable"),
])
def test_unusable_scans_are_refused_by_name(ranges, angle_max, text):
    with pytest.raises(InputError, match=text):
        scan_from_fields(ranges, -1.0, 0.1, 0.05, 10.0, angle_max)


def test_a_mounted_laser_is_seen_from_the_robot_centre():
    # The laser 0.2 m ahead of the centre, turned left by 90 degrees; its beam at 0 sees a return 1 m away: that
    # point is (0.2, 1.0) in the base frame, so 1.0198 m from the centre at atan2(1, 0.2).
    report = scan_from_fields([1.0, math.inf], 0.0, 0.1, 0.05, 10.0, mount=LaserMount(0.2, 0.0, math.pi / 2))
    assert report.scan.ranges[0] == pytest.approx(math.hypot(0.2, 1.0))
    assert report.scan.angles[0] == pytest.approx(math.atan2(1.0, 0.2))
    assert report.scan.ranges[1] == math.inf and report.scan.angles[1] == pytest.approx(math.pi / 2 + 0.1)


def test_quaternions_and_odometry():
    for yaw in (-3.0, -1.0, 0.0, 0.7, 3.1):
        assert yaw_from_quaternion(*quaternion_from_yaw(yaw)) == pytest.approx(yaw)
    with pytest.raises(InputError, match="quaternion"):
        yaw_from_quaternion(0, 0, 0, 0)
    with pytest.raises(InputError, match="odometry vx"):
        Odom(0, 0, 0, math.nan)
    odom = Odom(1.0, 2.0, math.pi / 2, 1.0, 0.0, 0.3)  # driving forward while facing +y
    assert np.allclose(odom.world_velocity, [0.0, 1.0])


def test_people_ids_stay_stable_and_nan_people_are_named():
    ids = PeopleIds()
    tracks, notes = people_from_fields(["a", "b"], [(1, 2), (3, 4)], [(0, 0), (1, 0)], ids)
    assert tracks.ids.tolist() == [0, 1] and not notes
    tracks, notes = people_from_fields(["b", "c", "a"], [(3, 4), (math.nan, 1), (1, 2)], [(0, 0)] * 3, ids)
    assert tracks.ids.tolist() == [1, 0]  # c left out; b and a keep their ids
    assert len(notes) == 1 and "'c'" in notes[0]
    empty, notes = people_from_fields([], [], [], ids)  # nobody around: trackers send empty lists
    assert len(empty) == 0 and empty.positions.shape == (0, 2) and not notes
    odom = Odom(10.0, 0.0, math.pi / 2, 0.5, 0.0, 0.0)  # at (10, 0) facing +y, moving at 0.5 m/s
    tracks, _ = people_from_fields(["a"], [(2.0, 0.0)], [(0.0, 0.0)], ids, in_base_frame=True, odom=odom)
    assert np.allclose(tracks.positions, [[10.0, 2.0]])  # 2 m ahead of the robot
    assert np.allclose(tracks.velocities, [[0.0, 0.5]])  # standing in the base frame: moving with the robot


def test_commands_go_out_in_the_base_frame_and_back():
    heading = math.pi / 2
    assert twist_from_command(ActionXY(0.0, 1.0), heading) == pytest.approx((1.0, 0.0, 0.0))
    assert twist_from_command(ActionVW(0.4, -0.2), heading) == (0.4, 0.0, -0.2)
    back = command_from_twist(1.0, 0.0, 0.0, heading, "holonomic")
    assert isinstance(back, ActionXY) and back == pytest.approx((0.0, 1.0))
    assert command_from_twist(0.4, 0.0, -0.2, heading, "unicycle") == ActionVW(0.4, -0.2)
    with pytest.raises(InputError, match="cmd_vel must be finite"):
        command_from_twist(math.nan, 0, 0, 0, "holonomic")


def test_the_wall_guard_removes_motion_toward_near_returns_only():
    wall = np.array([[0.35, y] for y in np.linspace(-1, 1, 41)])
    (vx, vy, wz), changed = guard_twist((1.0, 0.3, 0.0), wall, 0.3, 0.1, "holonomic")
    assert changed and vx == pytest.approx(0.0, abs=1e-9) and vy == pytest.approx(0.3)  # slides along it, no closer
    assert guard_twist((-0.5, 0.0, 0.0), wall, 0.3, 0.1, "holonomic") == ((-0.5, 0.0, 0.0), False)  # backing off
    assert guard_twist((1.0, 0.0, 0.0), wall + [1.0, 0.0], 0.3, 0.1, "holonomic")[1] is False  # 1.35 m away
    corner = np.array([[0.35, 0.0], [0.0, 0.35]])
    assert guard_twist((1.0, 1.0, 0.0), corner, 0.3, 0.1, "holonomic")[0] == (0.0, 0.0, 0.0)
    assert guard_twist((0.8, 0.0, 0.5), wall, 0.3, 0.1, "unicycle") == ((0.0, 0.0, 0.5), True)  # may still turn


def test_the_reward_map_lands_where_each_cell_is():
    from solonav.features import GridPose, LocalGrid

    grid = LocalGrid(3, 4, 0.5)
    reward = np.arange(12, dtype=float).reshape(3, 4)  # every cell its own value
    pose = GridPose(2.0, -1.0, 0.6)
    msg = reward_grid(reward, grid.resolution, pose)
    data = msg.data.reshape(msg.height, msg.width)
    assert (msg.width, msg.height) == (3, 4)
    centres = grid.cell_centers_world(pose)  # (3, 4, 2): independent truth for where each cell is
    c, s = math.cos(msg.origin_yaw), math.sin(msg.origin_yaw)
    for i in range(3):
        for j in range(4):
            d = centres[i, j] - [msg.origin_x, msg.origin_y]
            u, v = c * d[0] + s * d[1], -s * d[0] + c * d[1]  # in the OccupancyGrid's frame
            w, h = int(u // msg.resolution), int(v // msg.resolution)
            assert data[h, w] == round(100 * (11 - reward[i, j]) / 11), (i, j)


class StepPolicy:
    """A stand-in policy: always drives toward +x in the world at 0.8 m/s."""

    def __init__(self):
        self.resets = 0
        self.waypoints = None
        self.last = None

    def reset(self, info):
        self.resets += 1

    def set_waypoints(self, waypoints):
        self.waypoints = waypoints

    def act(self, observation):
        return ActionXY(0.8, 0.0)


def _free_scan():
    return LidarScan(np.full(8, np.inf), np.linspace(-math.pi, math.pi, 8, endpoint=False), 0.05, 10.0)


def test_the_planner_core_holds_still_unless_inputs_are_fresh_and_a_goal_is_set():
    core = PlannerCore(StepPolicy(), PlannerParams(RobotBody(), rate=10.0, stale_timeout=0.5))
    assert core.watchdog(0.0).status.state == "stale"
    core.set_scan(_free_scan(), 1.0, 1.0)
    assert not core.ready()  # no odometry yet
    core.set_odom(Odom(0.0, 0.0, math.pi / 2), 0.9, 1.0)  # 0.1 s older than the scan: past sync_tolerance
    assert not core.ready()
    core.set_odom(Odom(0.0, 0.0, math.pi / 2), 1.0, 1.0)
    assert core.ready()
    decision = core.plan(1.0)
    assert decision.status.state == "idle" and decision.twist == (0.0, 0.0, 0.0) and decision.stamp == 1.0
    core.set_goal((3.0, 0.0))
    assert core.ready()  # a new goal: the same scan is planned on again
    decision = core.plan(1.05)
    assert decision.status.state == "moving" and decision.twist == pytest.approx((0.0, -0.8, 0.0))  # base frame
    assert core.repeat() is decision and not core.ready()
    assert core.watchdog(1.4) is None
    assert core.watchdog(1.6).status.state == "stale"  # the scan is 0.6 s old
    core.refuse("/people", "person 'x' has NaN")
    assert core.watchdog(1.05).status.state == "bad_input"
    core.accept("/people")
    core.set_scan(_free_scan(), 2.0, 2.0)
    core.set_odom(Odom(2.8, 0.0, 0.0), 2.0, 2.0)
    assert core.plan(2.0).status.state == "goal_reached"  # within the robot's radius


def test_the_planner_core_follows_a_plan_and_keeps_it_when_its_goal_comes_after():
    policy = StepPolicy()
    core = PlannerCore(policy)
    core.set_plan([(1.0, 0.0), (2.0, 0.0), (3.0, 1.0)])
    assert np.allclose(core.goal, (3.0, 1.0)) and policy.waypoints is not None
    core.set_goal((3.0, 1.0))  # the same goal, from another publisher, after its plan
    assert policy.waypoints is not None
    core.set_goal((5.0, 5.0))
    assert policy.waypoints is None
    with pytest.raises(ConfigError, match="finite"):
        core.set_plan([(math.nan, 0.0)])


def test_a_missing_model_is_an_error_state():
    core = PlannerCore(None, error="~model 'x.pt' does not load: boom")
    decision = core.watchdog(0.0)
    assert decision.status.state == "error" and "x.pt" in decision.status.detail and decision.twist == (0, 0, 0)


class RecordingPolicy(StepPolicy):
    """The stand-in policy, keeping the observations it was given."""

    def __init__(self):
        super().__init__()
        self.seen = []

    def act(self, observation):
        self.seen.append(observation)
        return super().act(observation)


def test_a_cycle_is_judged_by_stamps_not_by_a_clock_that_jumped():
    policy = RecordingPolicy()
    core = PlannerCore(policy, PlannerParams(RobotBody(), stale_timeout=0.5))
    core.set_goal((5.0, 0.0))
    people = PeopleIds()
    tracks, _ = people_from_fields(["a"], [(2.0, 1.0)], [(0.0, 0.0)], people)
    # A simulator's new episode: everything stamped 30.0 arrived while this node's clock still read 28.75, and
    # the clock (30.0) came after them. The inputs are fresh; only the arrival times look old.
    core.set_people(tracks, 30.0, 28.75)
    core.set_odom(Odom(0.0, 0.0, 0.0), 30.0, 28.75)
    core.set_scan(_free_scan(), 30.0, 28.75)
    assert core.ready()
    decision = core.plan(30.0)
    assert decision.status.state == "moving" and len(policy.seen[-1].people) == 1
    assert core.watchdog(30.0).status.state == "stale"  # the watchdog, between cycles, does judge arrival times
    # People stamped more than stale_timeout away from the scan are not used; odometry far newer than the scan
    # means the scan is stale: no cycle.
    core.set_odom(Odom(0.0, 0.0, 0.0), 31.0, 31.0)
    core.set_scan(_free_scan(), 31.0, 31.0)
    core.plan(31.0)
    assert len(policy.seen[-1].people) == 0
    core.set_scan(_free_scan(), 32.0, 32.0)
    core.set_odom(Odom(0.0, 0.0, 0.0), 33.0, 33.0)
    assert not core.ready()
