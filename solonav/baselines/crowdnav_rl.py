"""CrowdNav's value-based robot policies (CADRL, LSTM-RL, SARL): joint state, 81 actions, one-step lookahead.

As CrowdNav (Chen et al., "Crowd-Robot Interaction", ICRA 2019) defines them:

- **Joint state** (:func:`rotate`): CrowdNav's full state, robot ``px, py, vx, vy, radius, gx, gy, v_pref, theta``
  and per human ``px, py, vx, vy, radius``, turned into the robot-centred frame with x toward the goal. Robot
  features (6): distance to goal ``dg``, ``v_pref``, ``theta`` (heading relative to the goal direction for a
  unicycle robot, 0 for a holonomic one, as CrowdNav), ``radius``, ``vx``, ``vy`` (rotated). Per-human features
  (7): relative position ``px1, py1`` and velocity ``vx1, vy1`` (rotated), ``radius1``, centre distance ``da``,
  combined radius ``radius_sum``. A state is ``(N, 13)``: one row per human, the robot's 6 features repeated.
- **Actions** (:func:`action_space`): stop plus 5 exponentially spaced speeds ``(exp(i/5) - 1) / (e - 1) * v_pref``
  (i = 1..5) times 16 headings in ``[0, 2 pi)`` (holonomic) or 16 rotations in ``[-pi/4, pi/4]`` (unicycle),
  81 in all, in CrowdNav's order (rotation outer, speed inner).
- **Lookahead** (:class:`ValueNetworkPolicy`): every action is scored as ``reward + gamma^(dt * v_pref) * V(s')``
  with gamma 0.9, the robot propagated by the action and the humans by constant velocity; the reward is
  CrowdNav's ``compute_reward`` at the end positions (collision -0.25, goal 1, discomfort
  ``(d - 0.2) * 0.5 * dt`` within 0.2 m). This is CrowdNav's ``query_env = False`` mode: CrowdNav's default
  instead queried the simulator as an oracle for the humans' next states. All 81 actions go through the network in
  one batched forward pass.
- **Imitation learning** (:func:`collect_il_data`, :func:`fit_value_net`): ORCA-robot episodes (CrowdNav's IL
  policy, safety space 0.15, the robot invisible to the humans), kept only if they end in success or collision
  (as CrowdNav's explorer), each state's target the discounted return
  ``sum_t gamma^((t - i) * dt * v_pref) * r_t``; fitted with MSE by SGD (lr 0.01, momentum 0.9, batch 100).
  CADRL trains on one-human cases (CrowdNav's ``multiagent_training = False``), LSTM-RL and SARL on the crowd.
- **RL** (:func:`train_rl`): CrowdNav's trainer: epsilon-greedy exploration (0.5 -> 0.1 over 4000 episodes),
  replay memory, targets ``r + gamma^(dt * v_pref) * V_target(s')`` from a target network copied every 50
  episodes.

Weights are saved as a plain ``state_dict`` (:func:`save_value_net`) with a JSON record beside them and loaded with
``torch.load(weights_only=True)`` (:func:`load_value_net`).
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from solonav.baselines.orca import ORCARobot
from solonav.baselines.value_nets import JOINT_STATE_DIM, NETWORKS, make_value_net
from solonav.sim.robot import ActionVW, ActionXY, Command, RobotConfig
from solonav.sim.scenarios import make_scene
from solonav.sim.world import EpisodeInfo, Event, Observation, World, WorldConfig
from solonav.utils.io import atomic_write_bytes, atomic_write_text
from solonav.utils.validation import ConfigError, check_in, check_positive
from solonav.utils.weights import load_state_into, load_weights_file

GAMMA = 0.9
SPEED_SAMPLES = 5
ROTATION_SAMPLES = 16
SUCCESS_REWARD = 1.0
COLLISION_PENALTY = -0.25
DISCOMFORT_DIST = 0.2
DISCOMFORT_PENALTY_FACTOR = 0.5
# CrowdNav's ``multiagent_training``: CADRL is trained with one human (and valued as the minimum over pairs in a
# crowd), LSTM-RL and SARL with the full crowd.
MULTIAGENT_TRAINING = {"cadrl": False, "lstm_rl": True, "sarl": True}
LOOKAHEADS = ("cv", "oracle")
FAR_HUMAN_DISTANCE = 100.0  # a virtual, still human this far behind the robot stands in for an empty crowd


# --- joint state ------------------------------------------------------------------------------------------------
def rotate(self_state: torch.Tensor, human_states: torch.Tensor, kinematics: str = "holonomic") -> torch.Tensor:
    """CrowdNav's ``rotate``: full states to robot-centred joint states.

    ``self_state`` ``(B, 9)``: px, py, vx, vy, radius, gx, gy, v_pref, theta. ``human_states`` ``(B, N, 5)``:
    px, py, vx, vy, radius. Returns ``(B, N, 13)``: dg, v_pref, theta, radius, vx, vy, px1, py1, vx1, vy1,
    radius1, da, radius_sum.
    """
    b, n = human_states.shape[:2]
    s = self_state.unsqueeze(1).expand(b, n, 9)
    h = human_states
    dx, dy = s[..., 5] - s[..., 0], s[..., 6] - s[..., 1]
    rot = torch.atan2(dy, dx)
    cos, sin = torch.cos(rot), torch.sin(rot)
    dg = torch.hypot(dx, dy)
    vx = s[..., 2] * cos + s[..., 3] * sin
    vy = s[..., 3] * cos - s[..., 2] * sin
    theta = s[..., 8] - rot if kinematics == "unicycle" else torch.zeros_like(dg)
    rx, ry = h[..., 0] - s[..., 0], h[..., 1] - s[..., 1]
    px1 = rx * cos + ry * sin
    py1 = ry * cos - rx * sin
    vx1 = h[..., 2] * cos + h[..., 3] * sin
    vy1 = h[..., 3] * cos - h[..., 2] * sin
    da = torch.hypot(rx, ry)
    return torch.stack([dg, s[..., 7], theta, s[..., 4], vx, vy, px1, py1, vx1, vy1, h[..., 4], da,
                        s[..., 4] + h[..., 4]], dim=-1)


def full_states(observation: Observation) -> tuple[np.ndarray, np.ndarray]:
    """CrowdNav's full state of the robot ``(9,)`` and observable states of the humans ``(N, 5)``."""
    r, hs = observation.robot, observation.humans
    self_state = np.array([r.position[0], r.position[1], r.velocity[0], r.velocity[1], r.radius, r.goal[0],
                           r.goal[1], r.v_pref, r.heading], dtype=float)
    humans = np.concatenate([hs.positions.reshape(-1, 2), hs.velocities.reshape(-1, 2),
                             np.asarray(hs.radii, dtype=float).reshape(-1, 1)], axis=1)
    if len(humans) == 0:
        humans = _virtual_human(self_state)
    return self_state, humans


