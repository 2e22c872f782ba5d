"""Drawing an instant of the crowd world with matplotlib (headless): agents as discs with headings and trails,
obstacles, goals. Shared by the Gymnasium environment's ``rgb_array`` rendering and the episode pictures and
animations of :mod:`solonav.eval.plots`, so the drawing code exists once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.scenarios import Scene
from solonav.sim.world import Trajectory
from solonav.utils.validation import ConfigError, check_positive

ROBOT_COLOR = "tab:green"
GOAL_COLOR = "gold"
OBSTACLE_COLOR = "0.55"
# tab10 without its green (the robot's) and with grey last; cycled for larger crowds.
_HUMAN_PALETTE = ("tab:blue", "tab:orange", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive",
                  "tab:cyan", "navy", "darkorange", "crimson", "teal", "indigo", "sienna", "gray")


def human_colors(n: int) -> list[str]:
    """``n`` distinct-as-possible colours for people (none of them the robot's green)."""
    return [_HUMAN_PALETTE[i % len(_HUMAN_PALETTE)] for i in range(n)]


def new_figure(width_px: int = 480, height_px: int = 480, dpi: float = 80) -> tuple[Figure, Axes]:
    """A figure of the given pixel size with an Agg canvas attached and one axes; no pyplot involved."""
    check_positive("width_px", width_px)
    check_positive("height_px", height_px)
    check_positive("dpi", dpi)
    fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.11, 0.09, 0.86, 0.86))
    return fig, ax


def figure_to_array(fig: Figure) -> np.ndarray:
    """Draw ``fig`` on its Agg canvas and return the image as an ``(H, W, 3)`` uint8 array."""
    canvas = fig.canvas
    if not isinstance(canvas, FigureCanvasAgg):
        canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.array(canvas.buffer_rgba(), dtype=np.uint8)[..., :3].copy()


def draw_obstacles(ax: Axes, obstacles: ObstacleSet, *, label: str | None = "obstacle") -> None:
    """Static obstacles: discs and polygons in grey (one legend entry for all of them)."""
    for obstacle in obstacles.obstacles:
        if isinstance(obstacle, CircleObstacle):
            patch = Circle(obstacle.center, obstacle.radius)
        elif isinstance(obstacle, PolygonObstacle):
            patch = Polygon(np.asarray(obstacle.vertices), closed=True)
        else:  # pragma: no cover - ObstacleSet only holds the two kinds
            continue
        patch.set(facecolor=OBSTACLE_COLOR, edgecolor="0.25", linewidth=0.8, alpha=0.85, zorder=1, label=label)
        ax.add_patch(patch)
        label = None


def episode_limits(traj: Trajectory | None, scene: Scene, robot_radius: float = 0.3,
                   margin: float = 0.5) -> tuple[float, float, float, float]:
    """Axis limits (xmin, xmax, ymin, ymax) holding every position, goal and obstacle of an episode."""
    points = [scene.robot_start[None], scene.robot_goal[None], scene.human_starts, scene.human_goals]
    if traj is not None:
        points += [traj.robot_pos, traj.human_pos.reshape(-1, 2), traj.human_goal.reshape(-1, 2)]
    for obstacle in scene.obstacles.obstacles:
        if isinstance(obstacle, CircleObstacle):
            c, r = np.asarray(obstacle.center, float), obstacle.radius
            points.append(np.array([c - r, c + r]))
        else:
            points.append(np.asarray(obstacle.vertices, float))
    pts = np.concatenate([np.asarray(p, float).reshape(-1, 2) for p in points])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    pad = margin + max(robot_radius, float(scene.human_radii.max()) if scene.n_humans else 0.0)
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


@dataclass
class FrameState:
    """Everyone's state at one instant, as :class:`FrameDrawer` draws it."""

    time: float
    robot_pos: np.ndarray  # (2,)
    robot_vel: np.ndarray  # (2,)
    robot_heading: float
    human_pos: np.ndarray  # (N, 2)
    human_vel: np.ndarray  # (N, 2)
    robot_trail: np.ndarray | None = None  # (K, 2) past robot positions, oldest first, the current one last
    human_trails: np.ndarray | None = None  # (K, N, 2)

    @staticmethod
    def from_trajectory(traj: Trajectory, t: int, trail: int | None = None) -> FrameState:
        """Row ``t`` of a trajectory, with the last ``trail`` positions (all past ones if None) as trails."""
        start = 0 if trail is None else max(0, t + 1 - trail)
        return FrameState(float(traj.times[t]), traj.robot_pos[t], traj.robot_vel[t], float(traj.robot_heading[t]),
                          traj.human_pos[t], traj.human_vel[t], traj.robot_pos[start:t + 1],
                          traj.human_pos[start:t + 1])


