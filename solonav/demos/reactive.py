"""The reactive demonstrator (``reckless``): straight at the goal, swerving only from an imminent collision; and
the last-moment swerve the social-force demonstrators share."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solonav.demos.demonstrators import Demonstrator, DemonstratorParams, goal_velocity
from solonav.sim.world import Observation
from solonav.utils.validation import ConfigError, check_positive


@dataclass(frozen=True)
class ReactiveParams(DemonstratorParams):
    """Straight at the goal; swerves (or brakes) only when a collision is less than ``react_time`` seconds away.

    The candidate velocities are the goal direction turned by up to ``max_turn`` degrees (in ``turn_step``
    steps, the smallest turn first), at full and half speed, then standing still; the first whose predicted
    clearance over ``react_time`` (people at constant velocity) exceeds ``margin`` is taken.
    """

    react_time: float = 0.5
    margin: float = 0.0
    max_turn: float = 90.0
    turn_step: float = 15.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("demonstrator.react_time", self.react_time)
        check_positive("demonstrator.margin", self.margin, allow_zero=True)
        check_positive("demonstrator.max_turn", self.max_turn, allow_zero=True)
        if self.max_turn > 180:
            raise ConfigError(f"demonstrator.max_turn must be at most 180 degrees, got {self.max_turn!r}")
        check_positive("demonstrator.turn_step", self.turn_step)



def turn_angles(max_turn: float, turn_step: float) -> np.ndarray:
    """0, +-step, +-2 step, ... up to ``max_turn`` (degrees), as radians, the smallest turn first."""
    turns = [0.0]
    k = 1
    while k * turn_step <= max_turn + 1e-9:
        turns += [k * turn_step, -k * turn_step]
        k += 1
    return np.radians(turns)


def predicted_clearance(robot, positions, velocities, radii, velocity: np.ndarray, horizon: float,
                        obstacles=None) -> float:
    """Smallest gap over ``horizon`` s if the robot keeps ``velocity`` and the people theirs (and obstacles)."""
    best = math.inf
    if len(radii):
        rel = positions - robot.position
        rel_vel = velocities - velocity
        a = np.sum(rel_vel * rel_vel, axis=1)
        t = np.where(a > 1e-12, -np.sum(rel * rel_vel, axis=1) / np.maximum(a, 1e-12), 0.0)
        t = np.clip(t, 0.0, horizon)
        closest = rel + rel_vel * t[:, None]
        best = float((np.linalg.norm(closest, axis=1) - radii - robot.radius).min())
    if obstacles is not None and len(obstacles):
        end = robot.position + velocity * horizon
        best = min(best, obstacles.swept_disc_clearance(robot.position, end, robot.radius))
    return best


def last_moment_swerve(robot, preferred: np.ndarray, positions, velocities, radii, *, horizon: float,
                       margin: float, turns: np.ndarray, obstacles=None) -> np.ndarray:
    """``preferred`` if it stays clear by ``margin`` for ``horizon`` s; else the smallest turn of it (at full,
    then half speed) that does, else the candidate (standing still included) with the largest clearance."""
    clear = predicted_clearance(robot, positions, velocities, radii, preferred, horizon, obstacles)
    if clear > margin:
        return preferred
    speed = float(np.hypot(*preferred))
    if speed < 1e-9:
        return preferred
    base = math.atan2(preferred[1], preferred[0])
    best, best_clearance = preferred, clear
    stand = predicted_clearance(robot, positions, velocities, radii, np.zeros(2), horizon, obstacles)
    if stand > best_clearance:
        best, best_clearance = np.zeros(2), stand
    for fraction in (1.0, 0.5):
        for turn in turns:
            velocity = fraction * speed * np.array([math.cos(base + turn), math.sin(base + turn)])
            clearance = predicted_clearance(robot, positions, velocities, radii, velocity, horizon, obstacles)
            if clearance > margin:
                return velocity
            if clearance > best_clearance:
                best, best_clearance = velocity, clearance
    return best


class ReactiveDemonstrator(Demonstrator):
    """Straight to the goal at full speed, avoiding only an imminent collision at the last moment."""

    kind = "reactive"
    params: ReactiveParams

    def reset_state(self) -> None:
        self._turns = turn_angles(self.params.max_turn, self.params.turn_step)

    def desired_velocity(self, observation: Observation) -> np.ndarray:
        robot = observation.robot
        p = self.params
        straight = goal_velocity(robot, p.speed * robot.v_pref, self.time_step, self.target(robot))
        positions, velocities, radii = self.perceived(observation)
        return last_moment_swerve(robot, straight, positions, velocities, radii, horizon=p.react_time,
                                  margin=p.margin, turns=self._turns, obstacles=self.static_map)
