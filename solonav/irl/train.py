"""T-MEDIRL training (and MEDIRL, i.e. SoLo DIRL, with the ranking term off): a readable loop, CleanRL style.

Every step draws ``pairs_per_step`` pairs of training samples with different SVCR (from a generator seeded by
(seed, step), so a resumed run draws exactly what an uninterrupted one would); the MEDIRL term uses all samples of
the drawn pairs and the ranking term the pairs themselves. Both variants see the same data; only the ranking
weight differs. Checkpoints hold the weights, the optimizer state and the metrics so far.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from solonav.features.stack import FeatureSpec
from solonav.irl.medirl import (
    PAIRINGS,
    RANKING_GRADIENTS,
    SampleBatch,
    discounted_returns,
    distinct_pairs,
    medirl_loss,
    pair_accuracy,
    path_log_likelihoods,
    ranking_loss,
    ranking_pairs,
    t_medirl_loss,
)
from solonav.irl.reward_net import RewardNet, RewardNetConfig
from solonav.mdp import GridMDP
from solonav.utils.io import atomic_path, atomic_write_text, nan_to_null
from solonav.utils.validation import ConfigError, check_in, check_learning_rate, check_positive
from solonav.utils.weights import load_state_into, load_weights_file

MODEL_FORMAT = "solonav-reward-model"
MODEL_VERSION = 1


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 1500
    pairs_per_step: int = 16
    lr: float = 3e-3
    weight_decay: float = 1e-4
    ranking: bool = True
    ranking_weight: float = 100.0
    return_gamma: float = 0.95
    hidden: tuple[int, ...] = (32, 32)
    context: bool = False
    scene_bias: bool = False
    pairing: str = "all"  # which training pairs to rank: all, case (same case) or start (first segments of one case)
    ranking_gradient: str = "autograd"  # see RANKING_GRADIENTS
    seed: int = 0
    eval_every: int = 100
    checkpoint_every: int = 250

    def __post_init__(self) -> None:
        for name in ("steps", "pairs_per_step", "eval_every", "checkpoint_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ConfigError(f"train.{name} must be a positive integer, got {value!r}")
        check_learning_rate("train.lr", self.lr)
        check_positive("train.weight_decay", self.weight_decay, allow_zero=True)
        check_positive("train.ranking_weight", self.ranking_weight, allow_zero=True)
        check_in("train.ranking_gradient", self.ranking_gradient, RANKING_GRADIENTS)
        if self.pairing not in PAIRINGS:
            raise ConfigError(f"train.pairing must be one of {list(PAIRINGS)}, got {self.pairing!r}")
        if not 0 < self.return_gamma <= 1:
            raise ConfigError(f"train.return_gamma must be in (0, 1], got {self.return_gamma!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d


def data_digest(dataset_digest: str, spec: FeatureSpec, label: str = "svcr") -> str:
    """What a model was trained on: the dataset, the grid and features it was cut on, and the label that ranked
    its pairs (the default "svcr" adds nothing, so earlier models keep their digests)."""
    labelled = "" if label == "svcr" else f"|label={label.replace('-', '_')}"
    return hashlib.sha256(f"{dataset_digest}|{json.dumps(spec.to_dict(), sort_keys=True)}{labelled}".encode()
                          ).hexdigest()


@dataclass
class TrainResult:
    net: RewardNet
    metrics: dict
    log: list[dict] = field(default_factory=list)


def _evaluate(net: RewardNet, mdp: GridMDP, batch: SampleBatch, pairs: np.ndarray, gamma: float) -> dict:
    with torch.no_grad():
        reward = net(batch.features)
        returns = discounted_returns(reward, batch, gamma).numpy()
        loglik = path_log_likelihoods(mdp, reward, batch)
    moves = float((batch.lengths - 1).sum())
    return {"ranking_accuracy": pair_accuracy(returns, batch.svcr.numpy(), pairs), "pairs": int(len(pairs)),
            "nll_per_move": float(-loglik.sum() / max(moves, 1.0)), "samples": len(batch)}


def train(train_samples: list, val_samples: list, spec: FeatureSpec, config: TrainConfig, out: str | Path, *,
          data_digest: str = "", command: str = "", resume: bool = False, progress: bool = True,
          tensorboard: str | Path | None = None) -> TrainResult:
    """Train a reward network on ``train_samples``; write the model to ``out`` and its record beside it.

    ``tensorboard``: also log every step's metrics there as TensorBoard scalars (``train/...``, ``val/...``); a
    resumed run purges the steps after its checkpoint that an interrupted run had logged.
    """
    out = Path(out)
    if not train_samples:
        raise ConfigError("no training samples (is the dataset empty, or are all segments shorter than 2 cells?)")
    pairs = ranking_pairs(train_samples, config.pairing)
    if len(pairs) == 0:
        if config.pairing == "all":
            raise ConfigError("every training sample has the same SVCR: ranking needs demonstrations that differ")
        raise ConfigError(f"no training pairs with train.pairing={config.pairing!r}: no two samples of one case "
                          f"{'(both first segments) ' if config.pairing == 'start' else ''}differ in SVCR")
    mdp = GridMDP(spec.rows, spec.cols)
    succ = mdp.successors_torch()
    val_batch = SampleBatch.from_samples(val_samples) if val_samples else None
    val_pairs = distinct_pairs(val_batch.svcr.numpy()) if val_batch is not None else np.zeros((0, 2), int)

    torch.manual_seed(config.seed)
    net = RewardNet(RewardNetConfig(in_channels=len(spec.channels), hidden=tuple(config.hidden),
                                    context=config.context, scene_bias=config.scene_bias))
    optimizer = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    ckpt_path = out.with_suffix(out.suffix + ".ckpt")
    start_step, log = 0, []
    if resume and ckpt_path.exists():
        state = load_weights_file(ckpt_path, "training checkpoint")
        if not isinstance(state, dict) or state.get("config") != config.to_dict() \
                or state.get("data_digest") != data_digest:
            raise ConfigError(f"{ckpt_path}: checkpoint was made with another configuration or dataset; "
                              "delete it or train without --resume")
        load_state_into(net, state.get("model"), ckpt_path, "training checkpoint")
        try:
            optimizer.load_state_dict(state["optimizer"])
            start_step, log = int(state["step"]), list(state["log"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{ckpt_path}: incomplete training checkpoint ({type(exc).__name__}: {exc}); "
                              "delete it or train without --resume") from None
    weight = config.ranking_weight if config.ranking else 0.0
    writer = _tensorboard_writer(tensorboard, start_step) if tensorboard is not None else None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=config.steps, initial=start_step, desc="T-MEDIRL" if config.ranking else "MEDIRL",
                   unit="step")
    t0 = time.perf_counter()
    for step in range(start_step, config.steps):
        rng = np.random.default_rng([config.seed, step])
        chosen = pairs[rng.integers(len(pairs), size=config.pairs_per_step)]
        members, inverse = np.unique(chosen.reshape(-1), return_inverse=True)
        batch = SampleBatch.from_samples([train_samples[k] for k in members])
        reward = net(batch.features)
        loss_medirl, _ = medirl_loss(mdp, reward, batch, succ)
        returns = discounted_returns(reward, batch, config.return_gamma)
        idx = torch.from_numpy(inverse.reshape(-1, 2))
        loss_rank = ranking_loss(returns[idx[:, 0]], returns[idx[:, 1]], batch.svcr[idx[:, 0]], batch.svcr[idx[:, 1]])
        loss = t_medirl_loss(loss_medirl, loss_rank, reward, weight, config.ranking_gradient)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        row = {"step": step + 1, "loss": loss.item(), "medirl": loss_medirl.item(), "ranking": loss_rank.item()}
        if val_batch is not None and ((step + 1) % config.eval_every == 0 or step + 1 == config.steps):
            row.update({f"val_{k}": v for k, v in _evaluate(net, mdp, val_batch, val_pairs,
                                                             config.return_gamma).items()})
        log.append(row)
        if writer is not None:
            for key, value in row.items():
                if key != "step":
                    writer.add_scalar(f"val/{key[4:]}" if key.startswith("val_") else f"train/{key}", value, step + 1)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{row['loss']:.3f}", rank=f"{row['ranking']:.3f}")
        if (step + 1) % config.checkpoint_every == 0 and step + 1 < config.steps:
            if writer is not None:
                writer.flush()
            _save_checkpoint(ckpt_path, net, optimizer, step + 1, log, config, data_digest)
    if bar is not None:
        bar.close()
    if writer is not None:
        writer.close()
    metrics = {"train_seconds_this_run": time.perf_counter() - t0, "steps": config.steps,
               "train_samples": len(train_samples), "train_pairs": int(len(pairs))}
    if val_batch is not None:
        metrics.update({f"val_{k}": v for k, v in _evaluate(net, mdp, val_batch, val_pairs,
                                                             config.return_gamma).items()})
    save_reward_model(out, net, spec, config=config, metrics=metrics, data_digest=data_digest, command=command)
    _write_log(out.with_suffix(".csv"), log)
    if ckpt_path.exists():
        ckpt_path.unlink()
    return TrainResult(net, metrics, log)


def _tensorboard_writer(folder: str | Path, start_step: int):
    """A TensorBoard SummaryWriter on ``folder``; after a resume at ``start_step`` it purges later steps."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise ConfigError("tensorboard logging needs the tensorboard package: pip install 'solonav[tensorboard]'"
                          ) from None
    return SummaryWriter(str(folder), purge_step=start_step + 1 if start_step else None)


