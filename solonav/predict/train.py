"""Training: Adam on the ADE loss, batches of whole windows, validation-selected weights, resumable checkpoints.

Everything random derives from the seed: the initial weights (``torch.manual_seed(seed)``) and, per epoch, the
window order and the augmentation, rotation and mirroring (``numpy.random.default_rng([seed, epoch])``), so a
run resumed from a checkpoint continues exactly as the uninterrupted run would.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from solonav.predict.data import WindowSet
from solonav.predict.evaluate import evaluate_windows
from solonav.predict.models import ModelConfig, build_model, scene_pairs
from solonav.predict.predictor import TorchPredictor
from solonav.utils.io import atomic_path
from solonav.utils.validation import ConfigError, check_learning_rate, check_positive, config_from_dict


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings (recorded with the model)."""

    epochs: int = 20
    batch_windows: int = 64
    lr: float = 1e-3
    weight_decay: float = 0.0
    clip: float = 1.0
    rotate: bool = True
    flip: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_windows"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ConfigError(f"train.{name} must be a positive integer, got {value!r}")
        check_learning_rate("train.lr", self.lr)
        check_positive("train.weight_decay", self.weight_decay, allow_zero=True)
        check_positive("train.clip", self.clip)
        for name in ("rotate", "flip"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"train.{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        return config_from_dict(cls, data, prefix="train.")


@dataclass
class TrainResult:
    """The selected model and how training went."""

    model: torch.nn.Module
    best_epoch: int
    best_val: dict
    history: list[dict]
    wall_time_s: float
    epochs_run: int


def rotate_windows(obs: np.ndarray, fut: np.ndarray, sizes: np.ndarray, rng: np.random.Generator
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Rotate every window about the origin by its own random angle (the same for all its tracks)."""
    theta = np.repeat(rng.uniform(0.0, 2 * math.pi, len(sizes)), sizes)
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]

    def rot(x: np.ndarray) -> np.ndarray:
        return np.stack([c * x[..., 0] - s * x[..., 1], s * x[..., 0] + c * x[..., 1]], axis=-1)

    return rot(obs).astype(np.float32), rot(fut).astype(np.float32)


def flip_windows(obs: np.ndarray, fut: np.ndarray, sizes: np.ndarray, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Mirror half the windows (y -> -y, all tracks of a window alike), drawn at random."""
    sign = np.where(np.repeat(rng.random(len(sizes)) < 0.5, sizes), -1.0, 1.0).astype(np.float32)
    scale = np.stack([np.ones_like(sign), sign], axis=1)[:, None, :]
    return obs * scale, fut * scale


def ade_loss(pred: torch.Tensor, fut: torch.Tensor) -> torch.Tensor:
    """Mean Euclidean error over tracks and steps (the ADE itself)."""
    return (pred - fut).norm(dim=-1).mean()


def _batches(n_windows: int, batch: int, rng: np.random.Generator) -> list[np.ndarray]:
    order = rng.permutation(n_windows)
    return [order[i:i + batch] for i in range(0, n_windows, batch)]


@dataclass
class _Run:
    """The state of one training run that a checkpoint carries: the model and its optimiser, the best epoch so
    far and the history."""

    model: torch.nn.Module
    optimizer: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.LRScheduler
    best_state: dict
    best_val: dict = dataclasses.field(default_factory=dict)
    best_epoch: int = 0
    history: list = dataclasses.field(default_factory=list)
    epoch: int = 0  # epochs done
    elapsed: float = 0.0  # seconds spent before this process took over

    @classmethod
    def start(cls, model_config: ModelConfig, tc: TrainConfig) -> _Run:
        torch.manual_seed(tc.seed)
        model = build_model(model_config)
        optimizer = torch.optim.Adam(model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
        scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=tc.epochs, eta_min=tc.lr * 0.05)
        return cls(model, optimizer, scheduler, {k: v.clone() for k, v in model.state_dict().items()})

    def resume(self, ckpt: Path, model_config: ModelConfig, tc: TrainConfig) -> None:
        """Continue from the checkpoint ``ckpt``, refused if another configuration made it."""
        state = torch.load(ckpt, map_location="cpu", weights_only=True)
        if state.get("model_config") != model_config.to_dict() or state.get("train_config") != tc.to_dict():
            raise ConfigError(f"{ckpt}: checkpoint was made with another model/train config; "
                              f"remove it or drop --resume")
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.scheduler.load_state_dict(state["scheduler"])
        self.best_state, self.best_val, self.best_epoch = state["best_state"], state["best_val"], state["best_epoch"]
        self.history, self.epoch, self.elapsed = state["history"], state["epoch"], state["elapsed"]

    def save(self, ckpt: Path, model_config: ModelConfig, tc: TrainConfig, elapsed: float) -> None:
        """Rewrite the checkpoint ``ckpt`` atomically."""
        state = {"model_config": model_config.to_dict(), "train_config": tc.to_dict(),
                 "model": self.model.state_dict(), "optimizer": self.optimizer.state_dict(),
                 "scheduler": self.scheduler.state_dict(), "best_state": self.best_state, "best_val": self.best_val,
                 "best_epoch": self.best_epoch, "history": self.history, "epoch": self.epoch, "elapsed": elapsed}
        with atomic_path(ckpt) as tmp:
            torch.save(state, tmp)

    def keep_if_best(self, val: dict) -> None:
        """Record the epoch just done; its weights become the best if its validation ADE is the lowest so far."""
        if not self.best_val or val["ade"] < self.best_val["ade"]:
            self.best_val, self.best_epoch = {"ade": val["ade"], "fde": val["fde"]}, self.epoch
            self.best_state = {k: v.clone() for k, v in self.model.state_dict().items()}


def _train_epoch(run: _Run, tc: TrainConfig, train_set: WindowSet, epoch: int,
                 progress: Callable[[int, int, int, float], None] | None) -> float:
    """One pass over ``train_set`` in the epoch's seeded order and augmentation; the mean training ADE."""
    rng = np.random.default_rng([tc.seed, epoch])
    model, optimizer = run.model, run.optimizer
    model.train()
    batches = _batches(train_set.n_windows, tc.batch_windows, rng)
    total, count = 0.0, 0
    for b, windows in enumerate(batches):
        sub = train_set.subset(np.sort(windows))
        obs, fut = sub.obs, sub.fut
        if tc.rotate:
            obs, fut = rotate_windows(obs, fut, sub.window_sizes, rng)
        if tc.flip:
            obs, fut = flip_windows(obs, fut, sub.window_sizes, rng)
        pairs = scene_pairs(sub.starts)
        pred = model(torch.from_numpy(obs), pairs)
        loss = ade_loss(pred, torch.from_numpy(fut))
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), tc.clip)
        optimizer.step()
        total += loss.item() * len(obs)
        count += len(obs)
        if progress:
            progress(epoch, b, len(batches), loss.item())
    run.scheduler.step()
    return total / count


