"""The straight-to-goal robot: drives at v_pref straight at its goal, ignoring everyone (a sanity baseline)."""

from __future__ import annotations

import numpy as np

from solonav.baselines.orca import velocity_to_unicycle
from solonav.sim.robot import ActionXY, Command
from solonav.sim.world import EpisodeInfo, Observation


class StraightToGoal:
    """Heads for the goal at v_pref, slowing so as to stop on it."""

    name = "straight"

    def __init__(self) -> None:
        self.time_step = 0.25

    def reset(self, info: EpisodeInfo) -> None:
        self.time_step = info.time_step

    def act(self, observation: Observation) -> Command:
        robot = observation.robot
        delta = robot.goal - robot.position
        dist = float(np.hypot(*delta))
        speed = min(robot.v_pref, dist / self.time_step)
        velocity = delta / dist * speed if dist > 1e-9 else np.zeros(2)
        if robot.kinematics == "holonomic":
            return ActionXY(float(velocity[0]), float(velocity[1]))
        return velocity_to_unicycle(velocity, robot.heading, self.time_step)
