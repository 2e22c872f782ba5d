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
