"""How a learned reward ranks demonstrations (the paper's Table III), and the demonstrations' own SVCR.

A held-out pair is *correct* when the demonstration with the worse (higher) SVCR gets the lower discounted
cumulative reward along its cell path; accuracy is the fraction of correct pairs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from solonav.utils.validation import ConfigError

SPLITS = ("train", "val", "test")


def evaluate_reward_model(model_path: str | Path, data: str | Path, splits: Sequence[str] = ("test",)) -> dict:
    """A reward model's ranking accuracy and per-move likelihood on the samples of a dataset's ``splits``."""
    from solonav.demos.recording import DemoDataset
    from solonav.demos.samples import load_samples
    from solonav.features import FeatureStack, LocalGrid
    from solonav.features.stack import FeatureSpec
    from solonav.irl.medirl import SampleBatch, distinct_pairs
    from solonav.irl.train import _evaluate, load_reward_model
    from solonav.mdp import GridMDP

    for split in splits:
        if split not in SPLITS:
            raise ConfigError(f"split must be one of {list(SPLITS)}, got {split!r}")
    net, record = load_reward_model(model_path)
    spec = record["feature_spec"]
    stack = FeatureStack(LocalGrid(spec["rows"], spec["cols"], spec["resolution"]))
    stack.spec.check_compatible(FeatureSpec.from_dict(spec), what=f"model {model_path}")
    dataset = DemoDataset.open(data)
    per_split = load_samples(dataset, stack, splits=tuple(splits))
    samples = [s for split in splits for s in per_split[split]]
    if not samples:
        raise ConfigError(f"no {'/'.join(splits)} samples in {data}")
    batch = SampleBatch.from_samples(samples)
    gamma = (record.get("train_config") or {}).get("return_gamma", 0.95)
    out = _evaluate(net, GridMDP(stack.grid.rows, stack.grid.cols), batch, distinct_pairs(batch.svcr.numpy()), gamma)
    out.update(model=str(model_path), split="+".join(splits),
               ranking=(record.get("train_config") or {}).get("ranking"),
               mean_svcr=float(np.mean(batch.svcr.numpy())), skipped_files=len(dataset.problems))
    return out


def dataset_svcr(data: str | Path, splits: Sequence[str] = SPLITS) -> dict:
    """The demonstrations' SVCR measured like a planner's (:func:`solonav.eval.metrics.episode_sudden_changes`):
    all sudden changes over all path length, with the episode count and the per-episode mean."""
    from solonav.demos.recording import DemoDataset
    from solonav.eval.metrics import episode_sudden_changes

    dataset = DemoDataset.open(data)
    counts, lengths = [], []
    for split in splits:
        for record in dataset.episodes(split):
            counts.append(episode_sudden_changes(record, record.robot_goal))
            lengths.append(float(np.linalg.norm(np.diff(record.robot_pos, axis=0), axis=1).sum()))
    if not counts:
        raise ConfigError(f"no {'/'.join(splits)} episodes in {data}")
    total = float(sum(lengths))
    return {"episodes": len(counts), "sudden_changes": int(sum(counts)), "path_length": total,
            "svcr": sum(counts) / total if total > 0 else 0.0}
