"""Human motion policies. A policy maps the world's current state to every human's velocity for the next step.

Policies are vectorised over all humans where the model allows it (social force); ORCA runs one RVO2
planner per human, as CrowdNav does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from solonav.sim.orca import ORCAParams, ORCAPlanner

if TYPE_CHECKING:
    from solonav.sim.world import World


class HumanPolicy(Protocol):
    """What the world asks of a crowd model."""

    def reset(self, world: World) -> None:
        """Prepare for a new episode (the world's scene, robot and obstacles are set)."""

    def velocities(self, world: World) -> np.ndarray:
        """Velocities (N, 2) the humans take during the next step, from the state at the current time."""


class ORCAHumans:
    """Every human plans with its own RVO2 simulation, as in CrowdNav (see :mod:`solonav.sim.orca`)."""

    def __init__(self, params: ORCAParams | None = None) -> None:
        self.params = params or ORCAParams()
        self.planners: list[ORCAPlanner] = []

    def reset(self, world: World) -> None:
        radii = world.human_radius
        n = len(radii)
        self.planners = []
        for i in range(n):
            others = np.delete(radii, i)
            if world.robot_config.visible:
                others = np.append(others, world.robot_config.radius)
            self.planners.append(ORCAPlanner(world.time_step, self.params, float(radii[i]),
                                             float(world.human_v_pref[i]), others, world.obstacles))

    def velocities(self, world: World) -> np.ndarray:
        pos = world.human_pos.tolist()
        vel = world.human_vel.tolist()
        goals = world.human_goal.tolist()
        if world.robot_config.visible:
            robot_pos, robot_vel = world.robot_pos.tolist(), world.robot_vel.tolist()
        out = np.empty((len(pos), 2))
        for i, planner in enumerate(self.planners):
            other_pos = pos[:i] + pos[i + 1:]
            other_vel = vel[:i] + vel[i + 1:]
            if world.robot_config.visible:
                other_pos.append(robot_pos)
                other_vel.append(robot_vel)
            out[i] = planner.velocity(pos[i], vel[i], goals[i], other_pos, other_vel)
        return out

    def peek_velocities(self, world: World) -> np.ndarray:
        """The same as :meth:`velocities`: each call sets every agent's state afresh, so it changes nothing."""
        return self.velocities(world)


def make_human_policy(name: str, **options) -> HumanPolicy:
    """A crowd model by name: ``orca`` or ``social_force``."""
    from solonav.utils.validation import check_in

    check_in("humans.policy", name, ("orca", "social_force"))
    if name == "orca":
        return ORCAHumans(ORCAParams(**options))
    from solonav.sim.social_force import SocialForceHumans

    return SocialForceHumans(**options)