def _save_checkpoint(path: Path, net, optimizer, step: int, log: list, config: TrainConfig, digest: str) -> None:
    with atomic_path(path) as tmp:
        torch.save({"model": net.state_dict(), "optimizer": optimizer.state_dict(), "step": step, "log": log,
                    "config": config.to_dict(), "data_digest": digest}, tmp)


def _write_log(path: Path, log: list[dict]) -> None:
    keys: list[str] = []
    for row in log:
        keys += [k for k in row if k not in keys]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=keys)
    writer.writeheader()
    writer.writerows(log)
    atomic_write_text(path, buffer.getvalue())


def save_reward_model(path: str | Path, net: RewardNet, spec: FeatureSpec, *, config: TrainConfig | None = None,
                      metrics: dict | None = None, data_digest: str = "", command: str = "") -> None:
    """Weights and their record in one ``torch.save`` file (plain tensors and strings), plus ``<path>.json``."""
    path = Path(path)
    record = nan_to_null({"format": MODEL_FORMAT, "version": MODEL_VERSION, "reward_net": net.config.to_dict(),
                          "feature_spec": spec.to_dict(), "train_config": config.to_dict() if config else None,
                          "metrics": metrics or {}, "data_digest": data_digest, "command": command})
    with atomic_path(path) as tmp:
        torch.save({"record_json": json.dumps(record, sort_keys=True), "state_dict": net.state_dict()}, tmp)
    atomic_write_text(path.with_suffix(".json"), json.dumps(record, indent=2, sort_keys=True, default=str))


