"""Learn a known reward on synthetic grid worlds with solonav's generic IRL entry point, and measure it.

Each world is a grid of random features (C channels per cell); the true reward is a fixed function of them (a
linear part plus one product of two features, so a per-cell MLP is needed to fit it exactly). Demonstrations are
paths of ``horizon`` moves (stay or a 4-neighbour) drawn from the true reward's maximum-entropy policy, from a
random start. :func:`solonav.irl.fit_reward` then trains plain MEDIRL on the feature maps and paths alone (no
labels, no robot).

Score: the expected value difference (EVD) on held-out worlds, in true reward: the best path's true return minus
the true return of the policy that is optimal for the learned reward (ties broken uniformly at random), from the
same start over the same horizon. 0 means the learned reward leads where the true one does. References: a zero
reward (every path ties: a uniformly random walk) and a random reward.

    .venv/bin/python examples/gridworld_irl.py            # 400 worlds of 8 x 8, about a minute on one core
    .venv/bin/python examples/gridworld_irl.py --quick    # a small version (the test runs it)
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from solonav.irl import TrainConfig, fit_reward
from solonav.mdp import GridMDP, soft_value_iteration

WEIGHTS = np.array([2.0, -1.5, 1.0, 0.0])  # the true reward's linear part; channel 3 matters only in the product


def true_reward(features: np.ndarray) -> np.ndarray:
    """r = w . phi + 1.5 phi_2 phi_3 per cell, for features [N, C, H, W] -> [N, H, W]."""
    return np.einsum("c,nchw->nhw", WEIGHTS, features) + 1.5 * features[:, 2] * features[:, 3]


def make_worlds(n: int, size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random features [n, 4, size, size] in [0, 1) and a start cell per world."""
    return rng.random((n, len(WEIGHTS), size, size)).astype(np.float32), rng.integers(0, size * size, n)


def demonstrate(mdp: GridMDP, reward: np.ndarray, starts: np.ndarray, horizon: int,
                rng: np.random.Generator) -> list[np.ndarray]:
    """One path of ``horizon`` moves per world, drawn from the reward's maximum-entropy (soft-optimal) policy."""
    policy = soft_value_iteration(mdp, torch.as_tensor(reward, dtype=torch.float64), horizon=horizon)
    pi = policy.log_pi.exp().numpy()  # [T, B, S, A]
    succ = mdp.successors()
    state = starts.copy()
    paths = [state.copy()]
    for t in range(horizon):
        p = pi[t, np.arange(len(starts)), state]  # [B, A]
        actions = (rng.random(len(starts))[:, None] > np.cumsum(p, axis=1)).sum(axis=1).clip(0, p.shape[1] - 1)
        state = succ[state, actions]
        paths.append(state.copy())
    return list(np.stack(paths, axis=1))


def optimal_policy_value(mdp: GridMDP, plan_reward: np.ndarray, value_reward: np.ndarray, starts: np.ndarray,
                         horizon: int) -> np.ndarray:
    """Expected return under ``value_reward`` of the policy optimal for ``plan_reward`` (undiscounted, the start
    cell included), ties among best actions broken uniformly: [B]."""
    succ = mdp.successors()
    plan = plan_reward.reshape(len(starts), -1).astype(np.float64)
    true = value_reward.reshape(len(starts), -1).astype(np.float64)
    v_plan, v_true = plan.copy(), true.copy()  # values with k moves to go, k = 0
    for _ in range(horizon):
        q_plan = v_plan[:, succ]  # [B, S, A]
        best = q_plan.max(axis=2, keepdims=True)
        tied = q_plan >= best - 1e-9 * np.maximum(1.0, np.abs(best))
        v_true = true + (v_true[:, succ] * tied).sum(axis=2) / tied.sum(axis=2)
        v_plan = plan + best[..., 0]
    return v_true[np.arange(len(starts)), starts]


def run(maps: int = 400, test_maps: int = 100, size: int = 8, horizon: int = 10, steps: int = 400,
        seed: int = 0) -> dict:
    """Train on ``maps`` worlds, score on ``test_maps`` others: the EVD of the learned, zero and random rewards."""
    rng = np.random.default_rng(seed)
    mdp = GridMDP(size, size)
    features, starts = make_worlds(maps, size, rng)
    paths = demonstrate(mdp, true_reward(features), starts, horizon, rng)
    config = TrainConfig(ranking=False, steps=steps, pairs_per_step=16, lr=1e-2, weight_decay=0.0,
                         hidden=(16, 16), seed=seed, eval_every=steps)
    result = fit_reward(features, paths, config=config)

    test_features, test_starts = make_worlds(test_maps, size, rng)
    truth = true_reward(test_features)
    with torch.no_grad():
        learned = result.net(torch.from_numpy(test_features)).double().numpy()
    best = optimal_policy_value(mdp, truth, truth, test_starts, horizon)

    def evd(plan_reward: np.ndarray) -> float:
        return float(np.mean(best - optimal_policy_value(mdp, plan_reward, truth, test_starts, horizon)))

    return {"worlds": maps, "test_worlds": test_maps, "grid": f"{size}x{size}", "horizon": horizon, "steps": steps,
            "evd_learned": evd(learned), "evd_zero_reward": evd(np.zeros_like(truth)),
            "evd_random_reward": evd(rng.normal(size=truth.shape)), "evd_true_reward": evd(truth),
            "mean_best_return": float(best.mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", type=int, default=400)
    parser.add_argument("--size", type=int, default=8)
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="100 worlds of 6 x 6, 150 steps")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.quick:
        figures = run(maps=100, test_maps=50, size=6, horizon=8, steps=150, seed=args.seed)
    else:
        figures = run(args.maps, 100, args.size, args.horizon, args.steps, args.seed)
    print(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