def _virtual_human(self_state: np.ndarray) -> np.ndarray:
    """One still human far behind the robot (networks need N >= 1; CrowdNav always had humans)."""
    direction = self_state[5:7] - self_state[0:2]
    norm = float(np.hypot(*direction))
    unit = direction / norm if norm > 1e-9 else np.array([1.0, 0.0])
    pos = self_state[0:2] - FAR_HUMAN_DISTANCE * unit
    return np.array([[pos[0], pos[1], 0.0, 0.0, 0.3]])


def joint_state(observation: Observation) -> torch.Tensor:
    """The observation's rotated joint state, ``(N, 13)`` float32."""
    self_state, humans = full_states(observation)
    s = torch.as_tensor(self_state, dtype=torch.float64).unsqueeze(0)
    h = torch.as_tensor(humans, dtype=torch.float64).unsqueeze(0)
    return rotate(s, h, observation.robot.kinematics)[0].float()


# --- actions ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ActionSpace:
    """The 81 actions: ``speeds`` and ``rotations`` (heading in world frame, or heading change) per action."""

    kinematics: str
    speeds: np.ndarray  # (A,)
    rotations: np.ndarray  # (A,)

    def __len__(self) -> int:
        return len(self.speeds)

    def command(self, index: int, dt: float) -> Command:
        """The simulator command of action ``index`` (a unicycle turns by ``rotation`` over one step)."""
        v, r = float(self.speeds[index]), float(self.rotations[index])
        if self.kinematics == "holonomic":
            return ActionXY(v * math.cos(r), v * math.sin(r))
        return ActionVW(v, r / dt)


