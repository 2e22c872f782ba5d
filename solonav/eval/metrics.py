"""Navigation metrics, defined as in CrowdNav and the SoLo T-DIRL paper (docs/metrics.md says each in words).

Per episode (from its :class:`~solonav.sim.world.Trajectory`):
- outcome: success, collision or timeout (CrowdNav's termination);
- time: the clock when the episode ended (CrowdNav's ``global_time``);
- path_length: the robot's travelled distance (m);
- discomfort_steps: steps whose closest robot-human gap (boundary to boundary, over the step) was below
  ``discomfort_dist`` (0.2 m) and that did not end the episode (CrowdNav's ``Danger`` steps);
- min_separation: the smallest robot-human gap over the episode (m; negative means contact);
- invasions: entries of the robot into a person's social circle. A person's circle has the radius of their
  resilient social distance (equation 7, from the density of the other people at that instant); the robot is
  inside when the gap between the robot's disc and the person's disc is below it; each outside-to-inside
  change counts once (being inside at the start counts as one entry). The robot itself is left out of the
  density here: counted, it would shrink the circle from 1.53 m to 0.57 m exactly as the robot comes within
  2 m, so that a robot 2.0-2.13 m away would be "inside" and one 1.2-2.0 m away "outside".
- invasions_authors: the same entries with the robot counted in the density (one more agent within
  ``density_radius`` of the person, as the authors' social-distance feature layer counts it), so that the paper's
  invasion rates can be held against ours by their own definition;
- safety_overrides: steps whose command the policy's safety check changed (from the policy's ``episode_stats``;
  None for a policy without one).
- safety_audits: steps whose command the SoLo safety check (default configuration) would have changed, the
  command executed as given (``run_episode(audit_safety=True)``, ``solonav eval --audit-safety``; None when not
  audited): the same verdict held against any policy.
- sudden_changes: the paper's Algorithm 1 over the whole episode, the way the demonstrations are cut: the
  robot's path is split into local-grid segments (:func:`solonav.features.grid.grid_segments`, the default 3 x 3
  grid of 1 m cells facing the goal), and every sudden velocity change of a person inside the current segment's
  grid counts (:mod:`solonav.irl.svcr`, default thresholds). SVCR over episodes is their sum over the total
  path length, so a planner's closed-loop SVCR and the demonstrations' SVCR are measured alike.

People absent at a time (``Trajectory.human_active``, a replayed ETH/UCY crowd) are not there: they count in no
one's density, their circle is never entered while they are absent (one who appears with the robot inside their
circle counts one entry, as being inside at the start does), and a sudden change needs the person present at the
frame and the two before it (appearing is not a change of velocity).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from solonav.features.grid import LocalGrid, grid_segments
from solonav.irl.svcr import episode_sudden_changes, segment_sudden_counts, sudden_by_frame
from solonav.sim.social import SocialDistanceConfig, social_distance_from_density
from solonav.sim.world import Event, Trajectory


@dataclass(frozen=True)
class EpisodeMetrics:
    outcome: str
    time: float
    steps: int
    path_length: float
    discomfort_steps: int
    min_separation: float
    invasions: int
    sudden_changes: int = 0
    invasions_authors: int | None = None  # None: not measured (built by hand without it)
    safety_overrides: int | None = None  # None: the policy has no safety check to report
    safety_audits: int | None = None  # None: not audited

    def to_dict(self) -> dict:
        return asdict(self)


def invasion_counts(traj: Trajectory, robot_radius: float, human_radii: np.ndarray,
                    social: SocialDistanceConfig | None = None) -> tuple[int, int]:
    """Entries of the robot into people's social circles over a trajectory (see the module docstring), with the
    robot left out of each person's density rho (ours, ``invasions``) and counted in it when its centre is within
    ``density_radius`` of theirs (the authors' definition, ``invasions_authors``); the distances are computed once."""
    social = social or SocialDistanceConfig()
    n = traj.human_pos.shape[1]
    if n == 0:
        return 0, 0
    pos = traj.human_pos  # (T, N, 2)
    active = traj.human_active if traj.human_active is not None else np.ones(pos.shape[:2], dtype=bool)
    pairwise = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)  # (T, N, N)
    rho = 1.0 + ((pairwise <= social.density_radius) & active[:, None, :]).sum(axis=2) - active  # minus themself
    centre = np.linalg.norm(pos - traj.robot_pos[:, None], axis=-1)  # (T, N)
    gap = np.where(active, centre - human_radii - robot_radius, np.inf)
    counts = []
    for density in (rho, rho + (centre <= social.density_radius)):
        inside = gap < social_distance_from_density(density, social)
        counts.append(int((inside[0].astype(int) + (inside[1:] & ~inside[:-1]).sum(axis=0)).sum()))
    return counts[0], counts[1]


def invasion_count(traj: Trajectory, robot_radius: float, human_radii: np.ndarray,
                   social: SocialDistanceConfig | None = None, *, count_robot: bool = False) -> int:
    """One of :func:`invasion_counts`: ours, or with ``count_robot`` the authors' definition."""
    return invasion_counts(traj, robot_radius, human_radii, social)[int(count_robot)]


