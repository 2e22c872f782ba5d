"""Hyperparameter sweeps: the grid parser, local trials against the train/eval-irl commands, and Ray Tune."""

from __future__ import annotations

import json
import os

import pytest

from solonav.cli.main import main
from solonav.eval.closed_loop import ClosedLoop
from solonav.irl.sweep import parse_grid, run_sweep
from solonav.utils.validation import ConfigError
from tests.irl.test_train import make_small_dataset


@pytest.fixture
def dataset(tmp_path):
    return make_small_dataset(tmp_path / "demos", held_out="val", n_train=8)


def test_parse_grid():
    assert parse_grid(["ranking_weight=1,10", "rows=3,5"]) == {"ranking_weight": [1.0, 10.0], "rows": [3, 5]}
    assert parse_grid(["ranking-weight=2"]) == {"ranking_weight": [2.0]}
    with pytest.raises(ConfigError, match="'colour' cannot be swept"):
        parse_grid(["colour=1"])
    with pytest.raises(ConfigError, match="rows: values must be ints, got '3.5'"):
        parse_grid(["rows=3.5"])
    with pytest.raises(ConfigError, match="NAME=V1,V2"):
        parse_grid(["ranking_weight"])
    with pytest.raises(ConfigError, match="at least one"):
        parse_grid([])


