"""Robot sensors: a 2-D LiDAR by vectorised ray casting, and a people tracker (what a detector gives a robot).

Ranges follow ROS REP 117: a beam with no return within ``range_max`` reads +inf; a dropped beam reads NaN.
:func:`valid_returns` says which readings of any scan (simulated or a ROS ``LaserScan``) are measurements; every
consumer of scans (the obstacle feature layer, the safety check) goes through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solonav.sim.obstacles import ObstacleSet
from solonav.utils.validation import ConfigError, check_positive


@dataclass(frozen=True)
class LidarConfig:
    """A planar laser scanner; defaults: 360 beams over 360 degrees, 10 m (a Fetch-class SICK scanner)."""

    beams: int = 360
    fov: float = 2 * math.pi
    range_min: float = 0.05
    range_max: float = 10.0
    noise_std: float = 0.0
    dropout_prob: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.beams, int) or self.beams < 1:
            raise ConfigError(f"lidar.beams must be a positive integer, got {self.beams!r}")
        check_positive("lidar.fov", self.fov)
        if self.fov > 2 * math.pi + 1e-9:
            raise ConfigError(f"lidar.fov must be at most 2*pi, got {self.fov!r}")
        check_positive("lidar.range_min", self.range_min, allow_zero=True)
        check_positive("lidar.range_max", self.range_max)
        if self.range_min >= self.range_max:
            raise ConfigError(f"lidar.range_min ({self.range_min}) must be below lidar.range_max ({self.range_max})")
        check_positive("lidar.noise_std", self.noise_std, allow_zero=True)
        if not 0.0 <= self.dropout_prob < 1.0:
            raise ConfigError(f"lidar.dropout_prob must be in [0, 1), got {self.dropout_prob!r}")

    def beam_angles(self) -> np.ndarray:
        """Beam angles in the robot frame (0 = straight ahead, counter-clockwise positive)."""
        if self.fov >= 2 * math.pi - 1e-9:
            return -math.pi + np.arange(self.beams) * (2 * math.pi / self.beams)
        return np.linspace(-self.fov / 2, self.fov / 2, self.beams)


def valid_returns(ranges: np.ndarray, range_min: float = 0.0, range_max: float = math.inf) -> np.ndarray:
    """REP 117: a mask of the readings that are returns, finite and within [range_min, range_max]. +inf is no
    return (nothing within range); NaN, -inf and finite readings outside the range are invalid. Both are False."""
    ranges = np.asarray(ranges, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.isfinite(ranges) & (ranges >= range_min) & (ranges <= range_max)


@dataclass(frozen=True)
class LidarScan:
    """One scan: ranges (m) and beam angles in the robot frame (rad)."""

    ranges: np.ndarray
    angles: np.ndarray
    range_min: float
    range_max: float

    def points(self) -> np.ndarray:
        """Returns (hits only, :func:`valid_returns`) as (K, 2) points in the robot frame."""
        ok = valid_returns(self.ranges, self.range_min, self.range_max)
        r = self.ranges[ok]
        return np.stack([r * np.cos(self.angles[ok]), r * np.sin(self.angles[ok])], axis=1)


def ray_cast(origin: np.ndarray, directions: np.ndarray, disc_centers: np.ndarray, disc_radii: np.ndarray,
             seg_a: np.ndarray, seg_b: np.ndarray) -> np.ndarray:
    """Distance along each unit direction (B, 2) from ``origin`` to the first disc or segment hit; inf if none.

    All beams are intersected with all discs and segments at once (B x D and B x S arrays).
    """
    origin = np.asarray(origin, dtype=float)
    best = np.full(len(directions), np.inf)
    if len(disc_radii):
        oc = disc_centers - origin  # (D, 2)
        proj = directions @ oc.T  # (B, D)
        perp2 = np.sum(oc * oc, axis=1)[None] - proj**2
        half = np.sqrt(np.maximum(disc_radii[None] ** 2 - perp2, 0.0))
        hit = perp2 <= disc_radii[None] ** 2
        near, far = proj - half, proj + half
        t = np.where(near >= 0, near, np.where(far >= 0, 0.0, np.inf))  # origin inside a disc reads 0
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    if len(seg_a):
        e = seg_b - seg_a  # (S, 2)
        w = seg_a - origin  # (S, 2)
        dx, dy = directions[:, 0:1], directions[:, 1:2]
        denom = dx * e[None, :, 1] - dy * e[None, :, 0]  # cross(d, e)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / denom
            u = (w[None, :, 0] * dy - w[None, :, 1] * dx) / denom
        valid = (np.abs(denom) > 1e-12) & (t >= 0) & (u >= 0) & (u <= 1)
        best = np.minimum(best, np.where(valid, t, np.inf).min(axis=1))
    return best


class Lidar:
    """Casts the configured beams from the robot's pose against people (discs) and static obstacles."""

    def __init__(self, config: LidarConfig | None = None) -> None:
        self.config = config or LidarConfig()
        self.angles = self.config.beam_angles()

    def scan(self, position: np.ndarray, heading: float, people: np.ndarray, people_radii: np.ndarray,
             obstacles: ObstacleSet, rng: np.random.Generator | None = None) -> LidarScan:
        cfg = self.config
        world_angles = self.angles + heading
        directions = np.stack([np.cos(world_angles), np.sin(world_angles)], axis=1)
        centers = np.concatenate([np.asarray(people, float).reshape(-1, 2), obstacles.circle_centers])
        radii = np.concatenate([np.asarray(people_radii, float).reshape(-1), obstacles.circle_radii])
        ranges = ray_cast(position, directions, centers, radii, obstacles.edges_a, obstacles.edges_b)
        if rng is not None and cfg.noise_std > 0:
            ranges = ranges + rng.normal(0.0, cfg.noise_std, len(ranges))
        ranges = np.where(ranges > cfg.range_max, np.inf, np.maximum(ranges, cfg.range_min))
        if rng is not None and cfg.dropout_prob > 0:
            ranges = np.where(rng.random(len(ranges)) < cfg.dropout_prob, np.nan, ranges)
        return LidarScan(ranges, self.angles.copy(), cfg.range_min, cfg.range_max)


