"""CrowdNav's reward (env.config ``[reward]``): the one place of it, for the Gymnasium environment
(:mod:`solonav.sim.gym_env`) and the value-network baselines' training and lookahead (:mod:`solonav.baselines`).

+1 on success, -0.25 on collision, ``(gap - discomfort_dist) * 0.5 * dt`` on a discomfort step (the closest
robot-human gap below :data:`~solonav.sim.social.DISCOMFORT_DIST`), the timeout reward (0) on a timeout, 0 otherwise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from solonav.sim.world import Event
from solonav.utils.validation import ConfigError


@dataclass(frozen=True)
class RewardConfig:
    """CrowdNav's reward constants (env.config ``[reward]``)."""

    success: float = 1.0
    collision: float = -0.25
    discomfort_factor: float = 0.5
    timeout: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise ConfigError(f"reward.{f.name} must be a finite number, got {value!r}")

    def reward(self, event: Event, min_gap: float, discomfort_dist: float, time_step: float) -> float:
        """The reward of a step of ``time_step`` seconds that ended in ``event`` with closest robot-human gap
        ``min_gap`` (a discomfort step: a gap below ``discomfort_dist``, CrowdNav's
        :data:`~solonav.sim.social.DISCOMFORT_DIST`)."""
        if event is Event.SUCCESS:
            return float(self.success)
        if event is Event.COLLISION:
            return float(self.collision)
        if event is Event.TIMEOUT:
            return float(self.timeout)
        if event is Event.DISCOMFORT:
            return float((min_gap - discomfort_dist) * self.discomfort_factor * time_step)
        return 0.0


CROWDNAV_REWARD = RewardConfig()
"""CrowdNav's own constants, as the baselines were trained on them."""

__all__ = ["CROWDNAV_REWARD", "RewardConfig"]
