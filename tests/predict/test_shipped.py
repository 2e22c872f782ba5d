"""The shipped weights: small, safe to load, honest records, and usable from the simulator's tracker."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from solonav.cli.predict import register
from solonav.predict.data import FOLDS, data_digest, load_split, split_files
from solonav.predict.evaluate import evaluate_windows
from solonav.predict.history import TrackHistory
from solonav.predict.models import MODEL_KINDS
from solonav.predict.predictor import DEFAULT_KIND, SHIPPED_DIR, default_predictor, load_model, shipped_path

RECORD_KEYS = {"command", "data", "seed", "epochs", "wall_time_s", "metrics", "config", "fold", "kind"}


@pytest.mark.parametrize("kind", MODEL_KINDS)
@pytest.mark.parametrize("fold", [*FOLDS, "all"])
def test_shipped_model_loads_with_its_record(kind, fold, shared_data):
    path = shipped_path(kind, fold)
    assert path.is_file(), f"missing shipped weights {path}"
    assert path.stat().st_size < 1_000_000
    model = load_model(path, obs_len=8, pred_len=12, dt=0.4, kind=kind)
    record = json.loads(path.with_suffix(".json").read_text())
    assert RECORD_KEYS <= set(record) and record["fold"] == fold and record["kind"] == kind
    assert f"--fold {fold}" in record["command"] and f"--model {kind}" in record["command"]
    assert model.record["config"] == record["config"]
    root = shared_data / "ethucy"
    files = split_files(root, fold, "train") + split_files(root, fold, "val")
    assert record["data"]["digest"] == data_digest(files), "trained on other data than ../shared/data/ethucy"
    if fold != "all":  # held out: the test scene's recording is in no training or validation file
        assert record["held_out_scene"] == fold
        test_names = {p.name for p in split_files(root, fold, "test")}
        trained = {n.replace("_train", "").replace("_val", "") for n in record["data"]["train"] + record["data"]["val"]}
        assert not test_names & trained


@pytest.mark.parametrize("fold", ["eth", "hotel"])
def test_record_metrics_reproduce(fold, shared_data):
    model = load_model(shipped_path(DEFAULT_KIND, fold))
    got = evaluate_windows(model, load_split(shared_data / "ethucy", fold, "test"))
    want = model.record["metrics"]["test"]
    for protocol in ("sgan", "all"):
        assert got[protocol]["ade"] == pytest.approx(want[protocol]["ade"], abs=1e-5)
        assert got[protocol]["fde"] == pytest.approx(want[protocol]["fde"], abs=1e-5)
        assert got[protocol]["tracks"] == want[protocol]["tracks"]


def test_eval_without_model_uses_the_held_out_default(capsys):
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["predict", "eval", "--fold", "hotel", "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == DEFAULT_KIND and out["held_out"] is True
    assert out["weights"].endswith(f"{DEFAULT_KIND}-hotel.pt")


def test_no_stray_files_in_the_shipped_folder():
    names = {p.name for p in SHIPPED_DIR.iterdir()}
    expected = {f"{k}-{f}.{ext}" for k in MODEL_KINDS for f in (*FOLDS, "all") for ext in ("pt", "json")}
    assert names <= expected | {"README.md"}


def test_default_predictor_on_simulator_tracks():
    from solonav.sim import World, WorldConfig, make_scene

    predictor = default_predictor()
    world = World(WorldConfig())
    obs = world.reset(make_scene("circle_crossing", "test", 0))
    history = TrackHistory.for_predictor(predictor)
    for _ in range(16):  # 4 s of 0.25 s steps
        history.update(obs.time, obs.people)
        obs = world.step((0.0, 0.5)).observation
    history.update(obs.time, obs.people)
    pred = history.predict(predictor)
    people = obs.people
    assert set(pred.ids) == set(people.ids.tolist()) and pred.points.shape == (len(people), 12, 2)
    assert np.isfinite(pred.points).all()
    np.testing.assert_allclose(pred.current, people.positions[np.argsort(people.ids)], atol=1e-9)
    from solonav.features.stack import inputs_from_observation

    inputs = inputs_from_observation(obs, predictions=pred.points_for(people.ids))  # what the feature layer takes
    assert inputs.predictions.shape == (len(people), 12, 2)
    # one 0.4 s step ahead stays within what a walking person can cover
    step = np.linalg.norm(pred.points[:, 0] - pred.current, axis=1)
    assert (step < 1.0).all()
