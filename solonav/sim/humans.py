"""Human motion policies (crowd models), found by name in ``HUMAN_POLICIES``: a policy maps the world's current
state to every human's velocity for the next step.

``orca`` (:class:`solonav.sim.orca.ORCAHumans`, one RVO2 planner per human, as CrowdNav) and ``social_force``
(:class:`solonav.sim.social_force.SocialForceHumans`, vectorised over all humans) are registered here as lazy
references, so this module stays light and knows neither, and so are the ETH/UCY replays ``replay`` and
``replay_social_force`` (:mod:`solonav.sim.replay`); all read the world through :class:`CrowdState`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from solonav.utils.registry import Registry

if TYPE_CHECKING:
    from solonav.sim.obstacles import ObstacleSet
    from solonav.sim.robot import RobotConfig
    from solonav.sim.scenarios import Scene


class CrowdState(Protocol):
    """What a crowd model reads of the world (and, for new goals, writes: ``human_goal``); the World has it."""

    time: float
    time_step: float
    scene: Scene | None
    obstacles: ObstacleSet
    robot_config: RobotConfig
    robot_pos: np.ndarray
    robot_vel: np.ndarray
    human_pos: np.ndarray
    human_vel: np.ndarray
    human_goal: np.ndarray
    human_radius: np.ndarray
    human_v_pref: np.ndarray


class HumanPolicy(Protocol):
    """What the world asks of a crowd model."""

    def reset(self, world: CrowdState) -> None:
        """Prepare for a new episode (the world's scene, robot and obstacles are set)."""

    def velocities(self, world: CrowdState) -> np.ndarray:
        """Velocities (N, 2) the humans take during the next step, from the state at the current time."""


HUMAN_POLICIES: Registry = Registry("human policy")
HUMAN_POLICIES.register("orca", "solonav.sim.orca:ORCAHumans",
                        description="CrowdNav's ORCA through the real RVO2 library (pyrvo)")
HUMAN_POLICIES.register("social_force", "solonav.sim.social_force:SocialForceHumans",
                        description="Helbing & Molnar's social force as PedSim implements it, with groups and queues")
HUMAN_POLICIES.register("replay", "solonav.sim.replay:ReplayHumans",
                        description="ETH/UCY people exactly on their recorded tracks, never reacting to the robot")
HUMAN_POLICIES.register("replay_social_force", "solonav.sim.replay:ReplaySocialForceHumans",
                        description="ETH/UCY people following their recorded routes by the social force, "
                                    "avoiding a visible robot")


def make_human_policy(name: str, params: Any = None, **options: Any) -> HumanPolicy:
    """The crowd model ``name`` (a ``HUMAN_POLICIES`` entry) from its parameters ``params`` (e.g.
    :class:`~solonav.sim.orca.ORCAParams`) and/or ``options``, that dataclass's fields by name."""
    return HUMAN_POLICIES[name](params, **options)


__all__ = ["HUMAN_POLICIES", "CrowdState", "HumanPolicy", "make_human_policy"]
