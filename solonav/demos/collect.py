"""Collect demonstrations: run a demonstrator through scenario cases and store each episode in a DemoDataset.

:func:`collect` runs case ``start + i`` (``i < episodes``) of the scenario's CrowdNav ``split`` (the seeds: val
0+i, test 1000+i, train 2000+i) with a fresh world and demonstrator per episode, records it with
:func:`~solonav.sim.recording.record_episode` and adds it to the dataset folder under the *dataset* split that
:func:`~solonav.sim.recording.assign_split` gives the case (a hash of the case seed and ``split_seed``, so every
demonstrator's episode of one case lands in the same train/val/test split and no scene leaks across splits).

The robot is visible to the people by default: an invisible robot is never avoided, so the people's motion does
not depend on the demonstrator at all and a disturbance ranking (SVCR) has nothing to rank. The demonstrators are
told the scene's static map (an operator sees the furniture); the people they perceive through the observation.

Everything is reproducible: the demonstrator's noise stream for an episode is seeded from ``(seed, case seed)``,
the world from the case, and the files carry no time stamps, so the same call writes byte-identical files,
whatever the number of worker processes.

:func:`episode_stats` and :func:`summarize` measure what the demonstrations are like (success, time, closest
approach, how much the people had to change their velocity), for ``solonav demos info``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solonav.demos.presets import DEMONSTRATORS, make_demonstrator
from solonav.irl.samples import episode_case, time_step
from solonav.irl.svcr import SVCRConfig, sudden_by_frame
from solonav.sim.recording import (
    DemoDataset,
    EpisodeRecord,
    RobotFreeReplays,
    assign_split,
    record_episode,
    replay_without_robot,
)
from solonav.sim.scenarios import SPLIT_OFFSETS, case_range, make_scene
from solonav.sim.world import World, WorldConfig, scenario_world_config
from solonav.utils.validation import ConfigError, check_in
from solonav.utils.workers import worker_pool

SUDDEN_CHANGE = 0.5  # m/s within one step: a person's sudden velocity change (the summary's simple proxy)
NEARBY = 2.0  # m: people this close to the robot (centre to centre) count for the nearby velocity change


def episode_id(demonstrator: str, scenario: str, split: str, index: int, settings: str = "") -> str:
    """The id of a collected episode: ``<demonstrator>-<scenario>-<split>-<index:05d>``, then ``-<settings>``
    (:func:`settings_tag`) where the collection's settings are not the defaults."""
    return f"{demonstrator}-{scenario}-{split}-{int(index):05d}" + (f"-{settings}" if settings else "")


def settings_tag(scenario: str, *, seed: int = 0, overrides: tuple = (), options: tuple = (),
                 config: WorldConfig | None = None, known_map: bool = True, split_seed: int = 0) -> str:
    """``""`` for :func:`collect`'s default settings, else 8 hex digits of a digest of every setting that changes
    an episode's file (noise seed, demonstrator parameters, scenario options, world, known map, split seed).

    So two collections of one demonstrator and case share an episode id only if they write the same file: one
    run with other settings (say ``--humans 10``) adds its episodes beside the others instead of replacing them.
    """
    default = scenario_world_config(scenario)
    default = dataclasses.replace(default, robot=dataclasses.replace(default.robot, visible=True))

    def canonical(*values) -> str:
        return json.dumps(values, sort_keys=True, default=str)

    world = dataclasses.asdict(config if config is not None else default)
    chosen = canonical(seed, overrides, options, world, known_map, split_seed)
    if chosen == canonical(0, (), (), dataclasses.asdict(default), True, 0):
        return ""
    return hashlib.sha256(chosen.encode()).hexdigest()[:8]


@dataclass(frozen=True)
class _Job:
    demonstrator: str
    overrides: tuple
    scenario: str
    split: str
    index: int
    seed: int
    options: tuple
    config: WorldConfig
    known_map: bool
    split_seed: int
    settings: str = ""  # settings_tag of the collection


def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def run_case(job: _Job) -> tuple[EpisodeRecord, str]:
    """Record one episode (a fresh world and demonstrator) and its dataset split."""
    scene = make_scene(job.scenario, job.split, job.index, **dict(job.options))
    demonstrator = make_demonstrator(job.demonstrator, job.seed, **dict(job.overrides))
    demonstrator.set_episode_seed(int(scene.seed))
    meta = demonstrator.describe()
    meta["known_map"] = job.known_map
    record = record_episode(World(job.config), demonstrator, scene,
                            episode_id=episode_id(job.demonstrator, job.scenario, job.split, job.index, job.settings),
                            demonstrator=meta, scenario=job.scenario, split=job.split, index=job.index,
                            known_map=job.known_map)
    record.meta["scenario_options"] = dict(job.options)
    record.meta["robot_visible"] = bool(job.config.robot.visible)
    dataset_split = assign_split(int(scene.seed), job.split_seed)
    record.meta["dataset_split"] = dataset_split
    return record, dataset_split


