"""MEDIRL and ranking terms: gradients against independent computations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from solonav.irl import RewardNet, RewardNetConfig
from solonav.irl.medirl import (
    SampleBatch,
    best_returns,
    discounted_returns,
    distinct_pairs,
    expected_svf_per_horizon,
    medirl_loss,
    pair_accuracy,
    path_log_likelihoods,
    ranking_loss,
    t_medirl_loss,
    value_differences,
)
from solonav.irl.samples import DemoSample
from solonav.mdp import GridMDP, expected_svf, path_log_likelihood, soft_value_iteration
from solonav.utils.validation import ConfigError

MDP = GridMDP(3, 3)


def sample(path, svcr=0.0, features=None, seed=0):
    feats = np.random.default_rng(seed).normal(size=(6, 3, 3)).astype(np.float32) if features is None else features
    return DemoSample(feats, np.array(path), svcr, 0, 1.0, "e", "d", 0, 1)


PATHS = [[7, 4, 1], [7, 8, 5, 2, 1], [7, 6], [7, 4, 3, 0]]


def test_per_horizon_svf_equals_separate_solves():
    reward = torch.tensor(np.random.default_rng(0).normal(size=(4, 3, 3)))
    batch = SampleBatch.from_samples([sample(p) for p in PATHS])
    svf = expected_svf_per_horizon(MDP, reward, batch.paths[:, 0], batch.lengths - 1)
    for b, path in enumerate(PATHS):
        single = expected_svf(MDP, soft_value_iteration(MDP, reward[b], horizon=len(path) - 1), 7)[0]
        np.testing.assert_allclose(svf[b].numpy(), single.numpy(), atol=1e-12)


def test_per_horizon_likelihood_equals_separate_solves():
    reward = torch.tensor(np.random.default_rng(1).normal(size=(4, 3, 3)))
    batch = SampleBatch.from_samples([sample(p) for p in PATHS])
    ll = path_log_likelihoods(MDP, reward, batch)
    for b, path in enumerate(PATHS):
        policy = soft_value_iteration(MDP, reward[b], horizon=len(path) - 1)
        assert float(ll[b]) == pytest.approx(float(path_log_likelihood(MDP, policy, torch.tensor([path]))), abs=1e-10)


def test_medirl_gradient_is_the_svf_difference_and_the_likelihood_gradient():
    reward = torch.tensor(np.random.default_rng(2).normal(size=(4, 3, 3)), requires_grad=True)
    batch = SampleBatch.from_samples([sample(p) for p in PATHS])
    loss, diff = medirl_loss(MDP, reward, batch)
    (grad,) = torch.autograd.grad(loss, reward)
    np.testing.assert_allclose(grad.reshape(4, -1).numpy(), -diff.numpy() / 4, atol=1e-12)
    nll = -path_log_likelihoods(MDP, reward, batch).mean()
    (grad_nll,) = torch.autograd.grad(nll, reward)
    np.testing.assert_allclose(grad.numpy(), grad_nll.numpy(), atol=1e-10)


def test_discounted_returns_by_hand():
    reward = torch.arange(9, dtype=torch.float64).reshape(1, 3, 3)
    batch = SampleBatch.from_samples([sample([7, 4, 1])])
    assert float(discounted_returns(reward, batch, 0.5)[0]) == pytest.approx(7 + 0.5 * 4 + 0.25 * 1)


def _brute_force_best(mdp: GridMDP, reward: np.ndarray, start: int, moves: int, gamma: float) -> float:
    """Every sequence of ``moves`` actions from ``start``, enumerated."""
    succ = mdp.successors()
    best = -np.inf
    for actions in itertools.product(range(mdp.n_actions), repeat=moves):
        s, total = start, reward[start]
        for t, a in enumerate(actions, start=1):
            s = succ[s, a]
            total += gamma**t * reward[s]
        best = max(best, total)
    return float(best)


@pytest.mark.parametrize("rows, cols, gamma", [(3, 3, 0.95), (2, 4, 1.0), (3, 2, 0.5)])
def test_best_returns_equal_brute_force_enumeration(rows, cols, gamma):
    mdp = GridMDP(rows, cols)
    rng = np.random.default_rng(rows * 10 + cols)
    maps = rng.normal(size=(12, rows, cols))
    starts = rng.integers(rows * cols, size=12)
    horizons = np.arange(12) % 5
    best = best_returns(torch.tensor(maps), torch.tensor(starts), torch.tensor(horizons), gamma)
    for b in range(12):
        expected = _brute_force_best(mdp, maps[b].ravel(), int(starts[b]), int(horizons[b]), gamma)
        assert float(best[b]) == pytest.approx(expected, abs=1e-12)


def test_value_difference_is_zero_for_the_best_path_and_positive_otherwise():
    reward = torch.tensor([[[0.0, 0.0, 0.0], [0.0, 5.0, 0.0], [1.0, 0.0, 0.0]]], dtype=torch.float64).repeat(2, 1, 1)
    batch = SampleBatch.from_samples([sample([7, 4, 4]), sample([7, 6, 6])])  # to the 5 and stay / to the 1
    evd = value_differences(reward, batch, 0.5)
    assert float(evd[0]) == pytest.approx(0.0)
    assert float(evd[1]) == pytest.approx((0 + 0.5 * 5 + 0.25 * 5) - (0 + 0.5 * 1 + 0.25 * 1))


def test_ranking_loss_by_hand_and_pair_accuracy():
    r_i, r_j = torch.tensor([2.0, 0.0]), torch.tensor([0.0, 1.0])
    s_i, s_j = torch.tensor([0.1, 0.5]), torch.tensor([0.3, 0.2])
    # Pair 0: i better (R 2 vs 0): -log(e^2/(e^2+1)); pair 1: j better (R 1 vs 0): -log(e/(e+1)).
    expected = (np.log1p(np.exp(-2.0)) + np.log1p(np.exp(-1.0))) / 2
    assert float(ranking_loss(r_i, r_j, s_i, s_j)) == pytest.approx(expected)
    assert pair_accuracy(np.array([2.0, 0.0, 1.0]), np.array([0.1, 0.3, 0.2]),
                         np.array([[0, 1], [1, 2], [0, 2]])) == pytest.approx(1.0)
    np.testing.assert_array_equal(distinct_pairs(np.array([0.0, 0.0, 1.0])), [[0, 2], [1, 2]])


def toy_samples(n: int, seed: int) -> list:
    """Samples whose SVCR is how much 'social' feature (channel 5) their path crosses: learnable from features."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        feats = rng.normal(size=(6, 3, 3)).astype(np.float32)
        path = PATHS[k % len(PATHS)]
        cost = float(feats[5].reshape(-1)[path].sum())
        out.append(sample(path, svcr=max(0.0, cost + 2.0), features=feats))
    return out


