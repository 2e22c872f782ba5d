"""CrowdNav's joint state and action space for the value-network policies (CADRL, LSTM-RL, SARL).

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from solonav.sim.robot import ActionVW, ActionXY, Command
from solonav.sim.world import Observation

SPEED_SAMPLES = 5
ROTATION_SAMPLES = 16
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
