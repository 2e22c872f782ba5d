"""Ranking accuracy over resampled demonstrations and its paired episode bootstrap."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.irl.medirl import distinct_pairs, pair_accuracy
from solonav.irl.ranking import LEVEL_GRID, best_level, bootstrap_ranking, weighted_pair_accuracy
from solonav.utils.validation import ConfigError


def test_weighted_accuracy_equals_enumerating_the_expanded_multiset():
    rng = np.random.default_rng(3)
    for _ in range(20):
        m = int(rng.integers(2, 12))
        returns = rng.normal(size=m)
        svcr = rng.choice([0.0, 0.0, 0.1, 0.3, 0.5], size=m)  # ties, as real data has
        weights = rng.integers(0, 4, size=(3, m))
        got = weighted_pair_accuracy(returns, svcr, weights)
        for row, value in zip(weights, got, strict=True):
            copies = np.repeat(np.arange(m), row)  # every sample as many times as it was drawn
            pairs = distinct_pairs(svcr[copies])
            expected = pair_accuracy(returns[copies], svcr[copies], pairs) if len(pairs) else np.nan
            np.testing.assert_allclose(value, expected, atol=1e-12, equal_nan=True)


def test_bootstrap_is_paired_reproducible_and_brackets_the_estimate():
    rng = np.random.default_rng(0)
    episodes = [f"e{k // 3}" for k in range(90)]  # 30 episodes of 3 samples
    svcr = rng.choice([0.0, 0.2, 0.6], size=90)
    good = -svcr + rng.normal(scale=0.2, size=90)  # ranks mostly right
    noise = rng.normal(size=90)  # ranks at chance
    args = ({"good": good, "noise": noise, "same": good.copy()}, dict.fromkeys(("good", "noise", "same"), svcr),
            dict.fromkeys(("good", "noise", "same"), episodes))
    a = bootstrap_ranking(*args, resamples=500, seed=1)
    assert a == bootstrap_ranking(*args, resamples=500, seed=1)
    assert a["clusters"] == 30
    for figures in a["models"].values():
        low, high = figures["ci"]
        assert low <= figures["accuracy"] <= high
    assert a["models"]["good"]["ci"][0] > 0.75 and a["models"]["noise"]["ci"][0] < 0.5 < a["models"]["noise"]["ci"][1]
    assert a["differences"]["good - noise"]["ci"][0] > 0 and a["differences"]["good - noise"]["share_positive"] == 1
    # The same draw for every model: a model compared with its own copy differs by exactly zero.
    assert a["differences"]["good - same"] == {"value": 0.0, "ci": [0.0, 0.0], "share_positive": 0.0}
    with pytest.raises(ConfigError, match="resamples"):
        bootstrap_ranking(*args, resamples=0)
    with pytest.raises(ConfigError, match="level"):
        bootstrap_ranking(*args, level=1.5)


def test_too_few_clusters_give_no_interval_or_a_rough_one():
    rng = np.random.default_rng(1)
    svcr = rng.choice([0.0, 0.2, 0.6], size=30)
    returns = {"a": -svcr + rng.normal(scale=0.2, size=30), "b": rng.normal(size=30)}

    def run(clusters: int) -> dict:
        labels = [f"c{k % clusters}" for k in range(30)]
        return bootstrap_ranking(returns, dict.fromkeys("ab", svcr), dict.fromkeys("ab", labels), resamples=200,
                                 cluster_name="case")

    one = run(1)  # resampling one case only ever redraws the same pairs: no spread to read an interval from
    assert one["clusters"] == 1 and one["note"] == "only 1 case: no interval can be drawn from one"
    assert all(np.isnan(one["models"][m]["ci"]).all() for m in "ab")
    assert np.isnan(one["differences"]["a - b"]["ci"]).all() and np.isnan(one["differences"]["a - b"]["share_positive"])
    assert one["models"]["a"]["accuracy"] == run(30)["models"]["a"]["accuracy"]  # the estimate itself stands
    few = run(4)
    assert few["note"] == "only 4 cases: intervals from fewer than 10 are rough"
    assert np.isfinite(few["models"]["a"]["ci"]).all()
    assert "note" not in run(10)


def test_cluster_weights_equal_the_same_weights_on_every_sample_of_the_cluster():
    rng = np.random.default_rng(5)
    returns, svcr = rng.normal(size=40), rng.choice([0.0, 0.1, 0.4], size=40)
    cluster = rng.integers(0, 7, size=40)
    counts = rng.integers(0, 3, size=(6, 7))
    by_cluster = weighted_pair_accuracy(returns, svcr, counts, cluster)
    per_sample = weighted_pair_accuracy(returns, svcr, counts[:, cluster])
    np.testing.assert_allclose(by_cluster, per_sample, atol=1e-12, equal_nan=True)


def test_within_cluster_accuracy_equals_enumerating_pairs_inside_each_cluster():
    rng = np.random.default_rng(11)
    returns, svcr = rng.normal(size=30), rng.choice([0.0, 0.2, 0.7], size=30)
    cluster = rng.integers(0, 5, size=30)
    counts = rng.integers(0, 3, size=(4, 5))
    got = weighted_pair_accuracy(returns, svcr, counts, cluster, within=True)
    for row, value in zip(counts, got, strict=True):
        right = total = 0
        for c in range(5):
            members = np.flatnonzero(cluster == c)
            copies = np.repeat(members, row[c])  # the cluster drawn row[c] times
            for a in range(len(copies)):
                for b in range(a + 1, len(copies)):
                    i, j = copies[a], copies[b]
                    if svcr[i] != svcr[j]:
                        worse, better = (i, j) if svcr[i] > svcr[j] else (j, i)
                        right += returns[worse] < returns[better]
                        total += 1
        np.testing.assert_allclose(value, right / total if total else np.nan, atol=1e-12, equal_nan=True)


def _enumerated_accuracy(returns, svcr, groups=None) -> float:
    right = total = 0
    for i in range(len(svcr)):
        for j in range(len(svcr)):
            if svcr[i] > svcr[j] and (groups is None or groups[i] == groups[j]):
                total += 1
                right += returns[i] < returns[j]
    return right / total


@pytest.mark.parametrize("within", [False, True])
def test_best_level_is_the_best_of_the_grid_by_enumeration(within):
    rng = np.random.default_rng(3)
    n = 40
    returns, discounts = rng.normal(size=n), rng.integers(2, 6, size=n).astype(float)
    svcr = np.where(rng.random(n) < 0.3, rng.random(n), 0.0)
    groups = list(rng.integers(4, size=n)) if within else None
    level, accuracy = best_level(returns, discounts, svcr, groups, scale=0.5)
    scores = {c: _enumerated_accuracy(returns + c * discounts, svcr, groups) for c in 0.5 * LEVEL_GRID}
    assert accuracy == pytest.approx(max(scores.values()))
    assert scores[min(scores, key=lambda c: (-scores[c], abs(c)))] == pytest.approx(accuracy)
    assert _enumerated_accuracy(returns + level * discounts, svcr, groups) == pytest.approx(accuracy)


def test_best_level_by_hand():
    # Equal returns; the worse sample has the longer path, so only a negative level ranks the pair right.
    level, accuracy = best_level(np.zeros(2), np.array([3.0, 1.0]), np.array([1.0, 0.0]))
    assert level < 0 and accuracy == 1.0
    level, accuracy = best_level(np.zeros(2), np.array([1.0, 3.0]), np.array([1.0, 0.0]))
    assert level > 0 and accuracy == 1.0
    with pytest.raises(ConfigError, match="no pairs"):
        best_level(np.zeros(2), np.ones(2), np.zeros(2))
