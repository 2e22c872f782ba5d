"""Real recorded crowds: the five ETH/UCY scenes (eth, hotel, univ, zara1, zara2) replayed as the simulator's crowd.

Data: the whole recordings of ``../shared/data/ethucy/raw/all_data`` (tab-separated ``frame ped_id x y``, metres,
frame numbers stepping by 10, one annotated frame every 0.4 s): eth is ``biwi_eth``, hotel ``biwi_hotel``, univ
``students001`` and ``students003`` (a case picks one of the two), zara1 ``crowds_zara01``, zara2 ``crowds_zara02``.
``biwi_eth`` was interpolated from a coarser annotation, so at 0.4 s per frame step its people walk ~1.67x too fast;
it is replayed as published (everyone's protocol) unless the option ``frame_dt`` says otherwise (0.667 s per frame
step gives realistic speeds).

Tracks (:class:`ReplayTracks`): a person exists from their first to their last annotated frame (no recorded track
has a hole; one would be filled linearly at load time). Between two annotated frames the position is interpolated
linearly at the simulator's time, and the velocity is the track's: the displacement between the two frames over
``frame_dt`` (at a track's last frame, the last segment's).

Crowd models (``solonav.sim.humans.HUMAN_POLICIES``):
- ``replay`` (:class:`ReplayHumans`): everyone is exactly where the recording puts them, whatever the robot does
  (non-reactive, as trajectory-replay benchmarks are; the robot's visibility does not matter). A collision ends the
  robot's episode as usual; the person walks on.
- ``replay_social_force`` (:class:`ReplaySocialForceHumans`): people follow their recorded route with the social
  force model (:class:`~solonav.sim.social_force.SocialForceHumans`): each one's goal is the point of their own track
  ``lookahead`` seconds ahead (a moving waypoint), and with the goal slow-down radius at ``vmax * lookahead`` their
  desired velocity is the route's mean velocity over the coming ``lookahead``; they push one another and, when the
  robot is visible, avoid it, then return to the route. They appear and leave at their track's times.

Absent people: each episode keeps everyone whose track overlaps its window (a fixed N); ``World.human_active``
says who is present now. An absent person is parked far away (``PARK_ORIGIN``, ``PARK_SPACING`` apart, beyond any
interaction range), at rest, and the world leaves them out of the observation, the sensors and the collision check;
``solonav.eval.metrics`` leaves them out of invasions and SVCR.

Cases (:func:`recorded_scene`, registered as the scenarios ``eth`` ... ``zara2``): each seed draws (1) a window of
``time_limit`` seconds among the busy ones (windows whose mean number of people present is at least the median over
all windows of the recording with anyone in them, someone present at its start); (2) a robot crossing the region
walked in that window: a centre at a recorded position of someone present in the window, a random direction, a
length in ``[min_distance, max_distance]``; the start, the goal and the straight segment between them lie on ground
people walked in the whole recording (0.5 m cells with an annotated position, widened by one cell); nobody present
within ``robot_radius + human_radius + start_clearance`` of the start during the first ``clear_time`` seconds; the
goal that close to someone in at most ``goal_busy_max`` of the window's frames. No static obstacles: the recordings
carry no map, and the robot's start, goal and straight route lie on walked ground.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from solonav.sim.forces import SocialForceParams
from solonav.sim.scenarios import ScenarioError, Scene, apply_options
from solonav.sim.social_force import SocialForceHumans
from solonav.utils.validation import ConfigError, check_positive, with_options

if TYPE_CHECKING:
    from solonav.sim.humans import CrowdState

FRAME_DT = 0.4
"""Seconds between annotated frames (the standard ETH/UCY protocol)."""
RECORDINGS: dict[str, tuple[str, ...]] = {
    "eth": ("biwi_eth.txt",), "hotel": ("biwi_hotel.txt",), "univ": ("students001.txt", "students003.txt"),
    "zara1": ("crowds_zara01.txt",), "zara2": ("crowds_zara02.txt",)}
SPLIT_SIZES = {"val": 100, "test": 100}
"""Cases per split of every recorded scene (no train split: no policy trains on these recordings)."""
CASES_VERSION = 1
"""Bumped whenever the case generator changes, so that cached benchmark results of older cases are refused."""
PARK_ORIGIN = np.array([1.0e4, 1.0e4])
PARK_SPACING = 50.0
CELL = 0.5  # m: the walked-ground grid


def default_data_root() -> Path:
    """``../shared/data/ethucy`` relative to the repository root (the folder holding the ``solonav`` package)."""
    return Path(__file__).resolve().parents[2].parent / "shared" / "data" / "ethucy"


# --- recordings --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Recording:
    """One whole recording on its annotated frames: positions (F, P, 2) where ``present`` (F, P), and the ground
    people walked (a boolean grid of ``CELL`` cells from ``origin``)."""

    name: str
    positions: np.ndarray
    present: np.ndarray
    walked: np.ndarray
    origin: np.ndarray
    busy_starts: dict[int, np.ndarray] = field(default_factory=dict, repr=False)  # filled by :meth:`busy`

    def on_walked_ground(self, points: np.ndarray) -> np.ndarray:
        """Whether each point (..., 2) lies in a walked cell."""
        cells = np.floor((np.asarray(points, float) - self.origin) / CELL).astype(int)
        inside = np.all((cells >= 0) & (cells < self.walked.shape), axis=-1)
        cells = np.where(inside[..., None], cells, 0)
        return inside & self.walked[cells[..., 0], cells[..., 1]]

    def busy(self, frames: int) -> np.ndarray:
        """The first frames of the windows of ``frames`` frames whose mean number of people present is at least the
        median over the windows with anyone in them, and with someone present at their first frame."""
        if frames not in self.busy_starts:
            count = self.present.sum(axis=1).astype(float)
            if len(count) < frames:
                raise ConfigError(f"recording {self.name} has {len(count)} frames, fewer than a window of {frames}")
            mean = np.convolve(count, np.ones(frames) / frames, mode="valid")
            used = mean > 0
            self.busy_starts[frames] = np.flatnonzero(used & (mean >= np.median(mean[used])) & (count[:len(mean)] > 0))
        return self.busy_starts[frames]


@functools.lru_cache(maxsize=16)
def load_recording(path: str) -> Recording:
    """A recording file (``frame ped_id x y`` rows) on a dense frame axis; cached per process."""
    file = Path(path)
    if not file.is_file():
        raise ConfigError(f"ETH/UCY recording {path!r} does not exist (the data lives in ../shared/data/ethucy; "
                          "see its README, or pass the scenario option data=DIR)")
    data = np.loadtxt(file, ndmin=2)
    if data.ndim != 2 or data.shape[1] != 4 or not len(data):
        raise ConfigError(f"{path}: expected rows of 'frame ped_id x y', got an array of shape {data.shape}")
    frames = data[:, 0].astype(np.int64)
    unique = np.unique(frames)
    steps, counts = np.unique(np.diff(unique), return_counts=True)
    step = int(steps[counts.argmax()]) if len(steps) else 1
    if np.any((frames - unique[0]) % step):
        raise ConfigError(f"{path}: frame numbers are not all multiples of the frame step {step} from {unique[0]}")
    fi = (frames - unique[0]) // step
    ids, pi = np.unique(data[:, 1], return_inverse=True)
    positions = np.zeros((int(fi.max()) + 1, len(ids), 2))
    present = np.zeros(positions.shape[:2], dtype=bool)
    positions[fi, pi] = data[:, 2:4]
    present[fi, pi] = True
    _fill_holes(positions, present)
    points = positions[present]
    origin = points.min(axis=0) - 2 * CELL
    shape = tuple(np.ceil((points.max(axis=0) - origin) / CELL).astype(int) + 2)
    cells = np.floor((points - origin) / CELL).astype(int)
    walked = np.zeros(shape, dtype=bool)
    walked[cells[:, 0], cells[:, 1]] = True
    from scipy import ndimage

    walked = ndimage.binary_dilation(walked, structure=np.ones((3, 3), bool))
    return Recording(file.stem, positions, present, walked, origin)


def _fill_holes(positions: np.ndarray, present: np.ndarray) -> None:
    """Fill, in place and linearly, the frames missing inside a track (none in the shipped recordings)."""
    frames = np.arange(len(present))[:, None]
    first = present.argmax(axis=0)
    last = len(present) - 1 - present[::-1].argmax(axis=0)
    holes = (frames >= first) & (frames <= last) & ~present
    for p in np.flatnonzero(holes.any(axis=0)):  # load time only, and only people with holes
        known = np.flatnonzero(present[:, p])
        for axis in (0, 1):
            positions[holes[:, p], p, axis] = np.interp(np.flatnonzero(holes[:, p]), known, positions[known, p, axis])
        present[holes[:, p], p] = True


# --- tracks of one case --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ReplayTracks:
    """The recorded people of one case: positions (K, N, 2) on annotated frames ``frame_dt`` apart from the case's
    start, ``present`` (K, N), and where each one is parked while absent (N, 2)."""

    frame_dt: float
    positions: np.ndarray
    present: np.ndarray
    parks: np.ndarray

    def __post_init__(self) -> None:
        check_positive("replay.frame_dt", self.frame_dt)
        if self.positions.ndim != 3 or self.positions.shape[:2] != self.present.shape:
            raise ConfigError(f"replay tracks: positions {self.positions.shape} do not match present "
                              f"{self.present.shape}")

    @property
    def n(self) -> int:
        return self.present.shape[1]

    @functools.cached_property
    def last_time(self) -> np.ndarray:
        """Each person's last annotated time (s; -1 for someone never present)."""
        k = len(self.present) - 1 - self.present[::-1].argmax(axis=0)
        return np.where(self.present.any(axis=0), k * self.frame_dt, -1.0)

    @functools.cached_property
    def max_speed(self) -> float:
        """The fastest segment of any track (m/s)."""
        both = self.present[1:] & self.present[:-1]
        speed = np.linalg.norm(np.diff(self.positions, axis=0), axis=-1) / self.frame_dt
        return float(speed[both].max()) if both.any() else 0.0

    def at(self, times: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions (N, 2), velocities (N, 2), present (N,)) at ``times`` (one time, or one per person): linear
        between annotated frames, the track's velocity; absent people parked at rest."""
        t = np.broadcast_to(np.asarray(times, float), (self.n,))
        u = t / self.frame_dt
        k = np.floor(u + 1e-9).astype(int)  # a time on a frame (up to float noise) is that frame
        w = np.maximum(u - k, 0.0)
        last = len(self.present) - 1
        valid = (k >= 0) & (k <= last)
        kc, kn, kp = np.clip(k, 0, last), np.clip(k + 1, 0, last), np.clip(k - 1, 0, last)
        who = np.arange(self.n)
        here = valid & self.present[kc, who]
        ahead = here & (k + 1 <= last) & self.present[kn, who]
        behind = here & (k >= 1) & self.present[kp, who]
        on = here & (ahead | (w <= 1e-9))
        p0, p1, pm = self.positions[kc, who], self.positions[kn, who], self.positions[kp, who]
        pos = p0 + w[:, None] * (p1 - p0)
        vel = np.where(ahead[:, None], p1 - p0, np.where(behind[:, None], p0 - pm, 0.0)) / self.frame_dt
        return np.where(on[:, None], pos, self.parks), np.where(on[:, None], vel, 0.0), on


