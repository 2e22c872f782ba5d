"""Recorded demonstrations: one compressed file per episode plus a manifest (format version 1).

Episode file ``<episode_id>.npz`` (numpy's zip of arrays, loaded with ``allow_pickle=False``, so loading never
executes code), holding:

- ``meta``: a JSON string: ``format`` ("solonav-demo"), ``version`` (1), ``episode_id``, ``demonstrator`` (name and
  parameters), ``scenario``, ``split``/``index``/``seed`` of the case, ``world`` (the WorldConfig as a dict),
  ``outcome``, ``solonav_version``;
- ``times`` (T+1,), ``robot_pos``/``robot_vel`` (T+1, 2), ``robot_heading`` (T+1,), ``robot_goal`` (2,),
  ``robot_radius`` (), ``human_pos``/``human_vel``/``human_goal`` (T+1, N, 2), ``human_radius`` (N,),
  ``commands`` (T, 2), ``events`` (T,) event names, ``scan_ranges`` (T+1, B) and ``scan_angles`` (B,) of the
  robot's LiDAR, ``scan_range_max`` ().

``manifest.json`` lists the episodes with their file name, SHA-256 digest and train/val/test split. Every file
is written atomically. A file that is truncated, foreign or does not match its digest is refused with a message
naming it, and the rest of the dataset still loads (the refusals are reported in ``DemoDataset.problems``).

Several processes may add to one dataset at once (parallel ``solonav demos collect`` runs): each addition holds
the folder's lock file ``.manifest.lock`` while it writes the episode file, re-reads the manifest, merges its
entry in and replaces the manifest, so no writer's episodes are lost. A writer killed at any point leaves the
dataset as it was plus the episodes it had finished (at most one unlisted, complete episode file); the temporary
files of a killed write are removed by the next addition.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import zipfile
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solonav.utils.io import atomic_write_bytes, atomic_write_text, file_lock, remove_temporaries
from solonav.utils.validation import ConfigError, config_from_dict

FORMAT = "solonav-demo"
VERSION = 1
MANIFEST = "manifest.json"
LOCK = ".manifest.lock"  # held by every writer of the folder (DemoDataset.add)
ARRAYS = ("times", "robot_pos", "robot_vel", "robot_heading", "robot_goal", "robot_radius", "human_pos", "human_vel",
          "human_goal", "human_radius", "commands", "events", "scan_ranges", "scan_angles", "scan_range_max")


class DatasetError(ConfigError):
    """A demonstration file or manifest is unreadable, foreign, truncated or inconsistent."""


@dataclass
class EpisodeRecord:
    """One demonstration episode, in full."""

    meta: dict
    times: np.ndarray
    robot_pos: np.ndarray
    robot_vel: np.ndarray
    robot_heading: np.ndarray
    robot_goal: np.ndarray
    robot_radius: float
    human_pos: np.ndarray
    human_vel: np.ndarray
    human_goal: np.ndarray
    human_radius: np.ndarray
    commands: np.ndarray
    events: np.ndarray
    scan_ranges: np.ndarray
    scan_angles: np.ndarray
    scan_range_max: float

    @property
    def episode_id(self) -> str:
        return str(self.meta["episode_id"])

    @property
    def n_steps(self) -> int:
        return len(self.commands)

    def to_bytes(self) -> bytes:
        arrays = {name: np.asarray(getattr(self, name)) for name in ARRAYS}
        arrays["events"] = np.asarray(self.events).astype("U16")
        meta = dict(self.meta, format=FORMAT, version=VERSION)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
        return buffer.getvalue()

    @staticmethod
    def from_bytes(data: bytes, name: str = "<bytes>") -> EpisodeRecord:
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                contents = {key: npz[key] for key in npz.files}
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
            raise DatasetError(f"{name}: not a readable solonav demonstration file ({exc})") from None
        if "meta" not in contents:
            raise DatasetError(f"{name}: not a solonav demonstration file (no meta record)")
        try:
            meta = json.loads(str(contents.pop("meta")))
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{name}: corrupt meta record ({exc})") from None
        if meta.get("format") != FORMAT:
            raise DatasetError(f"{name}: foreign file (format {meta.get('format')!r}, expected {FORMAT!r})")
        if meta.get("version") != VERSION:
            raise DatasetError(f"{name}: demonstration format version {meta.get('version')!r} is not supported "
                               f"(this solonav reads version {VERSION})")
        missing = [a for a in ARRAYS if a not in contents]
        if missing:
            raise DatasetError(f"{name}: missing arrays {missing}")
        record = EpisodeRecord(meta=meta, **{a: contents[a] for a in ARRAYS})
        record.robot_radius = float(record.robot_radius)
        record.scan_range_max = float(record.scan_range_max)
        record.validate(name)
        return record

    def validate(self, name: str = "episode") -> None:
        """Check the arrays' shapes agree (T steps, N humans, B beams) and hold finite states."""
        t1 = len(self.times)
        n = len(self.human_radius)
        checks = {"robot_pos": (t1, 2), "robot_vel": (t1, 2), "robot_heading": (t1,), "human_pos": (t1, n, 2),
                  "human_vel": (t1, n, 2), "human_goal": (t1, n, 2), "commands": (t1 - 1, 2), "events": (t1 - 1,),
                  "robot_goal": (2,)}
        for key, shape in checks.items():
            if tuple(np.shape(getattr(self, key))) != shape:
                raise DatasetError(f"{name}: {key} has shape {np.shape(getattr(self, key))}, expected {shape}")
        if np.shape(self.scan_ranges) != (t1, len(self.scan_angles)):
            raise DatasetError(f"{name}: scan_ranges has shape {np.shape(self.scan_ranges)}, expected "
                               f"{(t1, len(self.scan_angles))}")
        for key in ("times", "robot_pos", "robot_vel", "human_pos", "human_vel"):
            if not np.all(np.isfinite(getattr(self, key))):
                raise DatasetError(f"{name}: {key} contains NaN or infinite values")