def test_ranking_term_alone_trains_theta_and_raises_accuracy():
    torch.manual_seed(0)
    net = RewardNet(RewardNetConfig(hidden=(16, 16)))
    train = SampleBatch.from_samples(toy_samples(64, 0))
    test = SampleBatch.from_samples(toy_samples(64, 1))
    pairs = distinct_pairs(train.svcr.numpy())
    test_pairs = distinct_pairs(test.svcr.numpy())

    def accuracy() -> float:
        with torch.no_grad():
            return pair_accuracy(discounted_returns(net(test.features), test, 0.95).numpy(), test.svcr.numpy(),
                                 test_pairs)

    before = accuracy()
    theta0 = [p.detach().clone() for p in net.parameters()]
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-2)
    idx = torch.from_numpy(pairs)
    for _ in range(150):
        returns = discounted_returns(net(train.features), train, 0.95)
        loss = ranking_loss(returns[idx[:, 0]], returns[idx[:, 1]], train.svcr[idx[:, 0]], train.svcr[idx[:, 1]])
        optimizer.zero_grad()
        loss.backward()
        assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in net.parameters())
        optimizer.step()
    changed = sum(float((p.detach() - q).abs().sum()) for p, q in zip(net.parameters(), theta0, strict=True))
    assert changed > 0.1
    after = accuracy()
    assert after > before + 0.2 and after > 0.85


