"""The social force robot: the robot driven by the same social force model as the PedSim-style humans.

Each step the robot's acceleration is the sum of

* the desired force ``(v0 e - v) / tau`` toward its goal (``v0`` = the robot's ``v_pref``, slowed linearly within
  ``goal_slowdown_radius`` of the goal, ``tau`` = ``relaxation_time / desired_factor``);
* the social force of every human within ``interaction_range``, from their positions and velocities, exactly as
  one human feels another (:func:`solonav.sim.forces.social_force`, times ``social_factor``);
* the obstacle force ``obstacle_factor * exp(-(d - r) / sigma)`` away from the nearest point of the static map
  (:func:`solonav.sim.forces.nearest_obstacle_points`, ``d`` its distance from the robot's centre, ``r`` the
  robot's radius), when the episode gives one (``EpisodeInfo.static_map``).

With the interaction forces ``F`` held over the step, ``dv/dt = (v_des - v) / tau + F`` is integrated exactly
from the robot's current velocity over one time step, as the human model integrates each sub-step, and the
result, capped at ``v_pref``, is the command: an ``ActionXY`` for a holonomic robot, or the unicycle command
that tracks it (:func:`solonav.baselines.orca.velocity_to_unicycle`). Within one robot radius of its goal the
robot stops.

The parameters are :class:`SocialForceParams` (only the fields above are used): PedSim's defaults except the
social factor, 25 instead of 5 (:data:`ROBOT_PARAMS`). PedSim's force ignores body radii, and with factor 5 the
0.3 m robot among 0.3 m people collides in most CrowdNav circle-crossing cases; 25 was the best of 5-40 on 300
*training* cases (visible and invisible robot), see docs/baselines.md. ``SocialForceRobot(SocialForceParams())``
is the plain PedSim agent.
"""

from __future__ import annotations

import math

import numpy as np

from solonav.baselines.orca import velocity_to_unicycle
from solonav.sim.forces import SocialForceParams, nearest_obstacle_points, social_force
from solonav.sim.obstacles import ObstacleSet
from solonav.sim.robot import ActionVW, ActionXY, Command
from solonav.sim.world import EpisodeInfo, Observation
from solonav.utils.validation import ConfigError, check_positive, with_options

_EXP_CAP = 50.0  # the obstacle force's exponent is capped here (deep inside an obstacle), as in the human model

ROBOT_PARAMS = SocialForceParams(social_factor=25.0)
"""The robot's default parameters: PedSim's with a stronger social force (tuned on training cases)."""


class SocialForceRobot:
    """The robot as one more social force agent. ``params`` default to :data:`ROBOT_PARAMS`; ``options``
    override their fields (e.g. ``social_factor=40.0`` for a warier robot, ``obstacle_factor=0.0`` to ignore
    the map)."""

    name = "social-force"

    def __init__(self, params: SocialForceParams | None = None, **options) -> None:
        if params is not None and not isinstance(params, SocialForceParams):
            raise ConfigError(f"social_force params must be a SocialForceParams, got {type(params).__name__}")
        self.params = with_options(ROBOT_PARAMS if params is None else params, "social_force", options,
                                   " for the social-force robot")
        self.info: EpisodeInfo | None = None

    def reset(self, info: EpisodeInfo) -> None:
        """Start an episode: remember the time step and the static map (if known)."""
        check_positive("episode.time_step", info.time_step)
        if info.static_map is not None and not isinstance(info.static_map, ObstacleSet):
            raise ConfigError(f"episode.static_map must be an ObstacleSet or None, "
                              f"got {type(info.static_map).__name__}")
        self.info = info

    def act(self, observation: Observation) -> Command:
        """The command for this step: the social force velocity, or a stop at the goal."""
        if self.info is None:
            raise RuntimeError("SocialForceRobot.act called before reset")
        robot = observation.robot
        to_goal = _finite("observation.robot.goal", robot.goal) - _finite("observation.robot.position",
                                                                          robot.position)
        if float(np.hypot(*to_goal)) < robot.radius:
            return ActionXY(0.0, 0.0) if robot.kinematics == "holonomic" else ActionVW(0.0, 0.0)
        velocity = self.velocity(observation)
        if robot.kinematics == "holonomic":
            return ActionXY(float(velocity[0]), float(velocity[1]))
        return velocity_to_unicycle(velocity, robot.heading, float(self.info.time_step))

    def velocity(self, observation: Observation) -> np.ndarray:
        """The robot's velocity (2,) after one step under the social force model, capped at ``v_pref``."""
        if self.info is None:
            raise RuntimeError("SocialForceRobot.velocity called before reset")
        p = self.params
        robot, humans = observation.robot, observation.humans
        dt = float(self.info.time_step)
        position = _finite("observation.robot.position", robot.position)
        v = _finite("observation.robot.velocity", robot.velocity)
        to_goal = _finite("observation.robot.goal", robot.goal) - position
        dist = float(np.hypot(*to_goal))
        v_pref = float(robot.v_pref)
        # Desired velocity: toward the goal, slowing linearly within the slowdown radius (as the humans do).
        slow = min(dist / p.goal_slowdown_radius, 1.0) if p.goal_slowdown_radius > 0 else 1.0
        desired = to_goal / dist * (v_pref * slow) if dist > 1e-9 else np.zeros(2)
        force = self.social_force(position, v, humans.positions, humans.velocities)
        force += self.obstacle_force(position, float(robot.radius))
        # Exact integration of dv/dt = (desired - v) / tau + F over the step, F held.
        tau = p.relaxation_time / p.desired_factor
        target = desired + tau * force
        v_next = target + (v - target) * math.exp(-dt / tau)
        speed = float(np.hypot(*v_next))
        if speed > v_pref:
            v_next *= v_pref / speed
        return v_next

    def social_force(self, position: np.ndarray, velocity: np.ndarray, human_positions: np.ndarray,
                     human_velocities: np.ndarray) -> np.ndarray:
        """The summed social force (2,) of the humans within ``interaction_range``, times ``social_factor``."""
        p = self.params
        hp = _finite("observation.humans.positions", human_positions).reshape(-1, 2)
        hv = _finite("observation.humans.velocities", human_velocities).reshape(-1, 2)
        if p.social_factor == 0 or not len(hp):
            return np.zeros(2)
        near = np.hypot(*(hp - position).T) < p.interaction_range
        if not near.any():
            return np.zeros(2)
        forces = social_force(position[None, :], velocity[None, :], hp[near], hv[near], p)
        return p.social_factor * forces.sum(axis=0)

    def obstacle_force(self, position: np.ndarray, radius: float) -> np.ndarray:
        """The static map's force (2,) on the robot, from its nearest obstacle point (none without a map)."""
        p = self.params
        static_map = self.info.static_map if self.info is not None else None
        if static_map is None or not len(static_map) or p.obstacle_factor == 0:
            return np.zeros(2)
        _, unit, signed = nearest_obstacle_points(static_map, position[None, :])
        exponent = min((radius - float(signed[0])) / p.obstacle_sigma, _EXP_CAP)
        return p.obstacle_factor * math.exp(exponent) * unit[0]


def _finite(name: str, value: np.ndarray) -> np.ndarray:
    """``value`` as a float array, or a ConfigError naming ``name`` if any entry is not finite."""
    array = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{name} must be finite, got {array!r}")
    return array


__all__ = ["ROBOT_PARAMS", "SocialForceRobot"]
