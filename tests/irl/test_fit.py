"""The generic entry point: any [N, C, H, W] feature maps with paths, checked input, and the grid-world example
recovering a known reward (its expected value difference far below a zero reward's)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from solonav.irl import TrainConfig, fit_reward, load_reward_model
from solonav.utils.validation import ConfigError

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "gridworld_irl.py"


def load_example():
    spec = importlib.util.spec_from_file_location("gridworld_irl", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_gridworld_example_recovers_the_known_reward():
    figures = load_example().run(maps=60, test_maps=40, size=5, horizon=6, steps=80, seed=1)
    assert figures["evd_true_reward"] == pytest.approx(0.0, abs=1e-9)
    assert figures["evd_zero_reward"] > 3.0
    assert figures["evd_learned"] < 0.2 * figures["evd_zero_reward"]
    assert figures["evd_learned"] < 0.2 * figures["evd_random_reward"]


def test_fit_reward_writes_a_loadable_model_and_ranks_with_labels(tmp_path):
    rng = np.random.default_rng(0)
    features = rng.random((20, 2, 3, 3)).astype(np.float32)
    paths = [[4, 1, 0]] * 10 + [[4, 5, 8]] * 10
    labels = [0.0] * 10 + [1.0] * 10
    result = fit_reward(features, paths, labels, TrainConfig(steps=3, hidden=(4,)), tmp_path / "m.pt",
                        val=(features[:4], paths[:4], labels[:4]))
    net, record = load_reward_model(tmp_path / "m.pt")
    assert record["feature_spec"]["layers"] == [["features", ["f0", "f1"]]]
    assert result.metrics["train_pairs"] == 100 and "val_ranking_accuracy" in result.metrics
    plain = fit_reward(features, paths, config=TrainConfig(ranking=False, steps=2, hidden=(4,)))
    assert plain.metrics["train_pairs"] == 0 and plain.log[-1]["ranking"] == 0.0


@pytest.mark.parametrize(("features", "paths", "labels", "message"), [
    (np.zeros((2, 3, 3)), [[0, 1]] * 2, None, r"features must be an \[N, C, H, W\] array"),
    (np.full((2, 1, 3, 3), np.nan), [[0, 1]] * 2, None, "features must be finite"),
    (np.zeros((2, 1, 3, 3)), [[0, 1]], None, r"paths must hold one path per feature map \(2\), got 1"),
    (np.zeros((2, 1, 3, 3)), [[0, 1], [0, 2]], None, r"paths\[1\] must be at least 2 cells .* got \[0, 2\]"),
    (np.zeros((2, 1, 3, 3)), [[0, 1], [9, 8]], None, r"paths\[1\] must be at least 2 cells"),
    (np.zeros((2, 1, 3, 3)), [[0, 1], [4]], None, r"paths\[1\] must be at least 2 cells"),
    (np.zeros((2, 1, 3, 3)), [[0, 1], [0, 3]], [0.0, np.inf], "labels must be 2 finite numbers"),
])
def test_bad_input_is_refused_by_name(features, paths, labels, message):
    with pytest.raises(ConfigError, match=message):
        fit_reward(features, paths, labels, TrainConfig(ranking=False, steps=1))