def test_sweep_trials_equal_the_train_command(tmp_path, dataset, capsys):
    results = run_sweep(dataset, tmp_path / "sweep", {"ranking_weight": [0.0, 50.0]}, base={"steps": 30},
                        workers=2, log=lambda m: None)
    assert len(results) == 2 and results[0]["val_accuracy"] >= results[1]["val_accuracy"]
    assert (tmp_path / "sweep" / "sweep.md").read_text().count("\n| ") == 3  # header + 2 trials
    trial = next(r for r in results if r["ranking_weight"] == 50.0)
    # The same settings through `solonav train` and `solonav eval-irl --split val` give the same figure.
    model = tmp_path / "direct.pt"
    assert main(["train", "--data", str(dataset), "--out", str(model), "--steps", "30", "--ranking-weight", "50",
                 "--quiet"]) == 0
    capsys.readouterr()
    assert main(["eval-irl", "--model", str(model), "--data", str(dataset), "--split", "val", "--json"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert trial["val_accuracy"] == pytest.approx(direct["ranking_accuracy"], abs=1e-12)
    assert trial["val_pairs"] == direct["pairs"] > 0


def test_sweep_over_space_time_trains_what_train_space_time_trains(tmp_path, dataset, capsys):
    results = run_sweep(dataset, tmp_path / "sweep", {"space_time": [False, True]}, base={"steps": 20},
                        workers=1, log=lambda m: None)
    timed = next(r for r in results if r["space_time"])
    free = next(r for r in results if not r["space_time"])
    assert json.loads(open(timed["model"].replace(".pt", ".json")).read())["planner"]["objective"] == "space_time"
    assert "planner" not in json.loads(open(free["model"].replace(".pt", ".json")).read())
    model = tmp_path / "direct.pt"
    assert main(["train", "--data", str(dataset), "--out", str(model), "--steps", "20", "--space-time",
                 "--quiet"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert timed["val_nll"] == pytest.approx(direct["val_nll_per_move"], abs=1e-12)
    assert timed["val_nll"] != pytest.approx(free["val_nll"], abs=1e-6)  # timed paths, not the time-free ones


def test_sweep_refuses_a_folder_that_is_no_dataset(tmp_path):
    with pytest.raises(ConfigError, match="not a demonstration dataset"):
        run_sweep(tmp_path, tmp_path / "out", {"ranking_weight": [1.0]}, log=lambda m: None)


def test_sweep_with_ray_tune_matches_processes(tmp_path, dataset, ray_local):
    grid = {"ranking_weight": [0.0, 50.0]}
    closed_loop = ClosedLoop(1)
    local = run_sweep(dataset, tmp_path / "local", grid, base={"steps": 30}, workers=1, closed_loop=closed_loop,
                      log=lambda m: None)
    tuned = run_sweep(dataset, tmp_path / "tune", grid, base={"steps": 30}, ray_address="local",
                      closed_loop=closed_loop, log=lambda m: None)
    key = lambda r: r["ranking_weight"]  # noqa: E731
    for column in ("val_accuracy", "cl_time", "cl_svcr"):
        assert [r[column] for r in sorted(tuned, key=key)] == [r[column] for r in sorted(local, key=key)]
    assert all(os.path.isfile(r["model"]) for r in tuned)


def test_sweep_over_the_label(tmp_path, dataset):
    assert parse_grid(["label=svcr,operator"]) == {"label": ["svcr", "operator"]}
    results = run_sweep(dataset, tmp_path / "sweep", {"label": ["svcr"]}, base={"steps": 5}, workers=1,
                        log=lambda m: None)
    assert results[0]["label"] == "svcr"
    with pytest.raises(ConfigError, match="label must be one of"):
        run_sweep(dataset, tmp_path / "bad", {"label": ["colour"]}, base={"steps": 5}, workers=1, log=lambda m: None)
    # The robot-caused labels replay each episode's case: the synthetic episodes here have none.
    with pytest.raises(ConfigError, match="cannot be replayed"):
        run_sweep(dataset, tmp_path / "none", {"label": ["operator"]}, base={"steps": 5}, workers=1,
                  log=lambda m: None)


def test_sweep_scores_each_trial_in_closed_loop_like_the_eval_command(tmp_path, dataset, capsys):
    grid = {"ranking_weight": [0.0, 50.0]}
    results = run_sweep(dataset, tmp_path / "sweep", grid, base={"steps": 20}, workers=2,
                        closed_loop=ClosedLoop(2), sort_by="cl_svcr", log=lambda m: None)
    assert [r["cl_svcr"] for r in results] == sorted(r["cl_svcr"] for r in results)
    header = (tmp_path / "sweep" / "sweep.csv").read_text().splitlines()[0]
    assert header.endswith("cl_success,cl_time,cl_svcr,cl_invasion,cl_overrides,cl_unchecked,model")
    assert "best cl_svcr first" in (tmp_path / "sweep" / "sweep.md").read_text()
    for trial in results:
        assert main(["eval", "--policy", "solo", "--model", trial["model"], "--split", "val", "--episodes", "2",
                     "--visible", "--json"]) == 0
        direct = json.loads(capsys.readouterr().out)
        assert (trial["cl_success"], trial["cl_time"], trial["cl_svcr"], trial["cl_invasion"],
                trial["cl_overrides"]) == pytest.approx((direct["success_rate"], direct["nav_time"], direct["svcr"],
                                                         direct["invasion_rate"], direct["safety_override_rate"]),
                                                        abs=1e-12)
        assert main(["eval", "--policy", "solo", "--model", trial["model"], "--split", "val", "--episodes", "2",
                     "--visible", "--no-safety", "--json"]) == 0
        assert trial["cl_unchecked"] == json.loads(capsys.readouterr().out)["success_rate"]


def test_sweep_refuses_a_closed_loop_order_without_closed_loop_and_bad_closed_loops(tmp_path, dataset, capsys):
    with pytest.raises(ConfigError, match=r"sort_by must be one of .*\(cl_\*: with closed_loop\), got 'cl_svcr'"):
        run_sweep(dataset, tmp_path / "s", {"steps": [5]}, sort_by="cl_svcr", log=lambda m: None)
    with pytest.raises(ConfigError, match="closed_loop.episodes must be a positive integer, got 0"):
        ClosedLoop(0)
    with pytest.raises(ConfigError, match="closed_loop.scenario must be one of .* got 'moon'"):
        ClosedLoop(2, "moon")
    assert main(["sweep", "--data", str(dataset), "--out", str(tmp_path / "c"), "--grid", "steps=5",
                 "--closed-loop", "-1"]) == 2
    assert "--closed-loop must be >= 0 episodes, got -1" in capsys.readouterr().err
