"""Grid MDPs: deterministic moves between cells, soft and hard value iteration, visitation frequencies.

Batched over B reward maps at once (torch tensors [B, H, W]) through successor-index tables; no dense
S x A x S transition tensor is ever built.
"""

from solonav.mdp.grid_mdp import ACTIONS_4, ACTIONS_8, GridMDP
from solonav.mdp.maxent import soft_log_partition, soft_visitation
from solonav.mdp.solvers import (
    SoftPolicy,
    best_path,
    expected_svf,
    hard_value_iteration,
    path_log_likelihood,
    soft_value_iteration,
)

__all__ = [
    "ACTIONS_4",
    "ACTIONS_8",
    "GridMDP",
    "SoftPolicy",
    "best_path",
    "expected_svf",
    "hard_value_iteration",
    "path_log_likelihood",
    "soft_log_partition",
    "soft_value_iteration",
    "soft_visitation",
]