def save_episode(record: EpisodeRecord, path: str | Path) -> str:
    """Write one episode file atomically; returns its SHA-256 digest."""
    record.validate(str(path))
    data = record.to_bytes()
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


def load_episode(path: str | Path, digest: str | None = None) -> EpisodeRecord:
    """Read one episode file, refusing it (DatasetError naming it) if unreadable, foreign or not matching ``digest``."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read ({exc.strerror})") from None
    if digest is not None and hashlib.sha256(data).hexdigest() != digest:
        raise DatasetError(f"{path}: contents do not match the manifest's digest (truncated or modified)")
    return EpisodeRecord.from_bytes(data, str(path))


@dataclass
class DemoDataset:
    """A folder of episode files and its manifest; episodes are split train / val / test by episode."""

    root: Path
    entries: list[dict] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @staticmethod
    def open(root: str | Path, *, create: bool = False) -> DemoDataset:
        root = Path(root)
        manifest = root / MANIFEST
        if not manifest.exists():
            if create:
                root.mkdir(parents=True, exist_ok=True)
                return DemoDataset(root)
            raise DatasetError(f"{root}: no {MANIFEST} (not a solonav demonstration dataset)")
        return DemoDataset(root, _read_manifest(manifest))

    def _write_manifest(self) -> None:
        payload = {"format": FORMAT, "version": VERSION, "episodes": self.entries}
        atomic_write_text(self.root / MANIFEST, json.dumps(payload, indent=1, sort_keys=True))

    def add(self, record: EpisodeRecord, split: str) -> None:
        """Save ``record`` and list it under ``split`` (replacing an episode of the same id).

        Safe with other processes adding to the same folder: under the folder's lock the manifest on disk is
        re-read and this entry merged into it, so ``entries`` afterwards also holds the other writers' episodes.
        """
        if split not in ("train", "val", "test"):
            raise ConfigError(f"split must be train, val or test, got {split!r}")
        name = f"{record.episode_id}.npz"
        self.root.mkdir(parents=True, exist_ok=True)
        with file_lock(self.root / LOCK):
            for pattern in ("*.npz", MANIFEST):  # left by writers killed mid-write; none writes while we hold the lock
                remove_temporaries(self.root, pattern)
            digest = save_episode(record, self.root / name)  # under the lock: the file matches the listed digest
            manifest = self.root / MANIFEST
            entries = _read_manifest(manifest) if manifest.exists() else []
            self.entries = [e for e in entries if e["episode_id"] != record.episode_id]
            self.entries.append({"episode_id": record.episode_id, "file": name, "sha256": digest, "split": split,
                                 "demonstrator": record.meta.get("demonstrator", {}).get("name"),
                                 "outcome": record.meta.get("outcome"), "steps": record.n_steps})
            self._write_manifest()

    def episodes(self, split: str | None = None) -> list[EpisodeRecord]:
        """Load the episodes (of one split); refused files are skipped and described in ``problems``."""
        out = []
        for entry in self.entries:
            if split is not None and entry["split"] != split:
                continue
            try:
                out.append(load_episode(self.root / entry["file"], entry.get("sha256")))
            except DatasetError as exc:
                if str(exc) not in self.problems:
                    self.problems.append(str(exc))
        return out

    def digest(self) -> str:
        """A digest of the whole dataset (the manifest's episode digests and splits), recorded by trained models."""
        h = hashlib.sha256()
        for e in sorted(self.entries, key=lambda e: e["episode_id"]):
            h.update(f"{e['episode_id']}:{e['sha256']}:{e['split']};".encode())
        return h.hexdigest()


def _read_manifest(manifest: Path) -> list[dict]:
    """The episode entries of a manifest file, checked (DatasetError naming the file otherwise)."""
    try:
        data = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{manifest}: unreadable manifest ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("version") != VERSION:
        raise DatasetError(f"{manifest}: not a version-{VERSION} {FORMAT} manifest")
    entries = data.get("episodes", [])
    if not isinstance(entries, list):
        raise DatasetError(f"{manifest}: episodes must be a list, got {type(entries).__name__}")
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict) or not all(isinstance(entry.get(key), str)
                                                  for key in ("episode_id", "file", "split")) \
                or Path(entry["file"]).name != entry["file"]:
            raise DatasetError(f"{manifest}: episodes[{i}] must name its episode_id, split and a file in the "
                               f"dataset folder, got {entry!r}"[:300])
    return list(entries)


