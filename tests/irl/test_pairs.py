"""Pairs without listing them: the lazy index is the materialised list (same pairs, same order, same draws), the
concordance count is pair_accuracy's, and training draws what it drew when pairs were listed."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.irl.config import TrainConfig
from solonav.irl.medirl import distinct_pairs, pair_accuracy, ranking_pairs
from solonav.irl.pairs import PairIndex, concordant_pairs, label_groups, ranking_pair_index
from solonav.irl.samples import DemoSample, PathSample
from solonav.irl.train import batch_sampler
from solonav.utils.validation import ConfigError


def random_labels(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    if kind == "ties":  # few distinct values
        return rng.integers(0, 4, n) * 0.25
    if kind == "near_ties":  # values 1e-12 apart count as one (within min_gap), 0.1 apart do not
        return rng.integers(0, 5, n) * 0.1 + rng.integers(0, 2, n) * 1e-12
    if kind == "chains":  # consecutive values within min_gap, a chain spanning more than it: the exact fallback
        return np.cumsum(rng.integers(0, 2, n)) * 6e-10
    return rng.normal(size=n).round(1)


def demo_samples(labels: np.ndarray, rng: np.random.Generator) -> list[DemoSample]:
    cases = rng.integers(0, 4, len(labels))
    starts = rng.integers(0, 2, len(labels)) * 5
    return [DemoSample(np.zeros((1, 2, 2), np.float32), np.array([0, 1]), float(v), t_start=int(t),
                       case=f"c{c}") for v, c, t in zip(labels, cases, starts, strict=True)]


@pytest.mark.parametrize("kind", ["ties", "near_ties", "chains", "rounded"])
@pytest.mark.parametrize("pairing", ["all", "case", "start"])
def test_lazy_index_is_the_listed_pairs_in_the_same_order(kind, pairing):
    rng = np.random.default_rng(hash((kind, pairing)) % 2**32)
    for n in (0, 1, 2, 7, 40, 90):
        samples = demo_samples(random_labels(rng, n, kind), rng)
        listed = ranking_pairs(samples, pairing)
        index = ranking_pair_index(samples, pairing)
        assert len(index) == len(listed)
        np.testing.assert_array_equal(index.to_array(), listed)
        if len(listed):
            draw = np.random.default_rng([3, n]).integers(len(listed), size=16)
            np.testing.assert_array_equal(index[draw], listed[draw])
            np.testing.assert_array_equal(index[draw.reshape(4, 4)], listed[draw].reshape(4, 4, 2))


def test_groups_decide_exactly_unless_a_chain_spans_more_than_min_gap():
    groups, exact = label_groups(np.array([0.3, 0.1, 0.1 + 1e-12, 0.3]), 1e-9)
    assert exact and groups.tolist() == [1, 0, 0, 1]
    assert not label_groups(np.array([0.0, 6e-10, 1.2e-9]), 1e-9)[1]  # 0 and 1.2e-9 differ, their chain is one
    with pytest.raises(IndexError):
        PairIndex(np.array([0.0, 1.0]))[np.array([1])]


@pytest.mark.parametrize("kind", ["ties", "near_ties", "chains", "rounded"])
def test_concordant_count_is_pair_accuracy_over_all_distinct_pairs(kind):
    rng = np.random.default_rng(len(kind))
    for n in (0, 1, 2, 5, 33, 200):
        labels = random_labels(rng, n, kind)
        scores = rng.integers(0, 6, n).astype(float)  # tied scores are never a right ranking
        right, total = concordant_pairs(scores, labels)
        pairs = distinct_pairs(labels)
        assert total == len(pairs)
        if total:
            assert right / total == pair_accuracy(scores, labels, pairs)
    assert concordant_pairs(np.array([np.nan, 2.0, 1.0]), np.array([0.0, 1.0, 2.0])) == (1, 3)  # NaN: never right


def listed_draws(samples: list, config: TrainConfig, steps: int) -> list[np.ndarray]:
    """Training's draws as they were when the pairs were listed (the shipped models' recorded commands)."""
    pairs = ranking_pairs(samples, config.pairing)
    out = []
    for step in range(steps):
        rng = np.random.default_rng([config.seed, step])
        out.append(np.unique(pairs[rng.integers(len(pairs), size=config.pairs_per_step)].reshape(-1)))
    return out


@pytest.mark.parametrize("ranking", [True, False])
@pytest.mark.parametrize("pairing", ["all", "case", "start"])
def test_training_draws_are_those_of_the_listed_pairs(ranking, pairing):
    rng = np.random.default_rng(7)
    samples = demo_samples(random_labels(rng, 60, "ties"), rng)
    config = TrainConfig(ranking=ranking, pairing=pairing, seed=4)
    draw, n_pairs = batch_sampler(samples, config)
    assert n_pairs == len(ranking_pairs(samples, pairing))
    for step, expected in enumerate(listed_draws(samples, config, 20)):
        members, places = draw(np.random.default_rng([config.seed, step]))
        np.testing.assert_array_equal(members, expected)
        assert places.shape == (config.pairs_per_step, 2)


def test_unlabelled_or_equal_labels_draw_uniformly_for_medirl_and_are_refused_for_ranking():
    plain = [PathSample(np.zeros((1, 2, 2), np.float32), np.array([0, 1])) for _ in range(50)]
    draw, n_pairs = batch_sampler(plain, TrainConfig(ranking=False, pairs_per_step=8))
    members, places = draw(np.random.default_rng(0))
    assert n_pairs == 0 and places is None and len(members) == 16 and len(set(members.tolist())) == 16
    draw, _ = batch_sampler(plain, TrainConfig(ranking=False, samples_per_step=5))
    assert len(draw(np.random.default_rng(0))[0]) == 5
    equal = [PathSample(s.features, s.path, 0.5) for s in plain]
    assert batch_sampler(equal, TrainConfig(ranking=False))[1] == 0
    with pytest.raises(ConfigError, match="same SVCR"):
        batch_sampler(equal, TrainConfig(ranking=True))
    with pytest.raises(ConfigError, match="train.ranking needs labelled samples"):
        batch_sampler(plain, TrainConfig(ranking=True))
    with pytest.raises(ConfigError, match="1 of 50 training samples have no label"):
        batch_sampler([*equal[:49], plain[0]], TrainConfig(ranking=False))
    with pytest.raises(ConfigError, match="pairing='case' .* needs DemoSamples"):
        batch_sampler(equal, TrainConfig(ranking=True, pairing="case"))
    with pytest.raises(ConfigError, match="train.samples_per_step must be a positive integer, got 0"):
        TrainConfig(samples_per_step=0)
