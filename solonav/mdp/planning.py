"""Fast single-map hard value iteration for the planner, in numpy on the 2-D grid itself.

On a grid the Bellman backup max_a V(succ(s, a)) is the maximum of V and its four (or eight) shifted copies, so
one backup is a handful of whole-array operations instead of an S x A gather. Same semantics as
:func:`solonav.mdp.solvers.hard_value_iteration` with a finite horizon (tests check they agree): T backups,
V_T = r, V_t = r + gamma max_a V_{t+1}(succ), and the greedy path follows argmax_a V_{t+1}(succ(s, a)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solonav.mdp.grid_mdp import ACTIONS_4, ACTIONS_8, STAY
from solonav.utils.validation import ConfigError


@dataclass
class GridPlan:
    """The finite-horizon values V_0..V_T (T + 1, H, W) and the greedy cell path from the start."""

    values: np.ndarray
    path: list[tuple[int, int]]

    @property
    def value(self) -> np.ndarray:
        return self.values[0]


def _neighbour_max(v: np.ndarray, diagonals: bool, pad: np.ndarray) -> np.ndarray:
    """max over the cell itself (stay, and moves off the grid) and its neighbours, via a -inf padded copy."""
    h, w = v.shape
    pad[1:-1, 1:-1] = v
    best = np.maximum(v, pad[:-2, 1:-1])  # up (row - 1)
    np.maximum(best, pad[2:, 1:-1], out=best)  # down
    np.maximum(best, pad[1:-1, :-2], out=best)  # left
    np.maximum(best, pad[1:-1, 2:], out=best)  # right
    if diagonals:
        for view in (pad[:-2, :-2], pad[:-2, 2:], pad[2:, :-2], pad[2:, 2:]):
            np.maximum(best, view, out=best)
    return best


def plan_on_grid(reward: np.ndarray, start: tuple[int, int], *, horizon: int | None = None, gamma: float = 1.0,
                 diagonals: bool = False) -> GridPlan:
    """Finite-horizon hard value iteration on one [H, W] reward map and the greedy path from ``start``.

    ``horizon`` defaults to H + W (enough to reach any cell). The path stops where "stay" is best (ties prefer
    staying, then the action order up, down, left, right[, diagonals]) or after ``horizon`` moves.
    """
    r = np.asarray(reward, dtype=float)
    if r.ndim != 2:
        raise ConfigError(f"reward must be a 2-D map, got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ConfigError("reward contains NaN or infinite values")
    h, w = r.shape
    if not (0 <= start[0] < h and 0 <= start[1] < w):
        raise ConfigError(f"start cell {start} is outside the {h} x {w} grid")
    if not 0 < gamma <= 1:
        raise ConfigError(f"gamma must be in (0, 1], got {gamma!r}")
    horizon = h + w if horizon is None else int(horizon)
    if horizon < 0:
        raise ConfigError(f"horizon must be >= 0, got {horizon}")
    values = np.empty((horizon + 1, h, w))
    values[horizon] = r
    pad = np.full((h + 2, w + 2), -np.inf)
    for t in range(horizon - 1, -1, -1):
        values[t] = r + gamma * _neighbour_max(values[t + 1], diagonals, pad)
    moves = ACTIONS_8 if diagonals else ACTIONS_4
    path = [(int(start[0]), int(start[1]))]
    for t in range(horizon):
        row, col = path[-1]
        nxt = values[t + 1]
        best_value, best = nxt[row, col], None  # "stay" first: ties keep the robot where it is
        for a, (_, dr, dc) in enumerate(moves):
            if a == STAY:
                continue
            rr, cc = row + dr, col + dc
            if 0 <= rr < h and 0 <= cc < w and nxt[rr, cc] > best_value:
                best_value, best = nxt[rr, cc], (rr, cc)
        if best is None:
            break
        path.append(best)
    return GridPlan(values, path)
