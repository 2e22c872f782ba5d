"""Sudden velocity change rate (SVCR, the paper's Algorithm 1): how much a robot disturbs the people around it.

For each time step t and each pedestrian n inside the segment's grid region S, a *sudden change* is counted when

    ||v_{t,n} - v_{t-1,n}|| / dt >= accel_threshold      (linear velocity change), or
    |w_{t,n} - w_{t-1,n}| / dt >= angular_accel_threshold (angular velocity change),

with v the person's velocity during a step and w their turn rate (heading change per second). SVCR is the count
divided by the robot's path length in the segment, floored at ``min_length`` so that a robot that did not move
cannot divide by zero.

Defaults, and why: the authors counted 20 % changes of speed or heading between 10 Hz samples; for a pedestrian at
the usual 1 m/s a 20 % change within 0.1 s is 2 m/s^2, so ``accel_threshold`` = 2 m/s^2 (a 0.5 m/s change between
our 0.25 s steps). For turning, 4 rad/s^2 is a change of turn rate of 1 rad/s within 0.25 s (an extra 14 degrees
of swerve in one step), far above the gentle curvature of a free walk. A person slower than ``min_speed`` has no
meaningful heading: their turn rate is taken as 0 (a person standing still never divides by zero). People
arriving at their own goal stop on purpose; with ``ignore_arrivals`` changes within ``arrival_radius`` of the
person's goal are not counted as disturbances. The first recorded velocity is the one after rest, so the start-up
acceleration of every person at t = 0 is never counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from solonav.features.grid import GridSegment, LocalGrid, grid_segments
from solonav.utils.validation import check_positive

if TYPE_CHECKING:
    from solonav.sim.recording import EpisodeRecord
    from solonav.sim.world import Trajectory


@dataclass(frozen=True)
class SVCRConfig:
    accel_threshold: float = 2.0
    angular_accel_threshold: float = 4.0
    min_speed: float = 0.1
    min_length: float = 0.1
    ignore_arrivals: bool = True
    arrival_radius: float = 0.5

    def __post_init__(self) -> None:
        check_positive("svcr.accel_threshold", self.accel_threshold)
        check_positive("svcr.angular_accel_threshold", self.angular_accel_threshold)
        check_positive("svcr.min_speed", self.min_speed, allow_zero=True)
        check_positive("svcr.min_length", self.min_length)
        check_positive("svcr.arrival_radius", self.arrival_radius, allow_zero=True)


def sudden_changes(velocities: np.ndarray, dt: float, config: SVCRConfig | None = None,
                   positions: np.ndarray | None = None, goals: np.ndarray | None = None) -> np.ndarray:
    """Boolean (T, N): whether person n changed velocity suddenly at step t (row 0, having no predecessor, is False).

    ``velocities`` (T, N, 2) are each person's velocity during consecutive steps of length ``dt``.
    """
    config = config or SVCRConfig()
    v = np.asarray(velocities, dtype=float)
    out = np.zeros(v.shape[:2], dtype=bool)
    if len(v) < 2:
        return out
    dv = np.linalg.norm(v[1:] - v[:-1], axis=-1) / dt
    speed = np.linalg.norm(v, axis=-1)
    heading = np.arctan2(v[..., 1], v[..., 0])
    moving = speed >= max(config.min_speed, 1e-12)
    turn = np.zeros(speed.shape)
    both = moving[1:] & moving[:-1]
    turn[1:] = np.where(both, (np.diff(heading, axis=0) + math.pi) % (2 * math.pi) - math.pi, 0.0) / dt
    dw = np.zeros(dv.shape)
    # A turn rate needs two moving steps in a row; its change needs two turn rates in a row.
    valid_w = both[1:] & both[:-1]
    dw[1:] = np.where(valid_w, np.abs(np.diff(turn[1:], axis=0)) / dt, 0.0)
    out[1:] = (dv >= config.accel_threshold) | (dw >= config.angular_accel_threshold)
    if config.ignore_arrivals and positions is not None and goals is not None:
        near_goal = np.linalg.norm(np.asarray(positions) - np.asarray(goals), axis=-1) < config.arrival_radius
        out[1:] &= ~(near_goal[1:] | near_goal[:-1])
    return out


def sudden_by_frame(human_pos: np.ndarray, human_vel: np.ndarray, human_goal: np.ndarray, dt: float,
                    config: SVCRConfig | None = None) -> np.ndarray:
    """(T, N): whether each person changed velocity suddenly arriving at frame t (SVCR's test). Frame 0 is the
    rest before the start, so the first recorded velocity, everyone's start-up, is not counted."""
    sudden = sudden_changes(human_vel[1:], dt, config, human_pos[1:], human_goal[1:])
    return np.concatenate([np.zeros((1, sudden.shape[1]), bool), sudden])


def svcr(count: int | float, path_length: float, config: SVCRConfig | None = None) -> float:
    """The rate: sudden changes per metre of robot path (path length floored at ``min_length``)."""
    config = config or SVCRConfig()
    return float(count) / max(float(path_length), config.min_length)


def segment_sudden_counts(grid: LocalGrid, segments: list[GridSegment], human_pos: np.ndarray,
                          sudden: np.ndarray) -> np.ndarray:
    """Sudden changes inside each segment's grid: frames ``start + 1 .. end``, people in the grid at the time.

    ``human_pos`` ``(T, N, 2)`` and ``sudden`` ``(T, N)`` (from :func:`sudden_changes`, indexed by frame).
    """
    counts = np.zeros(len(segments), dtype=np.int64)
    for k, segment in enumerate(segments):
        steps = np.arange(segment.start + 1, segment.end + 1)
        cells = grid.world_to_cell(human_pos[steps], segment.pose)
        counts[k] = int((sudden[steps] & grid.inside(cells)).sum())
    return counts


def episode_sudden_changes(traj: Trajectory | EpisodeRecord, robot_goal: np.ndarray, grid: LocalGrid | None = None,
                           config: SVCRConfig | None = None) -> int:
    """People's sudden velocity changes inside the robot's successive local grids (the default 3 x 3 grid of 1 m
    cells facing the goal), over a whole episode: the way the demonstrations are cut, so a planner's closed-loop
    SVCR (``solonav.eval.metrics``) and the demonstrations' SVCR are measured alike. ``traj``: anything with
    ``times``, ``robot_pos``, ``human_pos``, ``human_vel`` and ``human_goal`` (a Trajectory, an EpisodeRecord)."""
    if traj.human_pos.shape[1] == 0 or len(traj.times) < 3:
        return 0
    grid = grid or LocalGrid()
    dt = float(traj.times[1] - traj.times[0])
    # Frame 0 is at rest: the velocities start at frame 1, as the demonstrations' samples count them.
    sudden = sudden_by_frame(traj.human_pos, traj.human_vel, traj.human_goal, dt, config)
    segments = grid_segments(grid, traj.robot_pos, robot_goal)
    return int(segment_sudden_counts(grid, segments, traj.human_pos, sudden).sum())
