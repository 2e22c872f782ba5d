"""Soft (maximum-entropy) and hard value iteration, visitation frequencies and path extraction on a GridMDP.

Conventions (finite horizon ``T`` = number of actions):

- a path is s_0, a_0, s_1, ..., a_{T-1}, s_T (T + 1 cells) and its return is sum_t gamma^t r(s_t), t = 0..T;
- the maximum-entropy distribution over action sequences is P(a_0..a_{T-1} | s_0) ∝ exp(return), which soft
  value iteration produces exactly for gamma = 1:
  V_T = r, Q_t(s, a) = r(s) + gamma V_{t+1}(succ(s, a)), V_t = logsumexp_a Q_t, pi_t(a | s) = exp(Q_t - V_t);
- expected state-visitation frequencies are mu(s) = sum_{t=0..T} P(s_t = s), so they sum to T + 1.

Without a horizon, value iteration is run to convergence with discount gamma < 1 and gives a stationary policy.
All functions are batched: rewards are [B, H, W] (or [H, W]) tensors; they differentiate through torch autograd.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from solonav.mdp.grid_mdp import STAY, GridMDP
from solonav.utils.validation import ConfigError


@dataclass
class SoftPolicy:
    """A maximum-entropy policy: log_pi is [T, B, S, A] (time-dependent) or [B, S, A] (stationary)."""

    log_pi: torch.Tensor
    value: torch.Tensor  # V_0, [B, S]
    horizon: int | None

    @property
    def stationary(self) -> bool:
        return self.horizon is None

    def at(self, t: int) -> torch.Tensor:
        return self.log_pi if self.stationary else self.log_pi[t]


def _flat_reward(mdp: GridMDP, reward: torch.Tensor | np.ndarray) -> torch.Tensor:
    r = torch.as_tensor(reward)
    if not torch.is_floating_point(r):
        r = r.double()
    if r.dim() == 2:
        r = r.unsqueeze(0)
    if r.dim() != 3 or tuple(r.shape[1:]) != (mdp.height, mdp.width):
        raise ConfigError(f"reward must be [B, {mdp.height}, {mdp.width}] or [{mdp.height}, {mdp.width}], "
                          f"got shape {tuple(r.shape)}")
    if not torch.isfinite(r).all():
        raise ConfigError("reward contains NaN or infinite values")
    return r.reshape(r.shape[0], -1)


def _check_gamma(gamma: float, horizon: int | None) -> None:
    if not (0.0 < gamma <= 1.0):
        raise ConfigError(f"gamma must be in (0, 1], got {gamma!r}")
    if horizon is None and gamma >= 1.0:
        raise ConfigError("an infinite-horizon solve needs gamma < 1 (or give a finite horizon)")
    if horizon is not None and (not isinstance(horizon, int | np.integer) or horizon < 0):
        raise ConfigError(f"horizon must be a non-negative integer, got {horizon!r}")


def soft_value_iteration(mdp: GridMDP, reward: torch.Tensor | np.ndarray, *, horizon: int | None = None,
                         gamma: float = 1.0, tol: float = 1e-8, max_iter: int = 10_000,
                         successors: torch.Tensor | None = None) -> SoftPolicy:
    """Maximum-entropy value iteration; finite ``horizon`` (time-dependent policy) or discounted to convergence."""
    _check_gamma(gamma, horizon)
    r = _flat_reward(mdp, reward)
    succ = mdp.successors_torch(r.device) if successors is None else successors
    r_col = r.unsqueeze(-1)
    if horizon is not None:
        value = r
        log_pis = []
        for _ in range(horizon):
            q = r_col + gamma * value[:, succ]
            value = torch.logsumexp(q, dim=-1)
            log_pis.append(q - value.unsqueeze(-1))
        log_pis.reverse()
        log_pi = torch.stack(log_pis) if log_pis else r.new_zeros((0, r.shape[0], mdp.n_states, mdp.n_actions))
        return SoftPolicy(log_pi, value, horizon)
    value = torch.zeros_like(r)
    for _ in range(max_iter):
        q = r_col + gamma * value[:, succ]
        new_value = torch.logsumexp(q, dim=-1)
        delta = (new_value - value).abs().max()
        value = new_value
        if delta < tol:
            break
    q = r_col + gamma * value[:, succ]
    return SoftPolicy(q - value.unsqueeze(-1), value, None)


def _start_distribution(mdp: GridMDP, start, batch: int, like: torch.Tensor) -> torch.Tensor:
    start_t = torch.as_tensor(start)
    if start_t.dim() == 2 or (start_t.dim() == 1 and torch.is_floating_point(start_t) and
                              start_t.numel() == mdp.n_states):
        dist = start_t.to(like).reshape(-1, mdp.n_states).expand(batch, -1)
        if not torch.allclose(dist.sum(-1), torch.ones_like(dist[:, 0])):
            raise ConfigError("a start distribution must sum to 1")
        return dist
    idx = start_t.long().reshape(-1).expand(batch) if start_t.numel() == 1 else start_t.long().reshape(-1)
    if idx.numel() != batch or (idx < 0).any() or (idx >= mdp.n_states).any():
        raise ConfigError(f"start cells must be {batch} indices in [0, {mdp.n_states}), got {start!r}")
    dist = like.new_zeros((batch, mdp.n_states))
    dist[torch.arange(batch), idx] = 1.0
    return dist


def expected_svf(mdp: GridMDP, policy: SoftPolicy, start, horizon: int | None = None,
                 successors: torch.Tensor | None = None) -> torch.Tensor:
    """Expected visitation frequencies [B, S] over t = 0..T from a start cell (index per map) or distribution."""
    horizon = policy.horizon if horizon is None else horizon
    if horizon is None:
        raise ConfigError("a stationary policy needs an explicit horizon for the visitation frequencies")
    if not policy.stationary and horizon > policy.horizon:
        raise ConfigError(f"horizon {horizon} exceeds the policy's horizon {policy.horizon}")
    batch = policy.value.shape[0]
    succ = mdp.successors_torch(policy.value.device) if successors is None else successors
    flat_succ = succ.reshape(-1)
    dist = _start_distribution(mdp, start, batch, policy.value)
    total = dist
    for t in range(horizon):
        flow = (dist.unsqueeze(-1) * policy.at(t).exp()).reshape(batch, -1)
        dist = dist.new_zeros(dist.shape).index_add(1, flat_succ, flow)
        total = total + dist
    return total


def path_log_likelihood(mdp: GridMDP, policy: SoftPolicy, paths: torch.Tensor,
                        successors: torch.Tensor | None = None) -> torch.Tensor:
    """log P(cell path) [B] under a finite-horizon soft policy; paths are [B, T + 1] cell indices.

    Actions that lead to the same cell (e.g. a move off the grid and "stay") are summed, so the likelihood is
    that of the cell path, not of one action sequence.
    """
    paths = torch.as_tensor(paths).long()
    if paths.dim() == 1:
        paths = paths.unsqueeze(0)
    succ = mdp.successors_torch(policy.value.device) if successors is None else successors
    steps = paths.shape[1] - 1
    if not policy.stationary and steps > policy.horizon:
        raise ConfigError(f"paths have {steps} moves but the policy's horizon is {policy.horizon}")
    batch = torch.arange(paths.shape[0])
    total = policy.value.new_zeros(paths.shape[0])
    for t in range(steps):
        s, s_next = paths[:, t], paths[:, t + 1]
        match = succ[s] == s_next.unsqueeze(-1)  # [B, A]
        if not match.any(-1).all():
            raise ConfigError(f"path step {t} is not a single move on the grid")
        log_pi = policy.at(t)[batch, s]
        total = total + torch.logsumexp(log_pi.masked_fill(~match, -torch.inf), dim=-1)
    return total


@dataclass
class HardSolution:
    """Hard value iteration's values [B, S] and greedy actions [B, S]; for a horizon, per step [T, B, S]."""

    value: torch.Tensor
    actions: torch.Tensor
    iterations: int
    converged: bool
    horizon: int | None = None