def park_positions(n: int) -> np.ndarray:
    """Where absent people wait: far from the scene and ``PARK_SPACING`` apart (beyond any interaction range)."""
    return PARK_ORIGIN + np.stack([np.arange(n) * PARK_SPACING, np.zeros(n)], axis=1)


# --- the crowd models -------------------------------------------------------------------------------------------------
def scene_tracks(world: CrowdState) -> ReplayTracks:
    """The recorded tracks of the world's scene, or a ConfigError naming the scene that has none."""
    scene = world.scene
    tracks = scene.extras.get("replay") if scene is not None else None
    if not isinstance(tracks, ReplayTracks):
        name = scene.name if scene is not None else None
        raise ConfigError(f"the replay crowd models need a recorded scene ({', '.join(RECORDINGS)}); scene "
                          f"{name!r} has no recorded tracks")
    if tracks.n != len(world.human_pos):
        raise ConfigError(f"scene {scene.name}: {tracks.n} recorded tracks for {len(world.human_pos)} people")
    return tracks


class ReplayHumans:
    """The ``replay`` crowd: everyone where the recording puts them, never reacting to the robot."""

    def __init__(self, params: Any = None, **options: Any) -> None:
        if params is not None or options:
            raise ConfigError(f"the replay crowd takes no options, got {params or options!r}")

    def reset(self, world: CrowdState) -> None:
        self.tracks = scene_tracks(world)
        self.after_step(world)

    def velocities(self, world: CrowdState) -> np.ndarray:
        """The mean velocity over the coming step of everyone present now and then (the world moves them by it;
        :meth:`after_step` then puts everyone exactly on the recording)."""
        pos, _, on = self.tracks.at(world.time)
        nxt, _, on_next = self.tracks.at(world.time + world.time_step)
        both = (on & on_next)[:, None]
        return np.where(both, (nxt - pos) / world.time_step, 0.0)

    peek_velocities = velocities  # the recording does not depend on the robot: peeking is just asking

    def after_step(self, world: CrowdState) -> None:
        """Everyone at the recording's positions and velocities at the world's time; present as their tracks say."""
        world.human_pos, world.human_vel, world.human_active = self.tracks.at(world.time)


