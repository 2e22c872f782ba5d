"""The command line: JSON keys, errors that name the field, and the README/CI contract."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from solonav.cli.main import _add_episode_args, _world_config, main
from solonav.utils.validation import ConfigError

ROOT = Path(__file__).resolve().parents[1]
KEYS = {"success_rate", "collision_rate", "timeout_rate", "nav_time", "path_length", "discomfort_freq",
        "min_separation", "invasion_rate", "invasion_rate_authors", "safety_override_rate",
        "safety_audit_rate"}


def test_eval_json_has_the_documented_keys(capsys):
    assert main(["eval", "--policy", "orca", "--episodes", "4", "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= set(out)
    assert out["episodes"] == 4 and out["visible"] is False
    assert out["safety_override_rate"] is None  # ORCA has no safety check to report
    assert out["safety_audit_rate"] is None  # nor was it audited


def test_eval_audits_any_policy_against_the_safety_check(capsys):
    assert main(["eval", "--policy", "straight", "--episodes", "3", "--workers", "1", "--json",
                 "--audit-safety"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0 < out["safety_audit_rate"] < 1 and out["safety_override_rate"] is None


def test_eval_without_episodes_runs_the_rest_of_the_split_at_most_500(capsys):
    # A recorded scene has 100 test cases: the default is the rest of them, not CrowdNav's 500 (refused before).
    assert main(["eval", "--policy", "straight", "--scenario", "zara1", "--start", "97", "--workers", "1",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 3
    assert main(["eval", "--policy", "straight", "--start", "498", "--workers", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2  # CrowdNav's 500 test cases
    assert main(["eval", "--policy", "straight", "--scenario", "zara1", "--start", "100"]) == 2  # past the end
    assert "--start 100" in capsys.readouterr().err


def test_eval_is_reproducible_and_matches_library(capsys):
    main(["eval", "--episodes", "6", "--visible", "--safety-space", "0.15", "--workers", "1", "--json"])
    first = json.loads(capsys.readouterr().out)
    main(["eval", "--episodes", "6", "--visible", "--safety-space", "0.15", "--workers", "2", "--json"])
    second = json.loads(capsys.readouterr().out)
    for key in KEYS:
        assert first[key] == second[key]


def test_straight_policy_on_square_crossing_with_more_humans(capsys):
    assert main(["eval", "--policy", "straight", "--scenario", "square_crossing", "--humans", "10",
                 "--episodes", "3", "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 3


def test_unicycle_orca(capsys):
    assert main(["eval", "--kinematics", "unicycle", "--episodes", "3", "--workers", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 3


@pytest.mark.parametrize(("argv", "message"), [
    (["eval", "--episodes", "0"], "--episodes"),
    (["eval", "--policy", "straight", "--safety-space", "0.1"], "--safety-space"),
    (["eval", "--start", "499", "--episodes", "2"], "case index"),
    (["eval", "--humans", "-3", "--episodes", "1"], "human_num"),
    (["eval", "--config", "/nonexistent.yaml"], "--config"),
])
def test_bad_input_is_a_clear_error(capsys, argv, message):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "message"), [
    (["render", "--out", "{tmp}/episode.txt"], "--out: cannot write a picture as 'txt'"),
    (["render", "--out", "{tmp}/episode.png", "--gif", "{tmp}/episode.png"], "--gif must end in .gif or .mp4"),
    (["features", "--out", "{tmp}/features.doc"], "--out: cannot write a picture as 'doc'"),
    (["navigate", "--out", "{tmp}/navigate.xyz"], "--out: cannot write a picture as 'xyz'"),
    (["demo", "--episodes", "0", "--out-dir", "{tmp}"], "--episodes must be >= 1, got 0"),
])
def test_a_picture_that_cannot_be_written_is_refused_before_any_work(tmp_path, capsys, argv, message):
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text", [b"robot: [", b"robot: \xff\xfe"])
def test_config_file_that_is_not_yaml_is_refused(tmp_path, capsys, text):
    path = tmp_path / "world.yaml"
    path.write_bytes(text)
    assert main(["eval", "--config", str(path), "--episodes", "1"]) == 2
    assert f"--config: {path} is not valid YAML" in capsys.readouterr().err


def test_config_file_with_unknown_field_is_refused(tmp_path, capsys):
    path = tmp_path / "world.yaml"
    path.write_text("time_step: 0.1\nrobot:\n  radius: 0.35\n  wheels: 2\n")
    assert main(["eval", "--config", str(path), "--episodes", "1"]) == 2
    assert "robot.wheels" in capsys.readouterr().err


def test_config_file_is_applied(tmp_path, capsys):
    path = tmp_path / "world.yaml"
    path.write_text("time_step: 0.125\ntime_limit: 6.0\n")
    assert main(["eval", "--config", str(path), "--policy", "straight", "--episodes", "2", "--workers", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 2


def test_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "solonav.cli.main", "--version"], capture_output=True, text=True,
                          check=True)
    assert proc.stdout.startswith("solonav ")


def test_ci_runs_exactly_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci_lines = [line for line in (ROOT / ".ci" / "run").read_text().splitlines()
                if line.strip() and not line.startswith(("#", "set ", "cd ", "export "))]
    assert len(ci_lines) == 1
    blocks = re.findall(r"```bash\n(.*?)```", readme, flags=re.S)
    assert ci_lines[0] in [b.strip() for b in blocks]
    assert "-c constraints.txt" in ci_lines[0]
    assert "torch==2.13.0" in (ROOT / "constraints.txt").read_text()


def test_features_command_writes_heatmaps(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "features.png"
    assert main(["features", "--index", "1", "--time", "2", "--rows", "9", "--resolution", "0.3",
                 "--out", str(out)]) == 0
    with Image.open(out) as image:
        assert image.format == "PNG" and image.size[0] > 400
    assert main(["features", "--time", "-1", "--out", str(out)]) == 2


def test_benchmark_command_prints_the_tables(tmp_path, capsys):
    out = tmp_path / "bench"
    args = ["benchmark", "--out", str(out), "--methods", "orca", "--settings", "visible", "--scenarios",
            "circle_crossing", "--episodes", "2", "--no-table3", "--workers", "1", "--quiet"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "# Table II" in printed and "| ORCA | ours |" in printed and "episodes run 2, reused 0" in printed
    assert main(args) == 0  # the second run reuses both episodes
    assert "episodes run 0, reused 2" in capsys.readouterr().out
    assert main([*args[:-1], "--methods", "teleport"]) == 2
    assert "--methods must be one of" in capsys.readouterr().err


def test_sweep_command_needs_a_grid(tmp_path, capsys):
    assert main(["sweep", "--data", str(tmp_path), "--out", str(tmp_path / "s")]) == 2
    assert "--grid NAME=V1,V2" in capsys.readouterr().err


def test_every_command_gives_a_scenario_its_world_unless_told_otherwise(tmp_path):
    def world(*extra: str, scenario: str = "hall"):
        parser = argparse.ArgumentParser()
        _add_episode_args(parser, episodes=1)
        return _world_config(parser.parse_args(["--scenario", scenario, *extra]))

    assert world().time_limit == 55.0 and world().humans.policy == "social_force"
    assert world(scenario="circle_crossing").time_limit == 25.0
    assert world("--time-limit", "30").time_limit == 30.0
    assert world("--human-policy", "orca").humans.policy == "orca"
    path = tmp_path / "world.yaml"
    path.write_text("time_limit: 40.0\n")
    assert world("--config", str(path)).time_limit == 40.0  # the file's own limit stands
    path.write_text("time_step: 0.125\n")
    assert world("--config", str(path)).time_limit == 55.0
    with pytest.raises(ConfigError, match="world.time_limit"):
        world("--time-limit", "-3")


def test_cli_choices_match_the_library_constants():
    """The parser lists some choices literally (so --help needs no torch); they must not drift from the code."""
    from solonav.irl.medirl import PAIRINGS, RANKING_GRADIENTS
    from solonav.irl.sweep import HIGHER_IS_BETTER

    def choices(command: str, option: str) -> tuple:
        from solonav.cli.main import build_parser

        sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
        return tuple(next(a for a in sub.choices[command]._actions if option in a.option_strings).choices)

    assert choices("train", "--ranking-gradient") == RANKING_GRADIENTS
    assert choices("train", "--pairing") == choices("eval-irl", "--pairing") == PAIRINGS
    assert choices("sweep", "--sort-by") == tuple(HIGHER_IS_BETTER)
