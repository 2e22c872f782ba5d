"""Social-force demonstrators (``sf_polite``, ``sf_pushy``): pulled to the goal, pushed away from the people (and
known obstacles), with a last-moment swerve."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solonav.demos.demonstrators import Demonstrator, DemonstratorParams, check_fraction
from solonav.demos.reactive import last_moment_swerve
from solonav.sim.world import Observation
from solonav.utils.validation import check_positive

_SWERVE_TURNS = np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])


@dataclass(frozen=True)
class SocialForceDemoParams(DemonstratorParams):
    """A social-force robot: ``(v0 e - v) / relaxation_time`` toward the goal plus repulsion from people.

    Each person within ``interaction_range`` pushes with ``strength * exp((r - d) / range_b)`` along the line
    from them (``d`` the centre distance, ``r`` the radii's sum) at their position ``lookahead`` seconds ahead,
    weighted by ``anisotropy + (1 - anisotropy) (1 + cos phi) / 2`` (``phi``: the angle between the robot's
    heading of travel and the person), plus a sideways share ``side_bias`` of it that turns the robot to its
    right of a person ahead (so that head-on meetings resolve). Known static obstacles push with
    ``obstacle_strength * exp((r_robot - d) / obstacle_range)``. Integrated in sub-steps of ``substep`` seconds.
    With ``emergency_time`` > 0 the result is checked as ``reckless`` checks its course: a velocity that would
    touch someone (or something) within that many seconds is swerved from at the last moment.
    Within ``approach_dist`` of the goal the people's push fades linearly to ``approach_floor`` of itself at the
    goal, so that someone standing beside the goal does not keep the robot off it forever.
    """

    relaxation_time: float = 0.5
    strength: float = 2.0
    range_b: float = 0.5
    interaction_range: float = 4.0
    anisotropy: float = 0.3
    lookahead: float = 0.0
    side_bias: float = 0.3
    obstacle_strength: float = 5.0
    obstacle_range: float = 0.2
    substep: float = 0.05
    approach_dist: float = 1.5
    approach_floor: float = 0.2
    emergency_time: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_fraction("demonstrator.approach_floor", self.approach_floor)
        check_positive("demonstrator.emergency_time", self.emergency_time, allow_zero=True)
        check_positive("demonstrator.approach_dist", self.approach_dist, allow_zero=True)
        for name in ("relaxation_time", "range_b", "interaction_range", "obstacle_range", "substep"):
            check_positive(f"demonstrator.{name}", getattr(self, name))
        for name in ("strength", "lookahead", "side_bias", "obstacle_strength"):
            check_positive(f"demonstrator.{name}", getattr(self, name), allow_zero=True)
        check_fraction("demonstrator.anisotropy", self.anisotropy)



class SocialForceDemonstrator(Demonstrator):
    """A social-force robot: pulled to its goal, pushed away from the people (and known obstacles)."""

    kind = "social_force"
    params: SocialForceDemoParams

    def desired_velocity(self, observation: Observation) -> np.ndarray:
        robot = observation.robot
        p = self.params
        dt = self.time_step
        positions, velocities, radii = self.perceived(observation)
        n_sub = max(1, int(math.ceil(dt / p.substep - 1e-9)))
        h = dt / n_sub
        pos = np.asarray(robot.position, float).copy()
        vel = np.asarray(robot.velocity, float).copy()
        goal = self.target(robot)
        final = bool(np.array_equal(goal, robot.goal))  # heading for the goal itself, not a route point
        v0 = p.speed * robot.v_pref
        people = positions + velocities * p.lookahead
        for k in range(n_sub):
            delta = goal - pos
            dist = float(np.hypot(*delta))
            # Desired velocity: toward the goal, arriving at rest (speed limited by the remaining distance).
            desired = delta / dist * min(v0, dist / max(dt, p.relaxation_time)) if dist > 1e-9 else np.zeros(2)
            force = (desired - vel) / p.relaxation_time
            if len(radii):
                push = self._people_force(pos, vel, desired, people + velocities * (k * h), radii, robot.radius)
                if self.impatient:
                    push *= p.approach_floor
                elif final and p.approach_dist > 0 and dist < p.approach_dist:
                    push *= p.approach_floor + (1 - p.approach_floor) * dist / p.approach_dist
                force += push
            obstacles = self.static_map
            if obstacles is not None and len(obstacles) and p.obstacle_strength > 0:
                nearest, d = obstacles.nearest_points(pos[None])
                away = pos - nearest[0]
                norm = float(np.hypot(*away))
                if norm > 1e-9:
                    force += p.obstacle_strength * math.exp((robot.radius - float(d[0])) / p.obstacle_range) \
                        * away / norm
            vel = vel + force * h
            speed = float(np.hypot(*vel))
            if speed > robot.v_pref:
                vel *= robot.v_pref / speed
            pos = pos + vel * h
        if p.emergency_time > 0:
            vel = last_moment_swerve(robot, vel, positions, velocities, radii, horizon=p.emergency_time, margin=0.0,
                                     turns=_SWERVE_TURNS, obstacles=self.static_map)
        return vel

    def _people_force(self, pos, vel, desired, people, radii, robot_radius) -> np.ndarray:
        p = self.params
        rel = pos - people  # from each person to the robot
        d = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
        near = d < p.interaction_range
        if not near.any():
            return np.zeros(2)
        rel, d, radii = rel[near], d[near], radii[near]
        n = rel / d[:, None]
        travel = vel if np.hypot(*vel) > 1e-3 else desired
        tnorm = float(np.hypot(*travel))
        e = travel / tnorm if tnorm > 1e-9 else np.zeros(2)
        cos_phi = -(n @ e)
        weight = p.anisotropy + (1 - p.anisotropy) * (1 + cos_phi) / 2
        magnitude = p.strength * np.exp((radii + robot_radius - d) / p.range_b) * weight
        right = np.array([e[1], -e[0]])  # the robot's right-hand side
        side = p.side_bias * np.maximum(cos_phi, 0.0)
        return np.sum(magnitude[:, None] * (n + side[:, None] * right[None]), axis=0)