@dataclass(frozen=True)
class TrackerConfig:
    """A people detector/tracker: range and field of view, Gaussian noise, and missed detections."""

    range: float = 8.0
    fov: float = 2 * math.pi
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    dropout_prob: float = 0.0

    def __post_init__(self) -> None:
        check_positive("tracker.range", self.range)
        check_positive("tracker.fov", self.fov)
        check_positive("tracker.position_noise", self.position_noise, allow_zero=True)
        check_positive("tracker.velocity_noise", self.velocity_noise, allow_zero=True)
        if not 0.0 <= self.dropout_prob < 1.0:
            raise ConfigError(f"tracker.dropout_prob must be in [0, 1), got {self.dropout_prob!r}")


@dataclass(frozen=True)
class PeopleTracks:
    """Tracked people at one instant, in the world frame: stable ids, positions (N, 2), velocities (N, 2)."""

    ids: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)


class PeopleTracker:
    """Reports the people within range and field of view, with optional noise and dropouts."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()

    def track(self, position: np.ndarray, heading: float, people: np.ndarray, velocities: np.ndarray,
              ids: np.ndarray, rng: np.random.Generator | None = None) -> PeopleTracks:
        cfg = self.config
        people = np.asarray(people, float).reshape(-1, 2)
        rel = people - position
        dist = np.linalg.norm(rel, axis=1)
        bearing = (np.arctan2(rel[:, 1], rel[:, 0]) - heading + math.pi) % (2 * math.pi) - math.pi
        seen = (dist <= cfg.range) & (np.abs(bearing) <= cfg.fov / 2 + 1e-12)
        if rng is not None and cfg.dropout_prob > 0:
            seen &= rng.random(len(people)) >= cfg.dropout_prob
        pos = people[seen].copy()
        vel = np.asarray(velocities, float).reshape(-1, 2)[seen].copy()
        if rng is not None and cfg.position_noise > 0:
            pos += rng.normal(0.0, cfg.position_noise, pos.shape)
        if rng is not None and cfg.velocity_noise > 0:
            vel += rng.normal(0.0, cfg.velocity_noise, vel.shape)
        return PeopleTracks(np.asarray(ids)[seen].copy(), pos, vel)
