"""One interface for every trajectory predictor, and the safe save/load of trained models.

The feature layer calls :meth:`Predictor.predict` with the observed tracks of the N people of one scene, sampled
at the model's step ``dt`` (0.4 s for ETH/UCY models) in world coordinates, oldest first, and gets back their
predicted world-frame positions at ``dt, 2 dt, ..., pred_len * dt`` after the last observation.
:class:`solonav.predict.history.TrackHistory` turns the simulator's 0.25 s people tracks into such histories.

Trained models are two files: ``NAME.pt``, a ``torch.save`` of plain data (format tag, the :class:`ModelConfig`
as a dict, the state_dict) loaded with ``torch.load(weights_only=True)`` so loading never executes code, and
``NAME.json``, its record (command, data digest, seed, epochs, wall time, metrics). A model whose stored config
disagrees with its record, with its tensors, or with what the caller expects is refused with a message saying so.
"""

from __future__ import annotations

import json
import os
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

import numpy as np
import torch

from solonav.predict.models import ModelConfig, build_model, scene_pairs
from solonav.utils.io import atomic_path, atomic_write_text
from solonav.utils.validation import ConfigError
from solonav.utils.weights import load_state_into, load_weights_file

FORMAT = "solonav.predict.model"
FORMAT_VERSION = 1
SHIPPED_DIR = Path(__file__).resolve().parents[1] / "data" / "predict"
"""Where the shipped weights and their records live (``solonav/data/predict``)."""
BASELINES: tuple[str, ...] = ("cv", "linear")
DEFAULT_KIND = "ego_lstm"
"""The model family the planner uses by default (its ``all`` weights); per fold, eval's default."""