def load_reward_model(path: str | Path, expected: FeatureSpec | None = None) -> tuple[RewardNet, dict]:
    """Load a model without executing code (``weights_only``); refuse one whose features or grid differ."""
    path = Path(path)
    payload = load_weights_file(path, "solonav reward model")
    try:
        record = json.loads(payload["record_json"])
        state_dict = payload["state_dict"]
    except Exception as exc:  # noqa: BLE001 - any payload without its record gets the same clear message
        raise ConfigError(f"{path}: not a readable solonav reward model ({type(exc).__name__}: {exc})") from None
    if not isinstance(record, dict) or record.get("format") != MODEL_FORMAT or record.get("version") != MODEL_VERSION:
        raise ConfigError(f"{path}: not a version-{MODEL_VERSION} {MODEL_FORMAT} file")
    try:
        spec = FeatureSpec.from_dict(record["feature_spec"])
        cfg = record["reward_net"]
        net_config = RewardNetConfig(cfg["in_channels"], tuple(cfg["hidden"]), cfg["activation"],
                                     bool(cfg.get("context", False)), bool(cfg.get("scene_bias", False)))
    except (KeyError, TypeError, ValueError) as exc:  # ConfigError included: say which file it came from
        detail = f"missing {exc}" if isinstance(exc, KeyError) else str(exc)
        raise ConfigError(f"{path}: invalid model record ({detail})") from None
    if expected is not None:
        expected.check_compatible(spec, what=f"model {path.name}")
    net = RewardNet(net_config)
    load_state_into(net, state_dict, path, "reward model")
    net.eval()
    return net, record
