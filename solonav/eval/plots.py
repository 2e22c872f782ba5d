"""Headless figures of episodes: a static trajectory plot (the paper's Figure 5 style) and animations.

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
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib import animation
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
from solonav.utils.io import atomic_path
from solonav.utils.validation import ConfigError, check_positive


def _time_label(t: float) -> str:
    return f"{t:.4g}"


def plot_episode(traj: Trajectory, scene: Scene, path: str | os.PathLike, *, robot_radius: float = 0.3,
                 title: str | None = None, time_marks: float = 4.0, dpi: float = 120) -> Path:
    """Plot an episode's trajectories (the paper's Figure 5 style) and write it atomically to ``path``.

    The robot's path is green and each person's has its own colour; discs show everyone every ``time_marks``
    seconds (and at the end), labelled with the time; the robot's start is a green square and its goal a
    yellow star, the people's goals crosses in their colours; static obstacles are grey. The file format comes
    from the suffix of ``path`` (PNG without one).
    """
    check_positive("time_marks", time_marks)
    n = traj.human_pos.shape[1]
    if n != scene.n_humans:
        raise ConfigError(f"trajectory has {n} humans but the scene {scene.n_humans}")
    fig = Figure(figsize=(7.5, 6.5), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colors = human_colors(n)
    draw_obstacles(ax, scene.obstacles)
    ax.plot(traj.robot_pos[:, 0], traj.robot_pos[:, 1], color=ROBOT_COLOR, linewidth=2.0, zorder=3, label="robot")
    for i in range(n):
        ax.plot(traj.human_pos[:, i, 0], traj.human_pos[:, i, 1], color=colors[i], linewidth=1.2, zorder=2,
                label=f"human {i + 1}")
    # Discs every time_marks seconds, and at the last recorded time.
    times = np.asarray(traj.times, float)
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    marks = []
    for t_mark in np.arange(0.0, times[-1] + 1e-9, time_marks):
        k = int(np.argmin(np.abs(times - t_mark)))
        if abs(times[k] - t_mark) <= dt / 2 + 1e-9 and k not in marks:
            marks.append(k)
    if len(times) - 1 not in marks:
        marks.append(len(times) - 1)
    for k in marks:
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
    xmin, xmax, ymin, ymax = episode_limits(traj, scene, robot_radius)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    target = Path(path)
    fmt = target.suffix.lstrip(".").lower() or "png"
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format=fmt, bbox_inches="tight")
    return target


def _ffmpeg_available() -> bool:
    return animation.writers.is_available("ffmpeg")


def animate_episode(traj: Trajectory, scene: Scene, path: str | os.PathLike, *, robot_radius: float = 0.3,
                    fps: float | None = None, dpi: float = 80, trail: int | None = None) -> Path:
    """Write an animation of an episode, one frame per recorded time, atomically to ``path``.

    ``.gif`` is written with Pillow; ``.mp4`` needs ffmpeg on the PATH (a RuntimeError says so otherwise).
    ``fps`` defaults to real time (1 / time step); ``trail`` keeps that many past positions (all by default).
    """
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ConfigError(f"animation path must end in .gif or .mp4, got {str(path)!r}")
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
    "draw_obstacles",
    "episode_limits",
    "figure_to_array",
    "human_colors",
    "new_figure",
    "plot_episode",
    "render_frame",
]
