"""The exit objective (solonav.mdp.planning.plan_to_exit) against brute-force enumeration of every simple path."""

from __future__ import annotations

import numpy as np
import pytest

from solonav.mdp.planning import plan_to_exit, reward_to_cost
from solonav.utils.validation import ConfigError

MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))


def brute_force(cost: np.ndarray, start, exits: np.ndarray, step: float, rest: np.ndarray) -> float:
    """The cheapest start cell + entered cells + leaving cost over every simple 4-connected path to an exit."""
    h, w = cost.shape
    best = np.inf

    def walk(cell, total, seen):
        nonlocal best
        if exits[cell]:
            best = min(best, total + step + rest[cell])
        for dr, dc in MOVES:
            nxt = (cell[0] + dr, cell[1] + dc)
            if 0 <= nxt[0] < h and 0 <= nxt[1] < w and nxt not in seen:
                walk(nxt, total + step + cost[nxt], seen | {nxt})

    walk(start, cost[start], {start})
    return best


def path_cost(cost, path, step, rest) -> float:
    return cost[path[0]] + sum(step + cost[c] for c in path[1:]) + step + rest[path[-1]]


def random_exits(rng: np.random.Generator, h: int, w: int):
    """A random exit problem on an h x w grid: exits (at least one), start cell, step cost, exit costs."""
    exits = rng.random((h, w)) < 0.3
    exits[rng.integers(h), rng.integers(w)] = True
    start = (int(rng.integers(h)), int(rng.integers(w)))
    return exits, start, float(rng.choice([0.1, 0.5, 2.0])), rng.random((h, w)) * 2


@pytest.mark.parametrize("seed", range(40))
def test_exit_plan_is_the_cheapest_path_and_ends_at_an_exit(seed):
    rng = np.random.default_rng(seed)
    h, w = (int(n) for n in rng.integers(2, 4, size=2))
    reward = rng.normal(size=(h, w))
    exits, start, step, rest = random_exits(rng, h, w)
    plan = plan_to_exit(reward, start, exits, step_cost=step, exit_cost=rest)
    cost = reward_to_cost(reward)
    expected = brute_force(cost, start, exits, step, rest)
    assert plan.path[0] == start and exits[plan.path[-1]]
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(plan.path, plan.path[1:], strict=False))
    assert path_cost(cost, plan.path, step, rest) == pytest.approx(expected)
    assert plan.value[start] == pytest.approx(expected)


def test_a_constant_or_a_positive_factor_on_the_reward_leaves_the_plan_unchanged():
    rng = np.random.default_rng(3)
    for _ in range(100):
        h, w = (int(n) for n in rng.integers(2, 9, size=2))
        reward = rng.normal(size=(h, w))
        exits = np.zeros((h, w), bool)
        exits[0] = True
        start = (h - 1, w // 2)
        base = plan_to_exit(reward, start, exits)
        level, scale = float(rng.uniform(-50, 50)), float(rng.uniform(0.01, 100))
        assert plan_to_exit(reward + level, start, exits).path == base.path
        assert plan_to_exit(scale * reward + level, start, exits).path == base.path


def test_the_path_goes_around_a_low_reward_wall_and_straight_on_a_flat_map():
    reward = np.zeros((3, 3))
    exits = np.zeros((3, 3), bool)
    exits[0] = True
    assert plan_to_exit(reward, (2, 1), exits).path == [(2, 1), (1, 1), (0, 1)]
    reward[1, 1] = reward[0, 1] = -10.0  # a person ahead: go round on the left (the tie-break order)
    assert plan_to_exit(reward, (2, 1), exits).path == [(2, 1), (2, 0), (1, 0), (0, 0)]


def test_the_old_horizon_objective_sits_on_the_best_cell_the_exit_objective_leaves():
    from solonav.mdp.planning import plan_on_grid

    reward = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # the robot's own cell is best
    exits = np.zeros((3, 3), bool)
    exits[0] = True
    assert plan_on_grid(reward, (2, 1)).path == [(2, 1)]
    assert plan_to_exit(reward, (2, 1), exits).path[-1][0] == 0


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"reward": np.full((2, 2), np.nan)}, "NaN"),
    ({"exits": np.zeros((2, 2), bool)}, "exits"),
    ({"exits": np.ones((3, 3), bool)}, "exits"),
    ({"step_cost": 0.0}, "step_cost"),
    ({"start": (5, 0)}, "start"),
])
def test_bad_input_is_refused_by_name(kwargs, field):
    args = {"reward": np.zeros((2, 2)), "start": (1, 0), "exits": np.ones((2, 2), bool), **kwargs}
    with pytest.raises(ConfigError, match=field):
        plan_to_exit(args.pop("reward"), args.pop("start"), args.pop("exits"), **args)
