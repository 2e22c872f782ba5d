"""CrowdNav's value networks (CADRL, LSTM-RL, SARL), vectorised over a batch of joint states and all humans.

Every network takes rotated joint states of shape ``(B, N, 13)`` (see :func:`solonav.baselines.joint_state.rotate`:
the first 6 features of each row are the robot's, the same in every row; the last 7 are one human's) and
returns values of shape ``(B, 1)``. Layer sizes are CrowdNav's ``policy.config`` defaults.

- :class:`CADRLNet`: MLP 13-150-100-100-1 on each robot-human pair, then the minimum over the humans (as
  CrowdNav's ``CADRL.predict`` does in a crowd); invariant to the order of the humans.
- :class:`LSTMRLNet`: an LSTM (hidden 50) over the humans sorted by distance, farthest first (so the closest is
  read last, as CrowdNav's ``LstmRL`` sorts), its last hidden state joined to the robot's 6 features, then MLP
  150-100-100-1. The sort is done inside ``forward`` on the distance feature, so it is order-invariant too.
- :class:`SARLNet`: mlp1 150-100 (ReLU after the last layer) on each pair, mlp2 100-50, attention MLP 100-100-1
  on each pair's mlp1 output joined to the mean over humans (the "global state"), softmax over humans,
  attention-weighted sum of mlp2 outputs joined to the robot's 6 features, mlp3 150-100-100-1. CrowdNav's masked
  exponent (``exp(s) * (s != 0)``) is replaced by a numerically stable softmax; they agree unless a score is
  exactly 0.
"""

from __future__ import annotations

import torch
from torch import nn

from solonav.utils.registry import Registry

SELF_STATE_DIM = 6
HUMAN_STATE_DIM = 7
JOINT_STATE_DIM = SELF_STATE_DIM + HUMAN_STATE_DIM
DISTANCE_FEATURE = SELF_STATE_DIM + 5  # index of the robot-human centre distance ``da`` in a joint-state row


def mlp(input_dim: int, dims: list[int], last_relu: bool = False) -> nn.Sequential:
    """CrowdNav's ``mlp``: linear layers with ReLU between them (and after the last one if ``last_relu``)."""
    layers: list[nn.Module] = []
    sizes = [input_dim, *dims]
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i != len(sizes) - 2 or last_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def _check(state: torch.Tensor) -> torch.Tensor:
    if state.dim() != 3 or state.shape[2] != JOINT_STATE_DIM or state.shape[1] < 1:
        raise ValueError(f"joint states must have shape (B, N >= 1, {JOINT_STATE_DIM}), got {tuple(state.shape)}")
    return state


class CADRLNet(nn.Module):
    """CADRL's value network on each robot-human pair; the crowd's value is the minimum over pairs."""

    kind = "cadrl"

    def __init__(self, mlp_dims: tuple[int, ...] = (150, 100, 100, 1)) -> None:
        super().__init__()
        self.mlp = mlp(JOINT_STATE_DIM, list(mlp_dims))

    def pair_values(self, state: torch.Tensor) -> torch.Tensor:
        """Values of every pair, ``(B, N)``."""
        b, n, d = _check(state).shape
        return self.mlp(state.reshape(b * n, d)).reshape(b, n)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.pair_values(state).min(dim=1, keepdim=True).values


class LSTMRLNet(nn.Module):
    """LSTM-RL's ValueNetwork1: LSTM over humans (farthest first), last hidden state + robot state, then MLP."""

    kind = "lstm_rl"

    def __init__(self, lstm_hidden_dim: int = 50, mlp_dims: tuple[int, ...] = (150, 100, 100, 1)) -> None:
        super().__init__()
        self.lstm_hidden_dim = lstm_hidden_dim
        self.lstm = nn.LSTM(JOINT_STATE_DIM, lstm_hidden_dim, batch_first=True)
        self.mlp = mlp(SELF_STATE_DIM + lstm_hidden_dim, list(mlp_dims))

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        _check(state)
        order = torch.argsort(state[:, :, DISTANCE_FEATURE], dim=1, descending=True, stable=True)
        ordered = torch.gather(state, 1, order.unsqueeze(2).expand_as(state))
        _, (hn, _) = self.lstm(ordered)  # zero initial states, as CrowdNav
        joint = torch.cat([state[:, 0, :SELF_STATE_DIM], hn.squeeze(0)], dim=1)
        return self.mlp(joint)


class SARLNet(nn.Module):
    """SARL's value network: pairwise embeddings, attention pooling with a global state, then MLP."""

    kind = "sarl"

    def __init__(self, mlp1_dims: tuple[int, ...] = (150, 100), mlp2_dims: tuple[int, ...] = (100, 50),
                 attention_dims: tuple[int, ...] = (100, 100, 1), mlp3_dims: tuple[int, ...] = (150, 100, 100, 1),
                 with_global_state: bool = True) -> None:
        super().__init__()
        self.with_global_state = with_global_state
        self.global_state_dim = mlp1_dims[-1]
        self.mlp1 = mlp(JOINT_STATE_DIM, list(mlp1_dims), last_relu=True)
        self.mlp2 = mlp(mlp1_dims[-1], list(mlp2_dims))
        self.attention = mlp(mlp1_dims[-1] * (2 if with_global_state else 1), list(attention_dims))
        self.mlp3 = mlp(mlp2_dims[-1] + SELF_STATE_DIM, list(mlp3_dims))
        self.last_weights: torch.Tensor | None = None  # (B, N) attention weights of the last forward pass

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        b, n, d = _check(state).shape
        h1 = self.mlp1(state.reshape(b * n, d))
        h2 = self.mlp2(h1).reshape(b, n, -1)
        if self.with_global_state:
            global_state = h1.reshape(b, n, -1).mean(dim=1, keepdim=True).expand(b, n, self.global_state_dim)
            attention_input = torch.cat([h1, global_state.reshape(b * n, -1)], dim=1)
        else:
            attention_input = h1
        scores = self.attention(attention_input).reshape(b, n)
        weights = torch.softmax(scores, dim=1)
        self.last_weights = weights.detach()
        pooled = (weights.unsqueeze(2) * h2).sum(dim=1)
        return self.mlp3(torch.cat([state[:, 0, :SELF_STATE_DIM], pooled], dim=1))


VALUE_NETWORKS: Registry[type[nn.Module]] = Registry("value network")
"""The value networks by kind; ``multiagent_training`` is CrowdNav's: CADRL is trained on one human (and valued as
the minimum over pairs in a crowd), LSTM-RL and SARL on the full crowd."""
VALUE_NETWORKS.register("cadrl", CADRLNet, multiagent_training=False,
                        description="CADRL: an MLP on each robot-human pair, the minimum over pairs")
VALUE_NETWORKS.register("lstm_rl", LSTMRLNet, multiagent_training=True,
                        description="LSTM-RL: an LSTM over the humans, farthest first, then an MLP")
VALUE_NETWORKS.register("sarl", SARLNet, multiagent_training=True,
                        description="SARL: pairwise embeddings pooled by attention with a global state, then an MLP")


def make_value_net(kind: str) -> nn.Module:
    """A fresh network of ``kind`` (see :data:`VALUE_NETWORKS`) with CrowdNav's layer sizes."""
    return VALUE_NETWORKS[kind]()
