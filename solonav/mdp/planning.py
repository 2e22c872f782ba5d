"""The planner's single-map solvers, in numpy on the 2-D grid itself (whole-array shifted copies, no S x A gather).

- :func:`plan_to_exit` (the planner's default objective): the cheapest path from the robot's cell to an exit cell
  on the cost :func:`reward_to_cost` derives from the reward, (max r - r) / std r + a step cost, which no constant
  added to the reward and no positive factor can change (docs/planning.md says why).
- :func:`plan_on_grid` (``objective="horizon"``): finite-horizon hard value iteration, the same semantics as
  :func:`solonav.mdp.solvers.hard_value_iteration` (tests check they agree): T backups, V_T = r,
  V_t = r + gamma max_a V_{t+1}(succ), and the greedy path follows argmax_a V_{t+1}(succ(s, a)).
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


def _checked_map(reward: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The reward as a finite 2-D float map with ``start`` on it, or a ConfigError saying what is wrong."""
    r = np.asarray(reward, dtype=float)
    if r.ndim != 2:
        raise ConfigError(f"reward must be a 2-D map, got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ConfigError("reward contains NaN or infinite values")
    if not (0 <= start[0] < r.shape[0] and 0 <= start[1] < r.shape[1]):
        raise ConfigError(f"start cell {start} is outside the {r.shape[0]} x {r.shape[1]} grid")
    return r


def plan_on_grid(reward: np.ndarray, start: tuple[int, int], *, horizon: int | None = None, gamma: float = 1.0,
                 diagonals: bool = False) -> GridPlan:
    """Finite-horizon hard value iteration on one [H, W] reward map and the greedy path from ``start``.

    ``horizon`` defaults to H + W (enough to reach any cell). The path stops where "stay" is best (ties prefer
    staying, then the action order up, down, left, right[, diagonals]) or after ``horizon`` moves.
    """
    r = _checked_map(reward, start)
    h, w = r.shape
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


def reward_to_cost(reward: np.ndarray) -> np.ndarray:
    """Each cell's cost of entering it, before the step cost: its reward's shortfall from the map's best, in units
    of the map's spread ((max r - r) / std r; 0 on a flat map).

    Adding a constant to the reward or multiplying it by a positive factor leaves the cost unchanged, so a plan
    on it cannot depend on the reward's level, which maximum-entropy IRL never pins down.
    """
    r = np.asarray(reward, dtype=float)
    spread = float(r.std())
    if spread > 1e-12 * max(1.0, float(np.abs(r).max())):
        return (r.max() - r) / spread
    return np.zeros_like(r)


def _exit_inputs(r: np.ndarray, exits: np.ndarray, step_cost: float, exit_cost: np.ndarray | None,
                 diagonals: bool) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int, float]]]:
    """The checked exit mask, what leaving through each cell still costs (rounded), and the moves with their costs."""
    shape = r.shape[-2:]
    exits = np.asarray(exits, dtype=bool)
    if exits.shape != shape or not exits.any():
        raise ConfigError(f"exits must be a non-empty boolean mask of shape {shape}, got shape {exits.shape} "
                          f"with {int(exits.sum())} exit cells")
    if not (np.isfinite(step_cost) and step_cost > 0):
        raise ConfigError(f"step_cost must be positive, got {step_cost!r}")
    rest = np.zeros(shape) if exit_cost is None else np.asarray(exit_cost, dtype=float)
    if rest.shape != shape or not np.all(np.isfinite(rest)):
        raise ConfigError(f"exit_cost must be a finite map of shape {shape}, got shape {rest.shape}")
    moves = [(dr, dc, step_cost * float(np.hypot(dr, dc))) for _, dr, dc in (ACTIONS_8 if diagonals else ACTIONS_4)
             if (dr, dc) != (0, 0)]
    return exits, np.round(rest, 9), moves


def _shifted_min(to_go: np.ndarray, moves: list[tuple[int, int, float]], pad: np.ndarray) -> np.ndarray:
    """Each cell's cheapest move: min over its neighbours on the grid of their cost to go plus the move's cost."""
    h, w = to_go.shape
    pad[1:-1, 1:-1] = to_go
    through = np.full((h, w), np.inf)
    for dr, dc, move in moves:
        np.minimum(through, pad[1 + dr:1 + dr + h, 1 + dc:1 + dc + w] + move, out=through)
    return through


