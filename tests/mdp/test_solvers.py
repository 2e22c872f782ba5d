"""Grid-MDP solvers against brute-force enumeration of every action sequence."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from solonav.mdp import (
    GridMDP,
    best_path,
    expected_svf,
    hard_value_iteration,
    path_log_likelihood,
    soft_value_iteration,
)
from solonav.utils.validation import ConfigError


def enumerate_paths(mdp: GridMDP, start: int, horizon: int):
    """Every action sequence of length ``horizon`` from ``start``, as its cell path (T + 1 cells)."""
    succ = mdp.successors()
    for actions in itertools.product(range(mdp.n_actions), repeat=horizon):
        path = [start]
        for a in actions:
            path.append(int(succ[path[-1], a]))
        yield actions, path


def brute_force_svf(mdp: GridMDP, reward: np.ndarray, start: int, horizon: int) -> np.ndarray:
    r = reward.reshape(-1)
    paths = [p for _, p in enumerate_paths(mdp, start, horizon)]
    returns = np.array([r[p].sum() for p in paths])
    weights = np.exp(returns - returns.max())
    weights /= weights.sum()
    svf = np.zeros(mdp.n_states)
    for w, p in zip(weights, paths, strict=True):
        np.add.at(svf, p, w)
    return svf


@pytest.mark.parametrize(("height", "width", "diagonals", "horizon", "start"),
                         [(3, 3, False, 5, 7), (4, 4, False, 5, 13), (3, 3, True, 4, 4), (4, 4, True, 4, 0),
                          (3, 4, False, 5, 10)])
def test_svf_matches_brute_force(height, width, diagonals, horizon, start):
    mdp = GridMDP(height, width, diagonals)
    rng = np.random.default_rng(height * 10 + width + horizon)
    reward = rng.normal(0, 1.0, (height, width))
    policy = soft_value_iteration(mdp, torch.tensor(reward), horizon=horizon)
    svf = expected_svf(mdp, policy, start)[0].numpy()
    np.testing.assert_allclose(svf, brute_force_svf(mdp, reward, start, horizon), atol=1e-9, rtol=0)
    assert svf.sum() == pytest.approx(horizon + 1)


def test_batched_maps_are_independent():
    mdp = GridMDP(3, 3)
    rng = np.random.default_rng(0)
    rewards = rng.normal(size=(4, 3, 3))
    starts = torch.tensor([7, 0, 4, 8])
    batched = expected_svf(mdp, soft_value_iteration(mdp, torch.tensor(rewards), horizon=4), starts).numpy()
    for b in range(4):
        single = expected_svf(mdp, soft_value_iteration(mdp, torch.tensor(rewards[b]), horizon=4), int(starts[b]))
        np.testing.assert_allclose(batched[b], single[0].numpy(), atol=1e-12)


def test_policy_probabilities_match_brute_force_path_distribution():
    mdp = GridMDP(3, 3)
    reward = np.random.default_rng(1).normal(size=(3, 3))
    policy = soft_value_iteration(mdp, torch.tensor(reward), horizon=3)
    r = reward.reshape(-1)
    seqs = list(enumerate_paths(mdp, 7, 3))
    returns = np.array([r[p].sum() for _, p in seqs])
    probs = np.exp(returns - np.logaddexp.reduce(returns))
    for (actions, path), prob in zip(seqs[:50], probs[:50], strict=True):
        logp = sum(float(policy.log_pi[t, 0, path[t], a]) for t, a in enumerate(actions))
        assert np.exp(logp) == pytest.approx(prob, abs=1e-12)
    assert float(policy.value[0, 7]) == pytest.approx(np.logaddexp.reduce(returns), abs=1e-10)


def test_log_likelihood_gradient_is_svf_difference():
    mdp = GridMDP(4, 4)
    horizon = 5
    reward = torch.tensor(np.random.default_rng(2).normal(size=(4, 4)), requires_grad=True)
    demo = torch.tensor([[13, 9, 5, 6, 2, 2]])  # up, up, right, up, stay
    policy = soft_value_iteration(mdp, reward, horizon=horizon)
    loglik = path_log_likelihood(mdp, policy, demo).sum()
    (grad,) = torch.autograd.grad(loglik, reward)
    mu_demo = torch.zeros(16, dtype=torch.float64).index_add(0, demo[0], torch.ones(6, dtype=torch.float64))
    with torch.no_grad():
        mu_expected = expected_svf(mdp, soft_value_iteration(mdp, reward, horizon=horizon), 13)[0]
    np.testing.assert_allclose(grad.reshape(-1).numpy(), (mu_demo - mu_expected).numpy(), atol=1e-10)


def test_log_likelihood_gradient_matches_finite_differences():
    mdp = GridMDP(3, 3, diagonals=True)
    base = np.random.default_rng(3).normal(size=(3, 3))
    demo = torch.tensor([[7, 3, 0, 1, 2]])

    def f(r: np.ndarray) -> float:
        policy = soft_value_iteration(mdp, torch.tensor(r), horizon=4)
        return float(path_log_likelihood(mdp, policy, demo).sum())

    reward = torch.tensor(base, requires_grad=True)
    (grad,) = torch.autograd.grad(path_log_likelihood(mdp, soft_value_iteration(mdp, reward, horizon=4), demo).sum(),
                                  reward)
    eps = 1e-6
    numeric = np.zeros_like(base)
    for idx in np.ndindex(base.shape):
        up, down = base.copy(), base.copy()
        up[idx] += eps
        down[idx] -= eps
        numeric[idx] = (f(up) - f(down)) / (2 * eps)
    np.testing.assert_allclose(grad.numpy(), numeric, atol=1e-6)


def test_path_likelihood_sums_over_actions_with_the_same_cell():
    mdp = GridMDP(3, 3)
    policy = soft_value_iteration(mdp, torch.zeros(3, 3, dtype=torch.float64), horizon=1)
    # From the bottom-left corner, "down", "left" and "stay" all stay put: 3 of 5 uniform actions.
    assert float(path_log_likelihood(mdp, policy, torch.tensor([[6, 6]])).exp()) == pytest.approx(3 / 5)
    with pytest.raises(ConfigError, match="not a single move"):
        path_log_likelihood(mdp, policy, torch.tensor([[6, 2]]))


def test_finite_horizon_best_path_is_the_highest_return_path():
    for seed in range(5):
        mdp = GridMDP(4, 4)
        reward = np.random.default_rng(seed).normal(size=(4, 4))
        horizon = 5
        sol = hard_value_iteration(mdp, torch.tensor(reward), horizon=horizon, gamma=1.0)
        r = reward.reshape(-1)
        best_return = max(r[p].sum() for _, p in enumerate_paths(mdp, 13, horizon))
        assert float(sol.value[0, 13]) == pytest.approx(best_return, abs=1e-12)


def test_discounted_hard_vi_is_a_bellman_fixed_point_and_path_reaches_the_goal():
    mdp = GridMDP(5, 5)
    reward = -np.ones((5, 5))
    reward[0, 4] = 0.0  # the goal cell: top right
    sol = hard_value_iteration(mdp, torch.tensor(reward), gamma=0.9, tol=1e-12)
    assert sol.converged
    v = sol.value[0].numpy()
    succ = mdp.successors()
    np.testing.assert_allclose(v, reward.reshape(-1) + 0.9 * v[succ].max(axis=1), atol=1e-10)
    path = best_path(mdp, sol, mdp.cell(4, 0))
    assert path[-1] == mdp.cell(0, 4)
    assert len(path) == 9  # 4 up + 4 right: a shortest path
    assert mdp.path_is_feasible(path)


def test_iteration_cap_is_reported():
    mdp = GridMDP(8, 8)
    reward = np.zeros((8, 8))
    reward[0, 0] = 1.0
    sol = hard_value_iteration(mdp, torch.tensor(reward), gamma=0.999, tol=1e-15, max_iter=3)
    assert sol.iterations == 3 and not sol.converged


def test_stationary_soft_policy_and_its_svf():
    mdp = GridMDP(3, 3)
    reward = torch.tensor(np.random.default_rng(4).normal(size=(2, 3, 3)))
    policy = soft_value_iteration(mdp, reward, gamma=0.9)
    assert policy.stationary
    np.testing.assert_allclose(policy.log_pi.exp().sum(-1).numpy(), 1.0, atol=1e-12)
    svf = expected_svf(mdp, policy, torch.tensor([7, 7]), horizon=6)
    np.testing.assert_allclose(svf.sum(-1).numpy(), 7.0)


def test_start_distribution():
    mdp = GridMDP(3, 3)
    policy = soft_value_iteration(mdp, torch.zeros(3, 3, dtype=torch.float64), horizon=2)
    dist = torch.full((9,), 1 / 9, dtype=torch.float64)
    svf = expected_svf(mdp, policy, dist)
    assert float(svf.sum()) == pytest.approx(3.0)
    with pytest.raises(ConfigError, match="sum to 1"):
        expected_svf(mdp, policy, torch.full((9,), 0.5, dtype=torch.float64))


@pytest.mark.parametrize(("kwargs", "message"), [({"horizon": None, "gamma": 1.0}, "gamma < 1"),
                                                 ({"horizon": -1}, "horizon"), ({"gamma": 1.5}, "gamma")])
def test_bad_solver_arguments(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        soft_value_iteration(GridMDP(3, 3), torch.zeros(3, 3), **kwargs)


def test_bad_rewards_are_refused():
    mdp = GridMDP(3, 3)
    with pytest.raises(ConfigError, match="shape"):
        soft_value_iteration(mdp, torch.zeros(4, 4), horizon=2)
    with pytest.raises(ConfigError, match="NaN"):
        soft_value_iteration(mdp, torch.full((3, 3), float("nan")), horizon=2)
    with pytest.raises(ConfigError, match="mdp.height"):
        GridMDP(0, 3)
    with pytest.raises(ConfigError, match="start cells"):
        expected_svf(mdp, soft_value_iteration(mdp, torch.zeros(3, 3), horizon=2), 9)


@pytest.mark.parametrize(("height", "width", "diagonals"), [(3, 3, False), (6, 5, False), (4, 7, True)])
def test_fast_grid_planner_agrees_with_the_batched_solver(height, width, diagonals):
    from solonav.mdp.planning import plan_on_grid

    mdp = GridMDP(height, width, diagonals)
    for seed in range(4):
        reward = np.random.default_rng(seed).normal(size=(height, width))
        horizon = height + width
        sol = hard_value_iteration(mdp, torch.tensor(reward), horizon=horizon, gamma=1.0)
        plan = plan_on_grid(reward, (height - 1, width // 2), horizon=horizon, diagonals=diagonals)
        np.testing.assert_allclose(plan.value.reshape(-1), sol.value[0].numpy(), atol=1e-12)
        states = [r * width + c for r, c in plan.path]
        assert mdp.path_is_feasible(states)
        # The path's return plus staying at its last cell for the remaining steps is the optimal return.
        r = reward.reshape(-1)
        ret = r[states].sum() + r[states[-1]] * (horizon + 1 - len(states))
        assert ret == pytest.approx(float(sol.value[0, states[0]]), abs=1e-9)


def test_fast_grid_planner_heads_for_the_best_cell():
    from solonav.mdp.planning import plan_on_grid

    reward = -np.ones((5, 5))
    reward[0, 4] = 0.0
    plan = plan_on_grid(reward, (4, 0))
    assert plan.path[0] == (4, 0) and plan.path[-1] == (0, 4) and len(plan.path) == 9
    with pytest.raises(ConfigError, match="outside"):
        plan_on_grid(reward, (5, 0))
    with pytest.raises(ConfigError, match="NaN"):
        plan_on_grid(np.full((2, 2), np.nan), (0, 0))


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_fast_grid_planner_ignores_the_reward_level(gamma):
    """Every plan is horizon + 1 cells long (staying counts), so a per-map constant c adds the same
    c * sum_t gamma^t to every plan: the path cannot change and the values shift by exactly that."""
    from solonav.mdp.planning import plan_on_grid

    rng = np.random.default_rng(7)
    for _ in range(50):
        height, width = (int(n) for n in rng.integers(2, 8, size=2))
        reward = rng.normal(size=(height, width))
        start = (int(rng.integers(height)), int(rng.integers(width)))
        level = float(rng.choice([-5.0, -0.5, 0.75, 4.0]))
        base, shifted = plan_on_grid(reward, start, gamma=gamma), plan_on_grid(reward + level, start, gamma=gamma)
        assert shifted.path == base.path
        horizon = height + width
        np.testing.assert_allclose(shifted.value - base.value, level * sum(gamma**t for t in range(horizon + 1)),
                                   atol=1e-9)
