"""ORCA through the real RVO2 library (PyPI's ``pyrvo``), configured exactly as CrowdNav's ``ORCA`` policy.

Each agent that plans with ORCA owns its own RVO2 simulation holding itself (agent 0) and every agent it
observes. Every step it copies in their positions and velocities, prefers a velocity toward its own goal
(capped at unit length, CrowdNav's rule, which equals v_pref for CrowdNav's v_pref = 1) while the others
prefer zero (their goals are unknown to it), takes one RVO2 step and reads back its own new velocity.
:class:`ORCAHumans` is the crowd model ``orca`` of :data:`solonav.sim.humans.HUMAN_POLICIES`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pyrvo

from solonav.sim.obstacles import ObstacleSet
from solonav.utils.validation import ConfigError, check_positive, with_options

if TYPE_CHECKING:
    from solonav.sim.humans import CrowdState


@dataclass(frozen=True)
class ORCAParams:
    """CrowdNav's ORCA parameters (crowd_sim/envs/policy/orca.py)."""

    neighbor_dist: float = 10.0
    max_neighbors: int = 10
    time_horizon: float = 5.0
    time_horizon_obst: float = 5.0
    safety_space: float = 0.0
    max_speed: float = 1.0  # max speed assumed for the other agents

    def __post_init__(self) -> None:
        check_positive("orca.neighbor_dist", self.neighbor_dist)
        check_positive("orca.time_horizon", self.time_horizon)
        check_positive("orca.time_horizon_obst", self.time_horizon_obst)
        check_positive("orca.safety_space", self.safety_space, allow_zero=True)
        check_positive("orca.max_speed", self.max_speed)
        if not isinstance(self.max_neighbors, int) or isinstance(self.max_neighbors, bool) or self.max_neighbors < 1:
            raise ConfigError(f"orca.max_neighbors must be a positive integer, got {self.max_neighbors!r}")


def obstacle_polygons(obstacles: ObstacleSet) -> list[list[tuple[float, float]]]:
    """Every obstacle as a counter-clockwise polygon, as RVO2 wants them (discs become 16-gons)."""
    return [[tuple(v) for v in o.polygon().tolist()] for o in obstacles.obstacles]


class ORCAPlanner:
    """One agent's ORCA planner over a fixed set of observed agents: CrowdNav's ``ORCA.predict``."""

    def __init__(self, time_step: float, params: ORCAParams, self_radius: float, self_v_pref: float,
                 other_radii: np.ndarray, obstacles: ObstacleSet | None = None) -> None:
        p = params
        args = (p.neighbor_dist, p.max_neighbors, p.time_horizon, p.time_horizon_obst)
        self.sim = pyrvo.RVOSimulator(time_step, *args, 0.3, p.max_speed)
        self.sim.add_agent((0.0, 0.0), *args, self_radius + 0.01 + p.safety_space, self_v_pref, (0.0, 0.0))
        for r in np.asarray(other_radii, dtype=float):
            self.sim.add_agent((0.0, 0.0), *args, float(r) + 0.01 + p.safety_space, p.max_speed, (0.0, 0.0))
            self.sim.set_agent_pref_velocity(self.sim.get_num_agents() - 1, (0.0, 0.0))
        if obstacles is not None and len(obstacles):
            for poly in obstacle_polygons(obstacles):
                self.sim.add_obstacle(poly)
            self.sim.process_obstacles()
        self.n_others = len(other_radii)

    def velocity(self, position: tuple[float, float], velocity: tuple[float, float], goal: tuple[float, float],
                 other_positions: list, other_velocities: list) -> tuple[float, float]:
        """The agent's next velocity given its own state and the observed agents' positions and velocities."""
        sim = self.sim
        sim.set_agent_position(0, position)
        sim.set_agent_velocity(0, velocity)
        for i in range(self.n_others):
            sim.set_agent_position(i + 1, other_positions[i])
            sim.set_agent_velocity(i + 1, other_velocities[i])
        dx, dy = goal[0] - position[0], goal[1] - position[1]
        speed = np.linalg.norm((dx, dy))
        sim.set_agent_pref_velocity(0, (dx / speed, dy / speed) if speed > 1 else (dx, dy))
        sim.do_step()
        v = sim.get_agent_velocity(0)
        return v.x, v.y


class ORCAHumans:
    """Every human plans with its own RVO2 simulation, as in CrowdNav; options are :class:`ORCAParams` fields."""

    def __init__(self, params: ORCAParams | None = None, **options: Any) -> None:
        self.params = with_options(params or ORCAParams(), "orca", options)
        self.planners: list[ORCAPlanner] = []

    def reset(self, world: CrowdState) -> None:
        """One planner per human, observing every other human (and the robot when it is visible)."""
        radii = world.human_radius
        n = len(radii)
        self.planners = []
        for i in range(n):
            others = np.delete(radii, i)
            if world.robot_config.visible:
                others = np.append(others, world.robot_config.radius)
            self.planners.append(ORCAPlanner(world.time_step, self.params, float(radii[i]),
                                             float(world.human_v_pref[i]), others, world.obstacles))

    def velocities(self, world: CrowdState) -> np.ndarray:
        """Every human's next velocity (N, 2) from its own planner, given everyone's current state."""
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

    def peek_velocities(self, world: CrowdState) -> np.ndarray:
        """The same as :meth:`velocities`: each call sets every agent's state afresh, so it changes nothing."""
        return self.velocities(world)