def assign_split(episode_index: int, seed: int, fractions: tuple[float, float, float] = (0.7, 0.15, 0.15)) -> str:
    """A reproducible train/val/test split by episode: a hash of (seed, index) against the fractions."""
    u = int(hashlib.sha256(f"{seed}:{episode_index}".encode()).hexdigest()[:12], 16) / 16**12
    if u < fractions[0]:
        return "train"
    return "val" if u < fractions[0] + fractions[1] else "test"


def record_episode(world, policy, scene, *, episode_id: str, demonstrator: dict, scenario: str, split: str,
                   index: int, known_map: bool = False) -> EpisodeRecord:
    """Run ``policy`` through ``scene`` in ``world`` and record everything (states, commands, scans, events).

    With ``known_map`` the policy is told the scene's static obstacles at reset (an operator who sees the room).
    """
    from solonav import __version__

    observation = world.reset(scene)
    policy.reset(world.episode_info(known_map and len(scene.obstacles) > 0))
    scans = [observation.scan.ranges]
    angles = observation.scan.angles
    while not world.done:
        observation = world.step(policy.act(observation)).observation
        scans.append(observation.scan.ranges)
    traj = world.trajectory()
    outcome = traj.events[-1].value if traj.events else "unfinished"
    meta = {"episode_id": episode_id, "demonstrator": demonstrator, "scenario": scenario, "split": split,
            "index": int(index), "seed": int(scene.seed), "world": _jsonable(dataclasses.asdict(world.config)),
            "outcome": outcome, "solonav_version": __version__}
    return EpisodeRecord(meta, traj.times, traj.robot_pos, traj.robot_vel, traj.robot_heading,
                         world.robot_goal.copy(), float(world.robot_config.radius), traj.human_pos, traj.human_vel,
                         traj.human_goal, world.human_radius.copy(), traj.commands,
                         np.array([e.value for e in traj.events], dtype="U16"), np.array(scans), angles,
                         float(world.config.lidar.range_max))


