"""Every bad command-line input or config file gets one clear line on stderr and exit code 2, before any work."""

from __future__ import annotations

import json

import pytest

from solonav.cli.main import main


def _config(tmp_path, text: str) -> str:
    path = tmp_path / "world.yaml"
    path.write_text(text)
    return str(path)


def test_a_config_number_without_a_dot_is_accepted(tmp_path, capsys):
    path = _config(tmp_path, "time_step: 25e-2\ndiscomfort_dist: 5e-1\nhumans:\n  orca:\n    neighbor_dist: 1e1\n")
    assert main(["eval", "--config", path, "--policy", "straight", "--episodes", "1", "--workers", "1",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 1


@pytest.mark.parametrize(("text", "message"), [
    ("robot: 5\n", "robot must be a mapping of RobotConfig fields, got 5"),
    ("humans:\n  orca:\n    max_neighbors: 0\n", "orca.max_neighbors must be a positive integer, got 0"),
    ("time_step: fast\n", "time_step must be a number, got 'fast'"),
])
def test_a_bad_config_value_is_one_line_naming_it(tmp_path, capsys, text, message):
    path = _config(tmp_path, text)
    assert main(["eval", "--config", path, "--policy", "straight", "--episodes", "1", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err == f"solonav eval: error: --config {path}: {message}\n"


@pytest.fixture
def no_episodes(monkeypatch):
    """Any episode run fails the test: a refusal must come before the work."""
    import solonav.eval.runner as runner

    def ran(*args, **kwargs):
        raise AssertionError("an episode ran before the input was refused")

    for name in ("iter_episodes", "run_episodes", "run_episode"):
        monkeypatch.setattr(runner, name, ran)


def _refused(argv: list[str], capsys, *messages: str, command: str = "eval") -> None:
    """``argv`` exits with code 2, printing nothing but one error line on stderr holding every one of ``messages``."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(f"solonav {command}: error: ") and captured.err.count("\n") == 1, captured.err
    for message in messages:
        assert message in captured.err, captured.err
    assert captured.out == ""


@pytest.mark.parametrize(("argv", "messages"), [
    (["--policy", "solo", "--split", "test", "--episodes", "501"],
     "case index must be in [0, 500) for split 'test', but --start 0 with --episodes 501 reaches case 500"),
    (["--start", "499", "--episodes", "3"], "--start 499 with --episodes 3 reaches case 501"),
    (["--split", "val", "--episodes", "101"], "case index must be in [0, 100) for split 'val'"),
    (["--start", "-1", "--episodes", "1"], "--start must be >= 0, got -1"),
    (["--split", "train", "--episodes", "100000000"],
     ("--episodes must be at most 100000 (each result is kept", "got 100000000")),
    (["--episodes", "1", "--workers", "0"], "--workers must be >= 1, got 0"),
    (["--episodes", "1", "--workers", "-3"], "--workers must be >= 1, got -3"),
    (["--episodes", "1", "--humans", "1000"], "could not place human"),
])
def test_eval_refuses_bad_ranges_before_any_episode(capsys, no_episodes, argv, messages):
    _refused(["eval", *argv], capsys, *([messages] if isinstance(messages, str) else messages))


def test_demo_refuses_more_episodes_than_the_test_split_before_any_work(tmp_path, capsys, no_episodes):
    _refused(["demo", "--episodes", "501", "--out-dir", str(tmp_path)], capsys, "case index must be in [0, 500)",
             command="demo")


@pytest.mark.parametrize(("flag", "target", "message"), [
    ("--out", "{file}/x.png", "is not a folder"),
    ("--out", "/proc/solonav-x.png", "cannot create a file in '/proc'"),
    ("--out", "{tmp}", "is a folder, not a file"),
    ("--gif", "{file}/x.gif", "is not a folder"),
])
def test_render_refuses_an_output_path_it_cannot_write_before_the_episode(tmp_path, capsys, no_episodes, flag,
                                                                          target, message):
    file = tmp_path / "ok.png"
    file.write_bytes(b"")
    target = target.format(file=file, tmp=tmp_path)
    argv = ["render", "--policy", "straight", "--out", str(tmp_path / "episode.png"), flag, target]
    _refused(argv, capsys, f"{flag}: ", message, command="render")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.png"]  # nothing written, no probe left behind


@pytest.mark.parametrize("buffered", [False, True])
def test_a_closed_output_pipe_is_one_line_and_exit_code_2(capsys, monkeypatch, buffered):
    import sys

    class ClosedPipe:
        """A pipe whose reader has gone: writing fails, or (buffered) only flushing does."""

        def write(self, text):
            if not buffered:
                raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            if buffered:
                raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["eval", "--policy", "straight", "--episodes", "1", "--workers", "1", "--json"]) == 2
    err = capsys.readouterr().err
    assert err == ("solonav eval: error: standard output was closed before the command finished (broken pipe)\n")


def test_a_closed_output_pipe_leaves_no_traceback_at_exit():
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "solonav.cli.main", "eval", "--policy", "straight", "--episodes",
                             "1", "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the command prints (``| head -0``)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 2
    assert err == "solonav eval: error: standard output was closed before the command finished (broken pipe)\n"