class FrameDrawer:
    """Draws instants of one episode on ``ax``: the scene once at construction, the agents on each :meth:`update`.

    The agents' artists are created once and moved on each update, so drawing many frames (an animation, a
    rendered environment) costs one canvas draw each.
    """

    def __init__(self, ax: Axes, scene: Scene, *, robot_radius: float = 0.3,
                 limits: tuple[float, float, float, float] | None = None, show_time: bool = True,
                 legend: bool = True) -> None:
        self.ax = ax
        self.scene = scene
        self.robot_radius = float(robot_radius)
        n = scene.n_humans
        self.colors = human_colors(n)
        xmin, xmax, ymin, ymax = limits if limits is not None else episode_limits(None, scene, robot_radius)
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        draw_obstacles(ax, scene.obstacles)
        ax.plot(*scene.robot_goal, marker="*", markersize=16, color=GOAL_COLOR, markeredgecolor="k",
                linestyle="none", zorder=2, label="goal")
        self.robot_trail = Line2D([], [], color=ROBOT_COLOR, linewidth=1.5, alpha=0.7, zorder=3)
        ax.add_line(self.robot_trail)
        self.human_trails = []
        for color in self.colors:
            line = Line2D([], [], color=color, linewidth=1.0, alpha=0.6, zorder=3)
            ax.add_line(line)
            self.human_trails.append(line)
        self.robot_disc = Circle((np.nan, np.nan), self.robot_radius, facecolor=ROBOT_COLOR, edgecolor="k",
                                 alpha=0.85, zorder=5, label="robot")
        ax.add_patch(self.robot_disc)
        self.heading_line = Line2D([], [], color="k", linewidth=1.5, zorder=6)
        ax.add_line(self.heading_line)
        self.human_discs = []
        for i, color in enumerate(self.colors):
            disc = Circle((np.nan, np.nan), float(scene.human_radii[i]), facecolor=color, edgecolor="k",
                          alpha=0.75, zorder=4, label="humans" if i == 0 else None)
            ax.add_patch(disc)
            self.human_discs.append(disc)
        quiver = {"angles": "xy", "scale_units": "xy", "scale": 1.0, "width": 0.004, "minlength": 0.0,
                  "zorder": 7}
        self.robot_arrow = ax.quiver([0.0], [0.0], [0.0], [0.0], color="k", **quiver)
        self.human_arrows = (ax.quiver(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), color=self.colors,
                                       **quiver) if n else None)
        self.clock = (ax.text(0.02, 0.97, "", transform=ax.transAxes, ha="left", va="top", fontsize=10,
                              bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"}, zorder=8)
                      if show_time else None)
        if legend:
            ax.legend(loc="upper right", fontsize=8, framealpha=0.8)

    def update(self, state: FrameState) -> None:
        """Move every agent to ``state``."""
        rx, ry = (float(v) for v in state.robot_pos)
        self.robot_disc.center = (rx, ry)
        hx, hy = math.cos(state.robot_heading), math.sin(state.robot_heading)
        self.heading_line.set_data([rx, rx + hx * self.robot_radius], [ry, ry + hy * self.robot_radius])
        self.robot_arrow.set_offsets([[rx, ry]])
        self.robot_arrow.set_UVC([float(state.robot_vel[0])], [float(state.robot_vel[1])])
        human_pos = np.asarray(state.human_pos, float).reshape(-1, 2)
        if len(human_pos) != len(self.human_discs):
            raise ConfigError(f"frame has {len(human_pos)} humans, the scene {len(self.human_discs)}")
        for disc, p in zip(self.human_discs, human_pos, strict=True):
            disc.center = (float(p[0]), float(p[1]))
        if self.human_arrows is not None:
            vel = np.asarray(state.human_vel, float).reshape(-1, 2)
            self.human_arrows.set_offsets(human_pos)
            self.human_arrows.set_UVC(vel[:, 0], vel[:, 1])
        if state.robot_trail is not None:
            trail = np.asarray(state.robot_trail, float).reshape(-1, 2)
            self.robot_trail.set_data(trail[:, 0], trail[:, 1])
        if state.human_trails is not None and self.human_trails:
            trails = np.asarray(state.human_trails, float).reshape(-1, len(self.human_discs), 2)
            for i, line in enumerate(self.human_trails):
                line.set_data(trails[:, i, 0], trails[:, i, 1])
        if self.clock is not None:
            self.clock.set_text(f"t = {state.time:.2f} s")


def render_frame(state: FrameState, ax: Axes, scene: Scene, *, robot_radius: float = 0.3,
                 limits: tuple[float, float, float, float] | None = None) -> FrameDrawer:
    """Draw one instant on ``ax`` (a fresh :class:`FrameDrawer`); returns the drawer for further updates."""
    drawer = FrameDrawer(ax, scene, robot_radius=robot_radius, limits=limits)
    drawer.update(state)
    return drawer