class RobotFreeReplays:
    """The robot-free replays of recently seen cases, owned by whoever replays many records (the demonstrations of
    one case share one run): at most ``size`` cases, least recently used dropped first."""

    def __init__(self, size: int = 64) -> None:
        self.size = size
        self._runs: OrderedDict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = OrderedDict()

    def get(self, case_json: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if case_json in self._runs:
            self._runs.move_to_end(case_json)
            return self._runs[case_json]
        run = _robot_free_run(case_json)
        self._runs[case_json] = run
        if len(self._runs) > self.size:
            self._runs.popitem(last=False)
        return run

    def __len__(self) -> int:
        return len(self._runs)


def replay_without_robot(record: EpisodeRecord, replays: RobotFreeReplays | None = None
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The people of a recorded episode's case replayed without the robot: positions, velocities and goals
    ``(T, N, 2)`` over the record's ``T`` frames (read-only arrays).

    The counterfactual for how much of the people's motion the robot caused: the same scene, world and crowd
    model, with the robot invisible to the people and parked far outside the scene (so it neither ends the
    episode nor appears in a scan the people could react to). A record made with an invisible robot is
    reproduced exactly. Needs the case and the world in the record's meta (``scenario``, ``split``, ``index``,
    ``world``), as :func:`~solonav.demos.collect.collect` writes them. The replay does not depend on the
    demonstrator, so the demonstrations of one case can share one run: pass the same ``replays`` for all.
    """
    meta = record.meta
    missing = [k for k in ("scenario", "split", "index", "world") if k not in meta]
    if missing:
        raise ConfigError(f"episode {record.episode_id!r} cannot be replayed: its meta lacks {', '.join(missing)}")
    case = [str(meta["scenario"]), str(meta["split"]), int(meta["index"]), meta.get("scenario_options") or {},
            meta["world"]]
    try:
        case_json = json.dumps(case, sort_keys=True)
        replay = replays.get(case_json) if replays is not None else _robot_free_run(case_json)
    except ConfigError as error:
        raise ConfigError(f"episode {record.episode_id!r} cannot be replayed: {error}") from None
    frames = len(record.times)
    if len(replay[0]) < frames:
        raise ConfigError(f"the robot-free replay of {record.episode_id!r} has {len(replay[0])} frames, the "
                          f"record {frames}: was it recorded with another time limit than its meta says?")
    return tuple(a[:frames] for a in replay)  # type: ignore[return-value]


def _robot_free_run(case_json: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The people of one case, without the robot, until the world's time limit."""
    from solonav.sim.scenarios import make_scene
    from solonav.sim.world import World, WorldConfig

    scenario, split, index, options, world_meta = json.loads(case_json)
    scene = make_scene(scenario, split, index, **options)
    far = np.array([scene.bounds[1], scene.bounds[3]], dtype=float) + 1000.0
    scene = dataclasses.replace(scene, robot_start=far, robot_goal=far + np.array([10.0, 0.0]))
    config = config_from_dict(WorldConfig, world_meta, prefix="world.")
    world = World(dataclasses.replace(config, robot=dataclasses.replace(config.robot, visible=False)))
    world.reset(scene)
    while not world.done:
        world.step((0.0, 0.0))
    traj = world.trajectory()
    out = (traj.human_pos, traj.human_vel, traj.human_goal)
    for array in out:
        array.flags.writeable = False
    return out


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value
