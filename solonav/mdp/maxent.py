"""Maximum-entropy visitation frequencies and log-partition values for many finite horizons at once (gamma = 1).

This is MEDIRL's inner loop. With gamma = 1, soft value iteration is linear in exp(V). With k moves to go,

    Y_0 = 1,   Y_k = P (e * Y_{k-1}),   V_k = r + log Y_k,   pi_k(a | s) = e(s') Y_{k-1}(s') / Y_k(s),  s' = succ(s, a)

where e = exp(r) and P[s, s'] counts the actions leading from s to s'. The forward pass is linear too: the state
distribution is d_t = q_t * Y_k with q_{t+1} = e * P^T q_t, and E[mu] = sum_t d_t. Both passes are one sparse
product per step with M = P diag(e), block-diagonal over the maps of a batch, where the log domain
(:func:`solonav.mdp.soft_value_iteration`) needs a gather, a logsumexp over the actions and an exponential per state
and action; the results are the same to round-off (tests compare them).

Every map is solved over its own number of moves T_b: a finite-horizon policy depends only on the moves to go, so
one solve with the longest horizon serves all, a map with T_b moves entering the forward pass T_b steps from the end.

The exponential domain is exact while its numbers are normal doubles. e = exp(r - max r) keeps Y_k within
[.., A^k]; a map whose e or Y_k (k <= T_b) falls under ``TINY`` (rewards that span several hundred over the
horizon) is solved in the log domain instead, and so is every map when A^T would come near the largest double.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import torch

try:  # the kernels behind ``csr @ vector`` and ``csc @ vector``, called without scipy's per-call dispatch
    from scipy.sparse._sparsetools import csc_matvec, csr_matvec
except ImportError:  # pragma: no cover - a scipy that moved them: the public products, a little slower
    csc_matvec = csr_matvec = None

from solonav.mdp.grid_mdp import GridMDP, transition_counts
from solonav.mdp.solvers import soft_value_iteration
from solonav.utils.validation import ConfigError

TINY = 1e-290  # the smallest e or Y the exponential domain keeps (a normal double, with room for one product)
LOG_HUGE = float(np.log(1e280))  # Y_k <= A^k must stay below this
DOMAINS = ("auto", "log")


class _ExpSolve:
    """One exponential-domain solve of maps r [B, S]: Y_0..Y_T [T + 1, B * S] through M = P diag(e), one block per
    map."""

    def __init__(self, counts: scipy.sparse.csr_matrix, r: np.ndarray, t_max: int) -> None:
        batch, n = r.shape
        self.top = r.max(1)
        e = np.exp(r - self.top[:, None])
        self.e_min = e.min(1)
        blocks = np.arange(batch, dtype=np.int64)[:, None]
        self.indptr = np.append((counts.indptr[:-1] + counts.nnz * blocks).ravel(), batch * counts.nnz)
        self.indices = (counts.indices + n * blocks).ravel()
        self.data = (counts.data * e[:, counts.indices]).ravel()  # M's CSR arrays
        self.shape = (batch, n)
        self._matrix: scipy.sparse.csr_matrix | None = None
        # Y and the forward pass's q in one block: one allocation, which the allocator reuses from call to call
        self._tables = np.empty((2, t_max + 1, batch * n))
        self.y = self._tables[0]
        self.y[0] = 1.0
        for k in range(1, t_max + 1):
            self.y[k] = 0.0
            self.product(self.y[k - 1], self.y[k])

    def product(self, x: np.ndarray, out: np.ndarray, transposed: bool = False) -> None:
        """out += M x (or M^T x, which in CSC form has M's CSR arrays)."""
        if csr_matvec is not None:
            (csc_matvec if transposed else csr_matvec)(len(x), len(x), self.indptr, self.indices, self.data, x, out)
            return
        if self._matrix is None:
            self._matrix = scipy.sparse.csr_matrix((self.data, self.indices, self.indptr), shape=(len(x), len(x)))
        out += (self._matrix.T if transposed else self._matrix) @ x

    def exact(self, horizons: np.ndarray) -> np.ndarray:
        """Which maps kept e and every Y_k of their own horizon at or above TINY [B] (bool)."""
        lowest = self.y.reshape(len(self.y), *self.shape).min(2)  # [T + 1, B]
        relevant = np.arange(len(lowest))[:, None] <= horizons[None, :]
        return (self.e_min >= TINY) & np.where(relevant, lowest >= TINY, True).all(0)

    def log_partition(self, r: np.ndarray, starts: np.ndarray, horizons: np.ndarray) -> np.ndarray:
        """V_{T_b}(s_b) = r(s_b) + T_b max r + log Y_{T_b}(s_b) [B]."""
        maps = np.arange(self.shape[0])
        with np.errstate(divide="ignore"):  # log 0 only in maps that are not exact (solved again in the log domain)
            return r[maps, starts] + horizons * self.top + np.log(self.y[horizons, maps * self.shape[1] + starts])

    def visitation(self, starts: np.ndarray, horizons: np.ndarray) -> np.ndarray:
        """Expected visitation frequencies over t = 0..T_b from each map's start cell [B, S]."""
        cells = np.arange(self.shape[0]) * self.shape[1] + starts
        entering = {int(k): cells[horizons == k] for k in np.unique(horizons)}
        q = self._tables[1]  # q[k]: the forward pass with k moves to go (0 for maps with T_b < k)
        for k in range(len(self.y) - 1, -1, -1):
            q[k] = 0.0
            if k + 1 < len(self.y):
                self.product(q[k + 1], q[k], transposed=True)
            if k in entering:
                with np.errstate(divide="ignore"):  # as in log_partition
                    q[k, entering[k]] = 1.0 / self.y[k, entering[k]]
        with np.errstate(invalid="ignore"):
            return np.einsum("ij,ij->j", q, self.y).reshape(self.shape)  # sum_k d_k, d_k = q[k] * Y_k


def _inputs(mdp: GridMDP, reward, starts, horizons) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
    """Rewards as float64 [B, S] (detached), start cells and horizons as int64 [B], refusing bad ones by name."""
    r = torch.as_tensor(reward).detach()
    if r.dim() == 3 and tuple(r.shape[1:]) == (mdp.height, mdp.width):
        r = r.reshape(r.shape[0], -1)
    if r.dim() != 2 or r.shape[1] != mdp.n_states:
        raise ConfigError(f"reward must be [B, {mdp.height}, {mdp.width}] or [B, {mdp.n_states}], "
                          f"got shape {tuple(r.shape)}")
    r = r.double().cpu()
    if not np.isfinite(r.numpy()).all():
        raise ConfigError("reward contains NaN or infinite values")
    s = torch.as_tensor(starts).reshape(-1).long().numpy()
    h = torch.as_tensor(horizons).reshape(-1).long().numpy()
    if len(s) != r.shape[0] or ((s < 0) | (s >= mdp.n_states)).any():
        raise ConfigError(f"starts must be {r.shape[0]} cell indices in [0, {mdp.n_states}), got {s.tolist()}")
    if len(h) != r.shape[0] or (h < 0).any():
        raise ConfigError(f"horizons must be {r.shape[0]} non-negative move counts, got {h.tolist()}")
    return r, s, h


def _counts(mdp: GridMDP, successors: torch.Tensor | None) -> tuple[scipy.sparse.csr_matrix, torch.Tensor]:
    """The transition counts and successor table to use: the MDP's own (cached) unless another table is given."""
    table = mdp._successor_table if successors is None else np.asarray(successors.cpu(), dtype=np.int64)
    if table is mdp._successor_table or np.array_equal(table, mdp._successor_table):
        return mdp.transition_counts(), torch.from_numpy(mdp.successors())
    return transition_counts(table), torch.from_numpy(table)


def _check_domain(domain: str) -> None:
    if domain not in DOMAINS:
        raise ConfigError(f"domain must be one of {list(DOMAINS)}, got {domain!r}")


def _exp_solve(mdp: GridMDP, counts: scipy.sparse.csr_matrix, r: torch.Tensor,
               horizons: np.ndarray) -> tuple[_ExpSolve | None, np.ndarray]:
    """The exponential-domain solve (None where A^T is too large for it) and which maps it solved exactly [B]."""
    t_max = int(horizons.max()) if len(horizons) else 0
    if t_max * np.log(mdp.n_actions) >= LOG_HUGE:
        return None, np.zeros(len(horizons), dtype=bool)
    solve = _ExpSolve(counts, r.numpy(), t_max)
    return solve, solve.exact(horizons)


def soft_visitation(mdp: GridMDP, reward, starts, horizons, *, successors: torch.Tensor | None = None,
                    domain: str = "auto") -> torch.Tensor:
    """E[mu] [B, S] (float64, no gradient) for maps [B, H, W], each from its start cell over its own number of moves.

    ``domain="log"`` forces the log-domain solve for every map (the reference; "auto" uses it only where the
    exponential domain would lose precision).
    """
    _check_domain(domain)
    r, s, h = _inputs(mdp, reward, starts, horizons)
    counts, succ = _counts(mdp, successors)
    if domain == "log":
        return _log_visitation(mdp, r, s, h, succ)
    solve, exact = _exp_solve(mdp, counts, r, h)
    out = torch.from_numpy(solve.visitation(s, h)) if solve is not None else r.new_empty(r.shape)
    if not exact.all():
        redo = np.flatnonzero(~exact)
        out[redo] = _log_visitation(mdp, r[redo], s[redo], h[redo], succ)
    return out


def _log_visitation(mdp: GridMDP, r: torch.Tensor, starts: np.ndarray, horizons: np.ndarray,
                    succ: torch.Tensor) -> torch.Tensor:
    """The log-domain reference: soft value iteration's log-policies, then the forward pass per map."""
    t_max = int(horizons.max()) if len(horizons) else 0
    batch = r.shape[0]
    h = torch.from_numpy(horizons)
    with torch.no_grad():
        maps = r.reshape(batch, mdp.height, mdp.width)
        pi = soft_value_iteration(mdp, maps, horizon=t_max, successors=succ).log_pi.exp()  # [T, B, S, A]
        dist = torch.zeros(batch, mdp.n_states, dtype=torch.float64)
        dist[torch.arange(batch), torch.from_numpy(starts)] = 1.0
        total = dist.clone()
        rows = torch.arange(batch)
        flat_succ = succ.reshape(-1)
        for k in range(t_max):
            active = k < h
            step = (t_max - h + k).clamp(0, max(t_max - 1, 0))
            flow = (dist.unsqueeze(-1) * pi[step, rows]).reshape(batch, -1)
            moved = torch.zeros_like(dist).index_add(1, flat_succ, flow)
            dist = torch.where(active[:, None], moved, dist)
            total = total + dist * active[:, None]
    return total


def _log_partition_values(mdp: GridMDP, r: torch.Tensor, starts: np.ndarray, horizons: np.ndarray,
                          succ: torch.Tensor) -> torch.Tensor:
    """V_{T_b}(s_b) [B] by log-domain soft value iteration (the reference)."""
    value = r
    out = r[torch.arange(len(starts)), torch.from_numpy(starts)].clone()
    for k in range(1, (int(horizons.max()) if len(horizons) else 0) + 1):
        value = r + torch.logsumexp(value[:, succ], dim=-1)
        done = torch.from_numpy(np.flatnonzero(horizons == k))
        out[done] = value[done, torch.from_numpy(starts)[done]]
    return out


class _LogPartition(torch.autograd.Function):
    """V_{T_b}(s_b) [B] whose gradient in the reward is the expected visitation frequency (the max-ent identity)."""

    @staticmethod
    def forward(ctx, flat: torch.Tensor, mdp: GridMDP, starts: np.ndarray, horizons: np.ndarray,
                successors: torch.Tensor | None, domain: str) -> torch.Tensor:
        r = flat.detach()
        counts, succ = _counts(mdp, successors)
        if domain == "log":
            values = _log_partition_values(mdp, r, starts, horizons, succ)
        else:
            solve, exact = _exp_solve(mdp, counts, r, horizons)
            values = (torch.from_numpy(solve.log_partition(r.numpy(), starts, horizons)) if solve is not None
                      else r.new_empty(len(starts)))
            if not exact.all():
                redo = np.flatnonzero(~exact)
                values[redo] = _log_partition_values(mdp, r[redo], starts[redo], horizons[redo], succ)
        ctx.args = (mdp, r, starts, horizons, successors, domain)
        return values

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        mdp, r, starts, horizons, successors, domain = ctx.args
        visits = soft_visitation(mdp, r, starts, horizons, successors=successors, domain=domain)
        return grad[:, None] * visits, None, None, None, None, None


def soft_log_partition(mdp: GridMDP, reward: torch.Tensor, starts, horizons, *,
                       successors: torch.Tensor | None = None, domain: str = "auto") -> torch.Tensor:
    """V_{T_b}(s_b) = log sum over every action sequence of T_b moves from s_b of exp(return), for maps [B, H, W]
    [B] (float64). Differentiable in ``reward``: the gradient is :func:`soft_visitation`."""
    _check_domain(domain)
    r, s, h = _inputs(mdp, reward, starts, horizons)
    if isinstance(reward, torch.Tensor) and reward.requires_grad and torch.is_grad_enabled():
        return _LogPartition.apply(reward.reshape(len(r), -1).double(), mdp, s, h, successors, domain)
    with torch.no_grad():
        return _LogPartition.apply(r, mdp, s, h, successors, domain)