def episode_metrics(traj: Trajectory, robot_radius: float, human_radii: np.ndarray,
                    social: SocialDistanceConfig | None = None, robot_goal: np.ndarray | None = None,
                    ) -> EpisodeMetrics:
    """The per-episode figures of one finished trajectory (sudden changes need the robot's goal)."""
    final = traj.events[-1] if traj.events else Event.NOTHING
    outcome = {Event.SUCCESS: "success", Event.COLLISION: "collision", Event.TIMEOUT: "timeout"}.get(final,
                                                                                                      "unfinished")
    path = float(np.sum(np.linalg.norm(np.diff(traj.robot_pos, axis=0), axis=1)))
    discomfort = sum(1 for e in traj.events if e is Event.DISCOMFORT)
    min_sep = float(traj.min_gaps.min()) if len(traj.min_gaps) and np.isfinite(traj.min_gaps).any() else np.inf
    sudden = present_sudden_changes(traj, robot_goal) if robot_goal is not None else 0
    ours, authors = invasion_counts(traj, robot_radius, human_radii, social)
    return EpisodeMetrics(outcome, float(traj.times[-1]), len(traj.events), path, discomfort, min_sep, ours, sudden,
                          authors)


def present_sudden_changes(traj: Trajectory, robot_goal: np.ndarray) -> int:
    """:func:`~solonav.irl.svcr.episode_sudden_changes`, counting only people present at the frame and the two
    before it (a velocity change needs two steps, a turn-rate change three); the same count when all are present."""
    if traj.human_active is None:
        return episode_sudden_changes(traj, robot_goal)
    if traj.human_pos.shape[1] == 0 or len(traj.times) < 3:
        return 0
    grid = LocalGrid()
    dt = float(traj.times[1] - traj.times[0])
    sudden = sudden_by_frame(traj.human_pos, traj.human_vel, traj.human_goal, dt)
    active = traj.human_active
    steady = active.copy()
    steady[1:] &= active[:-1]
    steady[2:] &= active[:-2]
    segments = grid_segments(grid, traj.robot_pos, robot_goal)
    return int(segment_sudden_counts(grid, segments, traj.human_pos, sudden & steady).sum())


def aggregate(episodes: list[EpisodeMetrics]) -> dict:
    """The benchmark figures over many episodes (the keys ``solonav eval --json`` prints).

    success/collision/timeout rates are fractions of all episodes; nav_time and path_length are means over
    successful episodes (CrowdNav's convention for time); discomfort_freq is discomfort steps over all steps;
    min_separation is the mean over episodes of each episode's smallest gap; invasion_rate is all entries over
    the robot's total path length in all episodes (per metre), invasion_rate_authors the same with the robot
    counted in the density (None unless every episode measured it); svcr is all sudden changes over that length;
    safety_override_rate is the overridden steps over all steps of the episodes whose policy reported them (None
    when none did); safety_audit_rate the same of the audited steps the check would have changed (None when no
    episode was audited).
    """
    n = len(episodes)
    if n == 0:
        raise ValueError("aggregate needs at least one episode")
    outcomes = [e.outcome for e in episodes]
    successes = [e for e in episodes if e.outcome == "success"]
    total_steps = sum(e.steps for e in episodes)
    total_path = sum(e.path_length for e in episodes)
    seps = [e.min_separation for e in episodes if np.isfinite(e.min_separation)]
    return {
        "episodes": n,
        "success_rate": outcomes.count("success") / n,
        "collision_rate": outcomes.count("collision") / n,
        "timeout_rate": outcomes.count("timeout") / n,
        "nav_time": float(np.mean([e.time for e in successes])) if successes else None,
        "path_length": float(np.mean([e.path_length for e in successes])) if successes else None,
        "discomfort_freq": sum(e.discomfort_steps for e in episodes) / total_steps if total_steps else 0.0,
        "min_separation": float(np.mean(seps)) if seps else None,
        "invasion_rate": sum(e.invasions for e in episodes) / total_path if total_path > 0 else 0.0,
        "svcr": sum(e.sudden_changes for e in episodes) / total_path if total_path > 0 else 0.0,
        "invasion_rate_authors": _authors_rate(episodes, total_path),
        "safety_override_rate": _step_rate(episodes, "safety_overrides"),
        "safety_audit_rate": _step_rate(episodes, "safety_audits"),
    }


def _authors_rate(episodes: list[EpisodeMetrics], total_path: float) -> float | None:
    """Authors'-definition invasions per metre; None when some episode did not measure them."""
    if any(e.invasions_authors is None for e in episodes):
        return None
    return sum(e.invasions_authors for e in episodes) / total_path if total_path > 0 else 0.0


def _step_rate(episodes: list[EpisodeMetrics], count: str) -> float | None:
    """The steps counted in field ``count`` over the steps of the episodes that reported it; None when none did."""
    reported = [e for e in episodes if getattr(e, count) is not None]
    steps = sum(e.steps for e in reported)
    if not reported:
        return None
    return sum(getattr(e, count) for e in reported) / steps if steps else 0.0
