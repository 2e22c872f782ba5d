"""Layer 1 of the navigation stack: the order in which to visit several goals so that the total travel is least.

The travel between two places is whatever ``distance_fn(a, b)`` says (the global planner's path length,
:meth:`VoronoiPlanner.distance`); the distances between the start and every goal, and between every two goals,
are computed once into a matrix. Then:

- up to ``exact_max`` goals (default 12): Held-Karp dynamic programming over subsets, exact, vectorised over all
  subsets of one size at a time (``O(2^n n^2)`` work, ``2^n n`` memory);
- beyond: nearest neighbour from the start, then 2-opt (segment reversal) and or-opt (moving a run of 1-3 goals,
  possibly reversed) local search to a local optimum; then iterated local search: ``restarts`` (default 32) random
  double-bridge kicks of the best order so far, each followed by the local search, keeping the best (seeded, so
  the result is reproducible). Each local-search step evaluates every 2-opt and or-opt move at once with numpy and
  takes the best one.

Both handle asymmetric distances. With ``return_to_start`` the tour ends back at the start (a closed tour),
otherwise it ends at the last goal.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from solonav.utils.validation import ConfigError

EXACT_MAX = 12
EXACT_LIMIT = 18  # Held-Karp's memory (2^n n floats: 38 MB at 18) beyond this is too much


class UnreachableGoalError(RuntimeError):
    """A goal cannot be reached from the start or from another goal (an infinite distance)."""


def _check_int(name: str, value: object, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low or (
            high is not None and value > high):
        bound = f">= {low}" if high is None else f"in {low}-{high}"
        raise ConfigError(f"{name} must be an integer {bound}, got {value!r}")
    return int(value)


def check_distance_matrix(dist: np.ndarray, labels: Sequence[str] | None = None) -> np.ndarray:
    """Validate a square matrix of travel distances (row = from, column = to; index 0 the start)."""
    try:
        d = np.asarray(dist, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"distance matrix must hold numbers, got {dist!r}") from None
    if d.ndim != 2 or d.shape[0] != d.shape[1] or d.shape[0] < 1:
        raise ConfigError(f"distance matrix must be square (1 + goals, 1 + goals), got shape {d.shape}")
    names = list(labels) if labels is not None else ["start"] + [f"goals[{i}]" for i in range(len(d) - 1)]
    bad = np.argwhere(np.isnan(d) | (d < 0))
    if len(bad):
        i, j = bad[0]
        raise ConfigError(f"distance from {names[i]} to {names[j]} must be a number >= 0, got {float(d[i, j])!r}")
    off = ~np.eye(len(d), dtype=bool)
    inf = np.argwhere(np.isinf(d) & off)
    if len(inf):
        i, j = inf[0]
        raise UnreachableGoalError(f"{names[j]} cannot be reached from {names[i]} (distance inf)")
    return d


def tour_length(dist: np.ndarray, order: Sequence[int], return_to_start: bool = False) -> float:
    """Travel of visiting goals ``order`` (0-based goal indices) from the start (matrix index 0)."""
    d = np.asarray(dist, dtype=float)
    seq = [0] + [int(g) + 1 for g in order] + ([0] if return_to_start else [])
    return float(sum(d[a, b] for a, b in zip(seq[:-1], seq[1:], strict=True)))


def held_karp(dist: np.ndarray, return_to_start: bool = False) -> tuple[list[int], float]:
    """The exact best order by Held-Karp dynamic programming; ``dist`` is (n + 1, n + 1) with the start at 0.

    ``best[S, j]``: least travel from the start through the goals of subset ``S`` ending at goal ``j`` (in S);
    all subsets of one size are computed together from those one smaller.
    """
    d = np.asarray(dist, dtype=float)
    n = len(d) - 1
    if n == 0:
        return [], 0.0
    if n > EXACT_LIMIT:
        raise ConfigError(f"held_karp handles at most {EXACT_LIMIT} goals, got {n}")
    g = d[1:, 1:]
    full = 1 << n
    masks = np.arange(full, dtype=np.int64)
    popcount = np.zeros(full, dtype=np.int64)
    for k in range(n):
        popcount += (masks >> k) & 1
    best = np.full((full, n), np.inf)
    parent = np.full((full, n), -1, dtype=np.int8 if n < 127 else np.int16)
    singles = 1 << np.arange(n)
    best[singles, np.arange(n)] = d[0, 1:]
    for size in range(2, n + 1):
        layer = masks[popcount == size]
        for j in range(n):
            sel = layer[(layer >> j) & 1 == 1]
            prev = sel ^ (1 << j)
            cand = best[prev] + g[:, j]  # (len, n): arrive at j from each i of prev (inf where i not in prev)
            k = np.argmin(cand, axis=1)
            best[sel, j] = cand[np.arange(len(sel)), k]
            parent[sel, j] = k
    last = best[full - 1] + (d[1:, 0] if return_to_start else 0.0)
    j = int(np.argmin(last))
    total = float(last[j])
    order, mask = [], full - 1
    while j >= 0:
        order.append(j)
        pj = int(parent[mask, j])
        mask ^= 1 << j
        j = pj
    return order[::-1], total


def _sequence_cost(d: np.ndarray, seq: np.ndarray) -> float:
    return float(d[seq[:-1], seq[1:]].sum())


def _two_opt_move(d: np.ndarray, seq: np.ndarray, closed: bool) -> tuple[float, tuple[int, int] | None]:
    """The best reversal seq[i..j] (1 <= i < j, j < end) and its gain; handles asymmetric distances."""
    m = len(seq)
    last = m - 2 if closed else m - 1  # seq[-1] is the start again when closed
    if last < 2:
        return 0.0, None
    fwd = np.concatenate([[0.0], np.cumsum(d[seq[:-1], seq[1:]])])  # fwd[k]: cost seq[0]..seq[k]
    bwd = np.concatenate([[0.0], np.cumsum(d[seq[1:], seq[:-1]])])  # same walked backwards
    i = np.arange(1, last + 1)[:, None]
    j = np.arange(1, last + 1)[None, :]
    valid = j > i
    ii, jj = np.broadcast_arrays(i, j)
    nxt = np.minimum(jj + 1, m - 1)
    has_next = jj + 1 <= m - 1
    before = d[seq[ii - 1], seq[ii]] + (fwd[jj] - fwd[ii]) + np.where(has_next, d[seq[jj], seq[nxt]], 0.0)
    after = d[seq[ii - 1], seq[jj]] + (bwd[jj] - bwd[ii]) + np.where(has_next, d[seq[ii], seq[nxt]], 0.0)
    gain = np.where(valid, before - after, -np.inf)
    k = int(np.argmax(gain))
    a, b = divmod(k, gain.shape[1])
    return float(gain[a, b]), (int(ii[a, b]), int(jj[a, b]))


def _or_opt_move(d: np.ndarray, seq: np.ndarray, closed: bool) -> tuple[float, tuple | None]:
    """The best move of a run of 1-3 goals seq[i..e] (kept or reversed) to between seq[p] and seq[p + 1] (or to the
    end of an open path), and its gain; handles asymmetric distances."""
    m = len(seq)
    last = m - 2 if closed else m - 1
    best_gain, best_move = 0.0, None
    for run in (1, 2, 3):
        if last - run < 1:  # needs at least one goal outside the run
            break
        i = np.arange(1, last - run + 2)
        e = i + run - 1
        inner_f = np.zeros(len(i))
        inner_b = np.zeros(len(i))
        for k in range(run - 1):
            inner_f += d[seq[i + k], seq[i + k + 1]]
            inner_b += d[seq[i + k + 1], seq[i + k]]
        has_next = e + 1 <= m - 1
        nxt = seq[np.minimum(e + 1, m - 1)]
        saved = (d[seq[i - 1], seq[i]] + inner_f
                 + np.where(has_next, d[seq[e], nxt] - d[seq[i - 1], nxt], 0.0))
        p = np.arange(m)[None, :]
        valid = ((p <= i[:, None] - 2) | (p >= e[:, None] + 1)) & (p <= (m - 2 if closed else m - 1))
        q_exists = p + 1 <= m - 1
        a, b = seq[p], seq[np.minimum(p + 1, m - 1)]
        head, tail = seq[i][:, None], seq[e][:, None]
        for reverse in (False, True):
            first, final = (tail, head) if reverse else (head, tail)
            inner = (inner_b if reverse else inner_f)[:, None]
            cost = d[a, first] + inner + np.where(q_exists, d[final, b] - d[a, b], 0.0)
            gain = np.where(valid, saved[:, None] - cost, -np.inf)
            k = int(np.argmax(gain))
            r, c = divmod(k, gain.shape[1])
            if gain[r, c] > best_gain:
                best_gain, best_move = float(gain[r, c]), (int(i[r]), run, int(c), reverse)
    return best_gain, best_move


def _apply_or_opt(seq: np.ndarray, move: tuple) -> np.ndarray:
    i, run, p, reverse = move
    block = seq[i:i + run]
    if reverse:
        block = block[::-1]
    rest = np.concatenate([seq[:i], seq[i + run:]])
    pos = p + 1 if p < i else p + 1 - run  # insert after the element that was at p
    return np.concatenate([rest[:pos], block, rest[pos:]])


def _local_search(d: np.ndarray, seq: np.ndarray, closed: bool, max_sweeps: int = 10_000) -> np.ndarray:
    eps = 1e-12 * max(1.0, float(np.abs(d).max()))
    for _ in range(max_sweeps):
        g2, m2 = _two_opt_move(d, seq, closed)
        go, mo = _or_opt_move(d, seq, closed)
        if max(g2, go) <= eps:
            break
        if g2 >= go:
            i, j = m2
            seq = np.concatenate([seq[:i], seq[i:j + 1][::-1], seq[j + 1:]])
        else:
            seq = _apply_or_opt(seq, mo)
    return seq


def _nearest_neighbour(d: np.ndarray) -> list[int]:
    n = len(d) - 1
    left = np.ones(n + 1, dtype=bool)
    left[0] = False
    cur, order = 0, []
    for _ in range(n):
        cand = np.where(left, d[cur], np.inf)
        nxt = int(np.argmin(cand))
        order.append(nxt)
        left[nxt] = False
        cur = nxt
    return order


def _double_bridge(seq: np.ndarray, closed: bool, rng: np.random.Generator) -> np.ndarray:
    """Cut the goals into four runs A B C D and reconnect them as A C B D (a kick 2-opt cannot undo)."""
    goals = seq[1:-1] if closed else seq[1:]
    n = len(goals)
    if n < 4:
        goals = rng.permutation(goals)
    else:
        a, b, c = np.sort(rng.choice(np.arange(1, n), size=3, replace=False))
        goals = np.concatenate([goals[:a], goals[b:c], goals[a:b], goals[c:]])
    return np.concatenate([seq[:1], goals, seq[-1:] if closed else []]).astype(np.int64)


def heuristic_order(dist: np.ndarray, return_to_start: bool = False, restarts: int = 32,
                    seed: int = 0) -> tuple[list[int], float]:
    """A good order: nearest neighbour from the start, then 2-opt + or-opt to a local optimum; then ``restarts``
    times a random double-bridge kick of the best order found and local search again (iterated local search,
    ``np.random.default_rng(seed)``), keeping the best."""
    d = np.asarray(dist, dtype=float)
    n = len(d) - 1
    if n == 0:
        return [], 0.0
    restarts = _check_int("restarts", restarts, 0)
    rng = np.random.default_rng(seed)
    closed = bool(return_to_start)
    seq = np.array([0] + _nearest_neighbour(d) + ([0] if closed else []), dtype=np.int64)
    best_seq = _local_search(d, seq, closed)
    best_cost = _sequence_cost(d, best_seq)
    for _ in range(restarts if n >= 3 else 0):
        seq = _local_search(d, _double_bridge(best_seq, closed, rng), closed)
        cost = _sequence_cost(d, seq)
        if cost < best_cost - 1e-12:
            best_seq, best_cost = seq, cost
    goals = best_seq[1:-1] if closed else best_seq[1:]
    return [int(g) - 1 for g in goals], float(best_cost)


def order_from_matrix(dist: np.ndarray, return_to_start: bool = False, exact_max: int = EXACT_MAX,
                      restarts: int = 32, seed: int = 0) -> tuple[list[int], float]:
    """:func:`order_goals` on a precomputed (1 + n, 1 + n) distance matrix (index 0 the start)."""
    d = check_distance_matrix(dist)
    exact_max = _check_int("exact_max", exact_max, 0, EXACT_LIMIT)
    if len(d) - 1 <= exact_max:
        return held_karp(d, return_to_start)
    return heuristic_order(d, return_to_start, restarts=restarts, seed=seed)


def order_goals(start: Sequence[float], goals: Sequence[Sequence[float]],
                distance_fn: Callable[[np.ndarray, np.ndarray], float], return_to_start: bool = False, *,
                exact_max: int = EXACT_MAX, symmetric: bool = True, restarts: int = 32,
                seed: int = 0) -> tuple[list[int], float]:
    """The order of ``goals`` (indices into it) that minimises the travel from ``start`` through all of them
    (and back with ``return_to_start``), and that travel.

    ``distance_fn(a, b)``: travel from point a to point b (e.g. ``VoronoiPlanner(...).distance``); called once per
    pair (once per unordered pair with ``symmetric``). Exact (Held-Karp) up to ``exact_max`` goals, else the
    heuristic (see the module docstring). A distance that is infinite, or a ``PlanningError`` from the planner,
    means a goal cannot be reached and is raised (as :class:`UnreachableGoalError` for an infinite distance).
    """
    if not callable(distance_fn):
        raise ConfigError(f"distance_fn must be callable (a, b) -> float, got {distance_fn!r}")
    exact_max = _check_int("exact_max", exact_max, 0, EXACT_LIMIT)
    s = _point("start", start)
    try:
        pts = [np.asarray(g, dtype=float) for g in goals]
    except (TypeError, ValueError):
        raise ConfigError(f"goals must be a sequence of (x, y) pairs, got {goals!r}") from None
    pts = [_point(f"goals[{i}]", g) for i, g in enumerate(pts)]
    points = [s] + pts
    n = len(points)
    names = ["start"] + [f"goals[{i}]" for i in range(len(pts))]
    dist = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i == j or (symmetric and j < i):
                continue
            value = distance_fn(points[i], points[j])
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ConfigError(f"distance_fn({names[i]}, {names[j]}) must return a number, got {value!r}") \
                    from None
            dist[i, j] = value
            if symmetric:
                dist[j, i] = value
    d = check_distance_matrix(dist, names)
    return order_from_matrix(d, return_to_start, exact_max=exact_max, restarts=restarts, seed=seed)


def _point(name: str, value: object) -> np.ndarray:
    try:
        p = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be an (x, y) pair of numbers, got {value!r}") from None
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ConfigError(f"{name} must be a finite (x, y) pair, got {value!r}")
    return p


__all__ = ["EXACT_MAX", "UnreachableGoalError", "check_distance_matrix", "heuristic_order", "held_karp",
           "order_from_matrix", "order_goals", "tour_length"]
