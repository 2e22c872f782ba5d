"""Run episodes: one robot policy through scenes, serially, in parallel worker processes or as Ray tasks.

Workers receive picklable factories (``functools.partial`` of a constructor), build their own world and
policy once, and return per-episode results in the order of the episode list, so the numbers never depend on
the number of workers. The workers end with the process that started them, even when it is killed
(:func:`solonav.utils.workers.worker_pool`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

from solonav.eval.metrics import EpisodeMetrics, episode_metrics
from solonav.sim.policy import RobotPolicy
from solonav.sim.scenarios import make_scene
from solonav.sim.world import Trajectory, World, WorldConfig
from solonav.utils.distributed import connect_ray
from solonav.utils.workers import worker_pool


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to run: a scenario case, identified CrowdNav's way, with scenario options."""

    scenario: str
    split: str
    index: int
    options: tuple = ()  # (key, value) pairs passed to the scenario factory


@dataclass
class EpisodeResult:
    spec: EpisodeSpec
    metrics: EpisodeMetrics
    plan_time: float  # mean seconds per policy.act call
    trajectory: Trajectory | None = None


def run_episode(world: World, policy: RobotPolicy, spec: EpisodeSpec, *, known_map: bool = False,
                keep_trajectory: bool = False, audit_safety: bool = False) -> EpisodeResult:
    """Reset ``world`` to the case ``spec``, drive ``policy`` until the episode ends, and measure it.

    ``audit_safety`` also asks the SoLo safety check (its default configuration) about every command the policy
    gives, and counts the steps it would have changed (``EpisodeMetrics.safety_audits``); the command is executed
    as given and the check's time is not the policy's planning time. So any policy, a baseline without a check or a
    solo planner run ``--no-safety``, can be held against the check's verdict (docs/metrics.md)."""
    scene = make_scene(spec.scenario, spec.split, spec.index, **dict(spec.options))
    bind_world = getattr(policy, "bind_world", None)  # privileged policies (CrowdNav's oracle lookahead)
    if bind_world is not None:
        bind_world(world)
    observation = world.reset(scene)
    policy.reset(world.episode_info(known_map))
    plan_seconds = 0.0
    steps = audits = 0
    done = False
    while not done:
        t0 = time.perf_counter()
        command = policy.act(observation)
        plan_seconds += time.perf_counter() - t0
        if audit_safety:
            audits += _check_would_change(command, observation, world)
        result = world.step(command)
        observation, done = result.observation, result.done
        steps += 1
    traj = world.trajectory()
    metrics = episode_metrics(traj, world.robot_config.radius, world.human_radius, robot_goal=world.robot_goal)
    metrics = dataclasses.replace(metrics, safety_overrides=_safety_overrides(policy),
                                  safety_audits=audits if audit_safety else None)
    return EpisodeResult(spec, metrics, plan_seconds / max(steps, 1), traj if keep_trajectory else None)


def _check_would_change(command, observation, world: World) -> bool:
    """Whether the safety check, in its default configuration, would change ``command`` here."""
    from solonav.planning.safety import safe_command

    report = safe_command(command, observation, world.time_step, robot_config=world.robot_config)
    return report.command != command


def _safety_overrides(policy: RobotPolicy) -> int | None:
    """The episode's safety-check overrides, from ``policy.episode_stats()`` where the policy has one (the SoLo
    planner does); None for a policy that reports none."""
    episode_stats = getattr(policy, "episode_stats", None)
    if episode_stats is None:
        return None
    overrides = episode_stats().get("safety_overrides")
    return None if overrides is None else int(overrides)


_worker: dict = {}


def single_thread_torch() -> None:
    """One torch thread per worker process: with a worker per core, torch's default of one thread per core
    oversubscribes the CPUs (a value-network step took several times longer)."""
    import torch

    torch.set_num_threads(1)


@contextlib.contextmanager
def one_torch_thread() -> Iterator[None]:
    """One torch thread while the block runs, the caller's setting restored after (nothing to do if the policy
    never imported torch): the serial path runs like a worker. On a loaded 2-core machine torch's default threads
    made a SARL step among 30 recorded people 20 times slower (199 ms against 10 ms)."""
    torch = sys.modules.get("torch")
    if torch is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _init_worker(make_world: Callable[[], World], make_policy: Callable[[], RobotPolicy], known_map: bool,
                 audit_safety: bool = False) -> None:
    single_thread_torch()
    _worker["world"] = make_world()
    _worker["policy"] = make_policy()
    _worker["options"] = {"known_map": known_map, "audit_safety": audit_safety}


def _run_in_worker(spec: EpisodeSpec) -> EpisodeResult:
    return run_episode(_worker["world"], _worker["policy"], spec, **_worker["options"])


def ray_episodes(make_policy: Callable, specs: list[EpisodeSpec], config, address: str,
                  chunk: int = 8, audit_safety: bool = False) -> Iterator[EpisodeResult]:
    """Run ``specs`` as Ray tasks (``chunk`` episodes each), yielding results as tasks finish."""
    ray = connect_ray(address)
    task = ray.remote(_run_chunk)
    pending = [task.remote(make_policy, specs[i:i + chunk], config, audit_safety)
               for i in range(0, len(specs), chunk)]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield from ray.get(done[0])


def _run_chunk(make_policy: Callable, specs: list[EpisodeSpec], config,
               audit_safety: bool = False) -> list[EpisodeResult]:
    single_thread_torch()
    world, policy = World(config), make_policy()
    return [run_episode(world, policy, spec, audit_safety=audit_safety) for spec in specs]


def iter_episodes(make_policy: Callable[[], RobotPolicy], specs: Iterable[EpisodeSpec],
                  config: WorldConfig | None = None, *, workers: int | None = None,
                  known_map: bool = False, audit_safety: bool = False) -> Iterator[EpisodeResult]:
    """Yield each episode's result, in order, as it finishes; ``workers`` > 1 uses processes (default: cores).
    ``audit_safety``: :func:`run_episode`'s."""
    specs = list(specs)
    workers = os.cpu_count() or 1 if workers is None else workers
    make_world = _WorldFactory(config)
    if workers <= 1 or len(specs) < 2 * workers:
        world, policy = make_world(), make_policy()
        with one_torch_thread():
            for spec in specs:
                yield run_episode(world, policy, spec, known_map=known_map, audit_safety=audit_safety)
        return
    chunk = max(1, len(specs) // (workers * 8))
    with worker_pool(workers, _init_worker, (make_world, make_policy, known_map, audit_safety)) as pool:
        yield from pool.imap(_run_in_worker, specs, chunksize=chunk)  # the workers end with us if killed


def run_episodes(make_policy: Callable[[], RobotPolicy], specs: Iterable[EpisodeSpec],
                 config: WorldConfig | None = None, *, workers: int | None = None,
                 known_map: bool = False, audit_safety: bool = False) -> list[EpisodeResult]:
    """All results of :func:`iter_episodes`, as a list in the order of ``specs``."""
    return list(iter_episodes(make_policy, specs, config, workers=workers, known_map=known_map,
                              audit_safety=audit_safety))


@dataclass(frozen=True)
class _WorldFactory:
    config: WorldConfig | None

    def __call__(self) -> World:
        return World(self.config)
