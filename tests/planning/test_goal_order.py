"""Goal ordering: Held-Karp is exact (against brute force), the heuristic is close and takes over past the cut-over."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from solonav.planning import goal_order
from solonav.planning.goal_order import (
    UnreachableGoalError,
    held_karp,
    heuristic_order,
    order_from_matrix,
    order_goals,
    tour_length,
)
from solonav.utils.validation import ConfigError


def euclid(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


def instance(rng: np.random.Generator, n: int, asymmetric: bool = False) -> tuple[np.ndarray, np.ndarray]:
    points = rng.uniform(0, 20, (n + 1, 2))
    dist = np.linalg.norm(points[:, None] - points[None], axis=-1)
    if asymmetric:  # e.g. uphill/downhill, one-way doors
        dist = dist * rng.uniform(0.7, 1.3, dist.shape)
        np.fill_diagonal(dist, 0.0)
    return points, dist


def brute_force(dist: np.ndarray, return_to_start: bool) -> float:
    n = len(dist) - 1
    return min(tour_length(dist, p, return_to_start) for p in itertools.permutations(range(n)))


@pytest.mark.parametrize("return_to_start", [False, True])
def test_exact_equals_brute_force(return_to_start):
    rng = np.random.default_rng(0)
    for n in range(1, 8):
        for asymmetric in (False, True):
            points, dist = instance(rng, n, asymmetric)
            order, total = held_karp(dist, return_to_start)
            assert sorted(order) == list(range(n))
            assert total == pytest.approx(tour_length(dist, order, return_to_start))
            assert total == pytest.approx(brute_force(dist, return_to_start))
        # Through the public entry, with the distance function called on the points.
        order, total = order_goals(points[0], points[1:], euclid, return_to_start=return_to_start)
        assert total == pytest.approx(brute_force(np.linalg.norm(points[:, None] - points[None], axis=-1),
                                                  return_to_start))


@pytest.mark.parametrize("return_to_start", [False, True])
def test_heuristic_close_to_exact_on_ten_goals(return_to_start):
    rng = np.random.default_rng(1)
    gaps = []
    for k in range(20):
        _, dist = instance(rng, 10, asymmetric=k % 2 == 1)
        _, exact = held_karp(dist, return_to_start)
        order, total = heuristic_order(dist, return_to_start)
        assert sorted(order) == list(range(10))
        assert total == pytest.approx(tour_length(dist, order, return_to_start))
        gaps.append(total / exact - 1)
    assert max(gaps) <= 0.05 and np.mean(gaps) <= 0.01


def test_heuristic_is_used_beyond_the_cut_over(monkeypatch):
    calls = []
    real_heuristic, real_exact = goal_order.heuristic_order, goal_order.held_karp
    monkeypatch.setattr(goal_order, "heuristic_order", lambda *a, **k: calls.append("heuristic") or
                        real_heuristic(*a, **k))
    monkeypatch.setattr(goal_order, "held_karp", lambda *a, **k: calls.append("exact") or real_exact(*a, **k))
    rng = np.random.default_rng(2)
    points, _ = instance(rng, 13)
    order_goals(points[0], points[1:], euclid)
    order_goals(points[0], points[1:7], euclid)
    order_goals(points[0], points[1:7], euclid, exact_max=5)
    order_goals(points[0], points[1:13], euclid)  # 12 goals: the default cut-over is still exact
    assert calls == ["heuristic", "exact", "heuristic", "exact"]


def test_large_instance_beats_nearest_neighbour():
    rng = np.random.default_rng(3)
    _, dist = instance(rng, 60)
    greedy = goal_order._nearest_neighbour(dist)
    order, total = order_from_matrix(dist)
    assert sorted(order) == list(range(60))
    assert total < 0.97 * tour_length(dist, [g - 1 for g in greedy])
    assert order_from_matrix(dist) == (order, total)  # seeded: reproducible


def test_distances_computed_once_per_pair():
    rng = np.random.default_rng(4)
    points, _ = instance(rng, 5)
    calls = []

    def counting(a, b):
        calls.append((tuple(a), tuple(b)))
        return euclid(a, b)

    order_goals(points[0], points[1:], counting)
    assert len(calls) == 6 * 5 // 2 and len(set(calls)) == len(calls)
    calls.clear()
    order_goals(points[0], points[1:], counting, symmetric=False)
    assert len(calls) == 6 * 5


def test_small_cases_and_closed_tours():
    assert order_goals((0, 0), [], euclid) == ([], 0.0)
    assert order_goals((0, 0), [(3, 4)], euclid) == ([0], 5.0)
    assert order_goals((0, 0), [(3, 4)], euclid, return_to_start=True) == ([0], 10.0)
    # On a line: visit the near side first, unless we must come back (then either way round is the same).
    order, total = order_goals((0, 0), [(5, 0), (-1, 0), (2, 0)], euclid)
    assert order == [1, 2, 0] and total == pytest.approx(1 + 6)
    _, total = order_goals((0, 0), [(5, 0), (-1, 0), (2, 0)], euclid, return_to_start=True)
    assert total == pytest.approx(12.0)


def test_bad_inputs_are_named():
    with pytest.raises(ConfigError, match=r"goals\[1\] must be a finite \(x, y\) pair"):
        order_goals((0, 0), [(1, 1), (np.nan, 2)], euclid)
    with pytest.raises(ConfigError, match=r"start must be a finite \(x, y\) pair"):
        order_goals((0, 0, 0), [(1, 1)], euclid)
    with pytest.raises(ConfigError, match="distance_fn must be callable"):
        order_goals((0, 0), [(1, 1)], 3.0)
    with pytest.raises(ConfigError, match="exact_max must be an integer in 0-18, got 30"):
        order_goals((0, 0), [(1, 1)], euclid, exact_max=30)
    with pytest.raises(UnreachableGoalError, match=r"goals\[1\] cannot be reached from start"):
        order_goals((0, 0), [(1, 1), (9, 9)], lambda a, b: np.inf if 9 in (a[0], b[0]) else euclid(a, b))
    with pytest.raises(ConfigError, match=r"distance from start to goals\[0\] must be a number >= 0, got -1.0"):
        order_goals((0, 0), [(1, 1)], lambda a, b: -1.0)
    with pytest.raises(ConfigError, match=r"distance_fn\(start, goals\[0\]\) must return a number, got 'far'"):
        order_goals((0, 0), [(1, 1)], lambda a, b: "far")
    with pytest.raises(ConfigError, match="distance matrix must be square"):
        order_from_matrix(np.zeros((2, 3)))
    with pytest.raises(ConfigError, match="restarts must be an integer >= 0, got -1"):
        heuristic_order(np.ones((5, 5)), restarts=-1)