class ReplaySocialForceHumans:
    """The ``replay_social_force`` crowd: people follow their recorded route by the social force, a moving goal
    ``lookahead`` seconds ahead on their own track; they avoid one another and a visible robot.

    ``lookahead`` 2 s: with 1 s the pull back to a route point sliding away drove a person head-on into a robot
    standing 0.1-0.2 m off their line (gap -0.05 m); with 2 s they passed it 0.004-0.06 m clear, at most 0.5 m off
    their route (PedSim's forces, tests/sim/test_replay.py's walk). ``speed_margin``: everyone's top speed is this
    times the fastest recorded segment of the case (at least ``min_speed``), so that people can catch up with their
    route after a detour. Other options are
    :class:`~solonav.sim.forces.SocialForceParams` fields (``goal_slowdown_radius`` is set to ``vmax * lookahead``).
    """

    def __init__(self, params: SocialForceParams | None = None, *, lookahead: float = 2.0, speed_margin: float = 1.25,
                 min_speed: float = 0.5, **options: Any) -> None:
        self.lookahead = check_positive("replay_social_force.lookahead", lookahead)
        self.speed_margin = check_positive("replay_social_force.speed_margin", speed_margin)
        self.min_speed = check_positive("replay_social_force.min_speed", min_speed)
        self.params = with_options(params or SocialForceParams(), "social_force", options)

    def reset(self, world: CrowdState) -> None:
        self.tracks = scene_tracks(world)
        world.human_pos, world.human_vel, world.human_active = self.tracks.at(0.0)
        vmax = max(self.speed_margin * self.tracks.max_speed, self.min_speed)
        world.human_v_pref = np.full(self.tracks.n, vmax)
        self._set_goals(world)
        params = dataclasses.replace(self.params, goal_slowdown_radius=vmax * self.lookahead)
        self.crowd = SocialForceHumans(params)
        self.crowd.reset(world)

    def velocities(self, world: CrowdState) -> np.ndarray:
        return self.crowd.velocities(world)

    def peek_velocities(self, world: CrowdState) -> np.ndarray:
        return copy.deepcopy(self.crowd).velocities(world)

    def after_step(self, world: CrowdState) -> None:
        """Bring in those whose track starts, park those whose track ended, and move everyone's goal along."""
        pos, vel, on = self.tracks.at(world.time)
        was = world.human_active
        appear, leave = on & ~was, was & ~on
        changed = appear | leave
        if changed.any():
            world.human_pos[changed] = pos[changed]
            world.human_vel[changed] = vel[changed]
            crowd = self.crowd
            crowd._vel[changed] = world.human_vel[changed] @ np.array([1.0, 1.0j])  # the carried velocity too
            if crowd._returned is not None:
                crowd._returned[changed] = world.human_vel[changed]
        world.human_active = on
        self._set_goals(world)
        self.crowd.after_step(world)

    def _set_goals(self, world: CrowdState) -> None:
        """Each present person's goal: their own track ``lookahead`` ahead (near its end, its last point carried on
        at its last velocity: they walk on out of the scene rather than stop); the absent ones' their parking place."""
        ahead = world.time + self.lookahead
        end = self.tracks.last_time
        goal, velocity, _ = self.tracks.at(np.minimum(ahead, end))
        goal = goal + velocity * np.maximum(ahead - end, 0.0)[:, None]
        world.human_goal = np.where(world.human_active[:, None], goal, self.tracks.parks)


