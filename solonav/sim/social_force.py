"""The social force crowd (Helbing & Molnar 1995 as PedSim uses it, vectorised): the force terms of
:mod:`solonav.sim.forces` integrated over every person at once, with walking groups and a queue.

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
from typing import TYPE_CHECKING, Any

import numpy as np

from solonav.sim.forces import (
    EPS,
    ObstacleCandidates,
    ObstaclePrimitives,
    SocialForceParams,
    SocialKernel,
    as_complex,
    as_pairs,
    pair_force,
)
from solonav.utils.validation import ConfigError, check_positive, with_options

if TYPE_CHECKING:
    from solonav.sim.humans import CrowdState

_OBSTACLE_SKIN = 2.0  # m: obstacle primitives within the nearest distance plus this are tracked per person
_TRIU_CACHE_MAX = 400  # people: up to this many, the candidate pairs come from cached triangle indices


# --- agent pairs -----------------------------------------------------------------------------------------
class _Pairs:
    """The pairs of people (i < j) within interaction range at the start of a step, and a visible robot."""

    def __init__(self, policy: SocialForceHumans, z: np.ndarray, world: CrowdState) -> None:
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
        if len(d2) and d2.min() < EPS * EPS:
            same = np.flatnonzero(np.abs(z.take(pj) - z.take(pi)) < EPS)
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
            f = pair_force(self.kernel, z.take(pj) - z.take(pi), v.take(pi) - v.take(pj)).view(float)
            # f_ij on i, -f_ij on j: summed over the (x, y) components interleaved in the complex array.
            force = (np.bincount(self.add_to, f, minlength=2 * n)
                     - np.bincount(self.subtract_from, f, minlength=2 * n)).view(complex)
        else:
            force = np.zeros(n, dtype=complex)
        if self.robot is not None:
            rz, rv = self.robot
            near = self.robot_near
            force[near] += pair_force(self.kernel, rz + rv * t - z.take(near), v.take(near) - rv)
        return force


# --- the crowd -------------------------------------------------------------------------------------------
class SocialForceHumans:
    """A PedSim-like social force crowd (see the module docstring); options are :class:`SocialForceParams` fields."""

    def __init__(self, params: SocialForceParams | None = None, **options: Any) -> None:
        self.params = with_options(params or SocialForceParams(), "social_force", options)
        self._n = 0

    # --- episode ----------------------------------------------------------------------------------------
    def reset(self, world: CrowdState) -> None:
        scene = world.scene
        n = len(world.human_pos)
        self._n = n
        self._radius = np.array(world.human_radius, dtype=float)
        self._vel = np.zeros(n, dtype=complex)  # end-of-step velocity, carried to the next step
        self._returned: np.ndarray | None = None  # the mean velocity last handed to the world
        self._primitives = ObstaclePrimitives(world.obstacles)
        self._candidates: ObstacleCandidates | None = None
        self._anchor = np.zeros(0, dtype=complex)  # where people were when the obstacle candidates were taken
        self._kernel = SocialKernel(self.params, self.params.social_factor)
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

    def _setup_queue(self, world: CrowdState) -> None:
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

    def _setup_groups(self, world: CrowdState) -> None:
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
    def peek_velocities(self, world: CrowdState) -> np.ndarray:
        """:meth:`velocities` on a copy, leaving this crowd's carried-over state as it was."""
        return copy.deepcopy(self).velocities(world)

    def velocities(self, world: CrowdState) -> np.ndarray:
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
        v = self._vel if self._returned is not None and np.array_equal(self._returned, vel) else as_complex(vel)
        z0 = as_complex(world.human_pos)
        goal = as_complex(world.human_goal)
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
        inv_slow = 1.0 / max(p.goal_slowdown_radius, EPS)
        if self._queue:  # queue members slow down within their own radius, standing at their slots
            inv_slow = np.full(n, inv_slow)
            inv_slow[self._queue] = 1.0 / p.queue_wait_radius
        obstacle_k, inv_sigma = p.obstacle_factor, 1.0 / p.obstacle_sigma
        for s in range(steps):
            # Desired velocity: toward the goal (none at it), slowing linearly within the slowdown radius.
            to_goal = goal - z
            dist = np.abs(to_goal)
            direction = to_goal / np.maximum(dist, EPS)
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
        out = as_pairs(_cap((z - z0) / dt, vmax))
        self._returned = out
        return out

    def _obstacle_candidates(self, z: np.ndarray, travel: float) -> ObstacleCandidates | None:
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

    def after_step(self, world: CrowdState) -> None:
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


__all__ = ["SocialForceHumans"]
