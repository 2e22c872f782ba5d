"""Keyboard teleoperation: keys become commands; a headless window drives an episode that is recorded and reloads."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.backend_bases import KeyEvent

from solonav.cli.main import main as solonav_main
from solonav.demos.teleop import (
    KeyboardConfig,
    KeyboardPolicy,
    TeleopSession,
    TeleopWindow,
    parse_key_script,
    run_key_script,
)
from solonav.sim.recording import DemoDataset
from solonav.sim.robot import ActionVW, ActionXY, RobotConfig
from solonav.sim.scenarios import make_scene
from solonav.sim.world import EpisodeInfo, WorldConfig
from solonav.utils.validation import ConfigError


def _empty_scene():
    return make_scene("circle_crossing", "val", 0, human_num=0)


def _policy(mode: str = "increment", robot: RobotConfig | None = None) -> KeyboardPolicy:
    policy = KeyboardPolicy(KeyboardConfig(mode=mode))
    policy.reset(EpisodeInfo(0.25, robot or RobotConfig()))
    return policy


def test_increment_mode_adds_speed_per_press_capped_at_v_pref():
    policy = _policy()
    assert policy.command() == ActionXY(0.0, 0.0)
    for expected in (0.25, 0.5, 0.75, 1.0, 1.0):
        policy.press("up")
        assert policy.command() == pytest.approx(ActionXY(0.0, expected))
    policy.press("right")
    vx, vy = policy.command()
    assert math.hypot(vx, vy) == pytest.approx(1.0) and vx > 0
    policy.press(" ")
    assert policy.command() == ActionXY(0.0, 0.0)
    assert policy.press("x") is False  # unknown keys do nothing
    policy.press("escape")
    assert policy.quit_requested


def test_hold_mode_drives_while_held():
    policy = _policy("hold")
    policy.press("up")
    policy.press("right")
    assert policy.command() == pytest.approx(ActionXY(math.sqrt(0.5), math.sqrt(0.5)))
    policy.release("up")
    assert policy.command() == pytest.approx(ActionXY(1.0, 0.0))
    policy.release("right")
    assert policy.command() == ActionXY(0.0, 0.0)


def test_unicycle_keys_set_speed_and_turn_rate_within_limits():
    policy = _policy(robot=RobotConfig.fetch())
    policy.press("up")
    policy.press("left")
    assert policy.command() == pytest.approx(ActionVW(0.25, 0.5))
    for _ in range(10):
        policy.press("right")
    assert policy.command() == pytest.approx(ActionVW(0.25, -1.5))
    for _ in range(3):
        policy.press("down")
    assert policy.command().v == 0.0  # no reverse on the Fetch-like base
    hold = _policy("hold", RobotConfig.fetch())
    hold.press("up")
    hold.press("right")
    assert hold.command() == pytest.approx(ActionVW(1.0, -1.5))


def _press(fig, key: str) -> None:
    fig.canvas.callbacks.process("key_press_event", KeyEvent("key_press_event", fig.canvas, key))


def test_headless_window_drives_to_the_goal_and_records_the_commands(tmp_path):
    session = TeleopSession(_empty_scene(), WorldConfig(robot=RobotConfig(visible=True)), scenario="circle_crossing",
                            split="val", index=0)
    window = TeleopWindow(session)  # an Agg figure: no display needed
    assert window.interval_ms == 250
    expected = []
    for k in range(60):
        if k < 4:
            _press(window.figure, "up")
        if session.finished:
            break
        expected.append((0.0, min(0.25 * (k + 1), 1.0)))
        window.tick()
    assert session.outcome == "success"
    record = session.record()
    np.testing.assert_allclose(record.commands, np.array(expected))
    assert record.meta["outcome"] == "success"
    assert record.meta["demonstrator"]["name"] == "keyboard"
    assert [e[:2] for e in record.meta["demonstrator"]["keys"]] == [[k, "press"] for k in range(4)]
    assert np.linalg.norm(record.robot_pos[-1] - record.robot_goal) < 0.3
    assert record.scan_ranges.shape == (record.n_steps + 1, 360)

    dataset = DemoDataset.open(tmp_path / "ds", create=True)
    dataset.add(record, "train")
    loaded = DemoDataset.open(tmp_path / "ds").episodes()
    assert len(loaded) == 1
    np.testing.assert_array_equal(loaded[0].commands, record.commands)
    np.testing.assert_array_equal(loaded[0].robot_pos, record.robot_pos)
    assert loaded[0].meta["demonstrator"] == record.meta["demonstrator"]


def test_quitting_abandons_the_episode():
    session = TeleopSession(_empty_scene())
    window = TeleopWindow(session)
    closed = []
    window.on_quit = lambda: closed.append(True)
    _press(window.figure, "up")
    window.tick()
    _press(window.figure, "q")
    assert session.aborted and closed == [True]
    window.tick()  # nothing more happens
    assert len(session.commands) == 1
    with pytest.raises(ConfigError, match="aborted"):
        session.record()


def test_key_scripts():
    assert parse_key_script("up*3, ., !up,space,wait*2") == ["up"] * 3 + [".", "!up", "space", ".", "."]
    for bad in ("jump", "up*0", "up*x"):
        with pytest.raises(ConfigError, match="--headless-keys"):
            parse_key_script(bad)
    session = TeleopSession(_empty_scene())
    assert run_key_script(session, "up*4") == "success"
    np.testing.assert_allclose([c[1] for c in session.commands[:5]], [0.25, 0.5, 0.75, 1.0, 1.0])
    hold = TeleopSession(_empty_scene(), policy=KeyboardPolicy(KeyboardConfig(mode="hold")))
    assert run_key_script(hold, "up,.*5,!up", max_steps=20) == "running"
    assert [c[1] for c in hold.commands[:8]] == [1.0] * 6 + [0.0, 0.0]


def _cli(argv: list[str]) -> int:
    return solonav_main(argv)


def test_cli_teleop_refuses_without_display_and_runs_scripted(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    out = str(tmp_path / "ds")
    assert _cli(["demos", "teleop", "--humans", "0", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "--headless-keys" in err
    assert _cli(["demos", "teleop", "--humans", "0", "--split", "val", "--out", out, "--headless-keys", "up*4"]) == 0
    assert "success" in capsys.readouterr().out
    (record,) = DemoDataset.open(out).episodes()
    assert record.episode_id.startswith("keyboard-circle_crossing-val-00000-") and len(record.episode_id) == 43
    assert record.meta["robot_visible"] is True and record.meta["input"] == "script"
    # Another take of the same case (another operator's, say) is kept beside the first, not written over it;
    # the same take again is the same file under the same id.
    for keys in ("up*3,left,right", "up*4"):
        assert _cli(["demos", "teleop", "--humans", "0", "--split", "val", "--out", out, "--headless-keys", keys]) == 0
    takes = {r.episode_id: r for r in DemoDataset.open(out).episodes()}
    assert len(takes) == 2 and record.episode_id in takes
    assert all(i.startswith("keyboard-circle_crossing-val-00000-") for i in takes)
    capsys.readouterr()
    assert _cli(["demos", "teleop", "--humans", "0", "--out", out, "--headless-keys", "up,q"]) == 1
    assert "nothing written" in capsys.readouterr().out
    assert _cli(["demos", "teleop", "--out", out, "--headless-keys", "fly"]) == 2
