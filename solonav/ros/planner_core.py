"""The planner node's logic without ROS: the latest inputs, when to plan, and what to command.

:class:`PlannerCore` keeps the newest scan, odometry, people, goal and global plan (each with the time it
arrived and the stamp it carries), decides when a planning cycle may run (a new scan, with odometry, and people
when asked for, stamped no earlier than the scan less ``sync_tolerance``), runs the SoLo policy on an observation
built from them, and guards the command: zero when inputs are stale or missing, when the goal is reached or the
policy fails; no motion into a return closer than the robot's radius plus ``wall_margin``. The rospy node only
feeds it messages and publishes what it returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solonav.ros.core import (
    LaserMount,
    Odom,
    RobotBody,
    SensedObservation,
    Status,
    episode_info,
    guard_twist,
    limit_speed,
    no_people,
    observation,
    twist_from_command,
)
from solonav.sim.sensors import LidarScan, PeopleTracks
from solonav.utils.validation import ConfigError, check_positive

ZERO = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PlannerParams:
    """The planner node's parameters (the ``~`` rosparams of the same names)."""

    body: RobotBody = field(default_factory=RobotBody)
    rate: float = 10.0  # Hz: the control period the policy is told, and the watchdog's rate
    stale_timeout: float = 0.5  # s: zero velocity when /scan or /odom is older than this
    wall_margin: float = 0.1  # m: no motion toward a return closer than radius + this
    goal_tolerance: float | None = None  # m: the goal is reached within this (default: the robot's radius)
    sync_tolerance: float = 0.05  # s: odometry (and people) may be this much older than the scan planned on
    wait_for_people: bool = False  # a cycle also waits for /people stamped at the scan's time (lock-step sims)
    mount: LaserMount = field(default_factory=LaserMount)

    def __post_init__(self) -> None:
        check_positive("~rate", self.rate)
        check_positive("~stale_timeout", self.stale_timeout)
        check_positive("~wall_margin", self.wall_margin, allow_zero=True)
        check_positive("~sync_tolerance", self.sync_tolerance, allow_zero=True)
        if self.goal_tolerance is not None:
            check_positive("~goal_tolerance", self.goal_tolerance)

    @property
    def tolerance(self) -> float:
        return self.body.radius if self.goal_tolerance is None else self.goal_tolerance


@dataclass
class Stamped:
    """An input with the stamp it carries and the time (node clock) it arrived."""

    value: object
    stamp: float
    received: float


@dataclass
class Decision:
    """One command and why: the twist (base frame), the status, and the cycle's details when one ran."""

    twist: tuple[float, float, float]
    status: Status
    stamp: float | None = None  # the planned-on scan's stamp (None for watchdog decisions)
    observation: SensedObservation | None = None
    plan: object | None = None  # the policy's PlanStep