class Predictor(ABC):
    """Observed tracks of the people of one scene -> their predicted tracks."""

    name: str = "predictor"
    obs_len: int = 8
    pred_len: int = 12
    dt: float = 0.4

    def predict(self, history: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Predicted positions (N, pred_len, 2) from observed positions ``history`` (N, obs_len, 2).

        ``history`` is in world coordinates at steps of :attr:`dt`, oldest first, all N people of one scene (so a
        social model lets them interact). ``mask`` (N, obs_len), optional, marks real observations (False where the
        history was padded); models use it to ignore padded neighbours. N = 0 gives an empty (0, pred_len, 2).
        """
        history = self._check(history, "history")
        if mask is not None:
            mask = np.asarray(mask, dtype=bool)
            if mask.shape != history.shape[:2]:
                raise ConfigError(f"mask must have shape {history.shape[:2]} (people, obs_len), got {mask.shape}")
        if len(history) == 0:
            return np.zeros((0, self.pred_len, 2))
        return self.predict_batch(history, np.array([0, len(history)]), mask)

    @abstractmethod
    def predict_batch(self, obs: np.ndarray, starts: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Predictions for many scenes at once: scene ``w`` owns rows ``starts[w]:starts[w+1]`` of ``obs``."""

    def _check(self, history: Any, what: str) -> np.ndarray:
        history = np.asarray(history, dtype=np.float64)
        if history.ndim != 3 or history.shape[1:] != (self.obs_len, 2):
            raise ConfigError(f"{what} must have shape (N, {self.obs_len}, 2) for {self.name} (obs_len "
                              f"{self.obs_len}, dt {self.dt} s), got {history.shape}")
        if not np.isfinite(history).all():
            raise ConfigError(f"{what} must be finite")
        return history


class ConstantVelocity(Predictor):
    """The last observed step's velocity, held (Schoeller et al. 2020's baseline)."""

    name = "cv"

    def __init__(self, obs_len: int = 8, pred_len: int = 12, dt: float = 0.4) -> None:
        self.obs_len, self.pred_len, self.dt = obs_len, pred_len, dt

    def predict_batch(self, obs: np.ndarray, starts: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        v = obs[:, -1] - obs[:, -2]
        return obs[:, -1:] + v[:, None] * np.arange(1, self.pred_len + 1)[None, :, None]


class LinearFit(Predictor):
    """A least-squares straight line (position against time) through the observed points, extrapolated."""

    name = "linear"

    def __init__(self, obs_len: int = 8, pred_len: int = 12, dt: float = 0.4) -> None:
        self.obs_len, self.pred_len, self.dt = obs_len, pred_len, dt
        t = np.arange(obs_len, dtype=np.float64)
        design = np.stack([np.ones(obs_len), t], axis=1)
        future = np.stack([np.ones(pred_len), np.arange(obs_len, obs_len + pred_len)], axis=1)
        self._map = future @ np.linalg.pinv(design)  # (pred_len, obs_len): a fixed linear map

    def predict_batch(self, obs: np.ndarray, starts: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        return np.einsum("po,noc->npc", self._map, obs)


class TorchPredictor(Predictor):
    """A trained :mod:`solonav.predict.models` network behind the :class:`Predictor` interface."""

    def __init__(self, model: torch.nn.Module, record: dict | None = None, path: Path | None = None,
                 max_people: int = 4096) -> None:
        self.model = model.eval()
        self.config: ModelConfig = model.config
        self.name = self.config.kind
        self.obs_len, self.pred_len, self.dt = self.config.obs_len, self.config.pred_len, self.config.dt
        self.record = record or {}
        self.path = path
        self.max_people = max_people

    def predict_batch(self, obs: np.ndarray, starts: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        starts = np.asarray(starts, dtype=np.int64)
        out = np.empty((len(obs), self.pred_len, 2))
        w = 0
        n_scenes = len(starts) - 1
        with torch.inference_mode():
            while w < n_scenes:  # chunks of whole scenes, at most max_people rows (unless one scene is larger)
                end = int(np.searchsorted(starts, starts[w] + self.max_people, side="right")) - 1
                end = min(max(end, w + 1), n_scenes)
                a, b = starts[w], starts[end]
                x = torch.as_tensor(obs[a:b], dtype=torch.float32)
                m = None if mask is None else torch.as_tensor(mask[a:b], dtype=torch.bool)
                pairs = scene_pairs(starts[w:end + 1] - a)
                out[a:b] = self.model(x, pairs, m).double().numpy()
                w = end
        return out


class EnsemblePredictor(Predictor):
    """The mean of several predictors' predictions (same obs_len, pred_len and dt)."""

    def __init__(self, members: list[Predictor], name: str = "ensemble") -> None:
        if not members:
            raise ConfigError("an ensemble needs at least one member")
        first = members[0]
        for m in members[1:]:
            if (m.obs_len, m.pred_len, m.dt) != (first.obs_len, first.pred_len, first.dt):
                raise ConfigError(f"ensemble members disagree: {first.name} has obs_len/pred_len/dt "
                                  f"{first.obs_len}/{first.pred_len}/{first.dt}, "
                                  f"{m.name} {m.obs_len}/{m.pred_len}/{m.dt}")
        self.members = members
        self.name = name
        self.obs_len, self.pred_len, self.dt = first.obs_len, first.pred_len, first.dt
        records = [getattr(m, "record", None) for m in members]
        folds = {r.get("fold") for r in records if r}
        self.record = {"fold": folds.pop() if len(folds) == 1 else None, "members": [m.name for m in members]}

    def predict_batch(self, obs: np.ndarray, starts: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        return np.mean([m.predict_batch(obs, starts, mask) for m in self.members], axis=0)


def record_path(path: str | os.PathLike) -> Path:
    """The JSON record beside a ``.pt`` model file."""
    return Path(path).with_suffix(".json")


def save_model(model: torch.nn.Module, path: str | os.PathLike, record: dict) -> Path:
    """Write ``path`` (.pt: format, config, float32 state_dict) and its JSON record, each atomically."""
    path = Path(path)
    if path.suffix != ".pt":
        raise ConfigError(f"model file must end in .pt, got {str(path)!r}")
    config = model.config.to_dict()
    state = {k: v.detach().to(torch.float32).contiguous().clone() for k, v in model.state_dict().items()}
    payload = {"format": FORMAT, "version": FORMAT_VERSION, "config": config, "state_dict": state}
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    record = {**record, "config": config, "file": path.name, "bytes": path.stat().st_size}
    atomic_write_text(record_path(path), json.dumps(record, indent=2, sort_keys=False) + "\n")
    return path


def load_model(path: str | os.PathLike, *, obs_len: int | None = None, pred_len: int | None = None,
               dt: float | None = None, kind: str | None = None) -> TorchPredictor:
    """Load a model saved by :func:`save_model`, refusing any mismatch (see the module docstring).

    ``obs_len``/``pred_len``/``dt``/``kind``, when given, are what the caller needs; a model built otherwise is
    refused rather than silently fed the wrong history.
    """
    path = Path(path)
    payload = load_weights_file(path, "solonav predictor")
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ConfigError(f"{path}: not a solonav predictor file (format tag {FORMAT!r} missing)")
    if payload.get("version") != FORMAT_VERSION:
        raise ConfigError(f"{path}: format version {payload.get('version')!r}, this code reads {FORMAT_VERSION}")
    config = ModelConfig.from_dict(payload["config"])
    rec_file = record_path(path)
    record: dict = {}
    if rec_file.is_file():
        try:
            record = json.loads(rec_file.read_text())
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{rec_file}: invalid JSON record ({exc})") from None
        rec_config = record.get("config")
        if rec_config is not None and ModelConfig.from_dict(rec_config) != config:
            diff = {k: (rec_config.get(k), v) for k, v in config.to_dict().items() if rec_config.get(k) != v}
            raise ConfigError(f"{path}: config in the weights does not match its record {rec_file.name}: "
                              + ", ".join(f"{k}: record {a!r} vs weights {b!r}" for k, (a, b) in diff.items()))
    wanted = {"obs_len": obs_len, "pred_len": pred_len, "dt": dt, "kind": kind}
    for key, value in wanted.items():
        if value is not None and getattr(config, key) != value:
            raise ConfigError(f"{path}: model has {key}={getattr(config, key)!r} but {value!r} is required")
    model = build_model(config)
    load_state_into(model, payload.get("state_dict"), path, "predictor")
    return TorchPredictor(model, record, path)


def shipped_path(kind: str, fold: str) -> Path:
    """The shipped weights of ``kind`` trained for ``fold`` (one of the folds, or ``all``)."""
    return SHIPPED_DIR / f"{kind}-{fold}.pt"


def get_predictor(model: str | None, fold: str | None = None, **expect: Any) -> Predictor:
    """``cv``, ``linear``, a model kind (its shipped weights for ``fold``; ``all`` if no fold), ``ensemble`` (the
    mean of the shipped kinds), or a ``.pt`` path.

    With ``model`` None: :data:`DEFAULT_KIND`'s weights for ``fold`` (held out from that fold's test scene).
    """
    if model is None:
        model = DEFAULT_KIND
    if model == "cv":
        return ConstantVelocity(**{k: v for k, v in expect.items() if k in ("obs_len", "pred_len", "dt")})
    if model == "linear":
        return LinearFit(**{k: v for k, v in expect.items() if k in ("obs_len", "pred_len", "dt")})
    from solonav.predict.models import MODEL_KINDS

    if model == "ensemble":
        return EnsemblePredictor([get_predictor(k, fold, **expect) for k in MODEL_KINDS])
    if model in MODEL_KINDS:
        path = shipped_path(model, fold or "all")
        if not path.is_file():
            raise ConfigError(f"no shipped {model} weights for fold {fold or 'all'!r} ({path}); train them with "
                              f"'solonav predict train --model {model} --fold {fold or 'all'}'")
        return load_model(path, kind=model, **expect)
    if model.endswith(".pt") or os.sep in model:
        return load_model(model, **expect)
    raise ConfigError(f"--model must be one of {[*BASELINES, *MODEL_KINDS, 'ensemble']} or a .pt file, "
                      f"got {model!r}")


def default_predictor() -> Predictor:
    """The planner's default predictor: :data:`DEFAULT_KIND` trained on the train splits of all recordings."""
    return get_predictor(DEFAULT_KIND, "all", obs_len=8, pred_len=12, dt=0.4)