def action_space(v_pref: float, kinematics: str = "holonomic", speed_samples: int = SPEED_SAMPLES,
                 rotation_samples: int = ROTATION_SAMPLES) -> ActionSpace:
    """CrowdNav's ``build_action_space``: stop, then (rotation, speed) pairs, rotation outer."""
    speeds = [(math.exp((i + 1) / speed_samples) - 1) / (math.e - 1) * v_pref for i in range(speed_samples)]
    if kinematics == "holonomic":
        rotations = np.linspace(0, 2 * np.pi, rotation_samples, endpoint=False)
    elif kinematics == "unicycle":
        rotations = np.linspace(-np.pi / 4, np.pi / 4, rotation_samples)
    else:
        raise ValueError(f"kinematics must be holonomic or unicycle, got {kinematics!r}")
    rot = np.repeat(rotations, speed_samples)
    spd = np.tile(np.array(speeds), rotation_samples)
    return ActionSpace(kinematics, np.concatenate([[0.0], spd]), np.concatenate([[0.0], rot]))


# --- reward -----------------------------------------------------------------------------------------------------
def lookahead_reward(robot_pos: torch.Tensor, goal: torch.Tensor, robot_radius: float, human_pos: torch.Tensor,
                     human_radii: torch.Tensor, dt: float) -> torch.Tensor:
    """CrowdNav's ``compute_reward`` at the end positions, for ``A`` candidate robot positions ``(A, 2)``."""
    gaps = torch.cdist(robot_pos, human_pos) - robot_radius - human_radii.unsqueeze(0)  # (A, N)
    dmin = gaps.min(dim=1).values
    reaching = torch.linalg.norm(robot_pos - goal, dim=1) < robot_radius
    reward = torch.where(dmin < DISCOMFORT_DIST, (dmin - DISCOMFORT_DIST) * DISCOMFORT_PENALTY_FACTOR * dt,
                         torch.zeros_like(dmin))
    reward = torch.where(reaching, torch.full_like(dmin, SUCCESS_REWARD), reward)
    return torch.where((gaps < 0).any(dim=1), torch.full_like(dmin, COLLISION_PENALTY), reward)


def step_reward(event: Event, min_gap: float, dt: float) -> float:
    """CrowdNav's environment reward for one simulator step (timeout 0)."""
    if event is Event.COLLISION:
        return COLLISION_PENALTY
    if event is Event.SUCCESS:
        return SUCCESS_REWARD
    if event is Event.DISCOMFORT:
        return (min_gap - DISCOMFORT_DIST) * DISCOMFORT_PENALTY_FACTOR * dt
    return 0.0


