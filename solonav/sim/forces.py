"""The force terms of the social force model (Helbing & Molnar 1995) as PedSim (libpedsim / pedsim_ros) uses it.

Every human ``i`` is driven by the sum of

* the desired force ``(v0_i e_i - v_i) / tau`` toward its goal (relaxation time ``tau``, desired speed
  ``v0_i`` = its ``v_pref``, slowed linearly within ``goal_slowdown_radius`` of the goal so that it stops there);
* the social force of every other agent ``j`` within ``interaction_range``, libpedsim's ``Tagent::socialForce``
  after Moussaid et al. (2009): with ``d`` the distance and ``e`` the unit vector from ``i`` to ``j``, the
  interaction vector ``D = lambda (v_i - v_j) + e`` with direction ``t``, the angle ``theta`` from ``t`` to ``e``
  and ``B = gamma |D|``,

      f_ij = -exp(-d / B - (n' B theta)^2) t - sign(theta) exp(-d / B - (n B theta)^2) t_left

  (``t_left`` is ``t`` turned 90 degrees counter-clockwise; ``sign(0)`` is taken as +1, so two people meeting
  exactly head-on both step to their right instead of stopping nose to nose). Swapping ``i`` and ``j`` negates
  ``e`` and ``D`` and keeps ``theta`` and ``B``, so ``f_ji = -f_ij``: each pair is evaluated once;
* the obstacle force of the nearest obstacle point ``o``: ``exp(-(|x_i - o| - r_i) / sigma)`` along ``x_i - o``
  (libpedsim's ``obstacleForce``, with each person's own radius; inside an obstacle it pushes outward);
* for members of a walking group (``scene.groups``), pedsim_ros's group forces: gaze (when the other members'
  centre of mass ``c``, relative to the person, is outside the field of view around the unit walking direction
  ``w``, slow down by ``(w . c) w``), coherence (``c' (tanh(|c'| - (n - 1) / 2) + 1) / 2`` toward the whole
  group's centre ``c'``, n members) and repulsion (``x_i - x_j`` from each member closer than their radii plus
  ``group_repulsion_margin``).

The forces are weighted by pedsim_ros's default factors (desired 1, social 5, obstacle 10 with sigma 0.2 m,
gaze 3, coherence 2, repulsion 1). The robot is one more agent exerting a social force (moving on at its
current velocity during the step, as the people see it), only when ``world.robot_config.visible``; it is not
pushed itself. Like PedSim's, the model has no contact (body) force: where the crowd presses, people may overlap
a little.

This module holds the model's parameters and its force terms over arrays of agent pairs and obstacle
primitives; :mod:`solonav.sim.social_force` integrates them into a crowd
(:class:`~solonav.sim.social_force.SocialForceHumans`), and the social force robot baseline reuses them.
Positions, velocities and forces are complex numbers x + iy here: one numpy call per vector operation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from solonav.utils.validation import ConfigError, check_finite, check_positive

if TYPE_CHECKING:
    from solonav.sim.obstacles import ObstacleSet

EPS = 1e-9


@dataclass(frozen=True)
class SocialForceParams:
    """Parameters of the social force crowd; defaults are PedSim's (libpedsim and pedsim_ros params.yaml)."""

    relaxation_time: float = 0.5  # tau (s)
    desired_factor: float = 1.0
    social_factor: float = 5.0
    obstacle_factor: float = 10.0
    obstacle_sigma: float = 0.2  # m
    lambda_importance: float = 2.0  # weight of the velocity difference in the interaction vector
    gamma: float = 0.35  # B = gamma * |D|
    n: float = 2.0  # angular interaction of the sideways term
    n_prime: float = 3.0  # angular interaction of the velocity term
    interaction_range: float = 8.0  # m: agents farther apart at the start of a step do not interact
    group_gaze_factor: float = 3.0
    group_coherence_factor: float = 2.0
    group_repulsion_factor: float = 1.0
    group_vision_angle: float = 90.0  # degrees either side of the walking direction
    group_repulsion_margin: float = 0.1  # m beyond the two radii
    goal_slowdown_radius: float = 0.5  # m: the desired speed falls linearly to 0 at the goal (0: never)
    max_substep: float = 0.1  # s: 3 sub-steps of a 0.25 s world step
    queue_wait_radius: float = 0.3  # m: the goal slowdown radius of queue members, who stand at their slots
    queue_service_radius: float = 0.5  # m: the head is being served while this close to the head slot

    def __post_init__(self) -> None:
        positive = ("relaxation_time", "desired_factor", "obstacle_sigma", "gamma", "n", "n_prime",
                    "interaction_range", "max_substep", "queue_wait_radius", "queue_service_radius")
        non_negative = ("social_factor", "obstacle_factor", "lambda_importance", "group_gaze_factor",
                        "group_coherence_factor", "group_repulsion_factor", "group_repulsion_margin",
                        "goal_slowdown_radius")
        for name in positive:
            check_positive(f"social_force.{name}", getattr(self, name))
        for name in non_negative:
            check_positive(f"social_force.{name}", getattr(self, name), allow_zero=True)
        angle = check_finite("social_force.group_vision_angle", self.group_vision_angle)
        if not 0 < angle <= 180:
            raise ConfigError(f"social_force.group_vision_angle must be in (0, 180] degrees, "
                              f"got {self.group_vision_angle!r}")


