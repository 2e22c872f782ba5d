"""Episode metrics on hand-built trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.eval.metrics import EpisodeMetrics, aggregate, episode_metrics, invasion_count
from solonav.sim.social import SocialDistanceConfig
from solonav.sim.world import Event, Trajectory


def trajectory(robot_xy, human_xy, events=None):
    robot = np.asarray(robot_xy, float)
    humans = np.asarray(human_xy, float).reshape(len(robot), -1, 2)
    t = len(robot)
    return Trajectory(np.arange(t) * 0.25, robot, np.zeros_like(robot), np.zeros(t), humans,
                      np.zeros_like(humans), humans.copy(), np.zeros((t - 1, 2)), np.full(t - 1, 1.0),
                      events or [Event.NOTHING] * (t - 2) + [Event.SUCCESS])


def passing(y, x_from=-5.0, x_to=5.0, steps=41):
    xs = np.linspace(x_from, x_to, steps)
    return np.stack([xs, np.full(steps, y)], 1)


def test_one_pass_close_to_a_lone_person_is_one_invasion():
    # Lone person: rho = 1, d_social = 1.531 m; the robot (gap = distance - 0.6) passing 1 m away enters once.
    robot = passing(1.0)
    traj = trajectory(robot, np.zeros((len(robot), 1, 2)))
    assert invasion_count(traj, 0.3, np.array([0.3])) == 1
    metrics = episode_metrics(traj, 0.3, np.array([0.3]))
    assert metrics.path_length == pytest.approx(10.0)
    assert metrics.outcome == "success"


def test_passing_outside_the_circle_is_no_invasion():
    robot = passing(2.2)  # gap 1.6 m > 1.531 m
    assert invasion_count(trajectory(robot, np.zeros((len(robot), 1, 2))), 0.3, np.array([0.3])) == 0


def test_each_entry_counts_and_starting_inside_counts():
    there = passing(1.0)
    back = there[::-1][1:]
    robot = np.concatenate([there, back])
    assert invasion_count(trajectory(robot, np.zeros((len(robot), 1, 2))), 0.3, np.array([0.3])) == 2
    start_inside = passing(1.0, x_from=0.0)
    assert invasion_count(trajectory(start_inside, np.zeros((len(start_inside), 1, 2))), 0.3, np.array([0.3])) == 1


def test_denser_crowd_shrinks_the_circle():
    # Two people 1 m apart: each has rho = 2, d_social = 0.573 m; a robot whose gap stays 0.8 m never enters.
    robot = passing(1.9)
    people = np.tile(np.array([[[0.0, 0.0], [0.0, 0.5]]]), (len(robot), 1, 1))
    # gap to the person at y=0.5 is 1.4 - 0.6 = 0.8 at the closest point.
    assert invasion_count(trajectory(robot, people), 0.3, np.array([0.3, 0.3])) == 0
    assert invasion_count(trajectory(robot, people[:, :1]), 0.3, np.array([0.3])) == 1


def test_invasion_respects_the_social_distance_config():
    robot = passing(1.0)
    traj = trajectory(robot, np.zeros((len(robot), 1, 2)))
    assert invasion_count(traj, 0.3, np.array([0.3]), SocialDistanceConfig(d_max=0.3)) == 0


def test_aggregate_follows_crowdnav_conventions():
    eps = [EpisodeMetrics("success", 10.0, 40, 8.0, 2, 0.1, 1), EpisodeMetrics("success", 12.0, 48, 9.0, 0, 0.3, 0),
           EpisodeMetrics("collision", 5.0, 20, 4.0, 1, -0.05, 2), EpisodeMetrics("timeout", 25.0, 96, 3.0, 0, 1.0, 0)]
    out = aggregate(eps)
    assert out["success_rate"] == 0.5 and out["collision_rate"] == 0.25 and out["timeout_rate"] == 0.25
    assert out["nav_time"] == pytest.approx(11.0)  # mean over successes only
    assert out["path_length"] == pytest.approx(8.5)
    assert out["discomfort_freq"] == pytest.approx(3 / 204)
    assert out["min_separation"] == pytest.approx((0.1 + 0.3 - 0.05 + 1.0) / 4)
    assert out["invasion_rate"] == pytest.approx(3 / 24.0)
    with pytest.raises(ValueError):
        aggregate([])


def test_no_success_gives_null_time():
    out = aggregate([EpisodeMetrics("collision", 5.0, 20, 4.0, 1, -0.05, 2)])
    assert out["nav_time"] is None and out["path_length"] is None


def test_episode_sudden_changes_hand_worked():
    """The robot walks up the y axis at 1 m/s toward (0, 10); grids of 3 x 3 one-metre cells face the goal.

    Person A walks beside the robot, 1 m to its left, and stops dead at frame 6 (a 1 m/s change in 0.25 s = 4 m/s^2,
    over the 2 m/s^2 threshold): one sudden change inside the robot's grid. Person B does the same 5 m to the
    side, outside every grid: not counted. A steady walker never counts.
    """
    from solonav.irl.svcr import episode_sudden_changes

    steps = 20
    t = np.arange(steps + 1) * 0.25
    robot = np.stack([np.zeros(steps + 1), t * 1.0], 1)
    vel = np.zeros((steps + 1, 3, 2))
    vel[1:, :, 1] = 1.0
    vel[6:, 0:2, 1] = 0.0  # A (index 0) and B (index 1) stop at frame 6; C (index 2) keeps walking
    pos = np.zeros((steps + 1, 3, 2))
    pos[0] = [[-1.0, 0.0], [-5.0, 0.0], [1.0, 0.0]]
    for k in range(1, steps + 1):
        pos[k] = pos[k - 1] + vel[k] * 0.25
    goals = np.tile(np.array([[-1.0, 50.0], [-5.0, 50.0], [1.0, 50.0]]), (steps + 1, 1, 1))
    traj = Trajectory(t, robot, np.zeros_like(robot), np.full(steps + 1, np.pi / 2), pos, vel, goals,
                      np.zeros((steps, 2)), np.full(steps, 1.0), [Event.NOTHING] * steps)
    assert episode_sudden_changes(traj, np.array([0.0, 10.0])) == 1
    vel_b_only = vel.copy()
    vel_b_only[6:, 0, 1] = 1.0  # now only B stops
    traj.human_vel = vel_b_only
    assert episode_sudden_changes(traj, np.array([0.0, 10.0])) == 0
    metrics = episode_metrics(traj, 0.3, np.full(3, 0.3), robot_goal=np.array([0.0, 10.0]))
    assert metrics.sudden_changes == 0
    assert aggregate([metrics])["svcr"] == 0.0
