"""MEDIRL and the T-MEDIRL trajectory-ranking loss, batched over demonstration samples.

- MEDIRL (equation 3): dL/dtheta = (mu_D - E[mu]) dr/dtheta. For each sample the expected visitation E[mu] comes
  from soft value iteration on the current reward with the sample's own horizon (its number of moves), from its
  start cell; the surrogate ``-sum_s (mu_D - E[mu])(s) r(s)`` (with the SVF difference held constant) has exactly
  that gradient. Weight decay on theta is the prior.
- Ranking (equation 5): for a pair with SVCR_i != SVCR_j, each demonstration's return R = sum_t gamma^t r(s_t)
  along its own cell path is computed in torch from the network's rewards, and
  L = -log(exp(R_better) / (exp(R_i) + exp(R_j))) = softplus(R_worse - R_better), better = lower SVCR.
  Its gradient reaches theta. The authors' code computed it on detached values and added its value to every cell's
  reward gradient, so it could only move the reward's level; ``t_medirl_loss`` reproduces that for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from solonav.mdp import GridMDP
from solonav.mdp.maxent import soft_log_partition, soft_visitation
from solonav.utils.validation import ConfigError, check_in


@dataclass
class SampleBatch:
    """Samples as tensors: features [B, C, H, W], padded paths [B, L] (-1 after the end), lengths [B], svcr [B].

    Timed samples (:mod:`solonav.irl.timed`, features [K, C, H, W] for a path of K cells) give features
    [B, L, C, H, W], each sample's last slice repeated past its path's end."""

    features: torch.Tensor
    paths: torch.Tensor
    lengths: torch.Tensor
    svcr: torch.Tensor

    @staticmethod
    def from_samples(samples: list) -> SampleBatch:
        if not samples:
            raise ConfigError("no demonstration samples to batch (an empty split?)")
        longest = max(len(s.path) for s in samples)
        paths = np.full((len(samples), longest), -1, dtype=np.int64)
        for i, s in enumerate(samples):
            paths[i, : len(s.path)] = s.path
        if samples[0].features.ndim == 4:
            features = np.stack([np.concatenate([s.features, np.repeat(s.features[-1:], longest - len(s.path), 0)])
                                 for s in samples])
        else:
            features = np.stack([s.features for s in samples])
        return SampleBatch(torch.from_numpy(features), torch.from_numpy(paths),
                           torch.tensor([len(s.path) for s in samples]), torch.tensor([s.svcr for s in samples]))

    def __len__(self) -> int:
        return len(self.lengths)

    def visitation_counts(self, n_states: int) -> torch.Tensor:
        """mu_D [B, S]: how often each sample's path visits each cell."""
        valid = self.paths >= 0
        counts = torch.zeros(len(self), n_states, dtype=torch.float64)
        counts.scatter_add_(1, self.paths.clamp(min=0), valid.double())
        return counts


def expected_svf_per_horizon(mdp: GridMDP, reward: torch.Tensor, starts: torch.Tensor, horizons: torch.Tensor,
                             successors: torch.Tensor | None = None) -> torch.Tensor:
    """E[mu] [B, S] for maps [B, H, W], each from its start cell over its own number of moves (float64, no grad).

    One solve with the longest horizon serves all (a finite-horizon policy depends only on the moves to go), in the
    exponential domain where that is exact (:func:`solonav.mdp.maxent.soft_visitation`).
    """
    return soft_visitation(mdp, reward, starts, horizons, successors=successors)


