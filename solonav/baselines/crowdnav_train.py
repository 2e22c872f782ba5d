"""CrowdNav's training of the value networks (CADRL, LSTM-RL, SARL): imitation learning from ORCA, then RL.

Driven from the command line by ``solonav baselines train KIND`` (:mod:`solonav.cli.baselines`). As CrowdNav
(Chen et al., "Crowd-Robot Interaction", ICRA 2019) trains them:

- **Imitation learning** (:func:`collect_il_data`, :func:`fit_value_net`): ORCA-robot episodes (CrowdNav's IL
  policy, safety space 0.15, the robot invisible to the humans), kept only if they end in success or collision
  (as CrowdNav's explorer), each state's target the discounted return
  ``sum_t gamma^((t - i) * dt * v_pref) * r_t``; fitted with MSE by SGD (lr 0.01, momentum 0.9, batch 100).
  CADRL trains on one-human cases (CrowdNav's ``multiagent_training = False``), LSTM-RL and SARL on the crowd.
- **RL** (:func:`train_rl`): CrowdNav's trainer: epsilon-greedy exploration (0.5 -> 0.1 over 4000 episodes),
  replay memory, targets ``r + gamma^(dt * v_pref) * V_target(s')`` from a target network copied every 50
  episodes.

The rewards are CrowdNav's (:mod:`solonav.sim.crowdnav_reward`).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from solonav.baselines.crowdnav_rl import GAMMA, ValueNetworkPolicy
from solonav.baselines.joint_state import joint_state
from solonav.baselines.orca import ORCARobot
from solonav.baselines.value_nets import JOINT_STATE_DIM, VALUE_NETWORKS
from solonav.sim.crowdnav_reward import CROWDNAV_REWARD
from solonav.sim.robot import RobotConfig
from solonav.sim.scenarios import make_scene
from solonav.sim.social import DISCOMFORT_DIST
from solonav.sim.world import Event, World, WorldConfig
from solonav.utils.validation import check_positive


def step_reward(event: Event, min_gap: float, dt: float) -> float:
    """CrowdNav's environment reward for one simulator step (timeout 0), as the value networks were trained."""
    return CROWDNAV_REWARD.reward(event, min_gap, DISCOMFORT_DIST, dt)


# --- imitation learning -----------------------------------------------------------------------------------------
@dataclass
class Transitions:
    """Joint states ``(M, N, 13)`` with value targets ``(M,)``, plus episode outcomes."""

    states: torch.Tensor
    values: torch.Tensor
    outcomes: dict[str, int] = field(default_factory=dict)
    steps: int = 0


def discounted_values(rewards: Sequence[float], dt: float, v_pref: float, gamma: float = GAMMA) -> np.ndarray:
    """CrowdNav's IL targets: value of state i = sum over t >= i of ``gamma^((t - i) * dt * v_pref) * r_t``."""
    values = np.zeros(len(rewards))
    running = 0.0
    discount = gamma ** (dt * v_pref)
    for i in range(len(rewards) - 1, -1, -1):
        running = rewards[i] + discount * running
        values[i] = running
    return values


def il_world_config(visible: bool = False) -> WorldConfig:
    """CrowdNav's training world: a holonomic robot, invisible to the humans (env.config's default) or visible
    (``visible = true``, CrowdNav's setting for its visible rows)."""
    return WorldConfig(robot=RobotConfig(visible=visible))


def il_safety_space(config: WorldConfig | None) -> float:
    """The ORCA demonstrator's safety space: 0.15 m with the robot invisible, 0 with it visible (CrowdNav's
    ``train.py``: humans that see the robot make room themselves)."""
    return 0.0 if config is not None and config.robot.visible else 0.15


def collect_il_data(n_episodes: int, scenario: str = "circle_crossing", split: str = "train", start: int = 0,
                    config: WorldConfig | None = None, safety_space: float | None = None, gamma: float = GAMMA,
                    scenario_options: dict | None = None) -> Transitions:
    """Run the ORCA robot on ``n_episodes`` cases and return CrowdNav's IL transitions (success/collision only).
    ``safety_space`` defaults to CrowdNav's for the world's visibility (:func:`il_safety_space`)."""
    world = World(config or il_world_config())
    policy = ORCARobot(safety_space=il_safety_space(config) if safety_space is None else safety_space)
    states: list[torch.Tensor] = []
    values: list[np.ndarray] = []
    outcomes: dict[str, int] = {}
    steps = 0
    for index in range(start, start + n_episodes):
        observation = world.reset(make_scene(scenario, split, index, **(scenario_options or {})))
        policy.reset(world.episode_info())
        episode_states, rewards = [], []
        done, event = False, Event.NOTHING
        while not done:
            episode_states.append(joint_state(observation))
            result = world.step(policy.act(observation))
            event = result.event
            rewards.append(step_reward(event, result.min_gap, world.time_step))
            observation, done = result.observation, result.done
        outcomes[event.value] = outcomes.get(event.value, 0) + 1
        steps += len(rewards)
        if event in (Event.SUCCESS, Event.COLLISION):
            states.extend(episode_states)
            values.append(discounted_values(rewards, world.time_step, world.robot_config.v_pref, gamma))
    if not states:
        return Transitions(torch.zeros(0, 1, JOINT_STATE_DIM), torch.zeros(0), outcomes, steps)
    if len({tuple(state.shape) for state in states}) > 1:
        raise ValueError("IL episodes must all have the same number of humans (states are stacked)")
    return Transitions(torch.stack(states), torch.as_tensor(np.concatenate(values), dtype=torch.float32),
                       outcomes, steps)


