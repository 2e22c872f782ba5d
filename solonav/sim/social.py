"""Resilient social distance (the paper's equation 7, after Lu et al. 2022).

A person's comfortable distance shrinks as the crowd around them grows denser:

    d_social(rho) = 1.577 / (rho - 0.8824) ** 0.215 - 0.967

with rho = 1 + the number of other people (the robot included) within ``density_radius`` (2 m) of that person,
as the authors' code takes it, so rho >= 1 and the formula is always real. The result is clamped to
[d_min, d_max]. It is used both by the social-distance feature layer and by the invasion-rate metric.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solonav.utils.validation import ConfigError, check_positive

DISCOMFORT_DIST = 0.2
"""CrowdNav's discomfort distance (m): a step closer than this to a person, gap between bodies, is a "Danger" step
(the discomfort frequency) and costs the value-network baselines reward. The one place this number lives."""

A_COEF = 1.577
RHO_OFFSET = 0.8824
EXPONENT = 0.215
SHIFT = 0.967


@dataclass(frozen=True)
class SocialDistanceConfig:
    """Parameters of the resilient social distance; defaults follow the paper (1.577, no extra offset)."""

    density_radius: float = 2.0
    d_min: float = 0.2
    d_max: float = 2.0

    def __post_init__(self) -> None:
        check_positive("social.density_radius", self.density_radius)
        check_positive("social.d_min", self.d_min, allow_zero=True)
        check_positive("social.d_max", self.d_max)
        if self.d_min > self.d_max:
            raise ConfigError(f"social.d_min ({self.d_min}) must not exceed social.d_max ({self.d_max})")


def social_distance_from_density(rho: np.ndarray | float, config: SocialDistanceConfig | None = None) -> np.ndarray:
    """Equation 7 for density counts ``rho`` (>= 1), clamped to [d_min, d_max]."""
    config = config or SocialDistanceConfig()
    rho = np.asarray(rho, dtype=float)
    if np.any(~np.isfinite(rho)) or np.any(rho < 1):
        raise ConfigError(f"rho must be finite and >= 1 (1 + number of neighbours), got {rho!r}")
    d = A_COEF / (rho - RHO_OFFSET) ** EXPONENT - SHIFT
    return np.clip(d, config.d_min, config.d_max)


def crowd_density(people: np.ndarray, others: np.ndarray | None = None, radius: float = 2.0) -> np.ndarray:
    """rho for each person: 1 + the number of other people (and ``others``, e.g. the robot) within ``radius``."""
    people = np.asarray(people, dtype=float).reshape(-1, 2)
    everyone = people if others is None else np.concatenate([people, np.asarray(others, float).reshape(-1, 2)])
    dist = np.linalg.norm(people[:, None, :] - everyone[None], axis=-1)
    close = dist <= radius
    close[np.arange(len(people)), np.arange(len(people))] = False
    return 1.0 + close.sum(axis=1)


def resilient_social_distance(people: np.ndarray, others: np.ndarray | None = None,
                              config: SocialDistanceConfig | None = None) -> np.ndarray:
    """Each person's social distance (m) given everyone's positions; ``others`` (the robot) counts as a neighbour."""
    config = config or SocialDistanceConfig()
    return social_distance_from_density(crowd_density(people, others, config.density_radius), config)