def train_model(model_config: ModelConfig, train_config: TrainConfig, train_set: WindowSet, val_set: WindowSet,
                checkpoint: str | os.PathLike | None = None, resume: bool = False,
                progress: Callable[[int, int, int, float], None] | None = None,
                log: Callable[[str], None] | None = None) -> TrainResult:
    """Train ``model_config`` on ``train_set``, keep the epoch with the best validation ADE (Social GAN windows).

    ``checkpoint`` (a .pt path) is rewritten atomically after every epoch; with ``resume`` an existing one is
    continued. ``progress(epoch, batch, n_batches, loss)`` is called after every batch.
    """
    if train_set.n_windows == 0:
        raise ConfigError("no training windows (every track shorter than obs_len + pred_len frames?)")
    if val_set.n_windows == 0:
        raise ConfigError("no validation windows")
    tc = train_config
    run = _Run.start(model_config, tc)
    ckpt = Path(checkpoint) if checkpoint is not None else None
    if resume and ckpt is not None and ckpt.is_file():
        run.resume(ckpt, model_config, tc)
        if log:
            log(f"resumed from {ckpt} after epoch {run.epoch}")
    start_epoch = run.epoch
    val_sgan = val_set.select()
    t0 = time.perf_counter() - run.elapsed
    for epoch in range(start_epoch, tc.epochs):
        te = time.perf_counter()
        train_ade = _train_epoch(run, tc, train_set, epoch, progress)
        train_time = time.perf_counter() - te
        val = evaluate_windows(TorchPredictor(run.model), val_sgan)["sgan"]
        run.model.train()
        run.epoch = epoch + 1
        run.history.append({"epoch": epoch + 1, "train_ade": train_ade, "val_ade": val["ade"], "val_fde": val["fde"],
                            "epoch_time_s": train_time})
        run.keep_if_best(val)
        if log:
            log(f"epoch {epoch + 1}/{tc.epochs}: train ADE {train_ade:.4f}  val ADE {val['ade']:.4f} "
                f"FDE {val['fde']:.4f}  ({train_time:.1f} s)")
        if ckpt is not None:
            run.save(ckpt, model_config, tc, time.perf_counter() - t0)
    run.model.load_state_dict(run.best_state)
    run.model.eval()
    return TrainResult(run.model, run.best_epoch, run.best_val, run.history, time.perf_counter() - t0,
                       tc.epochs - start_epoch)
