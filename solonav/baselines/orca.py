"""The ORCA robot: CrowdNav's ORCA policy driving the robot (it sees every human, visible or not)."""

from __future__ import annotations

import numpy as np

from solonav.sim.orca import ORCAParams, ORCAPlanner
from solonav.sim.robot import ActionVW, ActionXY, Command
from solonav.sim.world import EpisodeInfo, Observation


class ORCARobot:
    """ORCA with CrowdNav's parameters; ``safety_space`` pads every agent's radius (0.15 in the visible setting)."""

    name = "orca"

    def __init__(self, safety_space: float = 0.0, params: ORCAParams | None = None) -> None:
        base = params or ORCAParams()
        self.params = ORCAParams(base.neighbor_dist, base.max_neighbors, base.time_horizon, base.time_horizon_obst,
                                 safety_space, base.max_speed)
        self.planner: ORCAPlanner | None = None
        self.info: EpisodeInfo | None = None

    def reset(self, info: EpisodeInfo) -> None:
        self.info = info
        self.planner = None

    def act(self, observation: Observation) -> Command:
        if self.info is None:
            raise RuntimeError("ORCARobot.act called before reset")
        robot, humans = observation.robot, observation.humans
        if self.planner is None or self.planner.n_others != len(humans):
            self.planner = ORCAPlanner(self.info.time_step, self.params, robot.radius, robot.v_pref,
                                       humans.radii, self.info.static_map)
        vx, vy = self.planner.velocity(tuple(robot.position.tolist()), tuple(robot.velocity.tolist()),
                                       tuple(robot.goal.tolist()), humans.positions.tolist(),
                                       humans.velocities.tolist())
        if robot.kinematics == "holonomic":
            return ActionXY(vx, vy)
        return velocity_to_unicycle(np.array([vx, vy]), robot.heading, self.info.time_step)


def velocity_to_unicycle(velocity: np.ndarray, heading: float, dt: float) -> ActionVW:
    """Track a desired world-frame velocity with a unicycle: turn toward it, drive at its projected speed."""
    speed = float(np.hypot(*velocity))
    if speed < 1e-9:
        return ActionVW(0.0, 0.0)
    error = (np.arctan2(velocity[1], velocity[0]) - heading + np.pi) % (2 * np.pi) - np.pi
    return ActionVW(max(speed * np.cos(error), 0.0), float(error / dt))
