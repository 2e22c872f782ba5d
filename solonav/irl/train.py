"""T-MEDIRL training (and MEDIRL, i.e. SoLo DIRL, with the ranking term off): a readable loop, CleanRL style.

Every step draws ``pairs_per_step`` pairs of training samples with different labels (SVCR) from a generator
seeded by (seed, step), so a resumed run draws exactly what an uninterrupted one would; the MEDIRL term uses all
samples of the drawn pairs and the ranking term the pairs themselves. Both variants see the same data; only the
ranking weight differs. The pairs are never listed (:class:`~solonav.irl.pairs.PairIndex`), so memory grows
linearly with the number of samples. Plain MEDIRL on samples without labels (or all of one label) draws
``samples_per_step`` samples uniformly instead. Checkpoints (:mod:`solonav.irl.checkpoint`) hold the weights, the
optimizer state and the metrics so far; the model file is :mod:`solonav.irl.model`'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

import solonav.irl.checkpoint as checkpoint
from solonav.features.stack import FeatureSpec
from solonav.irl.config import TrainConfig
from solonav.irl.medirl import (
    SampleBatch,
    discounted_returns,
    medirl_loss,
    path_log_likelihoods,
    ranking_loss,
    t_medirl_loss,
)
from solonav.irl.model import save_reward_model
from solonav.irl.pairs import concordant_pairs, ranking_pair_index
from solonav.irl.reward_net import RewardNet, RewardNetConfig
from solonav.irl.timed import PLANNER, space_time_mdp, timed_log_likelihoods, timed_returns, timed_rewards
from solonav.mdp import GridMDP
from solonav.utils.validation import ConfigError

# A step's draw: the samples of the batch (sorted, distinct) and, for ranking, each pair's two places among them.
Draw = Callable[[np.random.Generator], tuple[np.ndarray, np.ndarray | None]]


@dataclass
class TrainResult:
    net: RewardNet
    metrics: dict
    log: list[dict] = field(default_factory=list)


def _timed(batch: SampleBatch) -> bool:
    return batch.features.ndim == 5


def _rewards(net: RewardNet, batch: SampleBatch) -> torch.Tensor:
    """Rewards [B, H, W], or [B, K, H, W] for a timed batch (one map per step)."""
    return timed_rewards(net, batch.features).double() if _timed(batch) else net(batch.features)


def _returns(mdp: GridMDP, reward: torch.Tensor, batch: SampleBatch, gamma: float) -> torch.Tensor:
    if _timed(batch):
        return timed_returns(mdp, reward, batch, gamma)
    return discounted_returns(reward, batch, gamma)


def evaluate(net: RewardNet, mdp: GridMDP, batch: SampleBatch, gamma: float) -> dict:
    """Ranking accuracy over all pairs of the batch with different labels (counted, never listed; NaN without
    such pairs), their number, the per-move negative log-likelihood of the paths and the number of samples
    (timed batches: of the timed paths, on the time-expanded ``mdp``)."""
    with torch.no_grad():
        reward = _rewards(net, batch)
        returns = _returns(mdp, reward, batch, gamma).numpy()
        loglik = timed_log_likelihoods(mdp, reward, batch) if _timed(batch) else _log_likelihoods(mdp, reward, batch)
    right, pairs = concordant_pairs(returns, batch.svcr.numpy())
    moves = float((batch.lengths - 1).sum())
    return {"ranking_accuracy": right / pairs if pairs else float("nan"), "pairs": int(pairs),
            "nll_per_move": float(-loglik.sum() / max(moves, 1.0)), "samples": len(batch)}


_POLICY_ENTRIES = 2**25  # a likelihood solve's policy [T, B, S, A] above this many entries goes in chunks of B


def _log_likelihoods(mdp: GridMDP, reward: torch.Tensor, batch: SampleBatch) -> torch.Tensor:
    """:func:`path_log_likelihoods` of the whole batch, solved in chunks of samples where one solve's policy
    would not fit in about 256 MB (a large validation set); batches below that are solved at once, as before."""
    per_sample = max(int(batch.lengths.max()) - 1, 1) * mdp.n_states * mdp.n_actions
    chunk = max(1, _POLICY_ENTRIES // per_sample)
    if len(batch) <= chunk:
        return path_log_likelihoods(mdp, reward, batch)
    parts = []
    for first in range(0, len(batch), chunk):
        rows = slice(first, first + chunk)
        part = SampleBatch(batch.features[rows], batch.paths[rows], batch.lengths[rows], batch.svcr[rows])
        parts.append(path_log_likelihoods(mdp, reward[rows], part))
    return torch.cat(parts)


def batch_sampler(samples: list, config: TrainConfig) -> tuple[Draw, int]:
    """How each step draws its batch, and the number of training pairs (0 when drawing samples uniformly).

    Pairs with different labels (``config.pairing``) as long as there are any; ranking needs them, so with
    ``config.ranking`` labels that are missing or all equal are refused. Plain MEDIRL without such pairs draws
    ``config.uniform_batch`` distinct samples uniformly.
    """
    labels = np.array([s.svcr for s in samples], dtype=float)
    unlabelled = np.isnan(labels)
    if unlabelled.any() and not unlabelled.all():
        raise ConfigError(f"{int(unlabelled.sum())} of {len(samples)} training samples have no label (NaN): "
                          "label every sample or none")
    if unlabelled.all() and config.ranking:
        raise ConfigError("train.ranking needs labelled samples (a label per sample ranks the pairs); "
                          "train with ranking off for plain MEDIRL")
    pairs = ranking_pair_index(samples, config.pairing) if not unlabelled.all() else None
    if pairs is not None and len(pairs):
        def draw_pairs(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
            chosen = pairs[rng.integers(len(pairs), size=config.pairs_per_step)]
            members, inverse = np.unique(chosen.reshape(-1), return_inverse=True)
            return members, inverse.reshape(-1, 2)

        return draw_pairs, len(pairs)
    if config.ranking:
        if config.pairing == "all":
            raise ConfigError("every training sample has the same SVCR: ranking needs demonstrations that differ")
        raise ConfigError(f"no training pairs with train.pairing={config.pairing!r}: no two samples of one case "
                          f"{'(both first segments) ' if config.pairing == 'start' else ''}differ in SVCR")
    size = min(len(samples), config.uniform_batch)
    return (lambda rng: (np.sort(rng.choice(len(samples), size=size, replace=False)), None)), 0


def _ranking_term(mdp: GridMDP, reward: torch.Tensor, batch: SampleBatch, places: np.ndarray | None,
                  gamma: float) -> torch.Tensor:
    """Equation 5 over the drawn pairs (0 for a uniform draw, which has none)."""
    if places is None:
        return torch.zeros((), dtype=reward.dtype)
    returns = _returns(mdp, reward, batch, gamma)
    idx = torch.from_numpy(places)
    return ranking_loss(returns[idx[:, 0]], returns[idx[:, 1]], batch.svcr[idx[:, 0]], batch.svcr[idx[:, 1]])


def train_step(net: RewardNet, optimizer: torch.optim.Optimizer, mdp: GridMDP, samples: list, draw: Draw,
               step: int, config: TrainConfig, successors: torch.Tensor | None = None) -> dict:
    """One training step (the body of :func:`train`'s loop): the batch drawn from a generator seeded by
    (seed, step), the MEDIRL and ranking terms, one optimizer step; the step's row of the log. Timed samples
    (``config.space_time``): the MEDIRL term is the timed paths' negative log-likelihood on the time-expanded
    ``mdp`` (the same gradient, expected minus demonstrated visits, per step and cell)."""
    members, places = draw(np.random.default_rng([config.seed, step]))
    batch = SampleBatch.from_samples([samples[k] for k in members])
    reward = _rewards(net, batch)
    if _timed(batch):
        loss_medirl = -timed_log_likelihoods(mdp, reward, batch).mean()
    else:
        loss_medirl, _ = medirl_loss(mdp, reward, batch, successors)
    loss_rank = _ranking_term(mdp, reward, batch, places, config.return_gamma)
    weight = config.ranking_weight if config.ranking else 0.0
    loss = t_medirl_loss(loss_medirl, loss_rank, reward, weight, config.ranking_gradient)
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return {"step": step + 1, "loss": loss.item(), "medirl": loss_medirl.item(), "ranking": loss_rank.item()}


def train(train_samples: list, val_samples: list, spec: FeatureSpec, config: TrainConfig,
          out: str | Path | None = None, *, data_digest: str = "", command: str = "", resume: bool = False,
          progress: bool = True, tensorboard: str | Path | None = None) -> TrainResult:
    """Train a reward network on ``train_samples``; write the model to ``out`` (none: no files, no checkpoints)
    with its record, and the per-step metrics to ``out`` with suffix .csv.

    ``tensorboard``: also log every step's metrics there as TensorBoard scalars (``train/...``, ``val/...``); a
    resumed run purges the steps after its checkpoint that an interrupted run had logged.
    """
    if not train_samples:
        raise ConfigError("no training samples (is the dataset empty, or are all segments shorter than 2 cells?)")
    timed = train_samples[0].features.ndim == 4
    if timed != config.space_time:
        raise ConfigError(f"train.space_time is {config.space_time} but the samples are "
                          f"{'timed' if timed else 'time-free'} (solonav.irl.timed.timed_samples makes timed ones)")
    draw, n_pairs = batch_sampler(train_samples, config)
    mdp = space_time_mdp(spec.rows, spec.cols) if timed else GridMDP(spec.rows, spec.cols)
    succ = mdp.successors_torch()
    val_batch = SampleBatch.from_samples(val_samples) if val_samples else None

    torch.manual_seed(config.seed)
    net = RewardNet(RewardNetConfig(in_channels=len(spec.channels), hidden=tuple(config.hidden),
                                    context=config.context, scene_bias=config.scene_bias))
    optimizer = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    ckpt_path = Path(f"{out}.ckpt") if out is not None else None
    start_step, log = 0, []
    if resume and ckpt_path is not None and ckpt_path.exists():
        start_step, log = checkpoint.load_checkpoint(ckpt_path, net, optimizer, config, data_digest)
    report = checkpoint.Reporter(config.steps, start_step, tensorboard, progress,
                                 "T-MEDIRL" if config.ranking else "MEDIRL")
    t0 = time.perf_counter()
    for step in range(start_step, config.steps):
        row = train_step(net, optimizer, mdp, train_samples, draw, step, config, succ)
        if val_batch is not None and ((step + 1) % config.eval_every == 0 or step + 1 == config.steps):
            row.update(_prefixed(evaluate(net, mdp, val_batch, config.return_gamma)))
        log.append(row)
        report.step(row)
        if ckpt_path is not None and (step + 1) % config.checkpoint_every == 0 and step + 1 < config.steps:
            report.flush()
            checkpoint.save_checkpoint(ckpt_path, net, optimizer, step + 1, log, config, data_digest)
    report.close()
    metrics = {"train_seconds_this_run": time.perf_counter() - t0, "steps": config.steps,
               "train_samples": len(train_samples), "train_pairs": n_pairs}
    if val_batch is not None:
        metrics.update(_prefixed(evaluate(net, mdp, val_batch, config.return_gamma)))
    if out is not None:
        _finish(Path(out), ckpt_path, net, spec, config, metrics, log, data_digest, command)
    return TrainResult(net, metrics, log)


def _prefixed(figures: dict) -> dict:
    return {f"val_{k}": v for k, v in figures.items()}


def _finish(out: Path, ckpt_path: Path, net: RewardNet, spec: FeatureSpec, config: TrainConfig, metrics: dict,
            log: list[dict], digest: str, command: str) -> None:
    """The model file and its record, the metrics log beside it; the checkpoint goes."""
    save_reward_model(out, net, spec, config=config, metrics=metrics, data_digest=digest, command=command,
                      planner=PLANNER if config.space_time else None)
    checkpoint.write_log(out.with_suffix(".csv"), log)
    if ckpt_path.exists():
        ckpt_path.unlink()