class PlannerCore:
    """Latest inputs -> commands, for a policy with ``reset(info)``, ``act(observation)`` and ``set_waypoints``.

    ``policy`` may be None (the model did not load): every decision is then zero with an ``error`` status.
    """

    def __init__(self, policy, params: PlannerParams | None = None, error: str = "") -> None:
        self.policy = policy
        self.params = params or PlannerParams()
        self.error = error if policy is None else ""
        self.scan: Stamped | None = None
        self.odom: Stamped | None = None
        self.people: Stamped | None = None
        self.goal: np.ndarray | None = None
        self.plan_end: np.ndarray | None = None
        self.last_planned: float | None = None
        self.problems: dict[str, str] = {}  # input -> why its last message was refused (zero velocity meanwhile)
        self.last: Decision | None = None
        self.steps = 0

    # --- inputs -------------------------------------------------------------------------------------------------
    def refuse(self, source: str, reason: str) -> None:
        """The last message of ``source`` could not be used: the robot is held still until a good one comes."""
        self.problems[source] = reason
        if source == "goal":
            self.goal = None

    def accept(self, source: str) -> None:
        self.problems.pop(source, None)

    def set_scan(self, scan: LidarScan, stamp: float, now: float) -> None:
        self.accept("/scan")
        if self.last_planned is not None and stamp < self.last_planned:  # the clock jumped back (a new sim run)
            self.last_planned = None
        self.scan = Stamped(scan, stamp, now)

    def set_odom(self, odom: Odom, stamp: float, now: float) -> None:
        self.accept("/odom")
        self.odom = Stamped(odom, stamp, now)

    def set_people(self, people: PeopleTracks, stamp: float, now: float) -> None:
        self.accept("/people")
        self.people = Stamped(people, stamp, now)

    def set_goal(self, goal, waypoints: np.ndarray | None = None) -> None:
        """A new goal (global frame); with ``waypoints`` (a global plan ending at it) the policy follows them."""
        goal = np.asarray(goal, dtype=float).reshape(2)
        if not np.all(np.isfinite(goal)):
            raise ConfigError(f"goal must be finite, got {goal.tolist()}")
        if waypoints is None and self.plan_end is not None and np.allclose(goal, self.plan_end, atol=1e-3):
            return  # the goal of the plan being followed (the global planner's /plan came first)
        self.accept("goal")
        self.last_planned = self.last = None  # the newest scan is planned on again, toward this goal
        self.goal = goal
        self.plan_end = None if waypoints is None else goal
        if self.policy is not None:
            self.policy.reset(episode_info(1.0 / self.params.rate, self.params.body))
            self.policy.set_waypoints(waypoints)

    def set_plan(self, waypoints: np.ndarray) -> None:
        """A global plan: its waypoints are followed to its last point, the goal from now on."""
        waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        if not len(waypoints) or not np.all(np.isfinite(waypoints)):
            raise ConfigError(f"a global plan needs finite waypoints, got {len(waypoints)} poses")
        self.set_goal(waypoints[-1], waypoints)

    # --- decisions ----------------------------------------------------------------------------------------------
    def stale(self, now: float) -> str:
        """Why the inputs cannot be trusted now ('' when they can)."""
        timeout = self.params.stale_timeout
        for name, item in (("/scan", self.scan), ("/odom", self.odom)):
            if item is None:
                return f"no {name} received yet"
            age = now - item.received
            if age > timeout:
                return f"{name} is {age:.2f} s old (stale_timeout {timeout} s)"
        return ""

    def ready(self) -> bool:
        """Whether a new cycle can run: a scan not planned on yet, and inputs stamped with it."""
        if self.scan is None or self.odom is None:
            return False
        if self.last_planned is not None and self.scan.stamp <= self.last_planned:
            return False
        earliest = self.scan.stamp - self.params.sync_tolerance
        if not earliest <= self.odom.stamp <= self.scan.stamp + self.params.stale_timeout:
            return False  # odometry from before the scan, or so much newer that the scan is stale
        return not self.params.wait_for_people or (self.people is not None and self.people.stamp >= earliest)

    def repeat(self) -> Decision | None:
        """The last cycle's decision when the newest scan is the one it planned on (a sender that missed the
        answer sends the same scan again), else None."""
        last = self.last
        if last is None or last.stamp is None or self.scan is None or self.scan.stamp != last.stamp:
            return None
        return last

    def watchdog(self, now: float, *, ages: bool = True) -> Decision | None:
        """The zero command when inputs are stale (``ages``: by when they arrived), the model failed, an input was
        refused or there is no goal; None when all is well."""
        if self.policy is None:
            return Decision(ZERO, Status("error", self.error))
        if self.problems:
            return Decision(ZERO, Status("bad_input", "; ".join(f"{k}: {v}" for k, v in sorted(self.problems.items()))))
        reason = self.stale(now) if ages else ""
        if reason:
            return Decision(ZERO, Status("stale", reason))
        if self.goal is None:
            return Decision(ZERO, Status("idle", "waiting for a goal"))
        return None

    def plan(self, now: float) -> Decision:
        """One planning cycle on the latest inputs (call when :meth:`ready`); always returns a safe command."""
        self.last = self._decide(now)
        return self.last

    def _decide(self, now: float) -> Decision:
        # A cycle runs on the arrival of its inputs, synchronised by their stamps (ready()); their arrival times are
        # the watchdog's business. Judged here, a clock that jumps between two arrivals (sim time at a new episode,
        # its /clock delivered late) would make fresh inputs look stale.
        held = self.watchdog(now, ages=False)
        if held is not None:  # answered all the same, stamped with the scan (a lock-step sender waits for it)
            held.stamp = self.last_planned = self.scan.stamp if self.scan is not None else None
            return held
        scan, odom, stamp = self.scan.value, self.odom.value, self.scan.stamp
        self.last_planned = stamp
        people = no_people()
        if self.people is not None and abs(stamp - self.people.stamp) <= self.params.stale_timeout:
            people = self.people.value  # people stamped stale_timeout from the scan have moved on: none are used
        obs = observation(stamp, odom, self.goal, scan, people, self.params.body, self.steps)
        self.steps += 1
        distance = float(np.hypot(*(self.goal - odom.position)))
        if distance < self.params.tolerance:
            return Decision(ZERO, Status("goal_reached", f"{distance:.2f} m from the goal"), stamp, obs)
        try:
            command = self.policy.act(obs)
        except (ConfigError, ValueError, FloatingPointError, RuntimeError) as exc:
            return Decision(ZERO, Status("error", f"the planner failed: {exc}"), stamp, obs)
        twist = limit_speed(twist_from_command(command, odom.yaw), self.params.body.max_speed)
        if not all(math.isfinite(v) for v in twist):
            twist, status = ZERO, Status("error", f"the planner gave a non-finite command {twist}")
        else:
            twist, guarded = guard_twist(twist, scan.points(), self.params.body.radius, self.params.wall_margin,
                                         self.params.body.kinematics)
            status = Status("blocked" if guarded else "moving",
                            "a return closer than radius + wall_margin" if guarded else "",
                            {"goal_distance": round(distance, 3)})
        return Decision(twist, status, stamp, obs, getattr(self.policy, "last", None))


__all__ = ["Decision", "PlannerCore", "PlannerParams", "Stamped"]
