"""Maximum entropy on the time-expanded grid: rewards that change with time, for learning what the space-time
planning objective (:func:`solonav.mdp.planning.plan_in_space_time`) plans on.

A sample's reward is a stack of maps r[t] (t = 0..K-1: the scene as predicted t steps ahead), and a path of T moves
(each a move of the grid MDP or a stay, i.e. a wait) visits one cell per step, s_0..s_T, with return
sum_t r[t, s_t]. Over every action sequence of T moves from s_0 (as :func:`solonav.mdp.soft_log_partition` counts
them, a move off the grid staying put),

    W_T = r[T],   W_t = r[t] + log sum_a exp W_{t+1}(succ(s, a)),   log Z = W_0(s_0),

and d log Z / d r[t, s] is the expected visitation of cell s at step t: MaxEnt IRL's gradient, here by autograd
through the log-domain recursion. With the same map at every step this is the time-free solver's (tests check it).
"""

from __future__ import annotations

import numpy as np
import torch

from solonav.mdp.grid_mdp import GridMDP
from solonav.utils.validation import ConfigError


def _checked(mdp: GridMDP, reward: torch.Tensor, starts, horizons) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The rewards as [B, K, S] float64 (graph kept), starts and horizons as int64 [B], or a ConfigError."""
    r = reward if isinstance(reward, torch.Tensor) else torch.as_tensor(np.asarray(reward, dtype=float))
    if r.ndim == 4:
        if tuple(r.shape[-2:]) != (mdp.height, mdp.width):
            raise ConfigError(f"reward maps are {tuple(r.shape[-2:])} but the grid is {mdp.height} x {mdp.width}")
        r = r.reshape(*r.shape[:2], -1)
    if r.ndim != 3 or r.shape[-1] != mdp.n_states or r.shape[1] < 1:
        raise ConfigError(f"reward must be [B, K, H, W] or [B, K, S] with S = {mdp.n_states}, got {tuple(r.shape)}")
    if not bool(torch.isfinite(r.detach()).all()):
        raise ConfigError("reward contains NaN or infinite values")
    s = torch.as_tensor(np.asarray(starts), dtype=torch.int64).reshape(-1)
    h = torch.as_tensor(np.asarray(horizons), dtype=torch.int64).reshape(-1)
    if len(s) != len(r) or len(h) != len(r):
        raise ConfigError(f"starts ({len(s)}) and horizons ({len(h)}) must have one entry per sample ({len(r)})")
    if len(r) and (int(s.min()) < 0 or int(s.max()) >= mdp.n_states):
        raise ConfigError(f"starts must be cells 0..{mdp.n_states - 1}, got {s.tolist()}")
    if len(r) and (int(h.min()) < 0 or int(h.max()) >= r.shape[1]):
        raise ConfigError(f"horizons must be 0..{r.shape[1] - 1} (the reward has {r.shape[1]} time slices), "
                          f"got {h.tolist()}")
    return r.double(), s, h


def space_time_log_partition(mdp: GridMDP, reward: torch.Tensor, starts, horizons, *,
                             successors: torch.Tensor | None = None) -> torch.Tensor:
    """log Z [B]: the log-sum over every action sequence of ``horizons[b]`` moves from ``starts[b]`` of
    exp(sum_t reward[b, t, s_t]), for time-indexed rewards [B, K, H, W] (or [B, K, S]) with K > every horizon.

    Differentiable in ``reward``: the gradient is :func:`space_time_visitation`."""
    r, s, h = _checked(mdp, reward, starts, horizons)
    succ = mdp.successors_torch() if successors is None else successors
    batch = len(r)
    if batch == 0:
        return r.new_zeros(0)
    value = r.new_zeros(batch, mdp.n_states)
    for t in range(int(h.max()), -1, -1):
        onward = torch.logsumexp(value[:, succ], dim=-1)
        value = r[:, t] + torch.where((t < h)[:, None], onward, torch.zeros_like(onward))
    return value[torch.arange(batch), s]


def space_time_visitation(mdp: GridMDP, reward: torch.Tensor, starts, horizons) -> torch.Tensor:
    """E[mu] [B, K, S]: the expected visits of each cell at each step under the MaxEnt path distribution (no grad;
    steps past a sample's horizon are 0)."""
    r, s, h = _checked(mdp, reward, starts, horizons)
    leaf = r.detach().clone().requires_grad_(True)
    with torch.enable_grad():
        (grad,) = torch.autograd.grad(space_time_log_partition(mdp, leaf, s, h).sum(), leaf)
    return grad


def _step_counts(mdp: GridMDP, paths: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    """How many actions make each step of each timed path [B, L - 1] (1 past a path's end); a step that no
    action makes is refused, naming sample and step."""
    steps = torch.arange(1, paths.shape[1])[None] < lengths[:, None]
    ways = (mdp.successors_torch()[paths[:, :-1].clamp(min=0)] == paths[:, 1:, None]).sum(-1)
    ways = torch.where(steps, ways, torch.ones_like(ways))
    if bool((ways == 0).any()):
        b, t = (int(i) for i in torch.nonzero(ways == 0)[0])
        raise ConfigError(f"timed path {b}: step {t} goes from cell {int(paths[b, t])} to "
                          f"{int(paths[b, t + 1])}, which no action of the {mdp.height} x {mdp.width} grid does")
    return ways


def timed_path_returns(mdp: GridMDP, reward: torch.Tensor, paths: torch.Tensor, lengths: torch.Tensor
                       ) -> torch.Tensor:
    """sum_t reward[b, t, paths[b, t]] over each timed cell path [B, L] (-1 after its ``lengths[b]`` cells, one
    cell per step), differentiable in ``reward``. A step that no action makes is refused, naming sample and step."""
    _step_counts(mdp, paths, lengths)
    return _returns(mdp, reward, paths, lengths)


def _returns(mdp: GridMDP, reward: torch.Tensor, paths: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    """:func:`timed_path_returns` of paths whose steps are already checked."""
    r, _, _ = _checked(mdp, reward, paths[:, 0].clamp(min=0), (lengths - 1).clamp(min=0))
    valid = torch.arange(paths.shape[1])[None] < lengths[:, None]
    k = min(paths.shape[1], r.shape[1])
    picked = r[:, :k].gather(2, paths[:, :k].clamp(min=0)[..., None])[..., 0]
    return (picked * valid[:, :k]).sum(-1)


def timed_path_log_likelihoods(mdp: GridMDP, reward: torch.Tensor, paths: torch.Tensor,
                               lengths: torch.Tensor) -> torch.Tensor:
    """log P(path) [B] under the MaxEnt distribution over action sequences of the same number of moves from the
    same start: the path's return, plus the log of how many action sequences make it (staying put on an edge cell
    is a stay or a move off the grid), minus log Z. Its negative mean is the space-time MEDIRL loss, whose gradient
    in the reward is the expected minus the demonstrated visitation of each (step, cell)."""
    ways = torch.log(_step_counts(mdp, paths, lengths).double()).sum(-1)
    log_z = space_time_log_partition(mdp, reward, paths[:, 0], lengths - 1)
    return _returns(mdp, reward, paths, lengths) + ways - log_z


__all__ = ["space_time_log_partition", "space_time_visitation", "timed_path_log_likelihoods", "timed_path_returns"]