# --- the scenes -------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ReplayLayout:
    """Options of the recorded scenes (see the module docstring for how a case is drawn)."""

    time_limit: float = 35.0  # s: the episode's limit and the recorded window (12 m at 1 m/s: 2.5 x 12 + 5)
    min_distance: float = 8.0
    max_distance: float = 12.0
    frame_dt: float = FRAME_DT
    human_radius: float = 0.3
    robot_radius: float = 0.3
    start_clearance: float = 0.2
    clear_time: float = 1.0
    goal_busy_max: float = 0.25
    data: str | None = None  # the ethucy folder (default ../shared/data/ethucy)
    max_tries: int = 2000

    def __post_init__(self) -> None:
        for name in ("time_limit", "min_distance", "max_distance", "frame_dt", "human_radius", "robot_radius"):
            check_positive(f"replay.{name}", getattr(self, name))
        for name in ("start_clearance", "clear_time", "goal_busy_max"):
            check_positive(f"replay.{name}", getattr(self, name), allow_zero=True)
        if self.time_limit <= 1.0:
            raise ConfigError(f"replay.time_limit must exceed 1 s, got {self.time_limit!r}")
        if self.max_distance < self.min_distance:
            raise ConfigError(f"replay.max_distance ({self.max_distance!r}) is below replay.min_distance "
                              f"({self.min_distance!r})")
        if isinstance(self.max_tries, bool) or not isinstance(self.max_tries, int) or self.max_tries < 1:
            raise ConfigError(f"replay.max_tries must be a positive integer, got {self.max_tries!r}")


