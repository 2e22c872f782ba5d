"""The social force model (Helbing & Molnar 1995) as PedSim (libpedsim / pedsim_ros) uses it, vectorised.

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

Integration: the world's step is cut into sub-steps of at most ``max_substep``. Within a sub-step the forces
other than the desired force, ``F``, are held fixed and ``dv/dt = (v_des - v) / tau + F`` is integrated exactly
(velocity and position), so the desired force alone follows the closed-form exponential approach whatever the
step; as the sub-step shrinks this tends to PedSim's explicit Euler update. The velocity is capped at ``v_pref``
(libpedsim's ``vmax``), and so is every sub-step's displacement. The world moves each person by the mean velocity
over the step that :meth:`SocialForceHumans.velocities` returns, which puts it exactly where the sub-steps took
it; the end-of-step velocity is kept to start the next step from. The default 0.1 s (three sub-steps of
CrowdNav's 0.25 s step) keeps the 30-person hall within 2 cm RMS of a 0.005 s integration over 10 s; 0.05 s within
1 cm, at about 1.5 times the cost.

Everything runs over all people at once with numpy: the pairs within range are found once per world step and
the sub-steps work on those pair lists; the obstacle force looks at each person's few nearest obstacle
primitives, a list refreshed whenever someone could have come nearer to another primitive (a Verlet list).

Queues (the hall scene): with ``scene.queue`` slots (head first) and ``scene.extras["queue_members"]``, queue
member ``k`` walks to slot ``k`` and stands there: its desired velocity falls linearly to zero within
``queue_wait_radius`` of the slot, so it comes to rest where that pull balances the forces on it (people in the
queue exert no social force on one another: they keep the spacing of the slots). Once the head has stood at the
head slot (within ``queue_service_radius``) for ``extras["queue_service_time"]`` seconds in all, it leaves for
``extras["queue_exit_goal"]`` (or a point drawn from ``scene.goal_region``) and everyone behind moves up one
slot. This runs in :meth:`after_step`, which also keeps a walking group on one shared goal: when the world
gives any member a new goal (on arrival), the whole group takes it.
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from solonav.utils.validation import ConfigError, check_finite, check_positive, with_options

if TYPE_CHECKING:
    from solonav.sim.obstacles import ObstacleSet
    from solonav.sim.world import World

_EPS = 1e-9
_OBSTACLE_SKIN = 2.0  # m: obstacle primitives within the nearest distance plus this are tracked per person
_TRIU_CACHE_MAX = 400  # people: up to this many, the candidate pairs come from cached triangle indices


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
# Positions, velocities and forces are complex numbers x + iy inside this module: one numpy call per vector op.


class _Primitives:
    """Every obstacle as capsules, segment a-b inflated by r: a circle is a = b with its radius, a polygon
    edge has r = 0 and the outward normal of its counter-clockwise polygon (a circle's "normal" is +x, used only
    at its very centre). All fields are (P,) arrays."""

    def __init__(self, obstacles: ObstacleSet | None) -> None:
        if obstacles is None or not len(obstacles):
            centers, radii, ea, eb = np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2))
        else:
            centers, radii = obstacles.circle_centers, obstacles.circle_radii
            ea, eb = obstacles.edges_a, obstacles.edges_b
        to_c = _complex
        d = to_c(eb) - to_c(ea)
        self.a = np.concatenate([to_c(centers), to_c(ea)])
        self.ab = np.concatenate([np.zeros(len(centers), dtype=complex), d])
        ab2 = np.abs(self.ab) ** 2
        self.ab2 = np.where(ab2 > 0, ab2, 1.0)  # circles: the projection is 0 whatever the divisor
        self.r = np.concatenate([radii, np.zeros(len(ea))])
        self.normal = np.concatenate([np.ones(len(centers), dtype=complex), -1j * d / np.maximum(np.abs(d), _EPS)])
        self.edge = np.concatenate([np.zeros(len(centers), dtype=bool), np.ones(len(ea), dtype=bool)])

    def __len__(self) -> int:
        return len(self.r)

    def gather(self, idx: np.ndarray) -> _Candidates:
        return _Candidates(self.a.take(idx), self.ab.take(idx), self.ab2.take(idx), self.r.take(idx),
                           self.normal.take(idx), self.edge.take(idx))

    def everything(self, n: int) -> _Candidates:
        return self.gather(np.broadcast_to(np.arange(len(self)), (n, len(self))))

    def candidates(self, z: np.ndarray, skin: float) -> _Candidates:
        """Per person, every primitive within its nearest distance plus ``skin``, as (N, K) arrays."""
        rz = z[:, None] - self.a
        u = np.minimum(np.maximum((rz * self.ab.conj()).real / self.ab2, 0.0), 1.0)
        dist = np.abs(rz - u * self.ab) - self.r  # 1-Lipschitz in the position
        k = int((dist <= dist.min(axis=1, keepdims=True) + skin).sum(axis=1).max())
        if k >= len(self):
            return self.everything(len(z))
        return self.gather(np.argpartition(dist, k - 1, axis=1)[:, :k])


class _Candidates:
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
        if dist.min() < _EPS:  # exactly on a segment or at a circle's centre: use the primitive's normal
            tiny = dist < _EPS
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


def _complex(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return points[:, 0] + 1j * points[:, 1]


def _pairs_of(z: np.ndarray) -> np.ndarray:
    return np.stack([z.real, z.imag], axis=-1)


def nearest_obstacle_points(obstacles: ObstacleSet, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The obstacle point the social force uses for each point (P, 2): the nearest surface point (P, 2), the
    outward unit direction from it (P, 2) and the signed distance (P,), negative inside an obstacle.

    Outside obstacles the point and distance are those of :meth:`ObstacleSet.nearest_points`.
    """
    z = _complex(points)
    prims = _Primitives(obstacles)
    if not len(prims):
        return np.full((len(z), 2), np.nan), np.zeros((len(z), 2)), np.full(len(z), np.inf)
    unit, signed, c, r = prims.everything(len(z)).nearest(z)
    return _pairs_of(z - c + unit * r), _pairs_of(unit), signed


