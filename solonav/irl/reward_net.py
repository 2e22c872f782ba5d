"""The reward network: a fully connected network applied to each cell's feature vector (the paper's Fig. 2).

r(s) = f(phi(s); theta): the same 3-layer MLP on every cell, so any grid size works with one set of weights.

With ``context=True`` each cell's input is its own feature vector joined to the grid-wide mean of every channel,
r(s) = f(phi(s), mean_s' phi(s'); theta): the reward may then depend on how crowded the whole grid is, not only
on the cell. MEDIRL cannot learn such a per-map level (its gradient mu_D - E[mu] sums to zero on every map), so it
is the trajectory ranking loss that makes use of it.

With ``scene_bias=True`` the reward is r(s) = f(phi(s)) + g(mean_s' phi(s')): a per-cell part and a per-scene
level from a small MLP g. The planner plans with f alone (:class:`NumpyRewardFunction` evaluates the per-cell MLP
only): the scene level serves the ranking of demonstrations, not the choice of a path.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from solonav.utils.validation import ConfigError


@dataclass(frozen=True)
class RewardNetConfig:
    """Sizes of the per-cell MLP: in_channels -> hidden[0] -> hidden[1] -> 1 (three linear layers)."""

    in_channels: int = 6
    hidden: tuple[int, ...] = (32, 32)
    activation: str = "relu"
    context: bool = False
    scene_bias: bool = False

    @property
    def input_size(self) -> int:
        return 2 * self.in_channels if self.context else self.in_channels

    def __post_init__(self) -> None:
        if not isinstance(self.in_channels, int) or self.in_channels < 1:
            raise ConfigError(f"reward_net.in_channels must be a positive integer, got {self.in_channels!r}")
        if not self.hidden or any(not isinstance(h, int) or h < 1 for h in self.hidden):
            raise ConfigError(f"reward_net.hidden must be positive integers, got {self.hidden!r}")
        if not isinstance(self.context, bool):
            raise ConfigError(f"reward_net.context must be true or false, got {self.context!r}")
        if not isinstance(self.scene_bias, bool):
            raise ConfigError(f"reward_net.scene_bias must be true or false, got {self.scene_bias!r}")
        if self.activation not in ACTIVATIONS:
            raise ConfigError(f"reward_net.activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d


ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}


class RewardNet(nn.Module):
    """Per-cell MLP: features [B, C, H, W] (or [C, H, W]) -> rewards [B, H, W] (or [H, W])."""

    def __init__(self, config: RewardNetConfig | None = None) -> None:
        super().__init__()
        self.config = config or RewardNetConfig()
        sizes = (self.config.input_size, *self.config.hidden)
        layers: list[nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:], strict=True):
            layers += [nn.Linear(a, b), ACTIVATIONS[self.config.activation]()]
        layers.append(nn.Linear(sizes[-1], 1))
        self.mlp = nn.Sequential(*layers)
        if self.config.scene_bias:
            width = self.config.hidden[0]
            self.scene = nn.Sequential(nn.Linear(self.config.in_channels, width),
                                       ACTIVATIONS[self.config.activation](), nn.Linear(width, 1))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        single = features.dim() == 3
        x = features.unsqueeze(0) if single else features
        if x.dim() != 4 or x.shape[1] != self.config.in_channels:
            raise ConfigError(f"features must be [B, {self.config.in_channels}, H, W], got {tuple(features.shape)}")
        x = x.permute(0, 2, 3, 1)
        scene = x.mean(dim=(1, 2), keepdim=True)
        if self.config.context:
            x = torch.cat([x, scene.expand_as(x)], dim=-1)
        r = self.mlp(x).squeeze(-1)
        if self.config.scene_bias:
            r = r + self.scene(scene).squeeze(-1)
        return r[0] if single else r


class NumpyRewardFunction:
    """The network's per-cell forward pass in numpy, for the planner's hot path (no autograd, no torch dispatch).

    A ``scene_bias`` network's per-scene level is left out: it is the same on every cell of a grid and only serves
    ranking (see the module docstring)."""

    def __init__(self, net: RewardNet) -> None:
        linears = [m for m in net.mlp if isinstance(m, nn.Linear)]
        self.weights = [m.weight.detach().cpu().numpy().T.astype(np.float32).copy() for m in linears]
        self.biases = [m.bias.detach().cpu().numpy().astype(np.float32).copy() for m in linears]
        self.activation = net.config.activation
        self.in_channels = net.config.in_channels
        self.context = net.config.context

    def _act(self, x: np.ndarray) -> np.ndarray:
        if self.activation == "relu":
            return np.maximum(x, 0.0, out=x)
        if self.activation == "tanh":
            return np.tanh(x, out=x)
        return np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """features [C, H, W] -> reward [H, W]."""
        c, h, w = features.shape
        if c != self.in_channels:
            raise ConfigError(f"features must have {self.in_channels} channels, got {c}")
        x = features.reshape(c, -1).T
        if self.context:
            x = np.concatenate([x, np.broadcast_to(x.mean(axis=0, dtype=np.float64).astype(x.dtype), x.shape)],
                               axis=1)
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = x @ weight
            x += bias
            if i < len(self.weights) - 1:
                x = self._act(x)
        return x.reshape(h, w)