def collect(demonstrator: str, scenario: str, episodes: int, out: str | Path, *, split: str = "train",
            start: int = 0, world_config: WorldConfig | None = None, seed: int = 0, humans: int | None = None,
            workers: int = 1, progress: bool = True, visible: bool = True, known_map: bool = True,
            split_seed: int = 0, overrides: dict | None = None) -> list[str]:
    """Record ``episodes`` episodes of ``demonstrator`` on ``scenario`` into the dataset folder ``out``.

    ``split``/``start``: the scenario cases (CrowdNav seeds); ``world_config``: the world (default: CrowdNav's,
    with the scenario's crowd model); ``visible``: the robot's visibility to the people (overrides the
    config's); ``seed``: the demonstrator's noise seed; ``humans``: the scenario's number of people;
    ``workers``: processes (the results never depend on it); ``known_map``: the demonstrator is told the static
    obstacles; ``split_seed``: the dataset's train/val/test assignment; ``overrides``: demonstrator parameters.
    Returns the episode ids in case order (:func:`episode_id`; other settings than the defaults give other ids);
    an episode of the same id already in the dataset is replaced (by the same file, unless the code has changed).
    """
    DEMONSTRATORS.info(demonstrator)  # an unknown name is refused naming the known ones
    check_in("split", split, SPLIT_OFFSETS)
    episodes = _check_int("episodes", episodes, 1)
    start = _check_int("start", start, 0)
    seed = _check_int("seed", seed, 0)
    workers = _check_int("workers", workers, 1)
    split_seed = _check_int("split_seed", split_seed, 0)
    if humans is not None:
        humans = _check_int("humans", humans, 0)
    if not isinstance(visible, bool):
        raise ConfigError(f"visible must be true or false, got {visible!r}")
    case_range(split, start, episodes, scenario=scenario)  # refuses a range beyond the split, naming start, episodes
    options = (("human_num", humans),) if humans is not None else ()
    overrides = tuple(sorted((overrides or {}).items()))
    make_demonstrator(demonstrator, seed, **dict(overrides))  # refuses bad parameters before any work
    make_scene(scenario, split, start, **dict(options))  # refuses an unknown scenario or option up front
    config = world_config if world_config is not None else scenario_world_config(scenario)
    if not isinstance(config, WorldConfig):
        raise ConfigError(f"world_config must be a WorldConfig, got {type(config).__name__}")
    config = dataclasses.replace(config, robot=dataclasses.replace(config.robot, visible=visible))
    settings = settings_tag(scenario, seed=seed, overrides=overrides, options=options, config=config,
                            known_map=known_map, split_seed=split_seed)
    jobs = [_Job(demonstrator, overrides, scenario, split, start + i, seed, options, config, known_map, split_seed,
                 settings) for i in range(episodes)]
    dataset = DemoDataset.open(out, create=True)
    ids = []
    bar = _progress_bar(len(jobs), f"{demonstrator} on {scenario}", progress)
    try:
        for record, dataset_split in _run(jobs, workers):
            dataset.add(record, dataset_split)
            ids.append(record.episode_id)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(record.meta["outcome"])
    finally:
        if bar is not None:
            bar.close()
    return ids


