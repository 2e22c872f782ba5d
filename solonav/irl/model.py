"""Reward model files: save and load (the planner and everyone who only uses a model import this, not the trainer).

A model is one ``torch.save`` file of plain tensors and strings (loaded with ``weights_only``, so loading never
executes code) holding the weights and a JSON record: the network's configuration, the feature spec it was
trained on, the training configuration, metrics, the data digest and the command that made it; the record is
also written beside it as ``<model>.json``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import torch

from solonav.features.stack import FeatureSpec
from solonav.irl.reward_net import RewardNet, RewardNetConfig
from solonav.utils.io import atomic_path, atomic_write_text, nan_to_null
from solonav.utils.validation import ConfigError
from solonav.utils.weights import load_state_into, load_weights_file

MODEL_FORMAT = "solonav-reward-model"
MODEL_VERSION = 1


def data_digest(dataset_digest: str, spec: FeatureSpec, label: str = "svcr", space_time: bool = False) -> str:
    """What a model was trained on: the dataset, the grid and features it was cut on, the label that ranked its
    pairs and whether the cut was timed (the defaults add nothing, so earlier models keep their digests)."""
    labelled = "" if label == "svcr" else f"|label={label.replace('-', '_')}"
    labelled += "|timed" if space_time else ""
    return hashlib.sha256(f"{dataset_digest}|{json.dumps(spec.to_dict(), sort_keys=True)}{labelled}".encode()
                          ).hexdigest()


def save_reward_model(path: str | Path, net: RewardNet, spec: FeatureSpec, *, config: Any = None,
                      metrics: dict | None = None, data_digest: str = "", command: str = "",
                      planner: dict | None = None) -> None:
    """Weights and their record in one ``torch.save`` file (plain tensors and strings), plus ``<path>.json``.
    ``config``: the training configuration (anything with ``to_dict()``, a :class:`~solonav.irl.config.TrainConfig`);
    ``planner``: the planner settings the reward was learned for (``LocalPlannerConfig`` fields, e.g. a space-time
    model's objective and moves), which the planner takes unless told otherwise."""
    path = Path(path)
    record = {"format": MODEL_FORMAT, "version": MODEL_VERSION, "reward_net": net.config.to_dict(),
              "feature_spec": spec.to_dict(), "train_config": config.to_dict() if config else None,
              "metrics": metrics or {}, "data_digest": data_digest, "command": command}
    if planner:
        record["planner"] = dict(planner)
    record = nan_to_null(record)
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