def recorded_scene(name: str, seed: int, layout: ReplayLayout | None = None, **overrides: Any) -> Scene:
    """Case ``seed`` of the recorded scene ``name`` (one of :data:`RECORDINGS`), its crowd the ``replay`` model."""
    if name not in RECORDINGS:
        raise ConfigError(f"recorded scene must be one of {sorted(RECORDINGS)}, got {name!r}")
    layout = apply_options(ReplayLayout, name, layout, overrides)
    root = Path(layout.data) if layout.data is not None else default_data_root()
    rng = np.random.default_rng(seed)
    files = RECORDINGS[name]
    recordings = [load_recording(str(root / "raw" / "all_data" / f)) for f in files]
    frames = math.ceil(layout.time_limit / layout.frame_dt) + 2
    for _ in range(layout.max_tries):
        recording = recordings[int(rng.integers(len(recordings)))]
        start = int(rng.choice(recording.busy(frames)))
        window = slice(start, start + frames)
        crossing = _crossing(recording, recording.positions[window], recording.present[window], layout, rng)
        if crossing is not None:
            return _scene(name, seed, recording, start, window, crossing, layout)
    raise ScenarioError(f"could not draw a case of {name} (seed {seed}) after {layout.max_tries} tries; relax "
                        "min_distance, start_clearance or goal_busy_max")


