"""scripts/study_handset_grid.py: a hand-set cost on any grid, with and without the check."""

from __future__ import annotations

import argparse
import importlib
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from solonav.cli.main import main
from solonav.planning.local_planner import LocalPlannerConfig
from solonav.sim.recording import DemoDataset

ROOT = Path(__file__).resolve().parents[2]


def test_on_the_papers_grid_it_is_the_shipped_hand_set_planner(capsys):
    """The shipped hand-set cost's weights (social -2) with the fifth layer weighted 0, on the 3 x 3 grid: the same
    plans, so the same figures as `solonav eval --policy solo-handset` with and without the check."""
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "study_handset_grid.py"), "--weights",
                           '{"social_distance": -2}', "--episodes", "3", "--workers", "1"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    row = proc.stdout.strip().splitlines()[-1]
    assert "3 x 3 of 1 m, 0 rows behind | visible" in row
    checked, unchecked = re.findall(r"\| ([^|]+ s [^|]+) ", row)[:2]
    figures = {}
    for flag in ((), ("--no-safety",)):
        assert main(["eval", "--policy", "solo-handset", "--split", "val", "--episodes", "3", "--visible",
                     "--workers", "1", "--json", *flag]) == 0
        figures[bool(flag)] = json.loads(capsys.readouterr().out)
    ours = figures[False]
    assert checked.split(" / ")[:2] == [f"{ours['success_rate']:.2f}", f"{ours['nav_time']:.2f} s"]
    assert checked.split(" / ")[-1].strip() == f"{ours['safety_override_rate']:.2f}"
    assert unchecked.split(" / ")[:2] == [f"{figures[True]['success_rate']:.2f}", f"{figures[True]['nav_time']:.2f} s"]


def _study_module(name: str):
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(ROOT / "scripts"))


def _args(*argv: str):
    study = _study_module("study_handset_grid")
    parser = argparse.ArgumentParser()
    study.add_planner_arguments(parser)
    return study, parser.parse_args(list(argv))


def test_planner_settings_reach_the_planner():
    """--planner's fields and --kp land in the planner the script runs; the defaults are the shipped planner's."""
    study, args = _args("--rows", "31", "--behind", "15", "--resolution", "0.2", "--weights",
                        '{"arrival_conflict": -8}', "--planner", '{"lookahead": 1.2, "diagonals": true}', "--kp", "4")
    weights, grid, config = study.planner_from_args(args)
    policy = study.planner(weights, grid, True, config)
    assert (grid.rows, grid.cols, grid.resolution, grid.behind) == (31, 31, 0.2, 15)
    assert policy.config.diagonals and policy.lookahead_cells == 6
    assert policy.controller.config.position.kp == 4
    assert policy.reward_fn.weights[policy.stack.spec.channels.index("arrival_conflict")] == -8
    _, default = _args()
    plain = study.planner(*study.planner_from_args(default)[:2], True, study.planner_from_args(default)[2])
    assert plain.config == LocalPlannerConfig()


def test_an_unknown_planner_setting_is_refused_by_name():
    study, args = _args("--planner", '{"look_ahead": 1}')
    with pytest.raises(SystemExit, match="look_ahead"):
        study.planner_from_args(args)


def test_plan_following_a_conflict_averse_plan_avoids_conflicts():
    """With a steep arrival cost the plan's next cells hold far fewer conflicts than the grid does; the fractions are
    fractions."""
    following = _study_module("study_plan_following")
    study, args = _args("--rows", "31", "--behind", "15", "--resolution", "0.2", "--weights",
                        '{"arrival_conflict": -32}')
    f = following.conflict_fractions(*study.planner_from_args(args), "train", 2, True)
    assert all(0 <= value <= 1 for value in f.values())
    assert f["plan"] < 0.5 * f["grid"]


def test_planner_demos_are_a_dataset_the_likelihood_reads(tmp_path):
    """Three variants (check, free, committed) on one case each: a dataset of three episodes under the variants'
    names, and one likelihood row per weight and scale."""
    demos = _study_module("study_planner_demos")
    assert demos.parse_variant('a8={"arrival_conflict": -8}:free') == ("a8", {"arrival_conflict": -8}, "free")
    assert demos.parse_variant("a0={}") == ("a0", {}, "check")
    assert demos.parse_variant("c0=:committed") == ("c0", {}, "committed")
    with pytest.raises(SystemExit, match="NAME=WEIGHTS_JSON"):
        demos.parse_variant("=[]")
    grid = ["--rows", "7", "--behind", "3", "--resolution", "0.5"]
    run = [sys.executable, str(ROOT / "scripts" / "study_planner_demos.py")]
    proc = subprocess.run([*run, "collect", str(tmp_path), *grid, "--variant", "straight={}", "--variant",
                           'averse={"arrival_conflict": -8}:free', "--variant", "kept={}:committed", "--episodes", "1",
                           "--workers", "1"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    dataset = DemoDataset.open(tmp_path / "demos")
    episodes = [e for split in ("train", "val", "test") for e in dataset.episodes(split)]
    names = sorted(e.meta["demonstrator"]["name"] for e in episodes)
    assert names == ["averse", "kept", "straight"]
    kept = next(e for e in episodes if e.meta["demonstrator"]["name"] == "kept")
    assert kept.meta["demonstrator"]["mode"] == "committed" and len(kept.times) > 10
    proc = subprocess.run([*run, "likelihood", str(tmp_path), *grid, "--arrival", "0,-8", "--scale", "1"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = [line for line in proc.stdout.splitlines() if re.match(r"\| -?\d", line)]
    assert [row.split(" | ")[0] for row in rows] == ["| 0", "| -8"]
