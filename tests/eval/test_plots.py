"""Episode figures: PNG and GIF output, frame counts, atomic writes, the shared frame drawer."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import animation
from matplotlib.figure import Figure
from PIL import Image, ImageSequence

from solonav.baselines.orca import ORCARobot
from solonav.baselines.straight import StraightToGoal
from solonav.eval import plots
from solonav.eval.plots import (
    FrameState,
    animate_episode,
    draw_episode,
    episode_limits,
    figure_to_array,
    methods_figure,
    new_figure,
    plot_episode,
    plot_methods,
    render_frame,
)
from solonav.eval.runner import EpisodeSpec, run_episode
from solonav.sim.obstacles import CircleObstacle, ObstacleSet, PolygonObstacle
from solonav.sim.scenarios import make_scene
from solonav.sim.world import World
from solonav.utils.validation import ConfigError


@pytest.fixture(scope="module")
def episode():
    result = run_episode(World(), ORCARobot(), EpisodeSpec("circle_crossing", "test", 0), keep_trajectory=True)
    return result.trajectory, make_scene("circle_crossing", "test", 0)


def _only(folder):
    return sorted(p.name for p in folder.iterdir())


def test_plot_episode_writes_a_png(episode, tmp_path):
    traj, scene = episode
    out = plot_episode(traj, scene, tmp_path / "ep.png", title="ORCA, test case 0")
    assert out == tmp_path / "ep.png" and out.stat().st_size > 0
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] > 100 and im.size[1] > 100
        im.verify()
    assert _only(tmp_path) == ["ep.png"]  # no temporary file left beside it


def test_plot_with_obstacles_into_a_missing_folder(episode, tmp_path):
    traj, scene = episode
    scene = make_scene("circle_crossing", "test", 0)
    scene.obstacles = ObstacleSet((CircleObstacle((2.0, 2.0), 0.5),
                                   PolygonObstacle.rectangle((-2.0, 2.0), 1.0, 0.6)))
    target = tmp_path / "a" / "b" / "ep.svg"
    plot_episode(traj, scene, target, time_marks=2.0)
    assert target.read_text().lstrip().startswith("<?xml")


def test_animate_episode_gif_has_one_frame_per_time(episode, tmp_path):
    traj, scene = episode
    target = tmp_path / "new" / "ep.gif"
    animate_episode(traj, scene, target, dpi=40)
    with Image.open(target) as im:
        assert im.format == "GIF"
        frames = sum(1 for _ in ImageSequence.Iterator(im))
        assert im.info["duration"] == 250  # real time: 1 / 0.25 s
    assert frames == len(traj.times)
    assert _only(target.parent) == ["ep.gif"]


def test_failed_png_write_leaves_no_file(episode, tmp_path, monkeypatch):
    traj, scene = episode
    target = tmp_path / "ep.png"
    original = Figure.savefig

    def broken(self, fname, **kwargs):
        original(self, fname, **kwargs)  # a complete temporary file, then the failure
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        plot_episode(traj, scene, target)
    assert _only(tmp_path) == []


def test_failed_gif_write_keeps_the_previous_file(episode, tmp_path, monkeypatch):
    traj, scene = episode
    target = tmp_path / "ep.gif"
    target.write_bytes(b"old")
    calls = []

    def broken(self, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("writer died")

    monkeypatch.setattr(animation.PillowWriter, "grab_frame", broken)
    with pytest.raises(RuntimeError, match="writer died"):
        animate_episode(traj, scene, target, dpi=40)
    assert target.read_bytes() == b"old"
    assert _only(tmp_path) == ["ep.gif"]


def test_mp4_without_ffmpeg_is_a_clear_error(episode, tmp_path, monkeypatch):
    traj, scene = episode
    monkeypatch.setattr(plots, "_ffmpeg_available", lambda: False)
    with pytest.raises(RuntimeError, match="ffmpeg"):
        animate_episode(traj, scene, tmp_path / "ep.mp4")
    with pytest.raises(ConfigError, match=r"\.gif or \.mp4"):
        animate_episode(traj, scene, tmp_path / "ep.avi")
    assert _only(tmp_path) == []


def test_render_frame_draws_on_given_axes(episode):
    traj, scene = episode
    fig, ax = new_figure(200, 160, dpi=40)
    drawer = render_frame(FrameState.from_trajectory(traj, 0), ax, scene)
    first = figure_to_array(fig)
    assert first.shape == (160, 200, 3) and first.dtype == np.uint8
    drawer.update(FrameState.from_trajectory(traj, len(traj.times) - 1, trail=3))
    assert not np.array_equal(first, figure_to_array(fig))
    with pytest.raises(ConfigError, match="humans"):
        drawer.update(FrameState(0.0, np.zeros(2), np.zeros(2), 0.0, np.zeros((2, 2)), np.zeros((2, 2))))


@pytest.fixture(scope="module")
def methods(episode):
    traj, scene = episode
    straight = run_episode(World(), StraightToGoal(), EpisodeSpec("circle_crossing", "test", 0), keep_trajectory=True)
    return {"ORCA": traj, "Straight": straight.trajectory}, scene


def _png_size(path):
    with Image.open(path) as im:
        assert im.format == "PNG"
        im.verify()
        return im.size


def test_plot_methods_writes_one_panel_per_method(methods, tmp_path):
    trajs, scene = methods
    three = {**trajs, "ORCA again": trajs["ORCA"]}
    one = plot_methods({"ORCA": trajs["ORCA"]}, scene, tmp_path / "one.png", dpi=40)
    out = plot_methods(three, scene, tmp_path / "three.png", title="test case 0", dpi=40)
    assert out == tmp_path / "three.png"
    (w1, h1), (w3, h3) = _png_size(one), _png_size(out)
    assert w3 > 2 * w1 and abs(h3 - h1) < 0.3 * h1  # one row of three panels
    five = {f"m{k}": trajs["Straight"] for k in range(5)}
    w5, h5 = _png_size(plot_methods(five, scene, tmp_path / "five.png", dpi=40))
    assert h5 > 1.6 * h1 and w5 > w3  # four columns, two rows
    assert _only(tmp_path) == ["five.png", "one.png", "three.png"]


def _outcome_of(traj):
    return traj.events[-1].value


def test_methods_figure_shares_limits_and_titles_outcomes(methods):
    trajs, scene = methods
    fig = methods_figure({**trajs, "SARL": trajs["ORCA"]}, scene, outcomes={"SARL": "success"}, dpi=40)
    assert len(fig.axes) == 3
    limits = {(ax.get_xlim(), ax.get_ylim()) for ax in fig.axes}
    assert len(limits) == 1
    (xmin, xmax), (ymin, ymax) = limits.pop()
    for traj in trajs.values():  # the limits hold every method's episode
        exmin, exmax, eymin, eymax = episode_limits(traj, scene)
        assert xmin <= exmin and exmax <= xmax and ymin <= eymin and eymax <= ymax
    end = {name: float(traj.times[-1]) for name, traj in trajs.items()}
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == f"ORCA: {_outcome_of(trajs['ORCA'])}, {end['ORCA']:.1f} s"
    assert titles[1].startswith("Straight: ") and titles[1].endswith(f", {end['Straight']:.1f} s")
    assert titles[2] == f"SARL: success, {end['ORCA']:.1f} s"
    assert len(fig.legends) == 1  # one legend for all panels


def test_draw_episode_on_given_axes_uses_the_limits(episode):
    traj, scene = episode
    fig, ax = new_figure(200, 200, dpi=40)
    draw_episode(ax, traj, scene, limits=(-10.0, 10.0, -8.0, 8.0), title="x")
    assert ax.get_xlim() == (-10.0, 10.0) and ax.get_ylim() == (-8.0, 8.0) and ax.get_title() == "x"
    assert "robot" in ax.get_legend_handles_labels()[1] and ax.get_legend() is None


def test_plot_methods_rejects_bad_input(methods, tmp_path):
    trajs, scene = methods
    target = tmp_path / "m.png"
    with pytest.raises(ConfigError, match=r"trajectories.*\{\}"):
        plot_methods({}, scene, target)
    with pytest.raises(ConfigError, match=r"time_marks.*-1"):
        plot_methods(trajs, scene, target, time_marks=-1)
    with pytest.raises(ConfigError, match=r"time_marks.*0"):
        plot_methods(trajs, scene, target, time_marks=0)
    other = make_scene("circle_crossing", "test", 0, human_num=scene.n_humans + 1)
    with pytest.raises(ConfigError, match=rf"trajectories\['ORCA'\] has {scene.n_humans} humans"):
        plot_methods(trajs, other, target)
    with pytest.raises(ConfigError, match=r"outcomes.*'SARL'"):
        plot_methods(trajs, scene, target, outcomes={"SARL": "success"})
    assert _only(tmp_path) == []


def test_failed_methods_write_keeps_the_previous_file(methods, tmp_path, monkeypatch):
    trajs, scene = methods
    target = tmp_path / "m.png"
    target.write_bytes(b"old")
    original = Figure.savefig

    def broken(self, fname, **kwargs):
        original(self, fname, **kwargs)
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        plot_methods(trajs, scene, target, dpi=40)
    assert target.read_bytes() == b"old"
    assert _only(tmp_path) == ["m.png"]