def _exit_to_go(cost: np.ndarray, exits: np.ndarray, rest: np.ndarray, step_cost: float,
                moves: list[tuple[int, int, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Each cell's cheapest cost to go to an exit on one cost map (its own cost included), and the cost of
    leaving from each cell (inf off the exits): Bellman-Ford over whole arrays."""
    h, w = cost.shape
    leave = np.where(exits, cost + step_cost + rest, np.inf)  # entering an exit cell, then leaving the grid
    to_go = leave.copy()
    pad = np.full((h + 2, w + 2), np.inf)
    for _ in range(h * w):  # converges in at most (cells - 1) sweeps
        updated = np.minimum(leave, cost + _shifted_min(to_go, moves, pad))
        if np.array_equal(updated, to_go):
            break
        to_go = updated
    return to_go, leave


def plan_to_exit(reward: np.ndarray, start: tuple[int, int], exits: np.ndarray, *, step_cost: float = 0.5,
                 exit_cost: np.ndarray | None = None, diagonals: bool = False) -> GridPlan:
    """The cheapest cell path from ``start`` to any exit cell on the cost :func:`reward_to_cost` derives from
    ``reward`` plus ``step_cost`` per move (a diagonal move sqrt(2) of them; the start cell's cost counts too).

    ``exits``: a boolean [H, W] mask of absorbing cells (the goal's cell, or the grid's edge toward it);
    ``exit_cost``: what leaving through each exit still costs (e.g. the straight-line rest of the way at the step
    cost; default 0). ``values`` holds one map, each cell's cost to go (lower is better). Ties prefer the action
    order up, down, left, right[, diagonals]; an unreachable exit set gives the one-cell path.
    """
    r = _checked_map(reward, start)
    exits, rest, moves = _exit_inputs(r, exits, step_cost, exit_cost, diagonals)
    # Costs to 1e-9: differences below that (float noise from another route to the same inputs, e.g. poses
    # through ROS messages) cannot flip a near-tie, so the same scene gives the same plan.
    to_go, leave = _exit_to_go(np.round(reward_to_cost(r), 9), exits, rest, step_cost, moves)
    return GridPlan(to_go[None], _descend(to_go, leave, exits, start, moves))


def plan_in_space_time(rewards: np.ndarray, start: tuple[int, int], exits: np.ndarray, *, step_cost: float = 0.5,
                       exit_cost: np.ndarray | None = None, diagonals: bool = False) -> GridPlan:
    """The cheapest path through space and time: ``rewards`` (K + 1, H, W) holds the reward map at each of the
    next K + 1 planning steps (slice k: the scene as predicted k steps ahead), and every step the robot moves to a
    neighbour or waits in its cell, arriving in the next slice.

    The cost of a cell at step k is :func:`reward_to_cost` over all slices together (one max and one spread, so
    costs compare across time and no constant or positive factor on the rewards changes the plan), plus
    ``step_cost`` per step, waiting included (waiting costs time; a diagonal move sqrt(2) steps' worth). From an
    exit cell the robot may leave at ``exit_cost`` (as :func:`plan_to_exit`); beyond the last slice the scene is
    taken to stay as slice K and the rest of the way is :func:`plan_to_exit`'s on it. ``values`` holds each
    slice's cost to go (K + 1, H, W); ``path`` is one cell per step (repeated cells are waits) until the plan
    leaves, continued past step K along the last slice. Ties prefer moving (up, down, left, right[, diagonals])
    over waiting.
    """
    r = np.asarray(rewards, dtype=float)
    if r.ndim != 3 or r.shape[0] < 1:
        raise ConfigError(f"rewards must be a (K + 1, H, W) stack of reward maps, got shape {r.shape}")
    for k in range(len(r)):
        _checked_map(r[k], start)
    exits, rest, moves = _exit_inputs(r, exits, step_cost, exit_cost, diagonals)
    cost = np.round(reward_to_cost(r), 9)
    h, w = r.shape[1:]
    to_go = np.empty(r.shape)
    to_go[-1], last_leave = _exit_to_go(cost[-1], exits, rest, step_cost, moves)
    leave = np.where(exits, step_cost + rest, np.inf)  # from an exit cell at any step, what leaving costs
    pad = np.full((h + 2, w + 2), np.inf)
    for k in range(len(r) - 2, -1, -1):
        onward = np.minimum(_shifted_min(to_go[k + 1], moves, pad), to_go[k + 1] + step_cost)  # move or wait
        to_go[k] = cost[k] + np.minimum(leave, onward)
    path = [(int(start[0]), int(start[1]))]
    for k in range(len(r) - 1):
        row, col = path[-1]
        if exits[row, col] and to_go[k, row, col] == cost[k, row, col] + leave[row, col]:
            return GridPlan(to_go, path)
        options = [(to_go[k + 1, row + dr, col + dc] + move, (row + dr, col + dc)) for dr, dc, move in moves
                   if 0 <= row + dr < h and 0 <= col + dc < w]
        options.append((to_go[k + 1, row, col] + step_cost, (row, col)))
        path.append(min(options, key=lambda option: option[0])[1])
    return GridPlan(to_go, path + _descend(to_go[-1], last_leave, exits, path[-1], moves)[1:])


def _descend(to_go: np.ndarray, leave: np.ndarray, exits: np.ndarray, start: tuple[int, int],
             moves: list[tuple[int, int, float]]) -> list[tuple[int, int]]:
    """The greedy path down the cost to go, until an exit where leaving is cheapest (first best move on ties)."""
    h, w = to_go.shape
    path = [(int(start[0]), int(start[1]))]
    while not (exits[path[-1]] and to_go[path[-1]] == leave[path[-1]]) and len(path) <= h * w:
        row, col = path[-1]
        options = [(to_go[row + dr, col + dc] + move, (row + dr, col + dc)) for dr, dc, move in moves
                   if 0 <= row + dr < h and 0 <= col + dc < w]
        best_cost, best = min(options, key=lambda option: option[0])
        if not np.isfinite(best_cost):
            break
        path.append(best)
    return path

