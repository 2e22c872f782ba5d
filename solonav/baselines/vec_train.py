"""The fast trainer of CrowdNav's value networks: many episodes stepped together, in worker processes or Ray.

The same algorithm as :mod:`solonav.baselines.crowdnav_train` (IL from ORCA, then CrowdNav's epsilon-greedy RL
with a replay memory and a target network, CrowdNav's reward and gamma), organised for throughput:

- **Rounds.** RL runs in rounds of ``episodes_per_round`` episodes (CrowdNav's ``sample_episodes``), all with the
  weights of the round's start; then ``episodes_per_round * train_batches`` SGD steps, so every episode is still
  followed by CrowdNav's 100 batches of 100. The target network is copied every ``target_update_interval``
  episodes (the round size must divide it, so the copy falls on the same episodes as CrowdNav's).
- **Rollouts** (:class:`Rollouts`): a round's episodes are split across workers; each worker steps its
  episodes together, one batched lookahead (:func:`~solonav.baselines.crowdnav_rl.lookahead_values`: all
  episodes' 81 actions in one forward pass) per simulator step. Workers are processes by default
  (:class:`ProcessRollouts`), Ray actors with ``ray="local"`` or a cluster address (:class:`RayRollouts`), or
  this process (:class:`LocalRollouts`, ``workers=0``).
- **Learner**: the round's TD targets in one target-network forward, the replay memory as torch tensors, SGD
  through :class:`~solonav.baselines.crowdnav_train.SGDStep` (``torch.compile``-d with ``compile=True``).

Episode ``e`` explores with its own generator seeded by ``(seed, case)``, so its actions do not depend on which
worker ran it; the same command (same workers, round size, seed) gives the same weights.
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from solonav.baselines.crowdnav_rl import (
    GAMMA,
    LOOKAHEADS,
    QUERYING_LOOKAHEADS,
    lookahead_values,
    stop_or_explore,
)
from solonav.baselines.crowdnav_train import (
    ModelSelection,
    ReplayMemory,
    RLConfig,
    SGDStep,
    Transitions,
    collect_il_data,
    epsilon_at,
    il_world_config,
    step_reward,
    td_targets,
    validation_summary,
)
from solonav.baselines.joint_state import action_space, full_states, joint_state, rotate
from solonav.baselines.value_nets import make_value_net
from solonav.sim.scenarios import make_scene
from solonav.sim.world import Event, World, WorldConfig
from solonav.utils.distributed import connect_ray
from solonav.utils.validation import ConfigError, check_in
from solonav.utils.workers import worker_pool


@dataclass(frozen=True)
class EpisodeTask:
    """One episode to run: case ``case`` of ``split``, exploring with probability ``epsilon``."""

    split: str
    case: int
    epsilon: float
    seed: int


@dataclass
class EpisodeRollout:
    """What one episode gave the learner: joint states ``(T + 1, N, 13)`` (the last after the end), CrowdNav
    rewards ``(T,)``, the end event's name and the episode's duration in seconds of simulated time."""

    states: torch.Tensor
    rewards: np.ndarray
    event: str
    seconds: float


@dataclass(frozen=True)
class RolloutSetting:
    """What every worker needs to build its worlds and networks."""

    kind: str
    scenario: str = "circle_crossing"
    scenario_options: tuple = ()
    lookahead: str = "oracle"
    gamma: float = GAMMA
    world: WorldConfig | None = None

    def make_world(self) -> World:
        return World(self.world or il_world_config())

    def scene(self, task: EpisodeTask):
        return make_scene(self.scenario, task.split, task.case, **dict(self.scenario_options))


def _grouped_by_humans(observations: Sequence) -> dict[int, list[int]]:
    """Indices of ``observations`` grouped by their number of humans (states are stacked per group)."""
    groups: dict[int, list[int]] = {}
    for i, observation in enumerate(observations):
        groups.setdefault(len(observation.humans), []).append(i)
    return groups


def run_episodes_together(worlds: Sequence[World], net: nn.Module, tasks: Sequence[EpisodeTask],
                          setting: RolloutSetting) -> list[EpisodeRollout]:
    """Run ``tasks`` (one per world) stepped together: one batched lookahead per step for all running episodes.

    Each episode acts as :class:`~solonav.baselines.crowdnav_rl.ValueNetworkPolicy` would: stop within a robot
    radius of the goal, a uniformly random action with probability ``epsilon``, else the best lookahead score.
    """
    if len(worlds) < len(tasks):
        raise ValueError(f"{len(tasks)} episodes need as many worlds, got {len(worlds)}")
    net.eval()
    observations = [world.reset(setting.scene(task)) for world, task in zip(worlds, tasks, strict=False)]
    robot = worlds[0].robot_config
    dt = worlds[0].time_step
    actions = action_space(robot.v_pref, robot.kinematics)
    rngs = [np.random.default_rng([task.seed, task.case]) for task in tasks]
    states: list[list[torch.Tensor]] = [[] for _ in tasks]
    rewards: list[list[float]] = [[] for _ in tasks]
    ends: list[EpisodeRollout | None] = [None] * len(tasks)
    running = list(range(len(tasks)))
    while running:
        choices: dict[int, int] = {}
        for group in _grouped_by_humans([observations[i] for i in running]).values():
            members = [running[j] for j in group]
            full = [full_states(observations[i]) for i in members]
            self_states = np.stack([f[0] for f in full])
            humans = np.stack([f[1] for f in full])
            joint = rotate(torch.as_tensor(self_states), torch.as_tensor(humans), robot.kinematics).float()
            greedy = []
            for row, i in enumerate(members):
                states[i].append(joint[row])
                chosen = stop_or_explore(observations[i].robot, tasks[i].epsilon, rngs[i], len(actions))
                if chosen is None:
                    greedy.append(row)
                else:
                    choices[i] = chosen
            if greedy:
                velocities = np.stack([
                    worlds[members[row]].peek_human_velocities()
                    if setting.lookahead in QUERYING_LOOKAHEADS and len(observations[members[row]].humans)
                    else humans[row, :, 2:4] for row in greedy])
                values = lookahead_values(net, self_states[greedy], humans[greedy], velocities, actions, dt,
                                          robot.kinematics, setting.gamma,
                                          step_reward=setting.lookahead == "env")
                for row, best in zip(greedy, torch.argmax(values, dim=1).tolist(), strict=True):
                    choices[members[row]] = int(best)
        still = []
        for i in running:
            result = worlds[i].step(actions.command(choices[i], dt))
            rewards[i].append(step_reward(result.event, result.min_gap, dt))
            observations[i] = result.observation
            if result.done:
                ends[i] = EpisodeRollout(torch.stack([*states[i], joint_state(result.observation)]),
                                         np.asarray(rewards[i], dtype=np.float32), result.event.value,
                                         worlds[i].time)
            else:
                still.append(i)
        running = still
    return [end for end in ends if end is not None]


# --- rollout backends -------------------------------------------------------------------------------------------
class Rollouts:
    """Where a round's episodes run. ``run(net, tasks)`` returns their rollouts in the order of ``tasks``."""

    workers: int = 1

    def run(self, net: nn.Module, tasks: Sequence[EpisodeTask]) -> list[EpisodeRollout]:
        raise NotImplementedError

    def collect_il(self, cases: range) -> Transitions:
        """CrowdNav's IL transitions from the ORCA robot on training ``cases`` (split across the workers)."""
        raise NotImplementedError

    def close(self) -> None:
        """Stop the workers."""

    def __enter__(self) -> Rollouts:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _chunks(items: Sequence, parts: int) -> list[list]:
    """``items`` in ``parts`` contiguous, nearly equal chunks (empty ones dropped)."""
    bounds = np.linspace(0, len(items), parts + 1).round().astype(int)
    return [list(items[a:b]) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


def _merge(parts: Sequence[Transitions]) -> Transitions:
    outcomes: dict[str, int] = {}
    for part in parts:
        for key, count in part.outcomes.items():
            outcomes[key] = outcomes.get(key, 0) + count
    kept = [part for part in parts if len(part.states)]
    if not kept:
        return Transitions(parts[0].states, parts[0].values, outcomes, sum(p.steps for p in parts))
    return Transitions(torch.cat([p.states for p in kept]), torch.cat([p.values for p in kept]), outcomes,
                       sum(p.steps for p in parts))


class LocalRollouts(Rollouts):
    """The episodes of a round stepped together in this process."""

    def __init__(self, setting: RolloutSetting) -> None:
        self.setting = setting
        self.worlds: list[World] = []
        self.net = make_value_net(setting.kind)

    def run_state(self, weights: dict, tasks: Sequence[EpisodeTask]) -> list[EpisodeRollout]:
        """Load ``weights`` into this worker's network and run ``tasks``."""
        self.net.load_state_dict(weights)
        while len(self.worlds) < len(tasks):
            self.worlds.append(self.setting.make_world())
        return run_episodes_together(self.worlds, self.net, tasks, self.setting)

    def run(self, net: nn.Module, tasks: Sequence[EpisodeTask]) -> list[EpisodeRollout]:
        return self.run_state(net.state_dict(), tasks)

    def collect_il(self, cases: range) -> Transitions:
        return collect_il_data(len(cases), start=cases.start, config=self.setting.world,
                               scenario=self.setting.scenario, scenario_options=dict(self.setting.scenario_options),
                               gamma=self.setting.gamma)


_worker: dict = {}


def _init_worker(setting: RolloutSetting) -> None:
    torch.set_num_threads(1)
    _worker["rollouts"] = LocalRollouts(setting)


def _worker_run(weights: dict, tasks: list[EpisodeTask]) -> list[EpisodeRollout]:
    return _worker["rollouts"].run_state(weights, tasks)


def _worker_il(cases: range) -> Transitions:
    return _worker["rollouts"].collect_il(cases)


class ProcessRollouts(Rollouts):
    """``workers`` worker processes (ending with this one), each stepping its share of a round together."""

    def __init__(self, setting: RolloutSetting, workers: int) -> None:
        self.workers = workers
        self.pool = worker_pool(workers, _init_worker, (setting,))

    def run(self, net: nn.Module, tasks: Sequence[EpisodeTask]) -> list[EpisodeRollout]:
        weights = {k: v.detach().clone() for k, v in net.state_dict().items()}
        parts = self.pool.starmap(_worker_run, [(weights, chunk) for chunk in _chunks(tasks, self.workers)])
        return [rollout for part in parts for rollout in part]

    def collect_il(self, cases: range) -> Transitions:
        return _merge(self.pool.map(_worker_il, [range(c[0], c[-1] + 1) for c in _chunks(cases, self.workers)]))

    def close(self) -> None:
        self.pool.terminate()
        self.pool.join()


class _RayWorker:
    """A Ray actor holding a :class:`LocalRollouts`."""

    def __init__(self, setting: RolloutSetting) -> None:
        _init_worker(setting)

    def run(self, weights: dict, tasks: list[EpisodeTask]) -> list[EpisodeRollout]:
        return _worker_run(weights, tasks)

    def collect_il(self, cases: range) -> Transitions:
        return _worker_il(cases)


class RayRollouts(Rollouts):
    """``workers`` Ray actors (``address``: ``"local"`` starts Ray here, else a cluster to join)."""

    def __init__(self, setting: RolloutSetting, workers: int, address: str = "local") -> None:
        self.ray = connect_ray(address)
        self.workers = workers
        actor = self.ray.remote(num_cpus=1)(_RayWorker)
        self.actors = [actor.remote(setting) for _ in range(workers)]

    def run(self, net: nn.Module, tasks: Sequence[EpisodeTask]) -> list[EpisodeRollout]:
        weights = self.ray.put({k: v.detach().clone() for k, v in net.state_dict().items()})
        chunks = _chunks(tasks, self.workers)
        calls = [actor.run.remote(weights, chunk) for actor, chunk in zip(self.actors, chunks, strict=False)]
        parts = self.ray.get(calls)
        return [rollout for part in parts for rollout in part]

    def collect_il(self, cases: range) -> Transitions:
        chunks = [range(c[0], c[-1] + 1) for c in _chunks(cases, self.workers)]
        return _merge(self.ray.get([a.collect_il.remote(c) for a, c in zip(self.actors, chunks, strict=False)]))

    def close(self) -> None:
        for actor in self.actors:
            self.ray.kill(actor)


def make_rollouts(setting: RolloutSetting, workers: int | None = None, ray: str | None = None) -> Rollouts:
    """The rollout backend: Ray actors if ``ray`` is given, else ``workers`` processes (default: the cores; 0 or 1:
    this process)."""
    check_in("lookahead", setting.lookahead, LOOKAHEADS)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 0:
        raise ConfigError(f"workers must be >= 0, got {workers}")
    if ray is not None:
        return RayRollouts(setting, max(workers, 1), ray)
    return LocalRollouts(setting) if workers <= 1 else ProcessRollouts(setting, workers)


# --- the learner ------------------------------------------------------------------------------------------------
def validate_together(rollouts: Rollouts, net: nn.Module, n_cases: int = 100) -> dict:
    """Greedy episodes on the first ``n_cases`` validation cases, all in one round: success/collision/timeout
    rates and the mean time of the successes (as :func:`~solonav.baselines.crowdnav_train.validate`)."""
    results = rollouts.run(net, [EpisodeTask("val", i, 0.0, 0) for i in range(n_cases)])
    return validation_summary([(result.event, result.seconds) for result in results])


def _remember(memory: ReplayMemory, target: nn.Module, results: Sequence[EpisodeRollout], discount: float) -> None:
    """Push the successful and colliding episodes of ``results`` with their TD targets (CrowdNav's rule)."""
    stored = [r for r in results if r.event in (Event.SUCCESS.value, Event.COLLISION.value)]
    if stored:
        targets = td_targets(target, [r.states for r in stored], [r.rewards for r in stored], discount)
        for result, values in zip(stored, targets, strict=True):
            memory.push(result.states[:-1], values)


def _check_round(rl: RLConfig, episodes_per_round: int) -> None:
    if episodes_per_round < 1 or rl.target_update_interval % episodes_per_round:
        raise ConfigError(f"episodes_per_round must be >= 1 and divide target_update_interval "
                          f"({rl.target_update_interval}), got {episodes_per_round}")
    if rl.validation_cases and rl.evaluation_interval % episodes_per_round:
        raise ConfigError(f"episodes_per_round must divide evaluation_interval ({rl.evaluation_interval}), got "
                          f"{episodes_per_round}")


def train_rl_together(net: nn.Module, rollouts: Rollouts, rl: RLConfig | None = None, start: int = 0,
                      memory: ReplayMemory | None = None, seed: int = 0, gamma: float = GAMMA,
                      episodes_per_round: int = 10, compile: bool = False, dt_v_pref: float = 0.25,
                      progress: Callable[[int, dict], None] | None = None,
                      checkpoint: Callable[[ModelSelection], None] | None = None) -> dict:
    """CrowdNav's RL phase in rounds of ``episodes_per_round`` episodes run by ``rollouts``.

    Episode ``e`` runs train case ``start + e`` with CrowdNav's epsilon schedule; a round's successful and
    colliding episodes go to the replay memory with TD targets ``r + gamma^(dt v_pref) V_target(s')`` (the last
    step: ``r``), then ``train_batches`` SGD steps per episode of the round. Validation (before the first round,
    every ``evaluation_interval`` episodes and at the end) keeps the best weights, as
    :func:`~solonav.baselines.crowdnav_train.train_rl` does (``checkpoint`` is called after each); the record
    has the same fields plus ``timing``.
    ``dt_v_pref``: the world's time step times the robot's preferred speed (the discount's exponent).
    """
    rl = rl or RLConfig()
    _check_round(rl, episodes_per_round)
    target = copy.deepcopy(net).eval()
    step = SGDStep(net, rl.lr, compile=compile)
    memory = memory if memory is not None else ReplayMemory(rl.capacity)
    generator = torch.Generator().manual_seed(seed)
    discount = gamma ** dt_v_pref
    outcomes: dict[str, int] = {}
    losses: list[float] = []
    timing = {"rollout_seconds": 0.0, "learn_seconds": 0.0, "validation_seconds": 0.0}
    t0 = time.perf_counter()
    selection = ModelSelection(net, t0, progress, checkpoint)

    def evaluate(episode: int) -> None:
        t = time.perf_counter()
        selection.add(episode, validate_together(rollouts, net, rl.validation_cases))
        timing["validation_seconds"] += time.perf_counter() - t

    if rl.validation_cases:
        evaluate(0)
    for first in range(0, rl.episodes, episodes_per_round):
        episodes = range(first, min(first + episodes_per_round, rl.episodes))
        t = time.perf_counter()
        results = rollouts.run(net, [EpisodeTask("train", start + e, epsilon_at(rl, e), seed) for e in episodes])
        timing["rollout_seconds"] += time.perf_counter() - t
        t = time.perf_counter()
        for result in results:
            outcomes[result.event] = outcomes.get(result.event, 0) + 1
        _remember(memory, target, results, discount)
        if len(memory) >= rl.batch_size:
            for _ in episodes:
                losses.append(float(np.mean([step(*memory.sample(rl.batch_size, generator, rl.batch_replacement))
                                             for _ in range(rl.train_batches)])))
        if any((e + 1) % rl.target_update_interval == 0 for e in episodes):
            target.load_state_dict(net.state_dict())
        timing["learn_seconds"] += time.perf_counter() - t
        if rl.validation_cases and any((e + 1) % rl.evaluation_interval == 0 or e + 1 == rl.episodes
                                       for e in episodes):
            evaluate(episodes[-1] + 1)
    seconds = time.perf_counter() - t0
    return {"episodes": rl.episodes, "outcomes": outcomes, "losses": losses, "seconds": seconds,
            "memory": len(memory), "evaluations": selection.evaluations, "kept": selection.kept,
            "best_state": selection.best_state,
            "timing": {**{k: round(v, 1) for k, v in timing.items()}, "workers": rollouts.workers,
                       "episodes_per_round": episodes_per_round, "compile": compile,
                       "episodes_per_second": round(rl.episodes / seconds, 3)}}