def hard_value_iteration(mdp: GridMDP, reward: torch.Tensor | np.ndarray, *, gamma: float = 0.95,
                         horizon: int | None = None, tol: float = 1e-6, max_iter: int | None = None,
                         successors: torch.Tensor | None = None) -> HardSolution:
    """Bellman optimality V = r + gamma max_a V(succ): to ``tol`` (capped at ``max_iter``) or for ``horizon`` steps.

    With a horizon the greedy actions are time-dependent ([T, B, S]) and, for gamma = 1, following them from a
    start cell gives the most likely path of the maximum-entropy distribution (the path of highest return).
    """
    _check_gamma(gamma, horizon)
    r = _flat_reward(mdp, reward)
    succ = mdp.successors_torch(r.device) if successors is None else successors
    with torch.no_grad() if not r.requires_grad else torch.enable_grad():
        if horizon is not None:
            value = r
            actions = []
            for _ in range(horizon):
                nxt = value[:, succ]
                best, act = nxt.max(dim=-1)
                value = r + gamma * best
                actions.append(act)
            actions.reverse()
            acts = torch.stack(actions) if actions else torch.zeros((0, *r.shape), dtype=torch.long)
            return HardSolution(value, acts, horizon, True, horizon)
        cap = max_iter if max_iter is not None else 20 * (mdp.height + mdp.width) + 100
        value = r.clone()
        converged = False
        iterations = 0
        while iterations < cap and not converged:
            new_value = r + gamma * value[:, succ].max(dim=-1).values
            converged = bool((new_value - value).abs().max() < tol)
            value = new_value
            iterations += 1
        nxt = value[:, succ]
        # Prefer "stay" among equal choices so the extracted path stops instead of wandering on a plateau.
        stay_best = nxt[..., STAY] >= nxt.max(dim=-1).values - 1e-12
        acts = torch.where(stay_best, torch.full_like(stay_best, STAY, dtype=torch.long), nxt.argmax(dim=-1))
        return HardSolution(value, acts, iterations, converged, None)


def best_path(mdp: GridMDP, solution: HardSolution, start: int, *, max_steps: int | None = None,
              batch_index: int = 0) -> list[int]:
    """The greedy cell path from ``start`` until the action is "stay", a cell repeats, or ``max_steps`` moves."""
    succ = mdp.successors()
    steps = solution.horizon if solution.horizon is not None else (max_steps or mdp.n_states)
    if max_steps is not None:
        steps = min(steps, max_steps)
    acts = solution.actions.detach().cpu().numpy()
    path = [int(start)]
    seen = {int(start)}
    for t in range(steps):
        table = acts[t, batch_index] if solution.horizon is not None else acts[batch_index]
        a = int(table[path[-1]])
        if a == STAY:
            break
        nxt = int(succ[path[-1], a])
        if nxt in seen:
            break
        path.append(nxt)
        seen.add(nxt)
    return path