class SGDStep:
    """One SGD step (momentum 0.9, CrowdNav's optimiser) on the MSE of ``net``'s values; returns the loss.

    ``compile=True`` runs the loss and its gradient through ``torch.compile`` (the same arithmetic, fused: about
    1.5x faster for SARL on CPU; the first steps pay the compilation, ~20 s).
    """

    def __init__(self, net: nn.Module, lr: float, momentum: float = 0.9, compile: bool = False) -> None:
        self.net = net
        self.optimizer = torch.optim.SGD(net.parameters(), lr=lr, momentum=momentum)

        def loss(states: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
            return nn.functional.mse_loss(net(states).squeeze(1), values)

        self.loss = torch.compile(loss, dynamic=False) if compile else loss

    def __call__(self, states: torch.Tensor, values: torch.Tensor) -> float:
        self.net.train()
        self.optimizer.zero_grad()
        loss = self.loss(states, values)
        loss.backward()
        self.optimizer.step()
        self.net.eval()
        return loss.item()


def fit_value_net(net: nn.Module, states: torch.Tensor, values: torch.Tensor, epochs: int = 50,
                  lr: float = 0.01, batch_size: int = 100, seed: int = 0, compile: bool = False) -> list[float]:
    """Fit ``net`` to ``values`` with MSE by SGD with momentum 0.9 (CrowdNav's trainer); per-epoch mean losses."""
    generator = torch.Generator().manual_seed(seed)
    step = SGDStep(net, lr, compile=compile)
    losses = []
    for _ in range(epochs):
        order = torch.randperm(len(states), generator=generator)
        total, count = 0.0, 0
        for start in range(0, len(states), batch_size):
            idx = order[start:start + batch_size]
            total += step(states[idx], values[idx]) * len(idx)
            count += len(idx)
        losses.append(total / max(count, 1))
    return losses


# --- reinforcement learning -------------------------------------------------------------------------------------
class ReplayMemory:
    """CrowdNav's replay memory of ``(joint state, value target)`` pairs, as preallocated tensors (a ring buffer).

    Every state must have the same number of humans (the first push fixes the shape); the oldest pairs are
    overwritten once ``capacity`` is reached.
    """

    def __init__(self, capacity: int = 100_000) -> None:
        self.capacity = int(check_positive("capacity", capacity))
        self.states: torch.Tensor | None = None
        self.values = torch.zeros(capacity)
        self.size = 0
        self.position = 0

    def __len__(self) -> int:
        return self.size

    def push(self, states: torch.Tensor, values: torch.Tensor) -> None:
        """Append ``states`` ``(M, N, 13)`` with their targets ``(M,)``."""
        if self.states is None:
            self.states = torch.zeros(self.capacity, *states.shape[1:])
        elif states.shape[1:] != self.states.shape[1:]:
            raise ValueError(f"replay memory holds states of shape {tuple(self.states.shape[1:])}, "
                             f"got {tuple(states.shape[1:])}")
        for start in range(0, len(states), self.capacity):
            chunk_s, chunk_v = states[start:start + self.capacity], values[start:start + self.capacity]
            idx = (self.position + torch.arange(len(chunk_s))) % self.capacity
            self.states[idx] = chunk_s
            self.values[idx] = chunk_v
            self.position = int((self.position + len(chunk_s)) % self.capacity)
            self.size = min(self.size + len(chunk_s), self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator, replacement: bool = True
               ) -> tuple[torch.Tensor, torch.Tensor]:
        """A uniform random batch, with replacement (default) or without, as CrowdNav's shuffled DataLoader draws
        each batch (``replacement=False``: ``batch_size`` distinct pairs, drawn again until no pair repeats)."""
        if self.states is None or self.size == 0:
            raise ValueError("cannot sample from an empty replay memory")
        if not replacement and batch_size > self.size:
            raise ValueError(f"cannot draw {batch_size} distinct pairs from a replay memory of {self.size}")
        while True:
            idx = torch.randint(self.size, (batch_size,), generator=generator)
            if replacement or len(torch.unique(idx)) == batch_size:
                return self.states[idx], self.values[idx]


@dataclass(frozen=True)
class RLConfig:
    """CrowdNav's ``train.config`` RL settings (its defaults, but the episode count, which is ours to choose)."""

    episodes: int = 10_000
    lr: float = 0.001
    train_batches: int = 100
    batch_size: int = 100
    capacity: int = 100_000
    target_update_interval: int = 50
    epsilon_start: float = 0.5
    epsilon_end: float = 0.1
    epsilon_decay: float = 4000
    evaluation_interval: int = 1000
    validation_cases: int = 100
    batch_replacement: bool = True  # False: each batch of distinct pairs, as CrowdNav's shuffled DataLoader


def epsilon_at(rl: RLConfig, episode: int) -> float:
    """CrowdNav's exploration rate at RL episode ``episode``: linear from start to end over ``epsilon_decay``."""
    if episode >= rl.epsilon_decay:
        return rl.epsilon_end
    return rl.epsilon_start + (rl.epsilon_end - rl.epsilon_start) / rl.epsilon_decay * episode


@torch.no_grad()
def td_targets(target: nn.Module, episodes: Sequence[torch.Tensor], rewards: Sequence[Sequence[float]],
               discount: float) -> list[torch.Tensor]:
    """CrowdNav's value targets ``r_t + discount * V_target(s_{t+1})`` of each episode (the last step: ``r``).

    ``episodes``: each episode's joint states ``(T + 1, N, 13)``, the last the state after the end; one
    target-network forward pass serves them all (grouped by the number of humans).
    """
    out: list[torch.Tensor | None] = [None] * len(episodes)
    groups: dict[int, list[int]] = {}
    for i, states in enumerate(episodes):
        groups.setdefault(states.shape[1], []).append(i)
    for members in groups.values():
        next_values = target(torch.cat([episodes[i][1:] for i in members])).squeeze(1)
        offset = 0
        for i in members:
            steps = len(episodes[i]) - 1
            values = torch.tensor(np.asarray(rewards[i]), dtype=torch.float32) \
                + discount * next_values[offset:offset + steps]
            values[-1] = float(rewards[i][-1])
            out[i] = values
            offset += steps
    return out  # type: ignore[return-value]


class ModelSelection:
    """Keeps the weights of ``net`` with the best validation result (success, then time) as they are added."""

    def __init__(self, net: nn.Module, t0: float, progress: Callable[[int, dict], None] | None = None,
                 checkpoint: Callable[[ModelSelection], None] | None = None) -> None:
        self.net = net
        self.t0 = t0
        self.progress = progress
        self.checkpoint = checkpoint
        self.evaluations: list[dict] = []
        self.best: tuple | None = None
        self.kept: dict | None = None
        self.best_state = copy.deepcopy(net.state_dict())

    def add(self, episode: int, validation: dict) -> dict:
        """Record ``validation`` (of the weights after ``episode`` RL episodes); keep the weights if best."""
        result = {"episode": episode, "seconds": round(time.perf_counter() - self.t0, 1), **validation}
        self.evaluations.append(result)
        score = (result["success"], -(result["time"] or math.inf))
        if self.best is None or score > self.best:
            self.best, self.kept = score, result
            self.best_state = copy.deepcopy(self.net.state_dict())
            result["best"] = True
        if self.progress is not None:
            self.progress(episode, result)
        if self.checkpoint is not None:
            self.checkpoint(self)
        return result


def run_value_episode(world: World, policy: ValueNetworkPolicy, scene, gamma: float = GAMMA,
                      ) -> tuple[list[torch.Tensor], list[float], Event, float]:
    """One episode of ``policy``: the joint states it saw (and the last), CrowdNav rewards, the end event, time."""
    policy.bind_world(world)
    observation = world.reset(scene)
    policy.reset(world.episode_info())
    states, rewards = [], []
    done, event = False, Event.NOTHING
    while not done:
        command = policy.act(observation)
        states.append(policy.last_state)
        result = world.step(command)
        event = result.event
        rewards.append(step_reward(event, result.min_gap, world.time_step))
        observation, done = result.observation, result.done
    states.append(joint_state(observation))
    return states, rewards, event, world.time


def validate(policy: ValueNetworkPolicy, n_cases: int = 100, scenario: str = "circle_crossing",
             config: WorldConfig | None = None, scenario_options: dict | None = None) -> dict:
    """Greedy episodes on the first ``n_cases`` validation cases: success/collision/timeout rates, mean time."""
    world = World(config or il_world_config())
    epsilon, policy.epsilon = policy.epsilon, 0.0
    ends = []
    for index in range(n_cases):
        _, _, event, seconds = run_value_episode(world, policy, make_scene(scenario, "val", index,
                                                                           **(scenario_options or {})))
        ends.append((event.value, seconds))
    policy.epsilon = epsilon
    return validation_summary(ends)


def validation_summary(ends: Sequence[tuple[str, float]]) -> dict:
    """Success/collision/timeout rates of episodes ending ``(event name, seconds)`` (any other end counts as a
    timeout) and the mean time of the successes (None without any)."""
    counts = {"success": 0, "collision": 0, "timeout": 0}
    times = []
    for event, seconds in ends:
        counts[event if event in counts else "timeout"] += 1
        if event == Event.SUCCESS.value:
            times.append(seconds)
    n_cases = len(ends)
    return {**{k: v / n_cases for k, v in counts.items()}, "time": float(np.mean(times)) if times else None,
            "cases": n_cases}


def train_rl(net: nn.Module, rl: RLConfig | None = None, scenario: str = "circle_crossing",
             config: WorldConfig | None = None, start: int = 0, gamma: float = GAMMA,
             memory: ReplayMemory | None = None, seed: int = 0, scenario_options: dict | None = None,
             lookahead: str = "oracle", progress: Callable[[int, dict], None] | None = None,
             checkpoint: Callable[[ModelSelection], None] | None = None) -> dict:
    """CrowdNav's RL phase on our simulator: epsilon-greedy episodes into replay, target-network TD updates.

    ``memory`` may hold the IL pairs, as CrowdNav keeps them. Each episode runs train case ``start + episode``
    (stored only if it ends in success or collision, CrowdNav's rule), then ``rl.train_batches`` SGD steps
    (momentum 0.9) on the replay memory; the target network is copied every ``rl.target_update_interval``
    episodes. Every ``rl.evaluation_interval`` episodes (and at the end) the greedy policy runs the validation
    cases (also once before the first episode); the weights with the best validation result (success, then
    time) are kept in the record's ``best_state``, that evaluation in ``kept``. For CADRL pass
    ``scenario_options=training_scenario_options("cadrl")`` (one human).
    """
    rl = rl or RLConfig()
    world = World(config or il_world_config())
    target = copy.deepcopy(net).eval()
    policy = ValueNetworkPolicy(net, seed=seed, lookahead=lookahead)
    step = SGDStep(net, rl.lr)
    memory = memory if memory is not None else ReplayMemory(rl.capacity)
    generator = torch.Generator().manual_seed(seed)
    discount = gamma ** (world.time_step * world.robot_config.v_pref)
    outcomes: dict[str, int] = {}
    losses: list[float] = []
    t0 = time.perf_counter()
    selection = ModelSelection(net, t0, progress, checkpoint)

    def evaluate(episode: int) -> None:
        selection.add(episode, validate(policy, rl.validation_cases, scenario, config, scenario_options))

    if rl.validation_cases:
        evaluate(0)  # the starting (IL) weights, as CrowdNav validates before RL
    for episode in range(rl.episodes):
        policy.epsilon = epsilon_at(rl, episode)
        net.eval()
        scene = make_scene(scenario, "train", start + episode, **(scenario_options or {}))
        states, rewards, event, _ = run_value_episode(world, policy, scene, gamma)
        outcomes[event.value] = outcomes.get(event.value, 0) + 1
        if event in (Event.SUCCESS, Event.COLLISION):
            episode_states = torch.stack(states)
            memory.push(episode_states[:-1], td_targets(target, [episode_states], [rewards], discount)[0])
        if len(memory) >= rl.batch_size:
            losses.append(float(np.mean([step(*memory.sample(rl.batch_size, generator, rl.batch_replacement))
                                         for _ in range(rl.train_batches)])))
        if (episode + 1) % rl.target_update_interval == 0:
            target.load_state_dict(net.state_dict())
        if rl.validation_cases and ((episode + 1) % rl.evaluation_interval == 0 or episode + 1 == rl.episodes):
            evaluate(episode + 1)
    return {"episodes": rl.episodes, "outcomes": outcomes, "losses": losses,
            "seconds": time.perf_counter() - t0, "memory": len(memory), "evaluations": selection.evaluations,
            "kept": selection.kept, "best_state": selection.best_state}


def training_scenario_options(kind: str) -> dict:
    """Scenario options for training ``kind``: one human where the network's registration says it is not trained
    on the crowd (CADRL: CrowdNav's ``multiagent_training = False``)."""
    return {} if VALUE_NETWORKS.info(kind)["multiagent_training"] else {"human_num": 1}