# --- agent pairs -----------------------------------------------------------------------------------------
class _Pairs:
    """The pairs of people (i < j) within interaction range at the start of a step, and a visible robot."""

    def __init__(self, policy: SocialForceHumans, z: np.ndarray, world: World) -> None:
        p = policy.params
        n = len(z)
        range2 = p.interaction_range ** 2
        if policy._pair_lists is not None:
            iu, ju = policy._pair_lists
            dz = z.take(ju) - z.take(iu)
            d2 = dz.real * dz.real + dz.imag * dz.imag
            keep = np.flatnonzero(d2 < range2)
            pi, pj = iu.take(keep), ju.take(keep)
        else:
            dz = np.subtract.outer(z, z)
            d2 = dz.real * dz.real + dz.imag * dz.imag
            pi, pj = np.nonzero((d2 < range2) & policy._pair_mask)
            d2 = np.where(policy._pair_mask, d2, np.inf)
        self.n, self.pi, self.pj = n, pi, pj
        self.add_to = np.stack([2 * pi, 2 * pi + 1], axis=1).ravel()
        self.subtract_from = np.stack([2 * pj, 2 * pj + 1], axis=1).ravel()
        # Coincident people would have no direction between them: nudge them apart along +x, by a different
        # number of micrometres each.
        self.nudge = None
        if len(d2) and d2.min() < _EPS * _EPS:
            same = np.flatnonzero(np.abs(z.take(pj) - z.take(pi)) < _EPS)
            involved = np.unique(np.concatenate([pi.take(same), pj.take(same)]))
            self.nudge = np.zeros(n, dtype=complex)
            self.nudge[involved] = 1e-6 * np.arange(1, len(involved) + 1)
        self.kernel = policy._kernel
        self.robot = None  # (position, velocity) of a visible robot within range of someone
        self.robot_near = None  # the people within range of it
        if world.robot_config.visible:
            rz = complex(*(float(c) for c in world.robot_pos))
            near = np.flatnonzero(np.abs(z - rz) < p.interaction_range)
            if len(near):
                self.robot = (rz, complex(*(float(c) for c in world.robot_vel)))
                self.robot_near = near

    def social(self, z: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """The social force on every person (times the social factor) at time ``t`` into the step."""
        n, pi, pj = self.n, self.pi, self.pj
        if len(pi):
            f = _social_force(self.kernel, z.take(pj) - z.take(pi), v.take(pi) - v.take(pj)).view(float)
            # f_ij on i, -f_ij on j: summed over the (x, y) components interleaved in the complex array.
            force = (np.bincount(self.add_to, f, minlength=2 * n)
                     - np.bincount(self.subtract_from, f, minlength=2 * n)).view(complex)
        else:
            force = np.zeros(n, dtype=complex)
        if self.robot is not None:
            rz, rv = self.robot
            near = self.robot_near
            force[near] += _social_force(self.kernel, rz + rv * t - z.take(near), v.take(near) - rv)
        return force


class _Kernel:
    """The constants of the social force formula."""

    def __init__(self, params: SocialForceParams, factor: float) -> None:
        self.lam, self.gamma = params.lambda_importance, params.gamma
        self.n2, self.np2 = params.n * params.n, params.n_prime * params.n_prime
        self.factor = factor


def _social_force(pairs: _Kernel, dz: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """libpedsim's ``socialForce`` of agent j on agent i, times the social factor, over arrays of pairs.

    ``dz`` is ``x_j - x_i`` and ``dv`` is ``v_i - v_j`` (complex). Coincident agents exert no force (the caller
    nudges them apart first).
    """
    d = np.abs(dz)
    e = dz * (1.0 / np.maximum(d, _EPS))
    interaction = pairs.lam * dv + e  # D; t = D / |D|
    length = np.maximum(np.abs(interaction), _EPS)  # D = 0 only on a set of measure zero: then B -> 0, f -> 0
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
    return _pairs_of(_social_force(_Kernel(params or SocialForceParams(), 1.0), xj - xi, vi - vj))


def _complex_any(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return a[..., 0] + 1j * a[..., 1]


# --- the crowd -------------------------------------------------------------------------------------------
class SocialForceHumans:
    """A PedSim-like social force crowd (see the module docstring); options are :class:`SocialForceParams` fields."""

    def __init__(self, params: SocialForceParams | None = None, **options) -> None:
        self.params = with_options(params or SocialForceParams(), "social_force", options)
        self._n = 0

    # --- episode ----------------------------------------------------------------------------------------
    def reset(self, world: World) -> None:
        scene = world.scene
        n = len(world.human_pos)
        self._n = n
        self._radius = np.array(world.human_radius, dtype=float)
        self._vel = np.zeros(n, dtype=complex)  # end-of-step velocity, carried to the next step
        self._returned: np.ndarray | None = None  # the mean velocity last handed to the world
        self._primitives = _Primitives(world.obstacles)
        self._candidates: _Candidates | None = None
        self._anchor = np.zeros(0, dtype=complex)  # where people were when the obstacle candidates were taken
        self._kernel = _Kernel(self.params, self.params.social_factor)
        self._rng = np.random.default_rng((int(scene.seed) if scene is not None else 0, 0x5F0))
        self._setup_queue(world)
        self._setup_groups(world)
        self._setup_pairs()

    def _setup_pairs(self) -> None:
        """The pairs (i < j) that may interact: all but two people waiting in the queue, who keep the spacing of
        its slots. Kept as index lists for up to a few hundred people, as a mask above that."""
        n = self._n
        mask = self._queue_mask
        if n <= _TRIU_CACHE_MAX:
            iu, ju = np.triu_indices(n, 1)
            keep = np.flatnonzero(~(mask.take(iu) & mask.take(ju)))
            self._pair_lists, self._pair_mask = (iu.take(keep), ju.take(keep)), None
        else:
            self._pair_lists = None
            self._pair_mask = np.triu(np.ones((n, n), dtype=bool), k=1) & ~(mask[:, None] & mask[None, :])

    def _setup_queue(self, world: World) -> None:
        scene = world.scene
        extras = scene.extras if scene is not None else {}
        members = extras.get("queue_members")
        self._queue: list[int] = []
        self._queue_mask = np.zeros(self._n, dtype=bool)
        self._service_elapsed = 0.0
        self.served: list[tuple[float, int]] = []  # (time, human) of everyone who left the head of the queue
        if members is None or len(members) == 0:
            return
        if scene.queue is None:
            raise ConfigError("scene.extras['queue_members'] is set but scene.queue (the slots) is not")
        slots = np.asarray(scene.queue, dtype=float).reshape(-1, 2)
        members = [self._human_index("scene.extras['queue_members']", m) for m in members]
        if len(set(members)) != len(members):
            raise ConfigError(f"scene.extras['queue_members'] lists someone twice: {members!r}")
        if len(members) > len(slots):
            raise ConfigError(f"scene.extras['queue_members'] has {len(members)} people for {len(slots)} "
                              f"queue slots")
        self._service_time = check_positive("scene.extras['queue_service_time']",
                                            extras.get("queue_service_time", 10.0))
        exit_goal = extras.get("queue_exit_goal")
        if exit_goal is not None:
            exit_goal = np.asarray(exit_goal, dtype=float)
            if exit_goal.shape != (2,) or not np.all(np.isfinite(exit_goal)):
                raise ConfigError(f"scene.extras['queue_exit_goal'] must be a finite (x, y), got {exit_goal!r}")
        elif scene.goal_region is None:
            raise ConfigError("a queue needs scene.extras['queue_exit_goal'] or scene.goal_region for those served")
        self._exit_goal = exit_goal
        self._slots = slots
        self._queue = members
        self._queue_mask[members] = True
        world.human_goal[members] = slots[: len(members)]

    def _setup_groups(self, world: World) -> None:
        scene = world.scene
        groups = [list(g) for g in (scene.groups if scene is not None else []) if len(g) >= 2]
        gid = np.full(self._n, -1)
        for k, group in enumerate(groups):
            for member in group:
                i = self._human_index("scene.groups", member)
                if gid[i] >= 0:
                    raise ConfigError(f"scene.groups: human {i} is in two groups")
                if self._queue_mask[i]:
                    raise ConfigError(f"scene.groups: human {i} is also in the queue")
                gid[i] = k
        self._gid = gid
        self._members = np.flatnonzero(gid >= 0)
        self._member_gid = gid[self._members]
        self._n_groups = len(groups)
        if self._n_groups:
            size = np.bincount(self._member_gid, minlength=self._n_groups).astype(float)[self._member_gid]
            self._coherence_threshold = (size - 1) / 2
            # Matrices from the members' positions to each one's offset to the others' centre of mass and to
            # the whole group's centre.
            same = (self._member_gid[:, None] == self._member_gid[None, :]).astype(float)
            eye = np.eye(len(size))
            self._to_others = ((same - eye) / (size - 1)[:, None] - eye).astype(complex)
            self._to_centre = (same / size[:, None] - eye).astype(complex)
            self._group_goal = world.human_goal[[g[0] for g in groups]].copy()
            member_pairs = [(i, j) for group in groups for i, j in itertools.combinations(sorted(group), 2)]
            gi, gj = (np.array(side, dtype=int) for side in zip(*member_pairs, strict=True))
            self._group_pairs = (gi, gj, self._radius.take(gi) + self._radius.take(gj)
                                 + self.params.group_repulsion_margin)
            world.human_goal[self._members] = self._group_goal[self._member_gid]
        self._cos_vision = math.cos(math.radians(self.params.group_vision_angle))

    def _human_index(self, what: str, value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= int(value) < self._n:
            raise ConfigError(f"{what} must hold human indices in [0, {self._n}), got {value!r}")
        return int(value)

    @property
    def queue(self) -> list[int]:
        """The people in the queue now, head first."""
        return list(self._queue)

    # --- one world step ---------------------------------------------------------------------------------
    def peek_velocities(self, world: World) -> np.ndarray:
        """:meth:`velocities` on a copy, leaving this crowd's carried-over state as it was."""
        return copy.deepcopy(self).velocities(world)

    def velocities(self, world: World) -> np.ndarray:
        """The mean velocity of every human over the coming step (N, 2), from the state at the current time."""
        n = len(world.human_pos)
        if n == 0:
            return np.zeros((0, 2))
        if n != self._n:
            raise RuntimeError(f"SocialForceHumans was reset for {self._n} humans, the world has {n}")
        p = self.params
        dt = float(world.time_step)
        vel = world.human_vel
        # Carry on from the end-of-step velocity unless someone changed the world's velocities since.
        v = self._vel if self._returned is not None and np.array_equal(self._returned, vel) else _complex(vel)
        z0 = _complex(world.human_pos)
        goal = _complex(world.human_goal)
        vmax = np.asarray(world.human_v_pref, dtype=float)
        radius = self._radius

        pairs = _Pairs(self, z0, world)
        z = z0 if pairs.nudge is None else z0 + pairs.nudge
        social = p.social_factor > 0 and (len(pairs.pi) > 0 or pairs.robot is not None)
        obstacles = self._obstacle_candidates(z0, float(vmax.max()) * dt) if p.obstacle_factor > 0 else None
        groups = self._n_groups > 0

        steps = max(1, math.ceil(dt / p.max_substep - 1e-9))
        h = dt / steps
        tau = p.relaxation_time / p.desired_factor
        decay = math.exp(-h / tau)
        lag = tau * (1 - decay)
        inv_slow = 1.0 / max(p.goal_slowdown_radius, _EPS)
        if self._queue:  # queue members slow down within their own radius, standing at their slots
            inv_slow = np.full(n, inv_slow)
            inv_slow[self._queue] = 1.0 / p.queue_wait_radius
        obstacle_k, inv_sigma = p.obstacle_factor, 1.0 / p.obstacle_sigma
        for s in range(steps):
            # Desired velocity: toward the goal (none at it), slowing linearly within the slowdown radius.
            to_goal = goal - z
            dist = np.abs(to_goal)
            direction = to_goal / np.maximum(dist, _EPS)
            speed = vmax * np.minimum(dist * inv_slow, 1.0)
            # Interaction forces, held over the sub-step.
            force = pairs.social(z, v, s * h) if social else np.zeros(n, dtype=complex)
            if obstacles is not None:
                unit, signed = obstacles.nearest(z)[:2]
                force += (obstacle_k * np.exp(np.minimum((radius - signed) * inv_sigma, 50.0))) * unit
            if groups:
                self._group_forces(z, direction, force, pairs)
            # Exact integration of dv/dt = (v_des - v) / tau + F over the sub-step.
            u = direction * speed + tau * force
            w = v - u
            step = u * h + lag * w
            v = _cap(u + w * decay, vmax)
            # |v| <= v_pref at both ends and |u| <= v_pref bound the displacement by v_pref * h; else cap it.
            if (np.abs(u) > vmax).any():
                step = _cap(step, vmax * h)
            z = z + step

        self._vel = v
        out = _pairs_of(_cap((z - z0) / dt, vmax))
        self._returned = out
        return out

    def _obstacle_candidates(self, z: np.ndarray, travel: float) -> _Candidates | None:
        """The per-person obstacle primitives for this step, refreshed only when they may be out of date.

        Distances change no faster than the person moves, so the primitives within the nearest distance plus
        the skin, taken at the anchor positions, hold the nearest one as long as nobody strays more than half
        the skin from its anchor, counting this step's travel.
        """
        if not len(self._primitives):
            return None
        if self._candidates is not None and self._anchor.shape == z.shape:
            if float(np.abs(z - self._anchor).max()) + travel <= _OBSTACLE_SKIN / 2:
                return self._candidates
        if travel > _OBSTACLE_SKIN / 2:  # steps too long for the skin: every primitive, every time
            self._candidates, self._anchor = self._primitives.everything(len(z)), np.zeros(0, dtype=complex)
            return self._candidates
        self._candidates = self._primitives.candidates(z, _OBSTACLE_SKIN)
        self._anchor = z.copy()
        return self._candidates

    def _group_forces(self, z: np.ndarray, direction: np.ndarray, force: np.ndarray, pairs: _Pairs) -> None:
        """Add pedsim_ros's group gaze, coherence and repulsion forces to ``force``, in place."""
        p = self.params
        mem = self._members
        zm = z.take(mem)
        g = np.zeros(len(mem), dtype=complex)
        if p.group_gaze_factor > 0:
            # The other members' centre of mass outside the field of view: slow down along the (unit) walking
            # direction w by (w . c) w, c the offset to that centre.
            c = self._to_others @ zm
            w = direction.take(mem)
            dot = (w.conj() * c).real
            outside = dot < self._cos_vision * (np.abs(w) * np.abs(c))
            g += np.where(outside, p.group_gaze_factor * dot, 0.0) * w
        if p.group_coherence_factor > 0:
            # Toward the whole group's centre, softened by tanh beyond (n - 1) / 2 m.
            c = self._to_centre @ zm
            g += ((0.5 * p.group_coherence_factor) * (np.tanh(np.abs(c) - self._coherence_threshold) + 1.0)) * c
        force[mem] += g
        if p.group_repulsion_factor > 0:
            # Members closer than their radii plus the margin: x_i - x_j on i and the opposite on j.
            gi, gj, threshold = self._group_pairs
            dz = z.take(gi) - z.take(gj)
            near = np.abs(dz) < threshold
            if near.any():
                n = len(z)
                push = np.where(near, p.group_repulsion_factor * dz, 0.0)
                force += (np.bincount(gi, push.real, minlength=n) - np.bincount(gj, push.real, minlength=n)) \
                    + 1j * (np.bincount(gi, push.imag, minlength=n) - np.bincount(gj, push.imag, minlength=n))

    def after_step(self, world: World) -> None:
        """After everyone moved: keep groups on one goal, serve the queue's head and move the queue up."""
        if self._n_groups:
            goals = world.human_goal[self._members]
            changed = np.any(goals != self._group_goal[self._member_gid], axis=1)
            if changed.any():  # someone got a new goal (arrival): the whole group takes it
                self._group_goal[self._member_gid[changed]] = goals[changed]
            world.human_goal[self._members] = self._group_goal[self._member_gid]
        if not self._queue:
            return
        head = self._queue[0]
        if np.linalg.norm(world.human_pos[head] - self._slots[0]) <= self.params.queue_service_radius:
            self._service_elapsed += world.time_step
        if self._service_elapsed >= self._service_time - 1e-9:
            self._queue.pop(0)
            self._queue_mask[head] = False
            self._setup_pairs()
            self._service_elapsed = 0.0
            self.served.append((world.time, head))
            if self._exit_goal is not None:
                world.human_goal[head] = self._exit_goal
            else:
                world.human_goal[head] = world.scene.goal_region.sample(self._rng, world.human_pos[head])
        if self._queue:
            world.human_goal[self._queue] = self._slots[: len(self._queue)]


def _cap(z: np.ndarray, limit: np.ndarray | float) -> np.ndarray:
    """The complex vectors ``z`` scaled down to at most ``limit`` long."""
    length = np.abs(z)
    over = length > limit
    if over.any():
        return z * np.where(over, limit / np.where(over, length, 1.0), 1.0)
    return z


__all__ = ["SocialForceHumans", "SocialForceParams", "nearest_obstacle_points", "social_force"]
