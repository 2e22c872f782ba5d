"""ORCA demonstrators (``careful``, ``normal``, ``timid``, ``hurried``, ``noisy``): ORCA toward the goal with a
demonstrator's margin, horizon, speed and (optionally) timid habits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solonav.demos.demonstrators import Demonstrator, DemonstratorParams, check_fraction
from solonav.sim.orca import ORCAParams, ORCAPlanner
from solonav.sim.world import Observation
from solonav.utils.validation import ConfigError, check_positive


@dataclass(frozen=True)
class ORCADemoParams(DemonstratorParams):
    """ORCA (RVO2, CrowdNav's parameters otherwise) with a safety margin, a time horizon and timid habits.

    Timidity: with ``slow_gap`` > 0 the top speed is scaled by ``(gap - stop_gap) / (slow_gap - stop_gap)``
    (clipped to [0, 1]) for the nearest person ahead (on the goal's side of the robot), where ``gap`` is the
    boundary-to-boundary distance; it never drops below ``creep`` for a person who is not approaching. While
    anyone is within ``slow_gap``, each step starts a hesitation of ``hesitate_time`` seconds (crawling at the
    ``dodge`` speed) with probability ``hesitate_prob``. Slowing caps ORCA's top speed (never below the fraction
    ``dodge``), so that a robot standing (nearly) still still steps aside; and when someone approaching comes
    closer than ``stop_gap`` anyway, the robot flinches out of their way at ORCA's full speed rather than being
    walked into.

    Within ``approach_dist`` of the goal the safety margin shrinks linearly to zero at the goal, as an operator
    squeezes past someone standing beside the goal (with the full margin ORCA could never reach a goal next to
    a person who stands still).
    """

    safety_space: float = 0.1
    approach_dist: float = 1.5
    time_horizon: float = 5.0
    time_horizon_obst: float = 2.0
    neighbor_dist: float = 10.0
    slow_gap: float = 0.0
    stop_gap: float = 0.0
    creep: float = 0.3
    dodge: float = 0.15
    hesitate_prob: float = 0.0
    hesitate_time: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("demonstrator.safety_space", self.safety_space, allow_zero=True)
        check_positive("demonstrator.approach_dist", self.approach_dist, allow_zero=True)
        check_positive("demonstrator.time_horizon", self.time_horizon)
        check_positive("demonstrator.time_horizon_obst", self.time_horizon_obst)
        check_positive("demonstrator.neighbor_dist", self.neighbor_dist)
        check_positive("demonstrator.slow_gap", self.slow_gap, allow_zero=True)
        check_positive("demonstrator.stop_gap", self.stop_gap, allow_zero=True)
        if self.slow_gap > 0 and self.stop_gap >= self.slow_gap:
            raise ConfigError(f"demonstrator.stop_gap ({self.stop_gap!r}) must be below demonstrator.slow_gap "
                              f"({self.slow_gap!r})")
        check_fraction("demonstrator.creep", self.creep)
        check_fraction("demonstrator.dodge", self.dodge)
        check_fraction("demonstrator.hesitate_prob", self.hesitate_prob)
        check_positive("demonstrator.hesitate_time", self.hesitate_time, allow_zero=True)



class ORCADemonstrator(Demonstrator):
    """ORCA toward the goal with a demonstrator's margin, horizon, speed and (optionally) timid habits."""

    kind = "orca"
    params: ORCADemoParams

    def reset_state(self) -> None:
        self.planner: ORCAPlanner | None = None
        self._pause_steps = 0
        self._margin = self.params.safety_space

    def _set_margin(self, robot, radii: np.ndarray) -> None:
        p = self.params
        if p.safety_space <= 0 or (p.approach_dist <= 0 and p.patience <= 0):
            return
        dist = float(np.hypot(*(robot.goal - robot.position)))
        near = min(1.0, dist / p.approach_dist) if p.approach_dist > 0 else 1.0
        margin = 0.0 if self.impatient else p.safety_space * near
        if abs(margin - self._margin) < 1e-9:
            return
        self._margin = margin
        sim = self.planner.sim
        sim.set_agent_radius(0, robot.radius + 0.01 + margin)
        for i, r in enumerate(radii):
            sim.set_agent_radius(i + 1, float(r) + 0.01 + margin)

    def route_margin(self) -> float:
        return self.params.safety_space  # ORCA pads the robot by its margin against obstacles too

    def _orca_params(self) -> ORCAParams:
        p = self.params
        return ORCAParams(neighbor_dist=p.neighbor_dist, time_horizon=p.time_horizon,
                          time_horizon_obst=p.time_horizon_obst, safety_space=p.safety_space)

    def desired_velocity(self, observation: Observation) -> np.ndarray:
        robot = observation.robot
        positions, velocities, radii = self.perceived(observation)
        p = self.params
        if self.planner is None or self.planner.n_others != len(radii):
            self.planner = ORCAPlanner(self.time_step, self._orca_params(), robot.radius, p.speed * robot.v_pref,
                                       radii, self.static_map)
            self._margin = p.safety_space
        self._set_margin(robot, radii)
        if p.slow_gap > 0 and len(radii) and not self.impatient:
            # Slowing down is done within ORCA (a smaller top speed), so that a slow robot still dodges.
            factor = max(self._timid_factor(robot, positions, velocities, radii), p.dodge)
            self.planner.sim.set_agent_max_speed(0, p.speed * robot.v_pref * factor)
        elif p.slow_gap > 0:
            self.planner.sim.set_agent_max_speed(0, p.speed * robot.v_pref)
        target = self.target(robot)
        vx, vy = self.planner.velocity(tuple(robot.position.tolist()), tuple(robot.velocity.tolist()),
                                       tuple(target.tolist()), positions.tolist(), velocities.tolist())
        return np.array([vx, vy])

    def _timid_factor(self, robot, positions, velocities, radii) -> float:
        p = self.params
        if self._pause_steps > 0:
            self._pause_steps -= 1
            return 0.0
        rel = positions - robot.position
        dist = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
        gap = dist - radii - robot.radius
        if gap.min() < p.slow_gap and p.hesitate_prob > 0 and self.rng.random() < p.hesitate_prob:
            self._pause_steps = max(int(round(p.hesitate_time / self.time_step)) - 1, 0)
            return 0.0
        ahead = rel @ (robot.goal - robot.position) > 0  # between the robot and its goal, roughly
        if not ahead.any():
            return 1.0
        closing = -np.sum(rel * (velocities - robot.velocity), axis=1) / dist > 0.05
        if np.any(closing & (gap < p.stop_gap)):
            return 1.0  # someone keeps coming closer: get out of their way (ORCA at full speed)
        factor = np.clip((gap - p.stop_gap) / (p.slow_gap - p.stop_gap), 0.0, 1.0)
        factor = np.where(closing, factor, np.maximum(factor, p.creep))
        return float(factor[ahead].min())