# --- the policy -------------------------------------------------------------------------------------------------
class ValueNetworkPolicy:
    """A CrowdNav value-network policy: one-step lookahead over the 81 actions.

    ``lookahead="cv"`` propagates the humans by constant velocity (CrowdNav's ``query_env = False``, what a real
    robot can do); ``"oracle"`` asks the simulator where they will be (CrowdNav's default ``query_env = True``,
    through :meth:`World.peek_human_velocities`; needs :meth:`bind_world`).

    ``epsilon`` > 0 explores (a uniformly random action with that probability), as CrowdNav's training phase.
    After each ``act``, ``last_state`` holds the observation's joint state and ``last_values`` the 81 scores.
    """

    def __init__(self, net: nn.Module, kind: str | None = None, gamma: float = GAMMA, epsilon: float = 0.0,
                 seed: int = 0, lookahead: str = "cv") -> None:
        check_in("lookahead", lookahead, LOOKAHEADS)
        self.net = net
        self.kind = kind or getattr(net, "kind", "value")
        self.lookahead = lookahead
        self.name = self.kind if lookahead == "cv" else f"{self.kind}-oracle"
        self.gamma = gamma
        self.epsilon = epsilon
        self.rng = np.random.default_rng(seed)
        self.info: EpisodeInfo | None = None
        self.actions: ActionSpace | None = None
        self.world: World | None = None
        self.last_state: torch.Tensor | None = None
        self.last_values: torch.Tensor | None = None
        self.last_action: int | None = None

    def bind_world(self, world: World) -> None:
        """Give the ``oracle`` lookahead the simulator to query (CrowdNav's ``set_env``); the runner calls it."""
        self.world = world

    def reset(self, info: EpisodeInfo) -> None:
        if self.lookahead == "oracle" and self.world is None:
            raise RuntimeError("the oracle lookahead needs the simulator: call bind_world(world) first")
        self.info = info
        self.actions = action_space(info.robot.v_pref, info.robot.kinematics)

    def act(self, observation: Observation) -> Command:
        if self.info is None or self.actions is None:
            raise RuntimeError(f"{type(self).__name__}.act called before reset")
        dt = self.info.time_step
        robot = observation.robot
        self.last_state = joint_state(observation)
        if float(np.linalg.norm(robot.position - robot.goal)) < robot.radius:  # CrowdNav: stop at the goal
            self.last_action = 0
            return self.actions.command(0, dt)
        if self.epsilon > 0 and self.rng.random() < self.epsilon:
            self.last_action = int(self.rng.integers(len(self.actions)))
            return self.actions.command(self.last_action, dt)
        values = self.action_values(observation)
        self.last_values = values
        self.last_action = int(torch.argmax(values))
        return self.actions.command(self.last_action, dt)

    @torch.no_grad()
    def action_values(self, observation: Observation) -> torch.Tensor:
        """``reward + gamma^(dt * v_pref) * V(s')`` for all actions, ``(A,)``, in one forward pass."""
        assert self.info is not None and self.actions is not None
        dt = self.info.time_step
        self_state, humans = full_states(observation)
        s = torch.as_tensor(self_state, dtype=torch.float64)
        h = torch.as_tensor(humans, dtype=torch.float64)
        speeds = torch.as_tensor(self.actions.speeds, dtype=torch.float64)
        rotations = torch.as_tensor(self.actions.rotations, dtype=torch.float64)
        kinematics = observation.robot.kinematics
        if kinematics == "holonomic":
            theta = torch.full_like(speeds, float(s[8]))
            heading = rotations
        else:
            theta = s[8] + rotations
            heading = theta
        vel = torch.stack([speeds * torch.cos(heading), speeds * torch.sin(heading)], dim=1)  # (A, 2)
        pos = s[0:2].unsqueeze(0) + vel * dt
        n_actions = len(speeds)
        next_self = torch.cat([pos, vel, s[4:8].expand(n_actions, 4), theta.unsqueeze(1)], dim=1)
        if self.lookahead == "oracle" and len(observation.humans):
            assert self.world is not None
            velocity = torch.as_tensor(self.world.peek_human_velocities(), dtype=torch.float64)
        else:
            velocity = h[:, 2:4]  # constant velocity
        next_humans = torch.cat([h[:, 0:2] + velocity * dt, velocity, h[:, 4:5]], dim=1)
        reward = lookahead_reward(pos, s[5:7].unsqueeze(0), float(s[4]), next_humans[:, 0:2], next_humans[:, 4], dt)
        states = rotate(next_self, next_humans.unsqueeze(0).expand(n_actions, -1, -1), kinematics).float()
        next_values = self.net(states).squeeze(1).double()
        return reward + self.gamma ** (dt * float(s[7])) * next_values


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


def il_world_config() -> WorldConfig:
    """CrowdNav's IL setting: holonomic robot invisible to the humans (env.config defaults)."""
    return WorldConfig(robot=RobotConfig(visible=False))


def collect_il_data(n_episodes: int, scenario: str = "circle_crossing", split: str = "train", start: int = 0,
                    config: WorldConfig | None = None, safety_space: float = 0.15, gamma: float = GAMMA,
                    scenario_options: dict | None = None) -> Transitions:
    """Run the ORCA robot on ``n_episodes`` cases and return CrowdNav's IL transitions (success/collision only)."""
    world = World(config or il_world_config())
    policy = ORCARobot(safety_space=safety_space)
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


