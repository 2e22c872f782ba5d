"""The local grid as a deterministic MDP: states are cells, actions move to a neighbour or stay.

Cells are numbered row-major, ``s = row * W + col``, row 0 being the far edge of the grid (the robot sits in
the bottom row, facing "up", i.e. toward row 0). A move off the grid leaves the agent where it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse
import torch

from solonav.utils.validation import ConfigError

# (name, d_row, d_col); "up" is toward row 0, i.e. forward for the robot.
ACTIONS_4: tuple[tuple[str, int, int], ...] = (("up", -1, 0), ("down", 1, 0), ("left", 0, -1), ("right", 0, 1),
                                               ("stay", 0, 0))
ACTIONS_8: tuple[tuple[str, int, int], ...] = ACTIONS_4 + (("up_left", -1, -1), ("up_right", -1, 1),
                                                           ("down_left", 1, -1), ("down_right", 1, 1))
STAY = 4


@dataclass(frozen=True)
class GridMDP:
    """An H x W grid with 5 actions (up, down, left, right, stay), or 9 with ``diagonals``."""

    height: int
    width: int
    diagonals: bool = False

    def __post_init__(self) -> None:
        for name in ("height", "width"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < 1:
                raise ConfigError(f"mdp.{name} must be a positive integer, got {value!r}")

    @property
    def actions(self) -> tuple[tuple[str, int, int], ...]:
        return ACTIONS_8 if self.diagonals else ACTIONS_4

    @property
    def n_states(self) -> int:
        return self.height * self.width

    @property
    def n_actions(self) -> int:
        return len(self.actions)

    @cached_property
    def _successor_table(self) -> np.ndarray:
        """The successor table, built once per MDP object and read-only (``successors`` hands out copies)."""
        rows, cols = np.divmod(np.arange(self.n_states), self.width)
        out = np.empty((self.n_states, self.n_actions), dtype=np.int64)
        for a, (_, dr, dc) in enumerate(self.actions):
            r, c = rows + dr, cols + dc
            inside = (r >= 0) & (r < self.height) & (c >= 0) & (c < self.width)
            out[:, a] = np.where(inside, r * self.width + c, rows * self.width + cols)
        out.setflags(write=False)
        return out

    def successors(self) -> np.ndarray:
        """succ[s, a]: the cell reached from cell s by action a (int64, S x A)."""
        return self._successor_table.copy()

    def successors_torch(self, device: torch.device | str | None = None) -> torch.Tensor:
        return torch.from_numpy(self.successors()).to(device)

    @cached_property
    def _transition_counts(self) -> scipy.sparse.csr_matrix:
        return transition_counts(self._successor_table)

    def transition_counts(self) -> scipy.sparse.csr_matrix:
        """P[s, s'] = how many actions lead from s to s' (sparse S x S, float64; built once per MDP object).

        A move off the grid and "stay" both lead back to s, so the diagonal counts both. Soft value iteration with
        gamma = 1 is linear in exp(V) through this matrix (:mod:`solonav.mdp.maxent`). Do not modify it.
        """
        return self._transition_counts

    def cell(self, row: int, col: int) -> int:
        """The state index of (row, col), refusing cells off the grid."""
        if not (0 <= row < self.height and 0 <= col < self.width):
            raise ConfigError(f"cell ({row}, {col}) is outside the {self.height} x {self.width} grid")
        return row * self.width + col

    def rowcol(self, state: int) -> tuple[int, int]:
        return divmod(int(state), self.width)

    def path_is_feasible(self, states: list[int] | np.ndarray) -> bool:
        """Whether each consecutive pair of states is one action apart."""
        succ = self.successors()
        states = np.asarray(states, dtype=np.int64)
        return bool(all(b in succ[a] for a, b in zip(states[:-1], states[1:], strict=True)))


def transition_counts(successors: np.ndarray) -> scipy.sparse.csr_matrix:
    """P[s, s'] = the number of actions a with successors[s, a] = s' (sparse S x S, float64)."""
    n_states, n_actions = successors.shape
    rows = np.repeat(np.arange(n_states), n_actions)
    counts = scipy.sparse.csr_matrix((np.ones(n_states * n_actions), (rows, np.asarray(successors).reshape(-1))),
                                     shape=(n_states, n_states))
    counts.sum_duplicates()
    return counts