def medirl_loss(mdp: GridMDP, reward: torch.Tensor, batch: SampleBatch,
                successors: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """The MEDIRL surrogate (mean over samples) and the SVF difference mu_D - E[mu] [B, S]."""
    starts = batch.paths[:, 0]
    horizons = batch.lengths - 1
    expected = expected_svf_per_horizon(mdp, reward, starts, horizons, successors)
    diff = batch.visitation_counts(mdp.n_states) - expected
    loss = -(diff.to(reward.dtype) * reward.reshape(len(batch), -1)).sum(-1).mean()
    return loss, diff


def discounted_returns(reward: torch.Tensor, batch: SampleBatch, gamma: float) -> torch.Tensor:
    """R_b = sum_t gamma^t r_b(s_t) along each sample's own cell path [B] (differentiable in the reward)."""
    flat = reward.reshape(len(batch), -1)
    valid = batch.paths >= 0
    cell_rewards = flat.gather(1, batch.paths.clamp(min=0)) * valid
    discounts = gamma ** torch.arange(batch.paths.shape[1], dtype=flat.dtype)
    return (cell_rewards * discounts).sum(-1)


def best_returns(reward: torch.Tensor, starts: torch.Tensor, horizons: torch.Tensor, gamma: float) -> torch.Tensor:
    """max over every path of ``horizons[b]`` moves (stay, up, down, left, right) from ``starts[b]`` of
    sum_t gamma^t r_b(s_t), for maps [B, H, W] at once (hard finite-horizon value iteration, no grad).

    With k moves to go V_k = r + gamma * max(V_{k-1} over the cell and its neighbours), V_0 = r; a sample with
    horizon L reads V_L at its start.
    """
    with torch.no_grad():
        r = reward.detach().double()
        batch, h, w = r.shape
        value = r.clone()
        best = torch.full((batch,), -torch.inf, dtype=torch.float64)
        rows, cols = starts // w, starts % w
        index = torch.arange(batch)
        t_max = int(horizons.max()) if len(horizons) else 0
        for k in range(t_max + 1):
            done = horizons == k
            best = torch.where(done, value[index, rows, cols], best)
            if k == t_max:
                break
            pad = F.pad(value, (1, 1, 1, 1), value=-torch.inf)
            neighbours = torch.stack([value, pad[:, :-2, 1:-1], pad[:, 2:, 1:-1], pad[:, 1:-1, :-2], pad[:, 1:-1, 2:]])
            value = r + gamma * neighbours.amax(0)
    return best


def value_differences(reward: torch.Tensor, batch: SampleBatch, gamma: float) -> torch.Tensor:
    """Expected value difference [B] of each demonstration under a reward: the best discounted return over
    paths of its own number of moves from its start cell, minus its own return (>= 0; 0 when the demonstration
    is optimal for the reward)."""
    maps = reward.detach().reshape(len(batch), *reward.shape[-2:]).double()
    best = best_returns(maps, batch.paths[:, 0], batch.lengths - 1, gamma)
    return best - discounted_returns(maps, batch, gamma)


def ranking_loss(returns_i: torch.Tensor, returns_j: torch.Tensor, svcr_i: torch.Tensor,
                 svcr_j: torch.Tensor) -> torch.Tensor:
    """Equation 5 averaged over pairs: -log(exp(R_better) / (exp(R_i) + exp(R_j))), better = lower SVCR."""
    i_better = svcr_i < svcr_j
    better = torch.where(i_better, returns_i, returns_j)
    worse = torch.where(i_better, returns_j, returns_i)
    return F.softplus(worse - better).mean()


# How the ranking loss reaches theta. "autograd": its true gradient through every return (ours). The authors'
# code computed the loss on detached rewards and added its value, one constant, to every cell's reward gradient:
# "broadcast_down" adds it to the loss gradient (descent lowers every reward), "broadcast_up" to the likelihood
# gradient (every reward rises). Neither tells the network which path was the better one.
RANKING_GRADIENTS = ("autograd", "broadcast_down", "broadcast_up")


def t_medirl_loss(loss_medirl: torch.Tensor, loss_rank: torch.Tensor, reward: torch.Tensor, weight: float,
                  ranking_gradient: str = "autograd") -> torch.Tensor:
    """The T-MEDIRL loss L_MEDIRL + weight * L_rank, whose gradient carries the ranking term as
    ``ranking_gradient`` says (the value is the same in every mode)."""
    if ranking_gradient == "autograd":
        return loss_medirl + weight * loss_rank
    check_in("ranking_gradient", ranking_gradient, RANKING_GRADIENTS)
    sign = 1.0 if ranking_gradient == "broadcast_down" else -1.0
    broadcast = sign * loss_rank.detach() * reward.sum() / reward.shape[0]  # d/dr = sign * L / B on every cell
    return loss_medirl + weight * (loss_rank.detach() + broadcast - broadcast.detach())


def pair_accuracy(returns: np.ndarray, svcr: np.ndarray, pairs: np.ndarray) -> float:
    """The paper's ranking accuracy: a pair is correct when the worse-SVCR demonstration has the lower return."""
    if len(pairs) == 0:
        return float("nan")
    i, j = pairs[:, 0], pairs[:, 1]
    worse_is_i = svcr[i] > svcr[j]
    r_worse = np.where(worse_is_i, returns[i], returns[j])
    r_better = np.where(worse_is_i, returns[j], returns[i])
    return float(np.mean(r_worse < r_better))


def distinct_pairs(svcr: np.ndarray, *, min_gap: float = 1e-9) -> np.ndarray:
    """All index pairs (i < j) whose SVCR differ, (K, 2), materialised: quadratic memory, for small sets
    (training and validation use :mod:`solonav.irl.pairs`, which never lists them)."""
    i, j = np.triu_indices(len(svcr), k=1)
    keep = np.abs(svcr[i] - svcr[j]) > min_gap
    return np.stack([i[keep], j[keep]], axis=1)


PAIRINGS = ("all", "case", "start")


def pairing_scope(samples: list, pairing: str = "all") -> tuple[np.ndarray, bool]:
    """Which samples a pairing ranks and whether only pairs within one case count: the single definition of the
    pairings, for training (:func:`ranking_pairs`, :func:`solonav.irl.pairs.ranking_pair_index`) and evaluation
    (``solonav.irl.ranking``).

    "all": any two samples (the paper). "case": two samples of the same case (``DemoSample.case``: one scene,
    driven by several demonstrators). "start": the first segments of two demonstrations of the same case, which
    begin in the same scene and differ only in what the demonstrators did (T-REX's same-start rankings).
    """
    if pairing not in PAIRINGS:
        raise ConfigError(f"pairing must be one of {list(PAIRINGS)}, got {pairing!r}")
    if pairing != "all" and samples and not hasattr(samples[0], "case"):
        raise ConfigError(f"pairing={pairing!r} pairs samples of one case: it needs DemoSamples (with case and "
                          f"t_start), got {type(samples[0]).__name__}")
    if pairing == "start":
        return np.array([k for k, s in enumerate(samples) if s.t_start == 0], dtype=int), True
    return np.arange(len(samples)), pairing == "case"


def ranking_pairs(samples: list, pairing: str = "all") -> np.ndarray:
    """The index pairs of ``samples`` that ``pairing`` ranks (:func:`pairing_scope`), (K, 2), all with different
    SVCR, materialised (:func:`solonav.irl.pairs.ranking_pair_index` is the same list, lazily)."""
    kept, within_case = pairing_scope(samples, pairing)
    pairs = kept[distinct_pairs(np.array([samples[k].svcr for k in kept], dtype=float))]
    if within_case and len(pairs):
        cases = np.array([s.case for s in samples])
        pairs = pairs[cases[pairs[:, 0]] == cases[pairs[:, 1]]]
    return pairs.reshape(-1, 2)


def path_log_likelihoods(mdp: GridMDP, reward: torch.Tensor, batch: SampleBatch,
                         successors: torch.Tensor | None = None) -> torch.Tensor:
    """log P(path) [B] of each sample's cell path under the max-ent policy with the sample's own horizon (float64,
    differentiable in the reward).

    Summed over its moves, log pi telescopes: log P = R(path) - V_T(s_0) + sum_t log n_t, with R the undiscounted
    return over every cell and n_t the number of actions leading from s_t to s_{t+1} (0 for a jump: -inf).
    """
    succ = mdp.successors_torch() if successors is None else successors
    flat = reward.reshape(len(batch), -1).double()
    valid = batch.paths >= 0
    cells = batch.paths.clamp(min=0)
    returns = (flat.gather(1, cells) * valid).sum(-1)
    moves = succ[cells[:, :-1]] == cells[:, 1:, None]  # [B, L - 1, A]
    log_n = torch.where(valid[:, 1:], moves.sum(-1).double().log(), 0.0).sum(-1)
    return returns + log_n - soft_log_partition(mdp, flat, batch.paths[:, 0], batch.lengths - 1, successors=succ)