def fit_value_net(net: nn.Module, states: torch.Tensor, values: torch.Tensor, epochs: int = 50,
                  lr: float = 0.01, batch_size: int = 100, seed: int = 0) -> list[float]:
    """Fit ``net`` to ``values`` with MSE by SGD with momentum 0.9 (CrowdNav's trainer); per-epoch mean losses."""
    generator = torch.Generator().manual_seed(seed)
    optimizer = torch.optim.SGD(net.parameters(), lr=lr, momentum=0.9)
    criterion = nn.MSELoss()
    losses = []
    net.train()
    for _ in range(epochs):
        order = torch.randperm(len(states), generator=generator)
        total, count = 0.0, 0
        for start in range(0, len(states), batch_size):
            idx = order[start:start + batch_size]
            optimizer.zero_grad()
            loss = criterion(net(states[idx]).squeeze(1), values[idx])
            loss.backward()
            optimizer.step()
            total += loss.item() * len(idx)
            count += len(idx)
        losses.append(total / max(count, 1))
    net.eval()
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

    def sample(self, batch_size: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """A uniform random batch (with replacement)."""
        if self.states is None or self.size == 0:
            raise ValueError("cannot sample from an empty replay memory")
        idx = torch.randint(self.size, (batch_size,), generator=generator)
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
    counts = {"success": 0, "collision": 0, "timeout": 0}
    times = []
    for index in range(n_cases):
        _, _, event, seconds = run_value_episode(world, policy, make_scene(scenario, "val", index,
                                                                           **(scenario_options or {})))
        key = event.value if event.value in counts else "timeout"
        counts[key] += 1
        if event is Event.SUCCESS:
            times.append(seconds)
    policy.epsilon = epsilon
    return {**{k: v / n_cases for k, v in counts.items()}, "time": float(np.mean(times)) if times else None,
            "cases": n_cases}


def train_rl(net: nn.Module, rl: RLConfig | None = None, scenario: str = "circle_crossing",
             config: WorldConfig | None = None, start: int = 0, gamma: float = GAMMA,
             memory: ReplayMemory | None = None, seed: int = 0, scenario_options: dict | None = None,
             lookahead: str = "oracle", progress: Callable[[int, dict], None] | None = None) -> dict:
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
    optimizer = torch.optim.SGD(net.parameters(), lr=rl.lr, momentum=0.9)
    criterion = nn.MSELoss()
    memory = memory if memory is not None else ReplayMemory(rl.capacity)
    generator = torch.Generator().manual_seed(seed)
    discount = gamma ** (world.time_step * world.robot_config.v_pref)
    outcomes: dict[str, int] = {}
    losses: list[float] = []
    evaluations: list[dict] = []
    best: tuple | None = None
    kept: dict | None = None
    best_state = copy.deepcopy(net.state_dict())
    t0 = time.perf_counter()

    def evaluate(episode: int) -> None:
        nonlocal best, best_state, kept
        result = {"episode": episode, "seconds": round(time.perf_counter() - t0, 1),
                  **validate(policy, rl.validation_cases, scenario, config, scenario_options)}
        evaluations.append(result)
        score = (result["success"], -(result["time"] or math.inf))
        if best is None or score > best:
            best, kept = score, result
            best_state = copy.deepcopy(net.state_dict())
            result["best"] = True
        if progress is not None:
            progress(episode, result)

    if rl.validation_cases:
        evaluate(0)  # the starting (IL) weights, as CrowdNav validates before RL
    for episode in range(rl.episodes):
        policy.epsilon = (rl.epsilon_end if episode >= rl.epsilon_decay else
                          rl.epsilon_start + (rl.epsilon_end - rl.epsilon_start) / rl.epsilon_decay * episode)
        net.eval()
        scene = make_scene(scenario, "train", start + episode, **(scenario_options or {}))
        states, rewards, event, _ = run_value_episode(world, policy, scene, gamma)
        outcomes[event.value] = outcomes.get(event.value, 0) + 1
        if event in (Event.SUCCESS, Event.COLLISION):
            with torch.no_grad():
                next_values = target(torch.stack(states[1:])).squeeze(1)
            targets = torch.as_tensor(rewards, dtype=torch.float32) + discount * next_values
            targets[-1] = rewards[-1]
            memory.push(torch.stack(states[:-1]), targets)
        if len(memory) >= rl.batch_size:
            net.train()
            total = 0.0
            for _ in range(rl.train_batches):
                batch_states, batch_values = memory.sample(rl.batch_size, generator)
                optimizer.zero_grad()
                loss = criterion(net(batch_states).squeeze(1), batch_values)
                loss.backward()
                optimizer.step()
                total += loss.item()
            losses.append(total / rl.train_batches)
            net.eval()
        if (episode + 1) % rl.target_update_interval == 0:
            target.load_state_dict(net.state_dict())
        if rl.validation_cases and ((episode + 1) % rl.evaluation_interval == 0 or episode + 1 == rl.episodes):
            evaluate(episode + 1)
    return {"episodes": rl.episodes, "outcomes": outcomes, "losses": losses,
            "seconds": time.perf_counter() - t0, "memory": len(memory), "evaluations": evaluations,
            "kept": kept, "best_state": best_state}


def _rl_phase(net: nn.Module, rl: RLConfig, start: int, memory: ReplayMemory, seed: int, scenario_options: dict,
              lookahead: str, say: Callable[[str], None]) -> dict:
    """One RL phase of :func:`train_baseline` or :func:`continue_training`: run it, keep the best weights in
    ``net``, and return the phase's record (losses averaged per 100 episodes)."""
    def progress(episode: int, result: dict) -> None:
        say(f"RL episode {episode}/{rl.episodes}: val success {result['success']:.2f} collision "
            f"{result['collision']:.2f} time {result['time']} ({result['seconds']:.0f} s)")

    run = train_rl(net, rl, start=start, memory=memory, seed=seed, scenario_options=scenario_options,
                   lookahead=lookahead, progress=progress)
    net.load_state_dict(run.pop("best_state"))
    losses = run.pop("losses")
    return {**run, "config": rl.__dict__, "lookahead": lookahead, "cases": [start, start + rl.episodes],
            "losses_every_100": [round(float(np.mean(losses[i:i + 100])), 6) for i in range(0, len(losses), 100)]}


# --- saving -----------------------------------------------------------------------------------------------------
def save_value_net(net: nn.Module, path: str | Path, record: dict | None = None) -> Path:
    """Save ``net``'s plain ``state_dict`` to ``path`` and a JSON record (kind, training details) beside it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    torch.save(net.state_dict(), buffer)
    atomic_write_bytes(path, buffer.getvalue())
    meta = {"kind": getattr(net, "kind", None), **(record or {})}
    atomic_write_text(path.with_suffix(".json"), json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return path


def load_value_net(path: str | Path, kind: str | None = None) -> nn.Module:
    """Load a network saved by :func:`save_value_net` (``weights_only=True``); ``kind`` from its record by default."""
    path = Path(path)
    state_dict = load_weights_file(path, "value network")
    if kind is None:
        record_file = path.with_suffix(".json")
        try:
            kind = json.loads(record_file.read_text())["kind"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ConfigError(f"{record_file}: no readable record naming the network kind of {path.name} "
                              f"({type(exc).__name__}: {exc})") from None
    if kind not in NETWORKS:
        raise ConfigError(f"{path}: value network kind must be one of {sorted(NETWORKS)}, got {kind!r}")
    net = make_value_net(kind)
    load_state_into(net, state_dict, path, f"{kind} value network")
    return net.eval()


def training_scenario_options(kind: str) -> dict:
    """Scenario options for training ``kind``: one human for CADRL (CrowdNav's single-agent training)."""
    if kind not in MULTIAGENT_TRAINING:
        raise ValueError(f"value network kind must be one of {sorted(MULTIAGENT_TRAINING)}, got {kind!r}")
    return {} if MULTIAGENT_TRAINING[kind] else {"human_num": 1}


SHIPPED_DIR = Path(__file__).resolve().parent.parent / "data" / "models" / "baselines"


def shipped_weights(kind: str) -> Path:
    """The shipped weights of ``kind`` (``solonav/data/models/baselines/<kind>.pt``, record beside it)."""
    training_scenario_options(kind)  # names the valid kinds
    path = SHIPPED_DIR / f"{kind}.pt"
    if not path.is_file():
        raise ConfigError(f"no shipped {kind} weights at {path}; train them with "
                          f"`python -m solonav.baselines.crowdnav_rl {kind} --out {path}`")
    return path


def value_network_policy(weights: str | Path | None = None, epsilon: float = 0.0, seed: int = 0,
                         lookahead: str = "cv", kind: str | None = None) -> ValueNetworkPolicy:
    """A :class:`ValueNetworkPolicy` on the network saved at ``weights`` (default: the shipped ``kind``)."""
    if weights is None:
        if kind is None:
            raise ConfigError("value_network_policy needs weights or a kind (cadrl, lstm_rl, sarl)")
        weights = shipped_weights(kind)
    net = load_value_net(weights)
    if kind is not None and getattr(net, "kind", kind) != kind:
        raise ConfigError(f"{weights} holds a {net.kind} network, not {kind}")
    return ValueNetworkPolicy(net, getattr(net, "kind", None), epsilon=epsilon, seed=seed, lookahead=lookahead)


def sarl_policy(lookahead: str = "cv", weights: str | Path | None = None) -> ValueNetworkPolicy:
    """The shipped SARL (for ``solonav.policies``)."""
    return value_network_policy(weights, lookahead=lookahead, kind="sarl")


def lstm_rl_policy(lookahead: str = "cv", weights: str | Path | None = None) -> ValueNetworkPolicy:
    """The shipped LSTM-RL (for ``solonav.policies``)."""
    return value_network_policy(weights, lookahead=lookahead, kind="lstm_rl")


def cadrl_policy(lookahead: str = "cv", weights: str | Path | None = None) -> ValueNetworkPolicy:
    """The shipped CADRL (for ``solonav.policies``)."""
    return value_network_policy(weights, lookahead=lookahead, kind="cadrl")


def train_il(kind: str, out: str | Path | None = None, n_episodes: int = 300, epochs: int = 50,
             lr: float = 0.01, seed: int = 0) -> tuple[nn.Module, dict]:
    """Imitation-learn a ``kind`` network from ``n_episodes`` ORCA train cases; save it to ``out`` if given."""
    net, record, _ = train_baseline(kind, out, il_episodes=n_episodes, il_epochs=epochs, il_lr=lr, seed=seed,
                                    rl=None)
    return net, record


def train_baseline(kind: str, out: str | Path | None = None, il_episodes: int = 3000, il_epochs: int = 50,
                   il_lr: float = 0.01, rl: RLConfig | None = RLConfig(), lookahead: str = "oracle",
                   seed: int = 0, log: Callable[[str], None] | None = None,
                   ) -> tuple[nn.Module, dict, ReplayMemory]:
    """CrowdNav's whole training of a ``kind`` network: IL from ORCA episodes, then RL (``rl=None``: IL only).

    IL runs train cases ``0 .. il_episodes - 1``, RL the cases after them, so no case is seen twice. CADRL's cases
    have one human (CrowdNav's ``multiagent_training = False``), the others CrowdNav's five; the robot is
    holonomic and invisible (CrowdNav's ``env.config``). The saved weights are RL's best on validation (success
    rate, then time, every ``rl.evaluation_interval`` episodes), the record says which.
    """
    say = log or (lambda message: None)
    torch.manual_seed(seed)
    net = make_value_net(kind)
    options = training_scenario_options(kind)
    t0 = time.perf_counter()
    data = collect_il_data(il_episodes, scenario_options=options)
    collect_seconds = time.perf_counter() - t0
    say(f"IL data: {len(data.states)} transitions from {il_episodes} ORCA episodes {data.outcomes} "
        f"({collect_seconds:.0f} s)")
    t1 = time.perf_counter()
    losses = fit_value_net(net, data.states, data.values, epochs=il_epochs, lr=il_lr, seed=seed)
    fit_seconds = time.perf_counter() - t1
    say(f"IL fit: {il_epochs} epochs, MSE {losses[0]:.4f} -> {losses[-1]:.4f} ({fit_seconds:.0f} s)")
    record: dict = {
        "kind": kind, "seed": seed, "scenario": "circle_crossing", "scenario_options": options,
        "world": "holonomic robot, invisible to the humans, ORCA humans (CrowdNav env.config)",
        "torch_threads": torch.get_num_threads(), "torch": torch.__version__,
        "imitation_learning": {
            "demonstrator": "orca (safety_space 0.15, robot invisible)", "split": "train",
            "cases": [0, il_episodes], "epochs": il_epochs, "lr": il_lr, "transitions": len(data.states),
            "outcomes": data.outcomes, "collect_seconds": round(collect_seconds, 2),
            "fit_seconds": round(fit_seconds, 2), "losses": [round(loss, 6) for loss in losses]},
    }
    command = (f"python -m solonav.baselines.crowdnav_rl {kind} --il-episodes {il_episodes} "
               f"--il-epochs {il_epochs} --seed {seed}")
    capacity = rl.capacity if rl is not None else RLConfig().capacity
    memory = ReplayMemory(capacity)
    if len(data.states):
        memory.push(data.states, data.values)  # CrowdNav keeps the IL pairs in the replay memory
    if rl is not None and rl.episodes > 0:
        record["reinforcement_learning"] = _rl_phase(net, rl, il_episodes, memory, seed, options, lookahead, say)
        command += (f" --rl-episodes {rl.episodes} --epsilon-decay {rl.epsilon_decay:g} "
                    f"--evaluation-interval {rl.evaluation_interval} --validation-cases {rl.validation_cases} "
                    f"--lookahead {lookahead}")
    else:
        command += " --rl-episodes 0"
    record["command"] = command
    if out is not None:
        save_value_net(net, out, record)
    return net.eval(), record, memory


def continue_training(weights: str | Path, out: str | Path | None, rl: RLConfig, lookahead: str = "oracle",
                      seed: int = 0, log: Callable[[str], None] | None = None) -> tuple[nn.Module, dict]:
    """More RL from saved weights, on the training cases after those the earlier phases used.

    The replay memory starts empty (the earlier run's is not saved); the first validation scores the starting
    weights, so the kept weights are never worse on validation than those given. The record is the earlier one
    with this phase appended under ``continued``.
    """
    say = log or (lambda message: None)
    weights = Path(weights)
    record = json.loads(weights.with_suffix(".json").read_text())
    kind = record["kind"]
    phases = [record["reinforcement_learning"], *record.get("continued", [])]
    start = int(phases[-1]["cases"][1])
    torch.manual_seed(seed)
    net = load_value_net(weights, kind)

    phase = _rl_phase(net, rl, start, ReplayMemory(rl.capacity), seed, training_scenario_options(kind), lookahead,
                      say)
    phase["from_sha256"] = hashlib.sha256(weights.read_bytes()).hexdigest()
    record.setdefault("continued", []).append(phase)
    record["command"] += (f" && python -m solonav.baselines.crowdnav_rl {kind} --continue-from {weights.name} "
                          f"--rl-episodes {rl.episodes} --epsilon-start {rl.epsilon_start:g} "
                          f"--epsilon-decay {rl.epsilon_decay:g} --evaluation-interval {rl.evaluation_interval} "
                          f"--validation-cases {rl.validation_cases} --lookahead {lookahead}")
    if out is not None:
        save_value_net(net, out, {k: v for k, v in record.items() if k != "kind"})
    return net.eval(), record


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description="Train a CrowdNav value network: IL from ORCA, then RL.")
    parser.add_argument("kind", choices=["cadrl", "lstm_rl", "sarl"])
    parser.add_argument("--il-episodes", type=int, default=3000)
    parser.add_argument("--il-epochs", type=int, default=50)
    parser.add_argument("--il-lr", type=float, default=0.01)
    parser.add_argument("--rl-episodes", type=int, default=10_000, help="0: imitation learning only")
    parser.add_argument("--epsilon-start", type=float, default=0.5)
    parser.add_argument("--epsilon-decay", type=float, default=4000)
    parser.add_argument("--continue-from", default=None, metavar="WEIGHTS",
                        help="more RL from these weights (no IL); their record is extended")
    parser.add_argument("--evaluation-interval", type=int, default=1000)
    parser.add_argument("--validation-cases", type=int, default=100, help="validation cases per evaluation")
    parser.add_argument("--lookahead", choices=LOOKAHEADS, default="oracle",
                        help="how RL's lookahead moves the humans (CrowdNav trained with the oracle)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=None, help="weights file (.pt); a .json record is written beside it")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    rl = RLConfig(episodes=args.rl_episodes, epsilon_start=args.epsilon_start, epsilon_decay=args.epsilon_decay,
                  evaluation_interval=args.evaluation_interval, validation_cases=args.validation_cases)
    log = lambda m: print(m, flush=True)  # noqa: E731
    if args.continue_from:
        _, record = continue_training(args.continue_from, args.out, rl, args.lookahead, args.seed, log)
        print(json.dumps({"command": record["command"], "kept": record["continued"][-1]["kept"]}, indent=2))
        return 0
    _, record, _ = train_baseline(args.kind, args.out, args.il_episodes, args.il_epochs, args.il_lr, rl,
                                  args.lookahead, args.seed, log=log)
    summary = {k: v for k, v in record.items() if k not in ("imitation_learning", "reinforcement_learning")}
    summary["kept"] = record.get("reinforcement_learning", {}).get("kept")
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