def _run(jobs: list[_Job], workers: int):
    if workers <= 1 or len(jobs) < 2:
        for job in jobs:
            yield run_case(job)
        return
    with worker_pool(min(workers, len(jobs))) as pool:  # its workers end with this process, even if killed
        yield from pool.imap(run_case, jobs, chunksize=max(1, len(jobs) // (workers * 8)))


def _progress_bar(total: int, desc: str, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="ep", file=sys.stderr, leave=False)


# --- what the demonstrations are like --------------------------------------------------------------------
def episode_stats(record: EpisodeRecord, *, sudden_change: float = SUDDEN_CHANGE,
                  nearby: float = NEARBY) -> dict:
    """One episode's outcome, time, path length, closest approach and disturbance of the people.

    ``sudden_per_step``: the mean over steps of the number of people whose velocity changed by more than
    ``sudden_change`` (m/s) in that step (whoever caused it); ``nearby_dv``: the mean over steps of the summed
    velocity change (m/s) of the people within ``nearby`` metres of the robot, the share of the crowd's
    reactions that the robot is most likely to have caused.
    """
    steps = record.n_steps
    gaps = (np.linalg.norm(record.human_pos - record.robot_pos[:, None], axis=-1) - record.human_radius[None]
            - record.robot_radius)
    path = float(np.linalg.norm(np.diff(record.robot_pos, axis=0), axis=1).sum())
    if steps and record.human_pos.shape[1]:
        dv = np.linalg.norm(np.diff(record.human_vel, axis=0), axis=-1)  # (T, N)
        near = np.linalg.norm(record.human_pos[1:] - record.robot_pos[1:, None], axis=-1) < nearby
        sudden = float((dv > sudden_change).sum(axis=1).mean())
        nearby_dv = float((dv * near).sum(axis=1).mean())
    else:
        sudden = nearby_dv = 0.0
    return {"outcome": str(record.meta.get("outcome")), "time": float(record.times[-1]), "steps": steps,
            "path_length": path, "min_separation": float(gaps.min()) if gaps.size else float("inf"),
            "discomfort_steps": int(np.sum(record.events == "discomfort")),
            "sudden_per_step": sudden, "nearby_dv": nearby_dv}


def robot_caused_changes(record: EpisodeRecord, config: SVCRConfig | None = None,
                         replays: RobotFreeReplays | None = None) -> int:
    """The sudden velocity changes (SVCR's definition, every person, the whole scene) that the robot caused: those
    of the recording minus those of its case replayed without the robot (:func:`replay_without_robot`)."""
    dt = time_step(record)
    seen = sudden_by_frame(record.human_pos, record.human_vel, record.human_goal, dt, config)
    unseen = sudden_by_frame(*replay_without_robot(record, replays), dt, config)
    return int(seen.sum()) - int(unseen.sum())


def summarize(records: list[EpisodeRecord], *, robot_caused: bool = False) -> dict[str, dict]:
    """Per demonstrator: episodes, success/collision/timeout rates, mean time of successes, mean closest
    approach, collisions, and the mean disturbance measures of :func:`episode_stats`; with ``robot_caused``
    also ``robot_caused_per_m``, the sudden changes the robot caused (:func:`robot_caused_changes`) per metre of
    its path, over all its episodes (one robot-free replay per case)."""
    groups: dict[str, list[dict]] = {}
    order = sorted(range(len(records)), key=lambda k: episode_case(records[k]))  # a case's replay is shared
    replays = RobotFreeReplays(size=1)
    for k in order:
        record = records[k]
        stats = episode_stats(record)
        if robot_caused:
            stats["robot_caused"] = robot_caused_changes(record, replays=replays)
        name = str(record.meta.get("demonstrator", {}).get("name"))
        groups.setdefault(name, []).append(stats)
    out = {}
    for name in sorted(groups):
        stats = groups[name]
        outcomes = Counter(s["outcome"] for s in stats)
        n = len(stats)
        times = [s["time"] for s in stats if s["outcome"] == "success"]
        out[name] = {
            "episodes": n,
            "success_rate": outcomes["success"] / n,
            "collision_rate": outcomes["collision"] / n,
            "timeout_rate": outcomes["timeout"] / n,
            "collisions": outcomes["collision"],
            "mean_time": float(np.mean(times)) if times else None,
            "mean_min_separation": float(np.mean([s["min_separation"] for s in stats])),
            "mean_path_length": float(np.mean([s["path_length"] for s in stats])),
            "sudden_per_step": float(np.mean([s["sudden_per_step"] for s in stats])),
            "nearby_dv": float(np.mean([s["nearby_dv"] for s in stats])),
        }
        if robot_caused:
            metres = sum(s["path_length"] for s in stats)
            out[name]["robot_caused_per_m"] = sum(s["robot_caused"] for s in stats) / max(metres, 1e-9)
    return out


def dataset_info(root: str | Path, *, stats: bool = True, robot_caused: bool = False) -> dict:
    """What a dataset folder holds: episodes per split, demonstrator and outcome, refused files, and (``stats``)
    :func:`summarize` of its loadable episodes (``robot_caused``: with what the robot caused)."""
    dataset = DemoDataset.open(root)
    entries = dataset.entries
    info = {
        "root": str(dataset.root),
        "episodes": len(entries),
        "digest": dataset.digest(),
        "splits": dict(sorted(Counter(e["split"] for e in entries).items())),
        "demonstrators": dict(sorted(Counter(str(e.get("demonstrator")) for e in entries).items())),
        "outcomes": dict(sorted(Counter(str(e.get("outcome")) for e in entries).items())),
    }
    records = dataset.episodes()  # checks every file, so that the refusals are reported
    info["problems"] = list(dataset.problems)
    if stats:
        info["summary"] = summarize(records, robot_caused=robot_caused)
    return info


__all__ = ["collect", "dataset_info", "episode_id", "episode_stats",
           "robot_caused_changes", "run_case", "settings_tag", "summarize"]