# --- obstacles -------------------------------------------------------------------------------------------
class ObstaclePrimitives:
    """Every obstacle as capsules, segment a-b inflated by r: a circle is a = b with its radius, a polygon
    edge has r = 0 and the outward normal of its counter-clockwise polygon (a circle's "normal" is +x, used only
    at its very centre). All fields are (P,) arrays."""

    def __init__(self, obstacles: ObstacleSet | None) -> None:
        if obstacles is None or not len(obstacles):
            centers, radii, ea, eb = np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2))
        else:
            centers, radii = obstacles.circle_centers, obstacles.circle_radii
            ea, eb = obstacles.edges_a, obstacles.edges_b
        to_c = as_complex
        d = to_c(eb) - to_c(ea)
        self.a = np.concatenate([to_c(centers), to_c(ea)])
        self.ab = np.concatenate([np.zeros(len(centers), dtype=complex), d])
        ab2 = np.abs(self.ab) ** 2
        self.ab2 = np.where(ab2 > 0, ab2, 1.0)  # circles: the projection is 0 whatever the divisor
        self.r = np.concatenate([radii, np.zeros(len(ea))])
        self.normal = np.concatenate([np.ones(len(centers), dtype=complex), -1j * d / np.maximum(np.abs(d), EPS)])
        self.edge = np.concatenate([np.zeros(len(centers), dtype=bool), np.ones(len(ea), dtype=bool)])

    def __len__(self) -> int:
        return len(self.r)

    def gather(self, idx: np.ndarray) -> ObstacleCandidates:
        return ObstacleCandidates(self.a.take(idx), self.ab.take(idx), self.ab2.take(idx), self.r.take(idx),
                           self.normal.take(idx), self.edge.take(idx))

    def everything(self, n: int) -> ObstacleCandidates:
        return self.gather(np.broadcast_to(np.arange(len(self)), (n, len(self))))

    def candidates(self, z: np.ndarray, skin: float) -> ObstacleCandidates:
        """Per person, every primitive within its nearest distance plus ``skin``, as (N, K) arrays."""
        rz = z[:, None] - self.a
        u = np.minimum(np.maximum((rz * self.ab.conj()).real / self.ab2, 0.0), 1.0)
        dist = np.abs(rz - u * self.ab) - self.r  # 1-Lipschitz in the position
        k = int((dist <= dist.min(axis=1, keepdims=True) + skin).sum(axis=1).max())
        if k >= len(self):
            return self.everything(len(z))
        return self.gather(np.argpartition(dist, k - 1, axis=1)[:, :k])


