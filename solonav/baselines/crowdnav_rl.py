"""CrowdNav's value-network robot policies (CADRL, LSTM-RL, SARL): one-step lookahead over the 81 actions.

As CrowdNav (Chen et al., "Crowd-Robot Interaction", ICRA 2019) defines it (the joint state and the actions are in
:mod:`solonav.baselines.joint_state`, the networks in :mod:`solonav.baselines.value_nets`, their training in
:mod:`solonav.baselines.crowdnav_train`):

- **Lookahead** (:class:`ValueNetworkPolicy`): every action is scored as ``reward + gamma^(dt * v_pref) * V(s')``
  with gamma 0.9, the robot propagated by the action and the humans by constant velocity; the reward is
  CrowdNav's ``compute_reward`` at the end positions (collision -0.25, goal 1, discomfort
  ``(d - 0.2) * 0.5 * dt`` within 0.2 m). This is CrowdNav's ``query_env = False`` mode: CrowdNav's default
  instead queried the simulator as an oracle for the humans' next states. All 81 actions go through the network in
  one batched forward pass.

Weights are saved as a plain ``state_dict`` (:func:`save_value_net`) with a JSON record beside them and loaded with
``torch.load(weights_only=True)`` (:func:`load_value_net`).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import torch
from torch import nn

from solonav.baselines.joint_state import ActionSpace, action_space, full_states, joint_state, rotate
from solonav.baselines.shipped import shipped_path
from solonav.baselines.value_nets import VALUE_NETWORKS, make_value_net
from solonav.sim.crowdnav_reward import CROWDNAV_REWARD
from solonav.sim.robot import Command
from solonav.sim.social import DISCOMFORT_DIST
from solonav.sim.world import EpisodeInfo, Observation, World
from solonav.utils.io import atomic_write_bytes, atomic_write_text
from solonav.utils.validation import ConfigError, check_in
from solonav.utils.weights import load_state_into, load_weights_file

GAMMA = 0.9
LOOKAHEADS = ("cv", "oracle", "env")
QUERYING_LOOKAHEADS = ("oracle", "env")  # those that ask the simulator where the humans go


# --- reward -----------------------------------------------------------------------------------------------------
def lookahead_reward(robot_pos: torch.Tensor, goal: torch.Tensor, robot_radius: float | torch.Tensor,
                     human_pos: torch.Tensor, human_radii: torch.Tensor, dt: float, batch: int = 1) -> torch.Tensor:
    """CrowdNav's ``compute_reward`` (:data:`~solonav.sim.crowdnav_reward.CROWDNAV_REWARD`) at the end positions.

    ``robot_pos`` ``(B * A, 2)``: ``A`` candidate robot positions in each of ``batch`` situations, whose humans are
    ``human_pos`` ``(B, N, 2)`` (or ``(N, 2)`` for one), radii ``(B, N)``; ``goal`` ``(2,)`` or ``(B * A, 2)``,
    ``robot_radius`` a number or ``(B * A,)``. Returns ``(B * A,)``.
    """
    human_pos = human_pos.reshape(batch, -1, 2)
    radii = human_radii.reshape(batch, 1, -1)
    robot_radius = torch.as_tensor(robot_radius, dtype=robot_pos.dtype)
    per_robot = robot_pos.reshape(batch, -1, 2)
    gaps = (torch.cdist(per_robot, human_pos) - radii).reshape(robot_pos.shape[0], -1) \
        - robot_radius.reshape(-1, 1)  # (B * A, N)
    dmin = gaps.min(dim=1).values
    reaching = torch.linalg.norm(robot_pos - goal, dim=1) < robot_radius
    reward = torch.where(dmin < DISCOMFORT_DIST, (dmin - DISCOMFORT_DIST) * CROWDNAV_REWARD.discomfort_factor * dt,
                         torch.zeros_like(dmin))
    reward = torch.where(reaching, torch.full_like(dmin, CROWDNAV_REWARD.success), reward)
    return torch.where((gaps < 0).any(dim=1), torch.full_like(dmin, CROWDNAV_REWARD.collision), reward)


def step_lookahead_reward(self_states: torch.Tensor, humans: torch.Tensor, robot_velocities: torch.Tensor,
                          dt: float) -> torch.Tensor:
    """The reward the simulator's step would give each action, ``(B, A)``: CrowdNav's ``onestep_lookahead``.

    As CrowdNav's ``CrowdSim.step``: the robot-human gap is checked along the step's relative motion (the humans at
    their current velocities, ``humans[..., 2:4]``, the robot at the action's), collision -0.25, reaching the goal
    (end position within a robot radius) 1, else the discomfort penalty on the smallest gap over the step.
    ``self_states`` ``(B, 9)``, ``humans`` ``(B, N, 5)``, ``robot_velocities`` ``(B, A, 2)``.
    """
    rel = (humans[:, :, 0:2] - self_states[:, None, 0:2]).unsqueeze(1)  # (B, 1, N, 2)
    motion = (humans[:, None, :, 2:4] - robot_velocities.unsqueeze(2)) * dt  # (B, A, N, 2)
    along = -(rel * motion).sum(dim=3) / (motion * motion).sum(dim=3).clamp_min(1e-12)
    closest = rel + along.clamp(0.0, 1.0).unsqueeze(3) * motion
    gaps = torch.linalg.norm(closest, dim=3) - humans[:, None, :, 4] - self_states[:, None, None, 4]  # (B, A, N)
    dmin = gaps.min(dim=2).values
    end = self_states[:, None, 0:2] + robot_velocities * dt
    reaching = torch.linalg.norm(end - self_states[:, None, 5:7], dim=2) < self_states[:, None, 4]
    reward = torch.where(dmin < DISCOMFORT_DIST, (dmin - DISCOMFORT_DIST) * CROWDNAV_REWARD.discomfort_factor * dt,
                         torch.zeros_like(dmin))
    reward = torch.where(reaching, torch.full_like(dmin, CROWDNAV_REWARD.success), reward)
    return torch.where((gaps < 0).any(dim=2), torch.full_like(dmin, CROWDNAV_REWARD.collision), reward)


def stop_or_explore(robot, epsilon: float, rng: np.random.Generator, n_actions: int) -> int | None:
    """The action CrowdNav takes without the lookahead: 0 (stop) within a robot radius of the goal, a uniformly
    random one with probability ``epsilon`` (one draw of ``rng``, only when ``epsilon`` > 0), else None (greedy)."""
    if float(np.linalg.norm(robot.position - robot.goal)) < robot.radius:
        return 0
    if epsilon > 0 and rng.random() < epsilon:
        return int(rng.integers(n_actions))
    return None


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
        self.name = self.kind if lookahead == "cv" else f"{self.kind}-{lookahead}"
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
        if self.lookahead in QUERYING_LOOKAHEADS and self.world is None:
            raise RuntimeError(f"the {self.lookahead} lookahead needs the simulator: call bind_world(world) first")
        self.info = info
        self.actions = action_space(info.robot.v_pref, info.robot.kinematics)

    def act(self, observation: Observation) -> Command:
        if self.info is None or self.actions is None:
            raise RuntimeError(f"{type(self).__name__}.act called before reset")
        dt = self.info.time_step
        self.last_state = joint_state(observation)
        chosen = stop_or_explore(observation.robot, self.epsilon, self.rng, len(self.actions))
        if chosen is not None:
            self.last_action = chosen
            return self.actions.command(chosen, dt)
        values = self.action_values(observation)
        self.last_values = values
        self.last_action = int(torch.argmax(values))
        return self.actions.command(self.last_action, dt)

    @torch.no_grad()
    def action_values(self, observation: Observation) -> torch.Tensor:
        """``reward + gamma^(dt * v_pref) * V(s')`` for all actions, ``(A,)``, in one forward pass."""
        assert self.info is not None and self.actions is not None
        self_state, humans = full_states(observation)
        velocity = (self.world.peek_human_velocities() if self.lookahead in QUERYING_LOOKAHEADS
                    and len(observation.humans) and self.world is not None else humans[:, 2:4])
        return lookahead_values(self.net, self_state[None], humans[None], velocity[None], self.actions,
                                self.info.time_step, observation.robot.kinematics, self.gamma,
                                step_reward=self.lookahead == "env")[0]


@torch.no_grad()
def lookahead_values(net: nn.Module, self_states: np.ndarray, humans: np.ndarray, human_velocities: np.ndarray,
                     actions: ActionSpace, dt: float, kinematics: str, gamma: float = GAMMA,
                     step_reward: bool = False) -> torch.Tensor:
    """The one-step lookahead scores of every action in ``B`` situations at once, ``(B, A)``: one forward pass.

    ``self_states`` ``(B, 9)`` and ``humans`` ``(B, N, 5)`` are CrowdNav's full states (:func:`full_states`),
    ``human_velocities`` ``(B, N, 2)`` how the humans move over the step (their current velocities for the
    constant-velocity lookahead, the simulator's answer for the oracle). Batching many episodes' steps into one
    call is what the vectorised trainer (:mod:`solonav.baselines.vec_train`) does; the policy calls it with B = 1.
    ``step_reward``: the reward of the simulator's step (:func:`step_lookahead_reward`, CrowdNav's
    ``onestep_lookahead``) instead of CrowdNav's ``compute_reward`` at the end positions.
    """
    s = torch.as_tensor(self_states, dtype=torch.float64)
    h = torch.as_tensor(humans, dtype=torch.float64)
    b, n = h.shape[:2]
    speeds = torch.as_tensor(actions.speeds, dtype=torch.float64)
    rotations = torch.as_tensor(actions.rotations, dtype=torch.float64)
    n_actions = len(speeds)
    if kinematics == "holonomic":
        theta = s[:, 8:9].expand(b, n_actions)
        heading = rotations.expand(b, n_actions)
    else:
        theta = s[:, 8:9] + rotations
        heading = theta
    vel = torch.stack([speeds * torch.cos(heading), speeds * torch.sin(heading)], dim=2)  # (B, A, 2)
    pos = s[:, None, 0:2] + vel * dt
    next_self = torch.cat([pos, vel, s[:, None, 4:8].expand(b, n_actions, 4), theta.unsqueeze(2)], dim=2)
    velocity = torch.as_tensor(human_velocities, dtype=torch.float64).reshape(b, n, 2)
    next_humans = torch.cat([h[..., 0:2] + velocity * dt, velocity, h[..., 4:5]], dim=2)  # (B, N, 5)
    if step_reward:
        reward = step_lookahead_reward(s, h, vel, dt)
    else:
        reward = lookahead_reward(pos.reshape(b * n_actions, 2), s[:, 5:7].repeat_interleave(n_actions, 0),
                                  s[:, 4].repeat_interleave(n_actions, 0), next_humans[..., 0:2],
                                  next_humans[..., 4], dt, batch=b).reshape(b, n_actions)
    states = rotate(next_self.reshape(b * n_actions, 9),
                    next_humans.unsqueeze(1).expand(b, n_actions, n, 5).reshape(b * n_actions, n, 5),
                    kinematics).float()
    next_values = net(states).reshape(b, n_actions).double()
    return reward + gamma ** (dt * s[:, 7:8]) * next_values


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
    try:
        net = make_value_net(kind)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    load_state_into(net, state_dict, path, f"{kind} value network")
    return net.eval()



def shipped_weights(kind: str, visible: bool = False) -> Path:
    """The shipped weights of ``kind`` (``solonav/data/models/baselines/<kind>.pt``, record beside it), trained with
    the robot invisible to the humans; for a robot the humans see (``visible``), ``<kind>_visible.pt``, trained so
    (``solonav baselines train --visible``, CrowdNav's protocol for its visible rows), where it is shipped."""
    VALUE_NETWORKS.info(kind)  # names the valid kinds
    path = shipped_path(kind, visible)
    if not path.is_file():
        raise ConfigError(f"no shipped {kind} weights at {path}; train them with "
                          f"`solonav baselines train {kind} --out {path}`")
    return path


def value_network_policy(weights: str | Path | None = None, epsilon: float = 0.0, seed: int = 0,
                         lookahead: str = "cv", kind: str | None = None, visible: bool = False
                         ) -> ValueNetworkPolicy:
    """A :class:`ValueNetworkPolicy` on the network saved at ``weights`` (default: the shipped ``kind`` for a robot
    the humans see or not, :func:`shipped_weights`)."""
    if weights is None:
        if kind is None:
            raise ConfigError("value_network_policy needs weights or a kind (cadrl, lstm_rl, sarl)")
        weights = shipped_weights(kind, visible)
    net = load_value_net(weights)
    if kind is not None and getattr(net, "kind", kind) != kind:
        raise ConfigError(f"{weights} holds a {net.kind} network, not {kind}")
    return ValueNetworkPolicy(net, getattr(net, "kind", None), epsilon=epsilon, seed=seed, lookahead=lookahead)


def sarl_policy(lookahead: str = "cv", weights: str | Path | None = None, visible: bool = False
                ) -> ValueNetworkPolicy:
    """The shipped SARL for a robot the humans see or not (:func:`shipped_weights`; for ``solonav.policies``)."""
    return value_network_policy(weights, lookahead=lookahead, kind="sarl", visible=visible)


def lstm_rl_policy(lookahead: str = "cv", weights: str | Path | None = None, visible: bool = False
                   ) -> ValueNetworkPolicy:
    """The shipped LSTM-RL for a robot the humans see or not (:func:`shipped_weights`; for ``solonav.policies``)."""
    return value_network_policy(weights, lookahead=lookahead, kind="lstm_rl", visible=visible)


def cadrl_policy(lookahead: str = "cv", weights: str | Path | None = None, visible: bool = False
                 ) -> ValueNetworkPolicy:
    """The shipped CADRL for a robot the humans see or not (:func:`shipped_weights`; for ``solonav.policies``)."""
    return value_network_policy(weights, lookahead=lookahead, kind="cadrl", visible=visible)
