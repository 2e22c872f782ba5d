"""The 8-connected grid graph: one home for the graph over free cells that the global planner's grid fallback and
the demonstrators' Route both search."""

from __future__ import annotations

import math

import numpy as np


def grid_graph(free: np.ndarray, resolution: float, *, cut_corners: bool = True):
    """The 8-connected graph of the ``free`` cells (sparse CSR, edge weights in metres), cells numbered row-major.

    Each undirected edge is stored once (search it with ``directed=False``). ``cut_corners=False`` keeps a diagonal
    only where both cells beside it are free too (the demonstrators' Route: no squeezing past an obstacle's corner)."""
    from scipy.sparse import coo_matrix

    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        c0, c1 = max(0, -dc), w - max(0, dc)
        both = free[:h - dr, c0:c1] & free[dr:, c0 + dc:c1 + dc]
        if dr and dc and not cut_corners:
            both &= free[dr:, c0:c1] & free[:h - dr, c0 + dc:c1 + dc]
        rows.append(idx[:h - dr, c0:c1][both])
        cols.append(idx[dr:, c0 + dc:c1 + dc][both])
        vals.append(np.full(int(both.sum()), math.hypot(dr, dc) * resolution))
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(h * w, h * w)).tocsr()


__all__ = ["grid_graph"]
