"""The training loop: T-MEDIRL vs MEDIRL, checkpoints and resume, model files."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from solonav.features import FeatureStack, LocalGrid
from solonav.irl import checkpoint as checkpoint_module
from solonav.irl.config import TrainConfig
from solonav.irl.model import load_reward_model, save_reward_model
from solonav.irl.train import train
from solonav.sim.recording import DemoDataset
from solonav.utils.validation import ConfigError
from tests.irl.test_medirl import toy_samples
from tests.sim.test_recording import straight_record

SPEC = FeatureStack(LocalGrid(3, 3, 1.0)).spec


def weights(net) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in net.state_dict().values()]


def test_ranking_beats_plain_medirl_on_a_ranked_toy_set(tmp_path):
    train_set, val_set = toy_samples(120, 0), toy_samples(60, 1)
    config = dict(steps=150, pairs_per_step=16, eval_every=50, hidden=(16, 16))
    tdirl = train(train_set, val_set, SPEC, TrainConfig(ranking=True, **config), tmp_path / "t.pt", progress=False)
    dirl = train(train_set, val_set, SPEC, TrainConfig(ranking=False, **config), tmp_path / "d.pt", progress=False)
    assert tdirl.metrics["val_ranking_accuracy"] > dirl.metrics["val_ranking_accuracy"] + 0.15
    assert tdirl.metrics["val_ranking_accuracy"] > 0.8
    log = (tmp_path / "t.csv").read_text().splitlines()
    assert log[0].startswith("step,loss,medirl,ranking") and len(log) == 151


@pytest.mark.parametrize("mode", ["broadcast_down", "broadcast_up"])
def test_the_authors_ranking_gradient_does_not_learn_the_ranking(tmp_path, mode):
    """With the ranking loss's value broadcast to every cell (the authors' code) the toy ranking stays at chance,
    where ours reaches over 80 % (the test above)."""
    config = dict(steps=150, pairs_per_step=16, eval_every=50, hidden=(16, 16))
    result = train(toy_samples(120, 0), toy_samples(60, 1), SPEC, TrainConfig(ranking_gradient=mode, **config),
                   tmp_path / "m.pt", progress=False)
    assert 0.3 < result.metrics["val_ranking_accuracy"] < 0.65
    assert json.loads((tmp_path / "m.json").read_text())["train_config"]["ranking_gradient"] == mode
    with pytest.raises(ConfigError, match="train.ranking_gradient must be one of .* got 'detached'"):
        TrainConfig(ranking_gradient="detached")


def test_interrupted_run_resumes_to_identical_weights(tmp_path, monkeypatch):
    samples, val = toy_samples(40, 0), toy_samples(20, 1)
    config = TrainConfig(steps=60, checkpoint_every=25, eval_every=30, hidden=(8, 8))
    full = train(samples, val, SPEC, config, tmp_path / "full.pt", progress=False)

    original = checkpoint_module.save_checkpoint

    def crash_after_first_checkpoint(*args, **kwargs):
        original(*args, **kwargs)
        raise KeyboardInterrupt("killed")

    monkeypatch.setattr(checkpoint_module, "save_checkpoint", crash_after_first_checkpoint)
    with pytest.raises(KeyboardInterrupt):
        train(samples, val, SPEC, config, tmp_path / "part.pt", progress=False)
    monkeypatch.undo()
    assert (tmp_path / "part.pt.ckpt").exists() and not (tmp_path / "part.pt").exists()
    resumed = train(samples, val, SPEC, config, tmp_path / "part.pt", progress=False, resume=True)
    for a, b in zip(weights(full.net), weights(resumed.net), strict=True):
        np.testing.assert_array_equal(a, b)
    assert resumed.log == full.log
    assert not (tmp_path / "part.pt.ckpt").exists()


def _tensorboard_scalars(folder) -> dict[str, list[tuple[int, float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(folder))
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in events.Tags()["scalars"]}


def test_tensorboard_log_of_a_killed_and_resumed_run_equals_the_metrics_log(tmp_path, monkeypatch):
    samples, val = toy_samples(40, 0), toy_samples(20, 1)
    config = TrainConfig(steps=60, checkpoint_every=25, eval_every=30, hidden=(8, 8))
    full = train(samples, val, SPEC, config, tmp_path / "full.pt", progress=False, tensorboard=tmp_path / "tb_full")
    original, calls = checkpoint_module.save_checkpoint, []

    def crash_at_second_checkpoint(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:  # steps 26-50 are logged, but the checkpoint stays at step 25
            raise KeyboardInterrupt("killed")
        original(*args, **kwargs)

    monkeypatch.setattr(checkpoint_module, "save_checkpoint", crash_at_second_checkpoint)
    with pytest.raises(KeyboardInterrupt):
        train(samples, val, SPEC, config, tmp_path / "part.pt", progress=False, tensorboard=tmp_path / "tb")
    monkeypatch.undo()
    resumed = train(samples, val, SPEC, config, tmp_path / "part.pt", progress=False, resume=True,
                    tensorboard=tmp_path / "tb")
    assert resumed.log == full.log
    for folder in ("tb_full", "tb"):
        scalars = _tensorboard_scalars(tmp_path / folder)
        assert [step for step, _ in scalars["train/loss"]] == list(range(1, 61))  # the orphaned 26-50 purged
        np.testing.assert_allclose([v for _, v in scalars["train/loss"]], [r["loss"] for r in full.log], rtol=1e-6)
        val_rows = [r for r in full.log if "val_ranking_accuracy" in r]
        assert [s for s, _ in scalars["val/ranking_accuracy"]] == [r["step"] for r in val_rows]
        np.testing.assert_allclose([v for _, v in scalars["val/ranking_accuracy"]],
                                   [r["val_ranking_accuracy"] for r in val_rows], rtol=1e-6)


def test_tensorboard_without_the_package_is_refused_with_the_install_hint(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)  # import now raises ImportError
    with pytest.raises(ConfigError, match=r"pip install 'solonav\[tensorboard\]'"):
        train(toy_samples(10, 0), [], SPEC, TrainConfig(steps=2), tmp_path / "m.pt", progress=False,
              tensorboard=tmp_path / "tb")


def test_resume_refuses_a_checkpoint_of_another_configuration(tmp_path, monkeypatch):
    samples = toy_samples(30, 0)
    original = checkpoint_module.save_checkpoint

    def crash(*args, **kwargs):
        original(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(checkpoint_module, "save_checkpoint", crash)
    with pytest.raises(KeyboardInterrupt):
        train(samples, [], SPEC, TrainConfig(steps=30, checkpoint_every=10), tmp_path / "m.pt", progress=False)
    monkeypatch.undo()
    with pytest.raises(ConfigError, match="another configuration"):
        train(samples, [], SPEC, TrainConfig(steps=30, checkpoint_every=10, lr=0.1), tmp_path / "m.pt",
              progress=False, resume=True)


def test_model_round_trip_and_refusal_of_a_mismatched_grid(tmp_path):
    result = train(toy_samples(30, 0), [], SPEC, TrainConfig(steps=5), tmp_path / "m.pt", progress=False)
    net, record = load_reward_model(tmp_path / "m.pt", SPEC)
    for a, b in zip(weights(result.net), weights(net), strict=True):
        np.testing.assert_array_equal(a, b)
    assert record["feature_spec"]["rows"] == 3
    assert json.loads((tmp_path / "m.json").read_text())["train_config"]["steps"] == 5
    with pytest.raises(ConfigError, match="grid 3x3 vs 31x31"):
        load_reward_model(tmp_path / "m.pt", FeatureStack(LocalGrid(31, 31, 0.1)).spec)
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ConfigError, match="not a readable solonav reward model"):
        load_reward_model(tmp_path / "junk.pt")
    # A pickle that would run code is refused by weights_only loading.
    torch.save({"record_json": "{}", "state_dict": {}, "evil": os.system}, tmp_path / "evil.pt")
    with pytest.raises(ConfigError, match="not a readable"):
        load_reward_model(tmp_path / "evil.pt")
    save_reward_model(tmp_path / "n.pt", net, SPEC)
    assert load_reward_model(tmp_path / "n.pt")[1]["train_config"] is None


def test_models_whose_weights_or_record_are_broken_are_refused(tmp_path):
    train(toy_samples(30, 0), [], SPEC, TrainConfig(steps=5), tmp_path / "m.pt", progress=False)
    payload = torch.load(tmp_path / "m.pt", weights_only=True)
    record = json.loads(payload["record_json"])

    def saved(name, **changes):
        torch.save({**payload, **changes}, tmp_path / name)
        return tmp_path / name

    wider = dict(record, reward_net=dict(record["reward_net"], hidden=[7, *record["reward_net"]["hidden"][1:]]))
    with pytest.raises(ConfigError, match=r"wider\.pt: the reward model weights do not fit .*size mismatch"):
        load_reward_model(saved("wider.pt", record_json=json.dumps(wider)))
    first = next(iter(payload["state_dict"]))
    nan = {k: (torch.full_like(v, float("nan")) if k == first else v) for k, v in payload["state_dict"].items()}
    with pytest.raises(ConfigError, match=rf"nan\.pt: the reward model weight '{first}' holds NaN"):
        load_reward_model(saved("nan.pt", state_dict=nan))
    no_spec = {k: v for k, v in record.items() if k != "feature_spec"}
    with pytest.raises(ConfigError, match=r"nospec\.pt: invalid model record \(missing 'feature_spec'\)"):
        load_reward_model(saved("nospec.pt", record_json=json.dumps(no_spec)))
    bad_net = dict(record, reward_net=dict(record["reward_net"], activation="sparkle"))
    with pytest.raises(ConfigError, match=r"act\.pt: invalid model record \(.*sparkle"):
        load_reward_model(saved("act.pt", record_json=json.dumps(bad_net)))


def test_a_metric_that_cannot_be_computed_is_null_in_the_model_record(tmp_path):
    import dataclasses

    val = [dataclasses.replace(s, svcr=0.0) for s in toy_samples(5, 1)]  # no pair to rank on validation
    result = train(toy_samples(20, 0), val, SPEC, TrainConfig(steps=3), tmp_path / "m.pt", progress=False)
    assert math.isnan(result.metrics["val_ranking_accuracy"]) and result.metrics["val_pairs"] == 0
    text = (tmp_path / "m.json").read_text()
    assert "NaN" not in text and json.loads(text)["metrics"]["val_ranking_accuracy"] is None
    assert load_reward_model(tmp_path / "m.pt")[1]["metrics"]["val_ranking_accuracy"] is None


def test_resume_refuses_a_corrupt_checkpoint_by_name(tmp_path):
    samples = toy_samples(30, 0)
    config = TrainConfig(steps=10, checkpoint_every=5)
    (tmp_path / "m.pt.ckpt").write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match=r"m\.pt\.ckpt: not a readable training checkpoint file"):
        train(samples, [], SPEC, config, tmp_path / "m.pt", progress=False, resume=True)


def test_all_equal_svcr_is_a_clear_error(tmp_path):
    samples = toy_samples(10, 0)
    for s in samples:
        s.svcr = 0.0
    with pytest.raises(ConfigError, match="same SVCR"):
        train(samples, [], SPEC, TrainConfig(steps=2), tmp_path / "m.pt", progress=False)


def make_small_dataset(root, held_out: str = "test", n_train: int = 9):
    """12 straight-line episodes, every other one with a jolt; the first ``n_train`` train, the rest ``held_out``.
    Episodes 2m and 2m + 1 are two demonstrations of one case (m), a calm and a jolting one."""
    dataset = DemoDataset.open(root, create=True)
    for k in range(12):
        record = straight_record(jolt_at=(3 + k) if k % 2 else None, episode_id=f"e{k:02d}")
        record.meta.update(scenario="straight", split="train", index=k // 2)
        dataset.add(record, "train" if k < n_train else held_out)
    return root


@pytest.fixture
def small_dataset(tmp_path):
    return make_small_dataset(tmp_path / "demos")


def run_cli(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "solonav.cli.main", *args], capture_output=True, text=True, **kwargs)


def test_eval_irl_on_one_held_out_case_draws_no_interval(tmp_path):
    data = make_small_dataset(tmp_path / "demos", n_train=10)  # the test split is case 5's two demonstrations
    for name, flag in (("m", ()), ("d", ("--no-ranking",))):
        run_cli("train", "--data", str(data), "--out", str(tmp_path / f"{name}.pt"), "--steps", "5", "--quiet",
                *flag, check=True)
    both = ["eval-irl", "--model", str(tmp_path / "m.pt"), "--compare", str(tmp_path / "d.pt"), "--data", str(data),
            "--bootstrap", "50"]
    out = run_cli(*both, "--json", check=True).stdout
    assert "NaN" not in out  # strict JSON: an interval that cannot be drawn is null
    result = json.loads(out)
    assert result["bootstrap"]["clusters"] == 1
    assert result["bootstrap"]["note"] == "only 1 case: no interval can be drawn from one"
    assert result["ranking_accuracy_ci"] == [None, None] and 0 <= result["ranking_accuracy"] <= 1
    (diff,) = result["differences"].values()
    assert diff["ci"] == [None, None] and diff["share_positive"] is None
    text = run_cli(*both, check=True).stdout
    assert "bootstrap over 1 case:" in text and "note: only 1 case" in text and "no interval" in text
    assert "nan" not in text


def test_train_killed_and_resumed_from_the_command_line(tmp_path, small_dataset):
    common = ["train", "--data", str(small_dataset), "--steps", "300", "--checkpoint-every", "10", "--quiet",
              "--hidden", "8,8"]
    full = run_cli(*common, "--out", str(tmp_path / "full.pt"), check=True)
    assert json.loads(full.stdout)["steps"] == 300
    target = tmp_path / "killed.pt"
    proc = subprocess.Popen([sys.executable, "-m", "solonav.cli.main", *common, "--out", str(target)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = tmp_path / "killed.pt.ckpt"
    deadline = time.time() + 60
    while not ckpt.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not target.exists(), "the run finished before it could be killed"
    run_cli(*common, "--out", str(target), "--resume", check=True)
    a, _ = load_reward_model(tmp_path / "full.pt")
    b, _ = load_reward_model(target)
    for x, y in zip(weights(a), weights(b), strict=True):
        np.testing.assert_array_equal(x, y)


def test_eval_irl_command(tmp_path, small_dataset):
    run_cli("train", "--data", str(small_dataset), "--out", str(tmp_path / "m.pt"), "--steps", "20", "--quiet",
            "--tensorboard", str(tmp_path / "tb"), check=True)
    assert [s for s, _ in _tensorboard_scalars(tmp_path / "tb")["train/loss"]] == list(range(1, 21))
    out = run_cli("eval-irl", "--model", str(tmp_path / "m.pt"), "--data", str(small_dataset), "--json", check=True)
    result = json.loads(out.stdout)
    assert {"ranking_accuracy", "pairs", "nll_per_move", "samples", "value_difference"} <= set(result)
    assert result["value_difference"] >= 0 and 0 <= result["value_difference_per_spread"]
    assert 0 < result["share_with_sudden_changes"] < 1
    per_demonstrator = result["demonstrators"]
    assert sum(d["samples"] for d in per_demonstrator.values()) == result["samples"]
    svcr = [d["mean_svcr"] for d in per_demonstrator.values()]
    assert svcr == sorted(svcr)
    weighted = sum(d["samples"] * d["value_difference_per_spread"] for d in per_demonstrator.values())
    assert weighted / result["samples"] == pytest.approx(result["value_difference_per_spread"])
    low, high = result["ranking_accuracy_ci"]
    assert low <= result["ranking_accuracy"] <= high
    assert result["bootstrap"]["note"] == "only 2 cases: intervals from fewer than 10 are rough"
    run_cli("train", "--data", str(small_dataset), "--out", str(tmp_path / "d.pt"), "--steps", "20", "--quiet",
            "--no-ranking", check=True)
    both = json.loads(run_cli("eval-irl", "--model", str(tmp_path / "m.pt"), "--compare", str(tmp_path / "d.pt"),
                              "--data", str(small_dataset), "--json", "--bootstrap", "200", check=True).stdout)
    diff = both["differences"][f"{tmp_path / 'm.pt'} - {tmp_path / 'd.pt'}"]
    other = both["compared"][str(tmp_path / "d.pt")]["accuracy"]
    assert diff["value"] == pytest.approx(both["ranking_accuracy"] - other)
    assert diff["ci"][0] <= diff["value"] <= diff["ci"][1]
    leveled = json.loads(run_cli("eval-irl", "--model", str(tmp_path / "m.pt"), "--compare", str(tmp_path / "d.pt"),
                                 "--data", str(small_dataset), "--json", "--bootstrap", "50", "--best-level",
                                 check=True).stdout)
    assert set(leveled["reward_levels"]) == {str(tmp_path / "m.pt"), str(tmp_path / "d.pt")}
    # Level 0 is among those tried, so no model ranks worse at its best level than at its own.
    assert leveled["ranking_accuracy_all_pairs_at_best_level"]["accuracy"] >= both["ranking_accuracy"] - 1e-12
    assert leveled["compared"][str(tmp_path / "d.pt")]["accuracy"] >= other - 1e-12
    start = json.loads(run_cli("eval-irl", "--model", str(tmp_path / "m.pt"), "--data", str(small_dataset), "--json",
                               "--split", "all", "--pairing", "start", "--bootstrap", "50", check=True).stdout)
    assert start["bootstrap"]["pairing"] == "start" and start["bootstrap"]["clusters"] == 6
    # Each case's two demonstrations start in the same scene and drive the same cells, so every reward gives them
    # the same return: no start pair can be ranked (a tie counts as wrong), whatever the model learned.
    first = start["ranking_accuracy_start_pairs"]
    assert first["pairs"] >= 1 and first["accuracy"] == 0.0
    # Training on the same-start pairs: the two first segments of each case (calm, jolting) are the only pairs.
    run_cli("train", "--data", str(small_dataset), "--out", str(tmp_path / "s.pt"), "--steps", "5", "--quiet",
            "--pairing", "start", check=True)
    assert json.loads((tmp_path / "s.json").read_text())["train_config"]["pairing"] == "start"
    wrong = run_cli("eval-irl", "--model", str(tmp_path / "m.pt"), "--data", str(small_dataset), "--pairing", "case",
                    "--cluster", "episode")
    assert wrong.returncode == 2 and "cluster='case'" in wrong.stderr
    bad = run_cli("eval-irl", "--model", str(tmp_path / "nope.pt"), "--data", str(small_dataset))
    assert bad.returncode == 2 and "does not exist" in bad.stderr
    # The robot-caused label replays each episode's case without the robot: synthetic episodes have no case.
    unplayable = run_cli("eval-irl", "--model", str(tmp_path / "m.pt"), "--data", str(small_dataset),
                         "--label", "robot-caused")
    assert unplayable.returncode == 2 and "cannot be replayed" in unplayable.stderr


def test_train_with_named_layers_records_them_and_the_planner_rebuilds_them(tmp_path, small_dataset):
    layers = "goal_distance,obstacles,predicted_trajectories,social_distance,arrival_conflict"
    run_cli("train", "--data", str(small_dataset), "--out", str(tmp_path / "five.pt"), "--steps", "5", "--quiet",
            "--layers", layers, check=True)
    net, record = load_reward_model(tmp_path / "five.pt")
    assert [name for name, _ in record["feature_spec"]["layers"]] == layers.split(",")
    assert record["feature_spec"]["layer_config"]["arrival_conflict"] == {"speed": 1.0, "window": 0.5,
                                                                          "radius": 0.6, "reach": 0.5}
    assert net.config.in_channels == 7
    from solonav.planning.local_planner import solo_policy

    planner = solo_policy(tmp_path / "five.pt")
    assert [layer.name for layer in planner.stack.layers] == layers.split(",")
    bad = run_cli("train", "--data", str(small_dataset), "--out", str(tmp_path / "x.pt"), "--layers",
                  "goal_distance,speed")
    assert bad.returncode == 2 and "unknown feature layer 'speed'; known: arrival_conflict" in bad.stderr
    assert not (tmp_path / "x.pt").exists()


def test_train_on_a_grid_around_the_robot_and_plan_with_it(tmp_path, small_dataset):
    """--behind puts rows of the grid behind the robot: the model records them, the planner rebuilds that grid and
    plans from the robot's cell, now inside the grid."""
    run_cli("train", "--data", str(small_dataset), "--out", str(tmp_path / "around.pt"), "--steps", "5", "--quiet",
            "--rows", "5", "--cols", "5", "--behind", "2", check=True)
    _, record = load_reward_model(tmp_path / "around.pt")
    assert record["feature_spec"]["behind"] == 2
    from solonav.eval.runner import EpisodeSpec, run_episode
    from solonav.planning.local_planner import solo_policy
    from solonav.sim.world import World

    planner = solo_policy(tmp_path / "around.pt")
    assert planner.grid.robot_cell == (2, 2)
    result = run_episode(World(), planner, EpisodeSpec("circle_crossing", "val", 0))
    assert result.metrics.steps > 10 and planner.last.plan.path[0] == (2, 2)
    bad = run_cli("train", "--data", str(small_dataset), "--out", str(tmp_path / "x.pt"), "--behind", "3")
    assert bad.returncode == 2 and "grid.behind must be an integer from 0 to rows - 1 = 2, got 3" in bad.stderr
