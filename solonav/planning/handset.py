"""A hand-set linear cost on the SoLo T-DIRL model's own feature layers: what the learning buys.

The ``solo-handset`` policy is the SoLo planner (same grid, same layers and parameters, read from the shipped
T-DIRL model's record, same exit objective, same safety check) with the learned reward network replaced by
``reward = - sum_k w_k * phi_k``, one weight per channel. The planner normalises each reward map by its spread
(``mdp.planning.reward_to_cost``), so only the weights' ratios matter, and since ``free + unknown + occupied = 1``
on every cell, adding a constant to those three weights changes nothing either: ``free`` is fixed at 0 and
``goal_distance`` at 1. The predicted-path and social layers are <= 0 where people are (0 elsewhere), so a
*negative* weight on them makes those cells cost more.

Default weights, chosen on the 100 CrowdNav validation cases only (circle crossing, robot visible) by
``scripts/choose_handset.py``, a coordinate search of 31 candidates; criterion, in order: success with the safety
check, fewest collisions without it, time (0.1 s), invasions per metre (docs/studies/handset_cost.md):
goal_distance 1, free 0, unknown 1, occupied 0.5, predicted_path 0, social_distance -2. Validation, visible: with
the check success 1.00, no collision, 10.82 s, 0.399 invasions / m, 51 % of commands changed by the check; without
it success 1.00, no collision, 8.00 s, 0.582 / m. This is the straight line: the visible robot's people step aside,
and every weight that makes it dodge them collides more without the check. Invisible robot, without the check:
0.98 collisions (as the shipped DIRL reward; T-DIRL 0.95), with it none.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from solonav.features.stack import FeatureSpec
from solonav.planning.local_planner import DEFAULT_MODELS, LocalPlannerConfig, SoloPlanner, with_options
from solonav.utils.validation import ConfigError

SPEC_RECORD = Path(DEFAULT_MODELS["solo"]).with_suffix(".json")
"""The record whose ``feature_spec`` the hand-set cost uses: the shipped T-DIRL model's, so the layout is the same."""

DEFAULT_WEIGHTS: dict[str, float] = {
    "goal_distance": 1.0,
    "free": 0.0,
    "unknown": 1.0,
    "occupied": 0.5,
    "predicted_path": 0.0,
    "social_distance": -2.0,
}
"""Cost weight per channel, chosen on validation (the module's docstring and docs/studies/handset_cost.md)."""


def handset_spec(record: str | Path = SPEC_RECORD) -> FeatureSpec:
    """The feature spec of a model record (``<model>.json``; default: the shipped T-DIRL model's)."""
    path = Path(record)
    try:
        return FeatureSpec.from_dict(json.loads(path.read_text())["feature_spec"])
    except (OSError, KeyError, json.JSONDecodeError) as error:
        raise ConfigError(f"handset.record: cannot read a feature_spec from {str(path)!r}: {error}") from error


class LinearCost:
    """``reward(phi) = - sum_k w_k phi_k`` over the channels of ``phi`` (C, H, W): a reward function for SoloPlanner.

    ``weights``: one finite number per channel of ``channels``, as a sequence in channel order or a mapping from
    channel name (every channel named once).
    """

    def __init__(self, weights: Sequence[float] | Mapping[str, float], channels: Sequence[str]) -> None:
        self.channels = tuple(channels)
        if isinstance(weights, Mapping):
            unknown = sorted(set(weights) - set(self.channels))
            missing = [c for c in self.channels if c not in weights]
            if unknown or missing:
                raise ConfigError(f"handset.weights must name each channel of {list(self.channels)} once; "
                                  f"unknown {unknown}, missing {missing}")
            weights = [weights[c] for c in self.channels]
        try:
            w = np.asarray(weights, dtype=float)
        except (TypeError, ValueError) as error:
            raise ConfigError(f"handset.weights must be numbers, got {weights!r}") from error
        if w.shape != (len(self.channels),):
            raise ConfigError(f"handset.weights must have one weight per channel ({len(self.channels)}: "
                              f"{list(self.channels)}), got {w.size} ({weights!r})")
        if not np.all(np.isfinite(w)):
            raise ConfigError(f"handset.weights must be finite, got {weights!r}")
        self.weights = w

    def __call__(self, features: np.ndarray) -> np.ndarray:
        phi = np.asarray(features)
        if phi.ndim != 3 or phi.shape[0] != len(self.weights):
            raise ConfigError(f"features must be ({len(self.weights)}, H, W), got shape {phi.shape}")
        return -np.tensordot(self.weights, phi, axes=1)

    def as_dict(self) -> dict[str, float]:
        """The weights by channel name."""
        return {c: float(w) for c, w in zip(self.channels, self.weights, strict=True)}


def handset_policy(weights: Sequence[float] | Mapping[str, float] | None = None, safety: bool = True,
                   config: LocalPlannerConfig | None = None, objective: str | None = None,
                   spec: FeatureSpec | None = None) -> SoloPlanner:
    """The ``solo-handset`` policy: the SoLo planner on :class:`LinearCost` (``DEFAULT_WEIGHTS`` unless given).

    ``safety=False`` switches the safety check off (``--no-safety``) and ``objective`` picks the planning objective
    (``--objective``), as for the solo policies. ``spec``: other layers or another grid than the shipped T-DIRL
    model's (the weights must then name its channels; scripts/study_handset_grid.py).
    """
    spec = spec or handset_spec()
    cost = LinearCost(DEFAULT_WEIGHTS if weights is None else weights, spec.channels)
    return SoloPlanner(None, spec, with_options(config, safety, objective), name="solo-handset", reward_fn=cost)


__all__ = ["DEFAULT_WEIGHTS", "SPEC_RECORD", "LinearCost", "handset_policy", "handset_spec"]
