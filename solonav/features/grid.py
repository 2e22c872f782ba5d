"""The local grid: H x W square cells in front of the robot, in the robot's (or planner's) frame.

Frame: x forward, y to the left (ROS convention), origin at the robot. The robot sits in the centre of the
bottom-centre cell, (row H - 1, column W // 2), facing "up" (toward row 0); with ``behind`` = B > 0 the grid
also covers B rows behind the robot, which then sits in row R = H - 1 - B. Cell (i, j) has its centre at
x = (R - i) * res, y = (W // 2 - j) * res. The grid's orientation in the world is ``GridPose.yaw``: the
robot's heading, or for a holonomic robot whichever direction the planner chooses (e.g. toward its next waypoint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from solonav.utils.validation import ConfigError, check_finite, check_positive


@dataclass(frozen=True)
class GridPose:
    """Where the grid is: the robot's position (its cell's centre) and the grid's forward direction (rad)."""

    x: float
    y: float
    yaw: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            check_finite(f"pose.{name}", getattr(self, name))

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y])

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 2) to the grid frame (x forward, y left)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = np.asarray(points, dtype=float) - self.position
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    def to_world(self, local: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        p = np.asarray(local, dtype=float)
        return np.stack([self.x + c * p[..., 0] - s * p[..., 1], self.y + s * p[..., 0] + c * p[..., 1]], axis=-1)


@dataclass(frozen=True)
class LocalGrid:
    """Grid geometry: ``rows`` x ``cols`` cells of ``resolution`` metres, ``behind`` of the rows behind the robot
    (0, the paper's grid: all in front)."""

    rows: int = 3
    cols: int = 3
    resolution: float = 1.0
    behind: int = 0

    def __post_init__(self) -> None:
        for name in ("rows", "cols"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"grid.{name} must be a positive integer, got {value!r}")
        check_positive("grid.resolution", self.resolution)
        behind = self.behind
        if not isinstance(behind, int | np.integer) or isinstance(behind, bool) or not 0 <= behind < self.rows:
            raise ConfigError(f"grid.behind must be an integer from 0 to rows - 1 = {self.rows - 1}, got {behind!r}")

    @property
    def robot_row(self) -> int:
        """The robot's row: the bottom one, or ``behind`` rows above it."""
        return self.rows - 1 - self.behind

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    @property
    def n_cells(self) -> int:
        return self.rows * self.cols

    @property
    def robot_cell(self) -> tuple[int, int]:
        return (self.robot_row, self.cols // 2)

    @property
    def robot_state(self) -> int:
        """The robot's cell as a row-major state index (as the grid MDP numbers cells)."""
        r, c = self.robot_cell
        return r * self.cols + c

    def extent(self) -> float:
        """The largest distance from the robot to any cell corner (m): how far a beam can matter."""
        forward = (max(self.robot_row, self.behind) + 0.5) * self.resolution
        side = (max(self.cols // 2, self.cols - 1 - self.cols // 2) + 0.5) * self.resolution
        return math.hypot(forward, side)

    def cell_centers_local(self) -> np.ndarray:
        """Centres of all cells in the grid frame, (H, W, 2): a read-only array this grid computes once."""
        return self._cell_centers

    def __getstate__(self) -> dict:
        """Pickle (and copy) the geometry only: the cell centres are rebuilt, read-only, on first use."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @cached_property
    def _cell_centers(self) -> np.ndarray:
        # Kept on the instance (cached_property writes its __dict__, which frozen allows): no module-level cache.
        i, j = np.meshgrid(np.arange(self.rows), np.arange(self.cols), indexing="ij")
        res = float(self.resolution)
        out = np.stack([(self.robot_row - i) * res, (self.cols // 2 - j) * res], axis=-1)
        out.setflags(write=False)
        return out

    def cell_centers_world(self, pose: GridPose) -> np.ndarray:
        return pose.to_world(self.cell_centers_local())

    def local_to_cell(self, local: np.ndarray) -> np.ndarray:
        """Grid-frame points (..., 2) to integer (row, col) (..., 2); cells off the grid are returned as well."""
        scaled = np.floor(np.asarray(local, dtype=float) / self.resolution + 0.5)
        out = np.empty(scaled.shape, dtype=np.int64)
        np.subtract(self.robot_row, scaled[..., 0], out=out[..., 0], casting="unsafe")
        np.subtract(self.cols // 2, scaled[..., 1], out=out[..., 1], casting="unsafe")
        return out

    def world_to_cell(self, points: np.ndarray, pose: GridPose) -> np.ndarray:
        return self.local_to_cell(pose.to_local(points))

    def cell_to_local(self, cells: np.ndarray) -> np.ndarray:
        cells = np.asarray(cells)
        return np.stack([(self.robot_row - cells[..., 0]) * self.resolution,
                         (self.cols // 2 - cells[..., 1]) * self.resolution], axis=-1).astype(float)

    def cell_to_world(self, cells: np.ndarray, pose: GridPose) -> np.ndarray:
        return pose.to_world(self.cell_to_local(cells))

    def inside(self, cells: np.ndarray) -> np.ndarray:
        cells = np.asarray(cells)
        return (cells[..., 0] >= 0) & (cells[..., 0] < self.rows) & (cells[..., 1] >= 0) & (cells[..., 1] < self.cols)

    def state_of(self, cells: np.ndarray) -> np.ndarray:
        """Row-major state index of (row, col) cells."""
        cells = np.asarray(cells)
        return cells[..., 0] * self.cols + cells[..., 1]


@dataclass(frozen=True)
class GridSegment:
    """The stretch of a path spent in one grid: placed at frame ``start``, left (or the path ended) at ``end``."""

    start: int
    end: int
    pose: GridPose


def grid_segments(grid: LocalGrid, robot_pos: np.ndarray, goal: np.ndarray, headings: np.ndarray | None = None,
                  frame: str = "goal", every: int = 0) -> list[GridSegment]:
    """Cut a robot path ``(T, 2)`` into grid segments, the paper's way.

    A grid is placed at the robot (facing the ``goal``, or its heading with ``frame="heading"``); the segment
    lasts until the first frame the robot is outside it (or the last frame), where the next grid is placed.
    ``every`` k > 0: a grid every k frames instead, each lasting until the robot leaves it or the next is placed
    (so each move is paired with the grid of the moment it was made).
    """
    if frame not in ("goal", "heading"):
        raise ConfigError(f"frame must be 'goal' or 'heading', got {frame!r}")
    if frame == "heading" and headings is None:
        raise ConfigError("frame='heading' needs the robot's headings")
    if not isinstance(every, int | np.integer) or isinstance(every, bool) or every < 0:
        raise ConfigError(f"every must be a whole number of frames >= 0, got {every!r}")
    robot_pos = np.asarray(robot_pos, dtype=float)
    goal = np.asarray(goal, dtype=float)
    n_frames = len(robot_pos)
    segments: list[GridSegment] = []
    t0 = 0
    while t0 < n_frames - 1:
        pos = robot_pos[t0]
        to_goal = goal - pos
        yaw = math.atan2(to_goal[1], to_goal[0]) if frame == "goal" else float(headings[t0])
        pose = GridPose(float(pos[0]), float(pos[1]), yaw)
        last = min(t0 + every, n_frames - 1) if every else n_frames - 1
        outside = np.flatnonzero(~grid.inside(grid.world_to_cell(robot_pos[t0:last + 1], pose)))
        t_exit = t0 + int(outside[0]) if len(outside) else last
        segments.append(GridSegment(t0, t_exit, pose))
        t0 = t0 + every if every else max(t_exit, t0 + 1)
    return segments
