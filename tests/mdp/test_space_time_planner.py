"""The space-time objective (solonav.mdp.planning.plan_in_space_time) against brute-force enumeration of every
sequence of moves and waits, then every simple path on the last slice."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from solonav.mdp.planning import plan_in_space_time, plan_to_exit, reward_to_cost
from solonav.utils.validation import ConfigError
from tests.mdp.test_exit_planner import brute_force as last_slice_brute_force
from tests.mdp.test_exit_planner import random_exits

STEPS = ((-1, 0), (1, 0), (0, -1), (0, 1), (0, 0))  # four moves and a wait


def brute_force(cost: np.ndarray, start, exits: np.ndarray, step: float, rest: np.ndarray) -> float:
    """The cheapest total over every way through the slices: each step a move or a wait (step cost each), leaving
    from an exit at any slice, or reaching the last slice and going on there along its cheapest simple path."""
    slices, h, w = cost.shape
    best = np.inf
    for steps in itertools.product(range(len(STEPS)), repeat=slices - 1):
        cell, total = start, cost[0][start]
        for k in range(slices):
            if exits[cell]:
                best = min(best, total + step + rest[cell])
            if k == slices - 1:
                best = min(best, total - cost[k][cell] + last_slice_brute_force(cost[k], cell, exits, step, rest))
                break
            dr, dc = STEPS[steps[k]]
            nxt = (cell[0] + dr, cell[1] + dc)
            if not (0 <= nxt[0] < h and 0 <= nxt[1] < w):
                break
            cell, total = nxt, total + step + cost[k + 1][nxt]
    return best


def path_cost(cost, path, step, rest) -> float:
    """A space-time path's total: one slice per cell up to the last slice, which the rest of the path stays on."""
    last = len(cost) - 1
    total = cost[0][path[0]]
    for i, cell in enumerate(path[1:], start=1):
        total += step + cost[min(i, last)][cell]
    return total + step + rest[path[-1]]


@pytest.mark.parametrize("seed", range(30))
def test_space_time_plan_is_the_cheapest_way_through_the_slices(seed):
    rng = np.random.default_rng(seed)
    slices = int(rng.integers(1, 5))
    h, w = (int(n) for n in rng.integers(2, 4, size=2))
    rewards = rng.normal(size=(slices, h, w))
    exits, start, step, rest = random_exits(rng, h, w)
    plan = plan_in_space_time(rewards, start, exits, step_cost=step, exit_cost=rest)
    cost = reward_to_cost(rewards)
    expected = brute_force(cost, start, exits, step, rest)
    assert plan.path[0] == start and exits[plan.path[-1]]
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) <= 1 for a, b in zip(plan.path, plan.path[1:], strict=False))
    assert path_cost(cost, plan.path, step, rest) == pytest.approx(expected)
    assert plan.value[start] == pytest.approx(expected)
    assert plan.values.shape == (slices, h, w)


def test_one_slice_is_the_exit_objective():
    rng = np.random.default_rng(7)
    for _ in range(50):
        reward = rng.normal(size=(4, 5))
        exits = np.zeros((4, 5), bool)
        exits[0] = True
        start = (3, 2)
        assert plan_in_space_time(reward[None], start, exits).path == plan_to_exit(reward, start, exits).path


def test_a_constant_or_a_positive_factor_on_the_rewards_leaves_the_plan_unchanged():
    rng = np.random.default_rng(4)
    for _ in range(100):
        rewards = rng.normal(size=(int(rng.integers(2, 6)), 3, 3))
        exits = np.zeros((3, 3), bool)
        exits[0] = True
        base = plan_in_space_time(rewards, (2, 1), exits)
        level, scale = float(rng.uniform(-50, 50)), float(rng.uniform(0.01, 100))
        assert plan_in_space_time(rewards + level, (2, 1), exits).path == base.path
        assert plan_in_space_time(scale * rewards + level, (2, 1), exits).path == base.path


def test_it_waits_for_a_person_crossing_ahead_and_then_goes_straight():
    """A person passes through the cell ahead at steps 1 and 2: the straight path waits twice, which beats the
    detour (four moves); a time-free plan on the first slice cannot wait."""
    rewards = np.zeros((4, 3, 3))
    rewards[1, 1, 1] = rewards[2, 1, 1] = -20.0  # the cell ahead is taken while the person crosses it
    rewards[:, :, 0] = rewards[:, :, 2] = -1.0  # the sides are worse than the middle (e.g. far from the path)
    exits = np.zeros((3, 3), bool)
    exits[0] = True
    plan = plan_in_space_time(rewards, (2, 1), exits, step_cost=0.1)
    assert plan.path == [(2, 1), (2, 1), (2, 1), (1, 1), (0, 1)]
    assert plan_to_exit(rewards[0], (2, 1), exits).path == [(2, 1), (1, 1), (0, 1)]


def test_bad_input_is_refused_by_name():
    exits = np.ones((2, 2), bool)
    with pytest.raises(ConfigError, match="rewards"):
        plan_in_space_time(np.zeros((2, 2)), (0, 0), exits)
    with pytest.raises(ConfigError, match="NaN"):
        plan_in_space_time(np.full((2, 2, 2), np.nan), (0, 0), exits)
    with pytest.raises(ConfigError, match="exits"):
        plan_in_space_time(np.zeros((2, 2, 2)), (0, 0), np.zeros((2, 2), bool))
    with pytest.raises(ConfigError, match="exit_cost"):
        plan_in_space_time(np.zeros((2, 2, 2)), (0, 0), exits, exit_cost=np.zeros(3))
