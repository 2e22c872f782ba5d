"""Two ways into training: from a demonstration dataset (cut samples, then train: ``solonav train`` and every
sweep trial), and the generic entry point :func:`fit_reward` for any feature maps with demonstrated cell paths.

:func:`fit_reward` needs no robot episodes: features ``[N, C, H, W]`` (any channels), one path of grid cells per
map (row-major state indices ``row * W + col``, each step a move of :class:`~solonav.mdp.GridMDP`: stay or one of
the four neighbours) and, optionally, one label per map (lower is better; with labels and ``ranking`` it trains
T-MEDIRL, which ranks pairs of different labels). Without labels it trains plain MEDIRL on uniformly drawn maps.
``examples/gridworld_irl.py`` recovers a known reward this way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from solonav.features.stack import FEATURE_VERSION, FeatureSpec, LayerSpec
from solonav.irl.config import TrainConfig
from solonav.irl.model import data_digest
from solonav.irl.samples import PathSample, load_samples
from solonav.irl.timed import timed_samples
from solonav.irl.train import TrainResult, train
from solonav.mdp import GridMDP
from solonav.sim.recording import DemoDataset
from solonav.utils.validation import ConfigError


def train_on_dataset(data: str | Path, stack, config: TrainConfig, out: str | Path | None, *, label: str = "svcr",
                     command: str = "", resume: bool = False, progress: bool = False,
                     tensorboard: str | Path | None = None, need_validation: bool = False,
                     warn: Callable[[str], None] | None = None) -> TrainResult:
    """Cut a dataset's train and val splits on ``stack`` (a :class:`~solonav.features.FeatureStack`), ranked by
    ``label``, and train on them; the model records the dataset, grid, features and label it was trained on.
    ``warn`` hears every refused episode file; ``need_validation`` refuses a dataset without validation samples.
    With ``config.space_time`` the samples are timed (:func:`solonav.irl.timed.timed_samples`)."""
    dataset = DemoDataset.open(data)
    label = label.replace("-", "_")
    splits = ("train", "val")
    records = {split: dataset.episodes(split) for split in splits} if config.space_time else None  # read once
    samples = load_samples(dataset, stack, splits=splits, label=label, records=records)
    if config.space_time:
        samples = timed_samples(dataset, stack, samples, records)
    for problem in dataset.problems:
        if warn is not None:
            warn(f"skipped {problem}")
    if need_validation and not samples["val"]:
        raise ConfigError(f"{data} has no validation samples to score on")
    return train(samples["train"], samples["val"], stack.spec, config, out,
                 data_digest=data_digest(dataset.digest(), stack.spec, label, config.space_time), command=command,
                 resume=resume, progress=progress, tensorboard=tensorboard)


def generic_spec(channels: int, rows: int, cols: int, resolution: float = 1.0) -> FeatureSpec:
    """The spec of feature maps that no solonav layer made: one layer "features" of ``channels`` channels."""
    return FeatureSpec(FEATURE_VERSION, (LayerSpec("features", tuple(f"f{k}" for k in range(channels))),), rows,
                       cols, float(resolution))


def path_samples(features: np.ndarray, paths: Sequence[Sequence[int]],
                 labels: Sequence[float] | None = None) -> list[PathSample]:
    """Checked :class:`PathSample` s: features [N, C, H, W] (finite), N paths of at least 2 cells, each step a
    move of the grid, and N finite labels (or none)."""
    features = np.asarray(features, dtype=np.float32)
    if features.ndim != 4 or 0 in features.shape:
        raise ConfigError(f"features must be an [N, C, H, W] array with no empty axis, got shape {features.shape}")
    if not np.all(np.isfinite(features)):
        raise ConfigError("features must be finite, got NaN or infinite values")
    n, _, rows, cols = features.shape
    if len(paths) != n:
        raise ConfigError(f"paths must hold one path per feature map ({n}), got {len(paths)}")
    if labels is not None:
        labels = np.asarray(labels, dtype=float).reshape(-1)
        if len(labels) != n or not np.all(np.isfinite(labels)):
            raise ConfigError(f"labels must be {n} finite numbers (one per map) or None, got {labels!r}")
    mdp = GridMDP(rows, cols)
    out = []
    for k, path in enumerate(paths):
        cells = np.asarray(path, dtype=np.int64).reshape(-1)
        if len(cells) < 2 or cells.min() < 0 or cells.max() >= rows * cols or not mdp.path_is_feasible(cells):
            raise ConfigError(f"paths[{k}] must be at least 2 cells of the {rows} x {cols} grid (0..{rows * cols - 1}),"
                              f" each a move from the one before (stay or a 4-neighbour), got {cells.tolist()}")
        out.append(PathSample(features[k], cells, float(labels[k]) if labels is not None else float("nan")))
    return out


def fit_reward(features: np.ndarray, paths: Sequence[Sequence[int]], labels: Sequence[float] | None = None,
               config: TrainConfig | None = None, out: str | Path | None = None, *,
               val: tuple | None = None, resolution: float = 1.0, progress: bool = False) -> TrainResult:
    """Train a per-cell reward network on any feature maps [N, C, H, W] with one demonstrated cell path each.

    ``labels`` (optional, lower is better) rank pairs of maps when ``config.ranking`` (T-MEDIRL); without labels
    pass ``TrainConfig(ranking=False)``: plain MEDIRL. ``val``: (features, paths[, labels]) scored on every
    ``config.eval_every`` steps. ``out``: also write the model file (loadable with
    :func:`solonav.irl.model.load_reward_model`), its record and the metrics log; None writes nothing.
    The result's ``net`` maps [B, C, H, W] feature tensors to rewards [B, H, W].
    """
    config = config or TrainConfig(ranking=labels is not None)
    samples = path_samples(features, paths, labels)
    val_samples = path_samples(*val) if val is not None else []
    if val_samples and val_samples[0].features.shape != samples[0].features.shape:
        raise ConfigError(f"val features must be maps of shape {samples[0].features.shape}, "
                          f"got {val_samples[0].features.shape}")
    channels, rows, cols = samples[0].features.shape
    return train(samples, val_samples, generic_spec(channels, rows, cols, resolution), config, out,
                 command="solonav.irl.fit_reward", progress=progress)
