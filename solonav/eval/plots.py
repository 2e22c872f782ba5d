"""Headless figures of episodes: static trajectory plots (the paper's Figure 5) and animations.

:func:`draw_episode` draws one episode's trajectories onto given axes; :func:`plot_episode` (one episode) and
:func:`plot_methods` (several methods on the same episode, one panel each) both use it.

Everything draws on matplotlib :class:`~matplotlib.figure.Figure` objects with an explicit Agg canvas, never
through ``pyplot``, so nothing depends on (or changes) the global backend and no window ever opens. Files are
written atomically (:func:`solonav.utils.io.atomic_path`): a failed write leaves no partial file and keeps any
previous file at the target.

:class:`FrameDrawer` draws one instant of an episode (obstacles, goal, agents as discs with heading and
velocity arrows, trails, the clock); both :func:`animate_episode` and the Gymnasium environment's
``rgb_array`` rendering (:mod:`solonav.sim.gym_env`) use it, so the drawing code exists once.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib import animation
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from solonav.sim.render import (  # noqa: F401 - re-exported: plots.py is where users look for them
    GOAL_COLOR,
    OBSTACLE_COLOR,
    ROBOT_COLOR,
    FrameDrawer,
    FrameState,
    draw_obstacles,
    episode_limits,
    figure_to_array,
    human_colors,
    new_figure,
    render_frame,
)
from solonav.sim.scenarios import Scene
from solonav.sim.world import Trajectory
from solonav.utils.io import atomic_path, save_figure
from solonav.utils.validation import ConfigError, check_positive

Limits = tuple[float, float, float, float]

MAX_COLUMNS = 4  # panels per row in plot_methods


def _time_label(t: float) -> str:
    return f"{t:.4g}"


def _check_trajectory(traj: Trajectory, scene: Scene, field: str = "trajectory") -> int:
    """The trajectory's number of humans, or a ConfigError unless it is the scene's."""
    n = traj.human_pos.shape[1]
    if n != scene.n_humans:
        raise ConfigError(f"{field} has {n} humans but the scene {scene.n_humans}")
    return n


def _mark_indices(times: np.ndarray, time_marks: float) -> list[int]:
    """Rows nearest each multiple of ``time_marks`` seconds (within half a step), and the last row."""
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    marks: list[int] = []
    for t_mark in np.arange(0.0, times[-1] + 1e-9, time_marks):
        k = int(np.argmin(np.abs(times - t_mark)))
        if abs(times[k] - t_mark) <= dt / 2 + 1e-9 and k not in marks:
            marks.append(k)
    if len(times) - 1 not in marks:
        marks.append(len(times) - 1)
    return marks


def draw_episode(ax: Axes, traj: Trajectory, scene: Scene, *, robot_radius: float = 0.3, time_marks: float = 4.0,
                 limits: Limits | None = None, title: str | None = None, xlabel: bool = True,
                 ylabel: bool = True) -> None:
    """Draw an episode's trajectories (the paper's Figure 5 style) onto ``ax``.

    The robot's path is green and each person's has its own colour; discs show everyone every ``time_marks``
    seconds (and at the end), labelled with the time; the robot's start is a green square and its goal a
    yellow star, the people's goals crosses in their colours; static obstacles are grey. ``limits``
    (xmin, xmax, ymin, ymax) default to :func:`episode_limits` of this episode. Every element is labelled, so
    ``ax.get_legend_handles_labels()`` gives the legend; none is drawn here.
    """
    check_positive("time_marks", time_marks)
    n = _check_trajectory(traj, scene)
    colors = human_colors(n)
    draw_obstacles(ax, scene.obstacles)
    ax.plot(traj.robot_pos[:, 0], traj.robot_pos[:, 1], color=ROBOT_COLOR, linewidth=2.0, zorder=3, label="robot")
    for i in range(n):
        ax.plot(traj.human_pos[:, i, 0], traj.human_pos[:, i, 1], color=colors[i], linewidth=1.2, zorder=2,
                label=f"human {i + 1}")
    times = np.asarray(traj.times, float)
    for k in _mark_indices(times, time_marks):
        label = _time_label(times[k])
        for i in range(n):
            p = traj.human_pos[k, i]
            ax.add_patch(Circle(p, float(scene.human_radii[i]), facecolor=colors[i], edgecolor=colors[i],
                                alpha=0.35, zorder=4))
            ax.text(p[0], p[1], label, ha="center", va="center", fontsize=7, zorder=6)
        p = traj.robot_pos[k]
        ax.add_patch(Circle(p, robot_radius, facecolor=ROBOT_COLOR, edgecolor="darkgreen", alpha=0.45, zorder=5))
        ax.text(p[0], p[1], label, ha="center", va="center", fontsize=7, fontweight="bold", zorder=6)
    ax.plot(*traj.robot_pos[0], marker="s", markersize=8, color=ROBOT_COLOR, markeredgecolor="k",
            linestyle="none", zorder=7, label="start")
    ax.plot(*scene.robot_goal, marker="*", markersize=18, color=GOAL_COLOR, markeredgecolor="k",
            linestyle="none", zorder=7, label="goal")
    for i in range(n):
        goals = np.unique(np.round(traj.human_goal[:, i], 6), axis=0)
        ax.plot(goals[:, 0], goals[:, 1], marker="x", markersize=7, color=colors[i], linestyle="none", zorder=7)
    xmin, xmax, ymin, ymax = limits if limits is not None else episode_limits(traj, scene, robot_radius)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal", adjustable="box")
    if xlabel:
        ax.set_xlabel("x (m)")
    if ylabel:
        ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)


def _save(fig: Figure, path: str | os.PathLike) -> Path:
    """Write ``fig`` atomically to ``path``, in the format of its suffix (PNG without one)."""
    return save_figure(fig, path, bbox_inches="tight")


def animation_suffix(path: str | os.PathLike, name: str = "animation path") -> str:
    """``.gif`` or ``.mp4``, the formats :func:`animate_episode` writes; anything else raises ConfigError."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ConfigError(f"{name} must end in .gif or .mp4, got {str(path)!r}")
    return suffix