class ObstacleCandidates:
    """Obstacle primitives gathered per person, (N, K) arrays, and the nearest obstacle point among them."""

    def __init__(self, a: np.ndarray, ab: np.ndarray, ab2: np.ndarray, r: np.ndarray, normal: np.ndarray,
                 edge: np.ndarray) -> None:
        self.a, self.ab, self.ab_conj, self.ab2, self.r, self.normal, self.edge = a, ab, ab.conj(), ab2, r, normal, edge
        self.k = a.shape[1]
        self.any_edge = bool(edge.any())
        self._rows = np.arange(a.shape[0]) * self.k

    def nearest(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The outward unit direction from the nearest obstacle point, the signed distance to it (negative
        inside an obstacle), and the offset from the nearest point of that primitive's core and its radius."""
        rz = z[:, None] - self.a
        u = np.minimum(np.maximum((rz * self.ab_conj).real / self.ab2, 0.0), 1.0)
        c = rz - u * self.ab  # from the nearest point of each primitive's core to the person
        dist = np.abs(c)
        if self.k == 1:
            c, dist, r, normal, edge = c[:, 0], dist[:, 0], self.r[:, 0], self.normal[:, 0], self.edge[:, 0]
        else:
            flat = self._rows + np.argmin(dist - self.r, axis=1)
            c, dist, r = c.take(flat), dist.take(flat), self.r.take(flat)
            normal, edge = self.normal.take(flat), self.edge.take(flat)
        signed = dist - r
        if dist.min() < EPS:  # exactly on a segment or at a circle's centre: use the primitive's normal
            tiny = dist < EPS
            unit = np.where(tiny, normal, c / np.where(tiny, 1.0, dist))
        else:
            unit = c / dist
        if self.any_edge:
            # On the inner side of a polygon edge, i.e. inside the polygon: push out along the outward normal.
            inside = edge & ((c * normal.conj()).real < 0)
            if inside.any():
                unit = np.where(inside, normal, unit)
                signed = np.where(inside, -dist, signed)
        return unit, signed, c, r


def as_complex(points: np.ndarray) -> np.ndarray:
    """Points (P, 2) as complex numbers x + iy (P,)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return points[:, 0] + 1j * points[:, 1]


def as_pairs(z: np.ndarray) -> np.ndarray:
    """Complex numbers (...,) back as (..., 2) points."""
    return np.stack([z.real, z.imag], axis=-1)


def nearest_obstacle_points(obstacles: ObstacleSet, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The obstacle point the social force uses for each point (P, 2): the nearest surface point (P, 2), the
    outward unit direction from it (P, 2) and the signed distance (P,), negative inside an obstacle.

    Outside obstacles the point and distance are those of :meth:`ObstacleSet.nearest_points`.
    """
    z = as_complex(points)
    prims = ObstaclePrimitives(obstacles)
    if not len(prims):
        return np.full((len(z), 2), np.nan), np.zeros((len(z), 2)), np.full(len(z), np.inf)
    unit, signed, c, r = prims.everything(len(z)).nearest(z)
    return as_pairs(z - c + unit * r), as_pairs(unit), signed


# --- agents --------------------------------------------------------------------------------------------
class SocialKernel:
    """The constants of the social force formula."""

    def __init__(self, params: SocialForceParams, factor: float) -> None:
        self.lam, self.gamma = params.lambda_importance, params.gamma
        self.n2, self.np2 = params.n * params.n, params.n_prime * params.n_prime
        self.factor = factor


def pair_force(pairs: SocialKernel, dz: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """libpedsim's ``socialForce`` of agent j on agent i, times the social factor, over arrays of pairs.

    ``dz`` is ``x_j - x_i`` and ``dv`` is ``v_i - v_j`` (complex). Coincident agents exert no force (the caller
    nudges them apart first).
    """
    d = np.abs(dz)
    e = dz * (1.0 / np.maximum(d, EPS))
    interaction = pairs.lam * dv + e  # D; t = D / |D|
    length = np.maximum(np.abs(interaction), EPS)  # D = 0 only on a set of measure zero: then B -> 0, f -> 0
    relative = interaction * e.conj()  # D in the frame of e: its angle from e is -theta
    phi = np.arctan2(relative.imag, relative.real)
    b = pairs.gamma * length
    ratio = d / b
    bt2 = b * phi
    bt2 *= bt2
    e_velocity = np.exp(-(ratio + pairs.np2 * bt2))
    e_angle = np.exp(-(ratio + pairs.n2 * bt2))
    # f = -e_velocity t - sign(theta) e_angle t_left with sign(0) = +1 and t_left = i t.
    fa = np.where(phi > 0, e_angle, -e_angle)
    return (fa * 1j - e_velocity) * interaction * (pairs.factor / length)


def social_force(positions: np.ndarray, velocities: np.ndarray, other_positions: np.ndarray,
                 other_velocities: np.ndarray, params: SocialForceParams | None = None) -> np.ndarray:
    """libpedsim's social force (before the social factor) of each ``other`` agent on each agent, pairwise.

    All arguments are (P, 2) arrays (or broadcast to them); returns the (P, 2) forces. Coincident agents
    exert none here (the crowd nudges them apart before it asks).
    """
    xi, vi, xj, vj = (np.atleast_1d(_complex_any(a)) for a in (positions, velocities, other_positions,
                                                                other_velocities))
    xi, vi, xj, vj = np.broadcast_arrays(xi, vi, xj, vj)
    return as_pairs(pair_force(SocialKernel(params or SocialForceParams(), 1.0), xj - xi, vi - vj))


def _complex_any(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return a[..., 0] + 1j * a[..., 1]


__all__ = ["EPS", "ObstacleCandidates", "ObstaclePrimitives", "SocialForceParams", "SocialKernel", "as_complex",
           "as_pairs", "nearest_obstacle_points", "pair_force", "social_force"]
