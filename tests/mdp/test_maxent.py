"""The exponential-domain visitation and log-partition (mdp.maxent) against the log-domain reference, brute-force
enumeration and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from solonav.mdp import GridMDP, expected_svf, maxent, soft_log_partition, soft_value_iteration, soft_visitation
from solonav.utils.validation import ConfigError
from tests.mdp.test_solvers import brute_force_svf, enumerate_paths


def random_batch(mdp: GridMDP, batch: int, max_horizon: int, seed: int, scale: float = 2.0):
    rng = np.random.default_rng(seed)
    reward = torch.tensor(rng.normal(0.0, scale, (batch, mdp.height, mdp.width)))
    starts = torch.tensor(rng.integers(0, mdp.n_states, batch))
    horizons = torch.tensor(rng.integers(0, max_horizon + 1, batch))
    return reward, starts, horizons


@pytest.mark.parametrize(("height", "width", "diagonals", "batch", "max_horizon"),
                         [(3, 3, False, 6, 6), (4, 5, False, 5, 12), (7, 7, True, 4, 15), (31, 31, False, 3, 39),
                          (1, 6, False, 3, 8), (5, 1, True, 2, 8)])
def test_equals_the_log_domain_reference_on_random_rewards(height, width, diagonals, batch, max_horizon):
    mdp = GridMDP(height, width, diagonals)
    reward, starts, horizons = random_batch(mdp, batch, max_horizon, seed=height * 100 + width)
    fast = soft_visitation(mdp, reward, starts, horizons)
    reference = soft_visitation(mdp, reward, starts, horizons, domain="log")
    np.testing.assert_allclose(fast.numpy(), reference.numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fast.sum(-1).numpy(), (horizons + 1).double().numpy(), rtol=1e-12)
    values = soft_log_partition(mdp, reward, starts, horizons)
    np.testing.assert_allclose(values.numpy(), soft_log_partition(mdp, reward, starts, horizons, domain="log").numpy(),
                               rtol=1e-12, atol=1e-10)


def test_per_map_horizons_equal_separate_full_solves():
    mdp = GridMDP(4, 4)
    reward, starts, horizons = random_batch(mdp, 5, 7, seed=3)
    fast = soft_visitation(mdp, reward, starts, horizons)
    for b in range(5):
        policy = soft_value_iteration(mdp, reward[b], horizon=int(horizons[b]))
        np.testing.assert_allclose(fast[b].numpy(), expected_svf(mdp, policy, int(starts[b]))[0].numpy(), atol=1e-12)
        assert float(soft_log_partition(mdp, reward[b:b + 1], starts[b:b + 1], horizons[b:b + 1])[0]) == \
            pytest.approx(float(policy.value[0, starts[b]]), abs=1e-10)


@pytest.mark.parametrize(("height", "width", "diagonals", "horizon", "start"),
                         [(3, 3, False, 5, 7), (3, 4, False, 5, 10), (3, 3, True, 4, 0)])
def test_matches_brute_force_enumeration(height, width, diagonals, horizon, start):
    mdp = GridMDP(height, width, diagonals)
    reward = np.random.default_rng(horizon + start).normal(0.0, 1.5, (height, width))
    svf = soft_visitation(mdp, reward[None], [start], [horizon])[0].numpy()
    np.testing.assert_allclose(svf, brute_force_svf(mdp, reward, start, horizon), atol=1e-10)
    returns = [reward.reshape(-1)[path].sum() for _, path in enumerate_paths(mdp, start, horizon)]
    assert float(soft_log_partition(mdp, reward[None], [start], [horizon])[0]) == \
        pytest.approx(np.logaddexp.reduce(returns), abs=1e-10)


def test_maps_whose_numbers_leave_the_doubles_are_solved_in_the_log_domain(monkeypatch):
    """A cell 2000 below the rest underflows exp(r - max r); a range of 60 over 39 moves underflows Y. Only those
    maps go to the log domain, and every map equals the reference."""
    mdp = GridMDP(31, 31)
    reward, starts, horizons = random_batch(mdp, 4, 39, seed=5, scale=0.5)
    horizons[:] = 39
    reward[1, 0, 0] = -2000.0
    reward[2] = torch.linspace(-30.0, 30.0, 31)[:, None].expand(31, 31)  # far rows 60 below the near ones
    starts[2] = mdp.cell(30, 15)
    redone = []
    original = maxent._log_visitation

    def spy(mdp_, r, s, h, succ):
        redone.append(len(r))
        return original(mdp_, r, s, h, succ)

    monkeypatch.setattr(maxent, "_log_visitation", spy)
    fast = soft_visitation(mdp, reward, starts, horizons)
    assert redone == [2]
    reference = original(mdp, reward.reshape(4, -1), starts.numpy(), horizons.numpy(), mdp.successors_torch())
    np.testing.assert_allclose(fast.numpy(), reference.numpy(), rtol=1e-10, atol=1e-12)
    assert torch.isfinite(soft_log_partition(mdp, reward, starts, horizons)).all()
    np.testing.assert_allclose(soft_log_partition(mdp, reward, starts, horizons).numpy(),
                               soft_log_partition(mdp, reward, starts, horizons, domain="log").numpy(), rtol=1e-12)


def test_a_horizon_too_long_for_the_exponential_domain_and_a_large_reward_level():
    mdp = GridMDP(3, 3)
    reward = torch.tensor(np.random.default_rng(6).normal(size=(2, 3, 3)))
    long = soft_visitation(mdp, reward, [4, 0], [420, 3])  # 5^420 > 1e280: all in the log domain
    np.testing.assert_allclose(long.sum(-1).numpy(), [421, 4])
    np.testing.assert_allclose(long.numpy(), soft_visitation(mdp, reward, [4, 0], [420, 3], domain="log").numpy())
    level = soft_visitation(mdp, reward + 1e4, [4, 0], [6, 3])  # the level does not change the policy
    np.testing.assert_allclose(level.numpy(), soft_visitation(mdp, reward, [4, 0], [6, 3]).numpy(), atol=1e-9)


def test_log_partition_gradient_is_the_visitation_and_matches_finite_differences():
    mdp = GridMDP(3, 4)
    reward, starts, horizons = random_batch(mdp, 3, 5, seed=7)
    reward.requires_grad_(True)
    (grad,) = torch.autograd.grad(soft_log_partition(mdp, reward, starts, horizons).sum(), reward)
    visits = soft_visitation(mdp, reward, starts, horizons)
    np.testing.assert_allclose(grad.reshape(3, -1).numpy(), visits.numpy(), atol=1e-12)
    eps = 1e-6
    for b, cell in ((0, 5), (1, 0), (2, 11)):
        bumped = reward.detach().clone().reshape(3, -1)
        bumped[b, cell] += eps
        up = soft_log_partition(mdp, bumped, starts, horizons)[b]
        bumped[b, cell] -= 2 * eps
        down = soft_log_partition(mdp, bumped, starts, horizons)[b]
        assert float(up - down) / (2 * eps) == pytest.approx(float(visits[b, cell]), abs=1e-6)


def test_another_successor_table_is_used_as_given():
    mdp = GridMDP(3, 3)
    reward, starts, horizons = random_batch(mdp, 2, 4, seed=8)
    permuted = mdp.successors_torch()[:, [4, 3, 2, 1, 0]]  # the same moves in another order
    np.testing.assert_allclose(soft_visitation(mdp, reward, starts, horizons, successors=permuted).numpy(),
                               soft_visitation(mdp, reward, starts, horizons).numpy(), atol=1e-13)
    stay_only = torch.arange(9)[:, None].expand(9, 5).contiguous()
    visits = soft_visitation(mdp, reward, starts, horizons, successors=stay_only)
    expected = torch.zeros(2, 9, dtype=torch.float64)
    expected[torch.arange(2), starts] = (horizons + 1).double()
    np.testing.assert_allclose(visits.numpy(), expected.numpy(), atol=1e-12)


def test_transition_counts_and_successors_are_built_once_per_mdp():
    mdp = GridMDP(4, 3, diagonals=True)
    counts = mdp.transition_counts()
    assert counts is mdp.transition_counts()
    np.testing.assert_array_equal(counts.sum(1).A1, np.full(12, 9.0))
    assert abs(counts - counts.T).max() == 0  # every move has its reverse
    table = mdp.successors()
    table[:] = 0  # a caller's copy: the MDP keeps its own
    assert mdp.successors()[5, 0] == 2 and not np.array_equal(mdp.successors(), table)


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(starts=[9, 0]), r"starts must be 2 cell indices in \[0, 9\), got \[9, 0\]"),
    (dict(starts=[0]), r"starts must be 2 cell indices"),
    (dict(horizons=[3, -1]), r"horizons must be 2 non-negative move counts, got \[3, -1\]"),
    (dict(reward=torch.zeros(2, 3, 4)), r"reward must be \[B, 3, 3\] or \[B, 9\], got shape \(2, 3, 4\)"),
    (dict(reward=torch.full((2, 3, 3), float("nan"))), "reward contains NaN"),
    (dict(domain="exp"), r"domain must be one of \['auto', 'log'\], got 'exp'"),
])
def test_bad_input_is_refused_by_name(kwargs, message):
    args = dict(reward=torch.zeros(2, 3, 3), starts=[0, 4], horizons=[3, 2])
    domain = kwargs.pop("domain", "auto")
    args.update(kwargs)
    for solve in (soft_visitation, soft_log_partition):
        with pytest.raises(ConfigError, match=message):
            solve(GridMDP(3, 3), args["reward"], args["starts"], args["horizons"], domain=domain)


def test_the_public_sparse_products_give_the_same_results(monkeypatch):
    """Without scipy's private matvec kernels (a scipy that moved them) the public products are used."""
    mdp = GridMDP(5, 4)
    reward, starts, horizons = random_batch(mdp, 3, 9, seed=9)
    direct = soft_visitation(mdp, reward, starts, horizons)
    monkeypatch.setattr(maxent, "csr_matvec", None)
    np.testing.assert_allclose(soft_visitation(mdp, reward, starts, horizons).numpy(), direct.numpy(), rtol=1e-14,
                               atol=1e-15)


def test_a_start_whose_exponential_values_underflow_to_zero_is_solved_without_warnings():
    mdp = GridMDP(3, 3)
    reward = torch.zeros(2, 3, 3, dtype=torch.float64)
    reward[0] = -1e4
    reward[0, 0, 0] = 0.0  # exp(r - max r) is 0 everywhere but in cell 0, so Y_1 is 0 at the start cell 7
    with np.errstate(divide="raise", invalid="raise", over="raise"):
        visits = soft_visitation(mdp, reward, [7, 7], [1, 3])
        values = soft_log_partition(mdp, reward, [7, 7], [1, 3])
    np.testing.assert_allclose(visits.numpy(), soft_visitation(mdp, reward, [7, 7], [1, 3], domain="log").numpy(),
                               atol=1e-12)
    assert torch.isfinite(values).all() and float(values[0]) == pytest.approx(-2e4 + np.log(5))