def test_ranking_pairs_all_within_a_case_and_same_start():
    from dataclasses import replace

    from solonav.irl.medirl import ranking_pairs

    base = toy_samples(6, 0)
    # Cases A (samples 0-3: 0 and 2 first segments) and B (4-5: both first segments).
    layout = [("A", 0), ("A", 10), ("A", 0), ("A", 10), ("B", 0), ("B", 0)]
    samples = [replace(s, case=case, t_start=t, svcr=0.1 * k)
               for k, (s, (case, t)) in enumerate(zip(base, layout, strict=True))]
    samples[5] = replace(samples[5], svcr=samples[4].svcr)  # B's two samples tie: never a pair
    as_set = lambda pairs: {tuple(p) for p in pairs.tolist()}  # noqa: E731
    assert as_set(ranking_pairs(samples, "all")) == {(i, j) for i in range(6) for j in range(i + 1, 6)} - {(4, 5)}
    assert as_set(ranking_pairs(samples, "case")) == {(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)}
    assert as_set(ranking_pairs(samples, "start")) == {(0, 2)}
    with pytest.raises(ConfigError, match="pairing"):
        ranking_pairs(samples, "scene")


def _reward_gradient(loss_of_reward, reward: torch.Tensor) -> torch.Tensor:
    reward = reward.clone().requires_grad_(True)
    loss_of_reward(reward).backward()
    return reward.grad


@pytest.mark.parametrize("mode, sign", [("broadcast_down", 1.0), ("broadcast_up", -1.0)])
def test_the_authors_ranking_gradient_is_one_constant_on_every_cell(mode, sign):
    """The authors' ranking term: the loss's value broadcast to every cell, blind to which path was better;
    ours: a gradient only on the cells of the ranked paths, of opposite signs for the better and the worse."""
    batch = SampleBatch.from_samples([sample([7, 4, 1], svcr=0.1), sample([7, 6], svcr=0.5, seed=1)])
    reward0 = torch.randn(2, 3, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    weight = 3.0

    def parts(reward):
        loss_medirl, _ = medirl_loss(MDP, reward, batch)
        returns = discounted_returns(reward, batch, 0.9)
        return loss_medirl, ranking_loss(returns[:1], returns[1:], batch.svcr[:1], batch.svcr[1:])

    medirl_only = _reward_gradient(lambda r: parts(r)[0], reward0)
    theirs = _reward_gradient(lambda r: t_medirl_loss(*parts(r), r, weight, mode), reward0)
    ours = _reward_gradient(lambda r: t_medirl_loss(*parts(r), r, weight), reward0)
    rank_value = float(parts(reward0)[1])
    np.testing.assert_allclose((theirs - medirl_only).numpy(), sign * weight * rank_value / 2, rtol=1e-12)
    added = (ours - medirl_only).reshape(2, -1)
    assert added[0, [7, 4, 1]].lt(0).all() and added[1, [7, 6]].gt(0).all()  # descent raises the better path
    untouched = [c for c in range(9) if c not in (7, 4, 1)]
    assert added[0, untouched].abs().max() == 0
    for mode_ in (mode, "autograd"):  # the value itself is the same in every mode
        assert float(t_medirl_loss(*parts(reward0), reward0, weight, mode_)) == pytest.approx(
            float(sum(v * w for v, w in zip(parts(reward0), (1.0, weight), strict=True))))
    with pytest.raises(ConfigError, match="ranking_gradient must be one of .* got 'detached'"):
        t_medirl_loss(*parts(reward0), reward0, weight, "detached")
