"""Ranking accuracy over resampled demonstrations and its paired episode bootstrap."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.eval.ranking import bootstrap_ranking, weighted_pair_accuracy
from solonav.irl.medirl import distinct_pairs, pair_accuracy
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