def plot_episode(traj: Trajectory, scene: Scene, path: str | os.PathLike, *, robot_radius: float = 0.3,
                 title: str | None = None, time_marks: float = 4.0, dpi: float = 120) -> Path:
    """Plot an episode's trajectories (:func:`draw_episode`) with a legend and write it atomically to ``path``.

    The file format comes from the suffix of ``path`` (PNG without one).
    """
    fig = Figure(figsize=(7.5, 6.5), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_episode(ax, traj, scene, robot_radius=robot_radius, time_marks=time_marks, title=title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    return _save(fig, path)


def _outcome(traj: Trajectory) -> str:
    final = traj.events[-1] if traj.events else None
    return final.value if final is not None and final.terminal else "unfinished"


def methods_figure(trajectories: Mapping[str, Trajectory], scene: Scene, *,
                   outcomes: Mapping[str, str] | None = None, robot_radius: float = 0.3, time_marks: float = 4.0,
                   title: str | None = None, dpi: float = 120) -> Figure:
    """The figure of :func:`plot_methods`, not written anywhere (its axes are ``fig.axes``, one per method)."""
    if len(trajectories) == 0:
        raise ConfigError(f"trajectories must hold at least one method, got {dict(trajectories)!r}")
    check_positive("time_marks", time_marks)
    for name, traj in trajectories.items():
        _check_trajectory(traj, scene, f"trajectories[{name!r}]")
    outcomes = dict(outcomes or {})
    unknown = sorted(set(outcomes) - set(trajectories))
    if unknown:
        raise ConfigError(f"outcomes names methods without a trajectory: {unknown!r}")
    boxes = np.array([episode_limits(traj, scene, robot_radius) for traj in trajectories.values()])
    limits = (float(boxes[:, 0].min()), float(boxes[:, 1].max()), float(boxes[:, 2].min()), float(boxes[:, 3].max()))
    ncols = min(MAX_COLUMNS, len(trajectories))
    nrows = -(-len(trajectories) // ncols)
    fig = Figure(figsize=(4.2 * ncols, 4.2 * nrows + (0.4 if title else 0.0)), dpi=dpi)
    FigureCanvasAgg(fig)
    for k, (name, traj) in enumerate(trajectories.items()):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        outcome = outcomes.get(name) or _outcome(traj)
        draw_episode(ax, traj, scene, robot_radius=robot_radius, time_marks=time_marks, limits=limits,
                     title=f"{name}: {outcome}, {float(traj.times[-1]):.1f} s",
                     xlabel=k + ncols >= len(trajectories), ylabel=k % ncols == 0)
    if title:
        fig.suptitle(title)
    fig.tight_layout()  # before the legend, which sits outside the panels (bbox_inches="tight" keeps it)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.0, fig.axes[0].get_position().y1),
               fontsize=8, borderaxespad=0.0)
    return fig


def plot_methods(trajectories: Mapping[str, Trajectory], scene: Scene, path: str | os.PathLike, *,
                 outcomes: Mapping[str, str] | None = None, robot_radius: float = 0.3, time_marks: float = 4.0,
                 title: str | None = None, dpi: float = 120) -> Path:
    """Plot several methods' trajectories on the same episode (the paper's Figure 5) atomically to ``path``.

    One panel per method, in the mapping's order, at most four to a row, all with the same axis limits (holding
    every trajectory); each panel is drawn by :func:`draw_episode` and titled with the method's name, outcome
    and time, e.g. "SARL: success, 10.5 s". ``outcomes`` overrides a method's outcome (by default the
    trajectory's final event). One legend serves all panels. The format comes from the suffix of ``path``.
    """
    fig = methods_figure(trajectories, scene, outcomes=outcomes, robot_radius=robot_radius,
                         time_marks=time_marks, title=title, dpi=dpi)
    return _save(fig, path)


def _ffmpeg_available() -> bool:
    return animation.writers.is_available("ffmpeg")


def animate_episode(traj: Trajectory, scene: Scene, path: str | os.PathLike, *, robot_radius: float = 0.3,
                    fps: float | None = None, dpi: float = 80, trail: int | None = None) -> Path:
    """Write an animation of an episode, one frame per recorded time, atomically to ``path``.

    ``.gif`` is written with Pillow; ``.mp4`` needs ffmpeg on the PATH (a RuntimeError says so otherwise).
    ``fps`` defaults to real time (1 / time step); ``trail`` keeps that many past positions (all by default).
    """
    target = Path(path)
    suffix = animation_suffix(path)
    times = np.asarray(traj.times, float)
    if fps is None:
        fps = 1.0 / float(times[1] - times[0]) if len(times) > 1 else 1.0
    check_positive("fps", fps)
    if suffix == ".mp4":
        if not _ffmpeg_available():
            raise RuntimeError(f"cannot write {target}: .mp4 needs ffmpeg on the PATH, which was not found; "
                               "install ffmpeg or write a .gif")
        writer: animation.AbstractMovieWriter = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    fig = Figure(figsize=(6.0, 6.0), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.11, 0.09, 0.86, 0.86))
    drawer = FrameDrawer(ax, scene, robot_radius=robot_radius, limits=episode_limits(traj, scene, robot_radius))
    with atomic_path(target) as tmp, mpl.rc_context({"savefig.bbox": None}):
        writer.setup(fig, str(tmp), dpi)
        try:
            for t in range(len(times)):
                drawer.update(FrameState.from_trajectory(traj, t, trail))
                writer.grab_frame()
        except BaseException:
            if isinstance(writer, animation.FFMpegWriter):  # stop the encoder; the temp file is then removed
                with contextlib.suppress(Exception):
                    writer.finish()
            raise
        writer.finish()
    return target


__all__ = [
    "FrameDrawer",
    "FrameState",
    "animate_episode",
    "draw_episode",
    "draw_obstacles",
    "episode_limits",
    "figure_to_array",
    "human_colors",
    "methods_figure",
    "new_figure",
    "plot_episode",
    "plot_methods",
    "render_frame",
]
