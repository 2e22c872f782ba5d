"""MaxEnt on the time-expanded grid (solonav.mdp.space_time) against brute-force enumeration of every action
sequence, the time-free solver on a constant stack, and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from solonav.mdp import GridMDP, soft_log_partition, soft_visitation
from solonav.mdp.space_time import (
    space_time_log_partition,
    space_time_visitation,
    timed_path_log_likelihoods,
    timed_path_returns,
)
from solonav.utils.validation import ConfigError
from tests.mdp.test_solvers import enumerate_paths as enumerate_action_paths


def enumerate_paths(mdp: GridMDP, start: int, moves: int):
    """Every action sequence of ``moves`` actions from ``start``, as its state path (a move off the grid stays)."""
    return (path for _, path in enumerate_action_paths(mdp, start, moves))


def brute_force(mdp: GridMDP, reward: np.ndarray, start: int, moves: int) -> tuple[float, np.ndarray]:
    """log Z and the expected visits [K, S] by summing over every action sequence."""
    paths = list(enumerate_paths(mdp, start, moves))
    returns = np.array([sum(reward[t, s] for t, s in enumerate(p)) for p in paths])
    log_z = float(np.logaddexp.reduce(returns))
    weights = np.exp(returns - log_z)
    visits = np.zeros_like(reward)
    for w, p in zip(weights, paths, strict=True):
        for t, s in enumerate(p):
            visits[t, s] += w
    return log_z, visits


@pytest.mark.parametrize("seed", range(12))
def test_log_partition_and_visitation_match_every_action_sequence(seed):
    rng = np.random.default_rng(seed)
    mdp = GridMDP(int(rng.integers(1, 4)), int(rng.integers(2, 4)), diagonals=bool(seed % 3 == 0))
    slices = 4
    rewards = rng.normal(size=(3, slices, mdp.n_states)) * 2
    starts = rng.integers(mdp.n_states, size=3)
    horizons = np.array([0, 2, 3]) if mdp.diagonals else rng.integers(0, slices, size=3)
    log_z = space_time_log_partition(mdp, torch.tensor(rewards), starts, horizons)
    visits = space_time_visitation(mdp, torch.tensor(rewards), starts, horizons)
    for b in range(3):
        expected_z, expected_visits = brute_force(mdp, rewards[b], int(starts[b]), int(horizons[b]))
        assert float(log_z[b]) == pytest.approx(expected_z, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(visits[b].numpy(), expected_visits, atol=1e-12)
        assert float(visits[b].sum()) == pytest.approx(horizons[b] + 1)  # one cell per step


def test_a_constant_stack_is_the_time_free_solver():
    rng = np.random.default_rng(5)
    mdp = GridMDP(3, 3)
    maps = torch.tensor(rng.normal(size=(4, 3, 3)))
    starts, horizons = np.array([7, 0, 4, 8]), np.array([1, 3, 5, 6])
    stack = maps[:, None].expand(4, 7, 3, 3)
    free = soft_log_partition(mdp, maps, starts, horizons)
    torch.testing.assert_close(space_time_log_partition(mdp, stack, starts, horizons), free)
    per_step = space_time_visitation(mdp, stack, starts, horizons)
    torch.testing.assert_close(per_step.sum(1), soft_visitation(mdp, maps, starts, horizons).reshape(4, -1))


def test_the_gradient_is_the_finite_difference():
    rng = np.random.default_rng(2)
    mdp = GridMDP(2, 3)
    reward = torch.tensor(rng.normal(size=(2, 4, 6)), requires_grad=True)
    starts, horizons = np.array([0, 5]), np.array([3, 2])
    assert torch.autograd.gradcheck(lambda r: space_time_log_partition(mdp, r, starts, horizons), (reward,))


def test_timed_likelihood_is_the_path_probability_and_waits_count():
    rng = np.random.default_rng(9)
    mdp = GridMDP(2, 2)
    reward = rng.normal(size=(1, 4, 4))
    path = [3, 3, 1, 0]  # wait, up, left
    paths, lengths = torch.tensor([path]), torch.tensor([4])
    log_z, _ = brute_force(mdp, reward[0], 3, 3)
    # Two action sequences give each path that stays in place once (stay, or a move off the grid): count them.
    sequences = sum(1 for p in enumerate_paths(mdp, 3, 3) if p == path)
    expected = np.log(sequences) + sum(reward[0, t, s] for t, s in enumerate(path)) - log_z
    assert float(timed_path_log_likelihoods(mdp, torch.tensor(reward), paths, lengths)[0]) == pytest.approx(expected)
    padded = torch.tensor([[3, 1, -1, -1]])
    assert float(timed_path_returns(mdp, torch.tensor(reward), padded, torch.tensor([2]))[0]) == pytest.approx(
        reward[0, 0, 3] + reward[0, 1, 1])


def test_bad_input_is_refused_by_name():
    mdp = GridMDP(2, 2)
    good = torch.zeros(1, 3, 4)
    with pytest.raises(ConfigError, match="reward must be"):
        space_time_log_partition(mdp, torch.zeros(1, 4), [0], [1])
    with pytest.raises(ConfigError, match="NaN"):
        space_time_log_partition(mdp, torch.full((1, 3, 4), float("nan")), [0], [1])
    with pytest.raises(ConfigError, match="horizons"):
        space_time_log_partition(mdp, good, [0], [3])
    with pytest.raises(ConfigError, match="starts"):
        space_time_log_partition(mdp, good, [4], [1])
    with pytest.raises(ConfigError, match="step 0 goes from cell 0 to 3"):
        timed_path_returns(mdp, good, torch.tensor([[0, 3]]), torch.tensor([2]))


def test_the_likelihoods_of_every_distinct_path_sum_to_one():
    rng = np.random.default_rng(11)
    mdp = GridMDP(2, 3)
    reward = torch.tensor(rng.normal(size=(1, 4, 6)))
    distinct = sorted({tuple(p) for p in enumerate_paths(mdp, 4, 3)})
    paths = torch.tensor(distinct)
    stacked = reward.expand(len(distinct), 4, 6)
    total = torch.exp(timed_path_log_likelihoods(mdp, stacked, paths, torch.full((len(distinct),), 4))).sum()
    assert float(total) == pytest.approx(1.0, abs=1e-12)
