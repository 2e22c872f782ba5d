"""Pedestrian trajectory prediction (ETH/UCY): data, predictors behind one interface, training and evaluation.

The feature layer's entry points::

    from solonav.predict import TrackHistory, default_predictor

    predictor = default_predictor()            # shipped weights, trained on every recording's train split
    history = TrackHistory.for_predictor(predictor)
    history.update(obs.time, obs.people)       # every simulator step (0.25 s), PeopleTracks or alike
    pred = history.predict(predictor)          # pred.points (N, 12, 2) world frame at pred.times (0.4 s steps)
    pred.at(obs.time + 0.25 * np.arange(1, 20))  # or resampled to any times

Depends on numpy and torch only (and :mod:`solonav.utils`); :mod:`solonav.predict.plot` adds matplotlib.
"""

from solonav.predict.data import FOLDS, WindowSet, load_split, load_windows, read_trajectory_file
from solonav.predict.history import Prediction, TrackHistory
from solonav.predict.models import MODEL_KINDS, EgoLSTM, ModelConfig, SocialLSTM, build_model
from solonav.predict.predictor import (
    DEFAULT_KIND,
    ConstantVelocity,
    EnsemblePredictor,
    LinearFit,
    Predictor,
    TorchPredictor,
    default_predictor,
    get_predictor,
    load_model,
    save_model,
)

__all__ = [
    "DEFAULT_KIND",
    "FOLDS",
    "MODEL_KINDS",
    "ConstantVelocity",
    "EgoLSTM",
    "EnsemblePredictor",
    "LinearFit",
    "ModelConfig",
    "Prediction",
    "Predictor",
    "SocialLSTM",
    "TorchPredictor",
    "TrackHistory",
    "WindowSet",
    "build_model",
    "default_predictor",
    "get_predictor",
    "load_model",
    "load_split",
    "load_windows",
    "read_trajectory_file",
    "save_model",
]