def _crossing(recording: Recording, pos: np.ndarray, present: np.ndarray, layout: ReplayLayout,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """One draw of a robot start and goal across the window's walked region, or None if it fails a check."""
    k, i = np.nonzero(present)
    j = int(rng.integers(len(k)))
    centre = pos[k[j], i[j]]
    angle = rng.uniform(0.0, 2 * math.pi)
    length = rng.uniform(layout.min_distance, layout.max_distance)
    half = 0.5 * length * np.array([math.cos(angle), math.sin(angle)])
    start, goal = centre - half, centre + half
    along = start + np.linspace(0.0, 1.0, math.ceil(length / (CELL / 2)) + 1)[:, None] * (goal - start)
    if not recording.on_walked_ground(along).all():
        return None
    reach = layout.robot_radius + layout.human_radius + layout.start_clearance
    early = math.floor(layout.clear_time / layout.frame_dt + 1e-9) + 1
    near_start = (np.linalg.norm(pos[:early] - start, axis=-1) < reach) & present[:early]
    if near_start.any():
        return None
    goal_taken = ((np.linalg.norm(pos - goal, axis=-1) < reach) & present).any(axis=1)
    if goal_taken.mean() > layout.goal_busy_max:
        return None
    return start, goal


def _scene(name: str, seed: int, recording: Recording, start: int, window: slice,
           crossing: tuple[np.ndarray, np.ndarray], layout: ReplayLayout) -> Scene:
    """The case's Scene: the people whose tracks overlap the window, their tracks in ``extras["replay"]``."""
    robot_start, robot_goal = crossing
    people = np.flatnonzero(recording.present[window].any(axis=0))
    pos, present = recording.positions[window][:, people], recording.present[window][:, people]
    tracks = ReplayTracks(layout.frame_dt, pos.copy(), present.copy(), park_positions(len(people)))
    starts, _, _ = tracks.at(0.0)
    last = len(present) - 1 - present[::-1].argmax(axis=0)
    goals = pos[last, np.arange(len(people))]
    both = present[1:] & present[:-1]
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=-1) / layout.frame_dt
    mean_speed = np.where(both.any(axis=0), (speed * both).sum(axis=0) / np.maximum(both.sum(axis=0), 1), 0.0)
    walked = recording.positions[recording.present]
    lo, hi = walked.min(axis=0) - 1.0, walked.max(axis=0) + 1.0
    heading = math.atan2(*(robot_goal - robot_start)[::-1])
    extras = {"human_policy": "replay", "time_limit": layout.time_limit, "replay": tracks,
              "recording": recording.name, "first_frame": start, "window_start": start * layout.frame_dt}
    return Scene(name, seed, robot_start, robot_goal, heading, starts, goals, layout.human_radius,
                 np.maximum(mean_speed, 0.1), bounds=(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])),
                 extras=extras)


def eth(seed: int, **options: Any) -> Scene:
    """ETH (``biwi_eth``; its speeds ~1.67x too high as published, see ``frame_dt``)."""
    return recorded_scene("eth", seed, **options)


def hotel(seed: int, **options: Any) -> Scene:
    """HOTEL (``biwi_hotel``)."""
    return recorded_scene("hotel", seed, **options)


def univ(seed: int, **options: Any) -> Scene:
    """UNIV (``students001`` or ``students003``, the case's draw)."""
    return recorded_scene("univ", seed, **options)


def zara1(seed: int, **options: Any) -> Scene:
    """ZARA1 (``crowds_zara01``)."""
    return recorded_scene("zara1", seed, **options)


def zara2(seed: int, **options: Any) -> Scene:
    """ZARA2 (``crowds_zara02``)."""
    return recorded_scene("zara2", seed, **options)


__all__ = ["CASES_VERSION", "FRAME_DT", "RECORDINGS", "SPLIT_SIZES", "Recording", "ReplayHumans", "ReplayLayout",
           "ReplaySocialForceHumans", "ReplayTracks", "eth", "hotel", "load_recording", "park_positions",
           "recorded_scene", "scene_tracks", "univ", "zara1", "zara2"]
