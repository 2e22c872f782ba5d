"""Trajectory models in PyTorch, vectorised over every person of every scene in a batch.

A batch is flat: ``obs`` (N, T_obs, 2) holds the observed tracks of all people of all scenes, and ``pairs``
(two (P,) index tensors ``ii, jj``) lists every ordered pair of distinct people in the same scene
(:func:`scene_pairs`). Social pooling works on the pair list with tensor ops (gather, floor, ``index_add``), never
with a Python loop over people.

* :class:`SocialLSTM` -- Alahi et al. (CVPR 2016): one LSTM per person (shared weights) whose input at every
  step is the embedded displacement and the embedded *social pooling tensor*: a ``grid x grid`` occupancy grid
  centred on the person (``neighborhood`` metres a side, axes of the world frame) in which every cell sums the
  previous hidden states of the neighbours inside it. Predictions are rolled out one step at a time, feeding back
  the predicted displacement and pooling at the predicted positions. Trained here on the deterministic output
  with an ADE (L2 distance) loss; the paper's own numbers come from the bivariate-Gaussian NLL variant.
* :class:`EgoLSTM` -- our better model: each track is expressed in its own frame (origin at the last observed
  position, x along the last observed velocity, lengths divided by the observed mean speed), encoded by an LSTM,
  joined with an ego-rotated social pooling grid over the neighbours' encodings and velocities at the last
  observed frame, and decoded in one shot into corrections of the constant-velocity extrapolation (the last layer
  starts at zero, so an untrained model *is* constant velocity). Rotation and speed invariant by construction.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from solonav.utils.validation import ConfigError, check_in, check_positive, config_from_dict

MODEL_KINDS: tuple[str, ...] = ("social_lstm", "ego_lstm")


@dataclass(frozen=True)
class ModelConfig:
    """Everything that fixes a trained model's shape and meaning; stored with its weights and checked on load.

    ``embed``/``hidden``: embedding and LSTM sizes; ``grid`` cells per side of the pooling square, ``neighborhood``
    metres a side; ``decoder_hidden``, ``min_speed`` (m per step) and ``speed_norm``: ego_lstm only; ``residual``
    (social_lstm only): predict the change of the displacement instead of the displacement.
    """

    kind: str = "social_lstm"
    obs_len: int = 8
    pred_len: int = 12
    dt: float = 0.4
    embed: int = 32
    hidden: int = 64
    grid: int = 4
    neighborhood: float = 4.0
    decoder_hidden: int = 128
    min_speed: float = 0.05
    residual: bool = False
    speed_norm: bool = True

    def __post_init__(self) -> None:
        check_in("model.kind", self.kind, MODEL_KINDS)
        for name in ("obs_len", "pred_len", "embed", "hidden", "grid", "decoder_hidden"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"model.{name} must be a positive integer, got {value!r}")
        if self.obs_len < 2:
            raise ConfigError(f"model.obs_len must be at least 2 (a velocity needs two points), got {self.obs_len}")
        check_positive("model.dt", self.dt)
        check_positive("model.neighborhood", self.neighborhood)
        check_positive("model.min_speed", self.min_speed)
        for name in ("residual", "speed_norm"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"model.{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> ModelConfig:
        return config_from_dict(cls, data, prefix="model.")


def scene_pairs(starts: np.ndarray | torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Every ordered pair (i, j), i != j, of rows in the same scene; scene ``w`` owns rows starts[w]:starts[w+1]."""
    starts = np.asarray(starts, dtype=np.int64)
    sizes = np.diff(starts)
    sq = sizes * sizes
    scene = np.repeat(np.arange(len(sizes)), sq)
    local = np.arange(int(sq.sum())) - np.repeat(np.cumsum(sq) - sq, sq)
    n = sizes[scene]
    ii = starts[:-1][scene] + local // np.maximum(n, 1)
    jj = starts[:-1][scene] + local % np.maximum(n, 1)
    keep = ii != jj
    return torch.from_numpy(ii[keep]), torch.from_numpy(jj[keep])


def grid_cells(rel: torch.Tensor, grid: int, neighborhood: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Grid cell of each relative position (..., 2) in a ``grid x grid`` square ``neighborhood`` metres a side.

    The square is centred on the person; cell ``(cx, cy)`` covers ``x in [-L/2 + cx*L/grid, -L/2 + (cx+1)*L/grid)``
    and likewise in y; the flat index is ``cx * grid + cy``. Returns (flat index with 0 for outside, inside mask).
    """
    g = torch.floor(rel * (grid / neighborhood) + grid / 2)
    inside = ((g >= 0) & (g < grid)).all(dim=-1)
    g = g.clamp(0, grid - 1).long()
    return g[..., 0] * grid + g[..., 1], inside


def social_pool(cells: torch.Tensor, inside: torch.Tensor, ii: torch.Tensor, messages: torch.Tensor, n: int,
                grid: int) -> torch.Tensor:
    """Sum each pair's message into person ``ii``'s grid cell: (n, grid*grid*F) from (P,) cells and (P, F) messages.

    ``messages`` is typically the neighbours' hidden states ``h[jj]``. Pairs outside the grid add nothing.
    """
    feat = messages.shape[-1]
    target = ii * (grid * grid) + cells
    out = messages.new_zeros(n * grid * grid, feat)
    out = out.index_add(0, target, messages * inside.unsqueeze(-1).to(messages.dtype))
    return out.view(n, grid * grid * feat)


class SocialLSTM(nn.Module):
    """Alahi et al.'s Social-LSTM (deterministic output): see the module docstring."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        if config.kind != "social_lstm":
            raise ConfigError(f"SocialLSTM needs model.kind 'social_lstm', got {config.kind!r}")
        self.config = config
        c = config
        self.input_embed = nn.Linear(2, c.embed)
        self.pool_embed = nn.Linear(c.grid * c.grid * c.hidden, c.embed)
        self.cell = nn.LSTMCell(2 * c.embed, c.hidden)
        self.output = nn.Linear(c.hidden, 2)
        if c.residual:  # predict the change of the displacement: an untrained model is constant velocity
            nn.init.zeros_(self.output.weight)
            nn.init.zeros_(self.output.bias)

    def _cells(self, rel: torch.Tensor, row0: torch.Tensor, ok: torch.Tensor | None = None) -> torch.Tensor:
        """Row of each pair's message in the flat (N * (grid**2 + 1), embed) table of projected neighbours.

        ``rel`` (P, ..., 2) are neighbour-minus-person offsets, ``row0`` (P,) = jj * (grid**2 + 1); a neighbour
        outside the grid (or not ``ok``) points at its own all-zero row ``grid**2``.
        """
        c = self.config
        g = torch.floor(rel * (c.grid / c.neighborhood) + c.grid / 2)
        u = g.clamp(0, c.grid - 1)
        inside = (u == g).all(dim=-1)
        if ok is not None:
            inside = inside & ok
        cell = torch.where(inside, (u[..., 0] * c.grid + u[..., 1]).long(), c.grid * c.grid)
        return cell + row0.view((-1,) + (1,) * (cell.dim() - 1))

    def _pool_weight(self) -> torch.Tensor:
        """``pool_embed.weight`` (embed, grid**2 * hidden) rearranged to (( grid**2 + 1) * embed, hidden), a zero
        block last: multiplying hidden states by it projects each neighbour for every cell at once."""
        c = self.config
        g2 = c.grid * c.grid
        w = self.pool_embed.weight.view(c.embed, g2, c.hidden).transpose(0, 1)  # (g2, E, H)
        return torch.cat([w, w.new_zeros(1, c.embed, c.hidden)]).reshape((g2 + 1) * c.embed, c.hidden)

    def _pool(self, rows: torch.Tensor, h: torch.Tensor, ii: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        """Embedded social pooling tensor (N, embed).

        Alahi's pooling sums neighbours' hidden states per cell and embeds the (grid**2 * hidden) tensor linearly;
        by linearity that equals summing, over neighbours, the embedding block of the cell each one is in:
        ``relu(b + sum_j W[cell_ij] h_j)``. Neighbours are projected once (``h @ W^T``), each pair gathers its row.
        """
        n = h.shape[0]
        proj = torch.nn.functional.linear(h, w).view(-1, self.config.embed)  # (N * (g2 + 1), E)
        a = h.new_zeros(n, self.config.embed).index_add_(0, ii, proj.index_select(0, rows))
        return torch.relu(a + self.pool_embed.bias)

    def forward(self, obs: torch.Tensor, pairs: tuple[torch.Tensor, torch.Tensor],
                mask: torch.Tensor | None = None) -> torch.Tensor:
        """Predicted positions (N, pred_len, 2) from observed positions (N, obs_len, 2).

        ``mask`` (N, obs_len) marks real observations; a neighbour enters the pooling grid at an observed step only
        where both it and the person are marked (all are, during the prediction).
        """
        c = self.config
        ii, jj = pairs
        n = obs.shape[0]
        row0 = jj * (c.grid * c.grid + 1)
        w_pool = self._pool_weight()
        cell = self.cell
        w_ih, w_hh, b_ih, b_hh = cell.weight_ih, cell.weight_hh, cell.bias_ih, cell.bias_hh
        disp = obs[:, 1:] - obs[:, :-1]
        emb = torch.relu(self.input_embed(disp))  # (N, obs_len-1, E): all observed steps at once
        ok = None if mask is None else (mask[ii, 1:] & mask[jj, 1:])
        rows = self._cells(obs[jj, 1:] - obs[ii, 1:], row0, ok)  # (P, obs_len-1): all observed steps at once
        h = obs.new_zeros(n, c.hidden)
        cs = obs.new_zeros(n, c.hidden)
        for t in range(c.obs_len - 1):
            x = torch.cat([emb[:, t], self._pool(rows[:, t], h, ii, w_pool)], dim=1)
            h, cs = torch.lstm_cell(x, (h, cs), w_ih, w_hh, b_ih, b_hh)
        pos = obs[:, -1]
        d = disp[:, -1]
        out = []
        for k in range(c.pred_len):
            d = d + self.output(h) if c.residual else self.output(h)
            pos = pos + d
            out.append(pos)
            if k + 1 < c.pred_len:
                rel = pos.index_select(0, jj) - pos.index_select(0, ii)
                x = torch.cat([torch.relu(self.input_embed(d)), self._pool(self._cells(rel, row0), h, ii, w_pool)], 1)
                h, cs = torch.lstm_cell(x, (h, cs), w_ih, w_hh, b_ih, b_hh)
        return torch.stack(out, dim=1)


def social_lstm_reference(model: SocialLSTM, obs) -> torch.Tensor:
    """The same Social-LSTM forward pass, one person and one neighbour at a time (the obvious per-person
    implementation): the independent reference that tests and the benchmark compare the vectorised model with."""
    import math

    c = model.config
    x = torch.as_tensor(obs, dtype=torch.float32)
    n = len(x)
    cell = c.neighborhood / c.grid

    def pool(pos: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        rows = []
        for i in range(n):
            grid = torch.zeros(c.grid, c.grid, c.hidden)
            for j in range(n):
                if j != i:
                    dx, dy = (pos[j] - pos[i]).tolist()
                    cx, cy = math.floor(dx / cell + c.grid / 2), math.floor(dy / cell + c.grid / 2)
                    if 0 <= cx < c.grid and 0 <= cy < c.grid:
                        grid[cx, cy] += h[j]
            rows.append(grid.reshape(-1))
        return torch.relu(model.pool_embed(torch.stack(rows)))

    with torch.no_grad():
        h = torch.zeros(n, c.hidden)
        cs = torch.zeros(n, c.hidden)
        for t in range(c.obs_len - 1):
            d = x[:, t + 1] - x[:, t]
            h, cs = model.cell(torch.cat([torch.relu(model.input_embed(d)), pool(x[:, t + 1], h)], 1), (h, cs))
        pos, out, d = x[:, -1], [], x[:, -1] - x[:, -2]
        for k in range(c.pred_len):
            d = d + model.output(h) if c.residual else model.output(h)
            pos = pos + d
            out.append(pos)
            if k + 1 < c.pred_len:
                h, cs = model.cell(torch.cat([torch.relu(model.input_embed(d)), pool(pos, h)], 1), (h, cs))
        return torch.stack(out, 1)


def ego_frames(obs: torch.Tensor, min_speed: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Each track's frame: unit heading (N, 2) of the last displacement, mean speed per step clamped to
    ``min_speed`` (N,), and the last displacement (N, 2). A track with no last motion takes the direction of its
    whole observed displacement, else the x axis."""
    disp = obs[:, 1:] - obs[:, :-1]
    v = disp[:, -1]
    whole = obs[:, -1] - obs[:, 0]
    vn = v.norm(dim=-1, keepdim=True)
    wn = whole.norm(dim=-1, keepdim=True)
    x_axis = torch.zeros_like(v)
    x_axis[:, 0] = 1.0
    u = torch.where(vn > 1e-6, v / vn.clamp_min(1e-6), torch.where(wn > 1e-6, whole / wn.clamp_min(1e-6), x_axis))
    scale = disp.norm(dim=-1).mean(dim=1).clamp_min(min_speed) if min_speed > 0 else torch.ones_like(v[:, 0])
    return u, scale, v


def to_frame(vec: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Rotate world vectors (N, ..., 2) into frames whose x axis is the unit ``u`` (N, 2)."""
    shape = (u.shape[0],) + (1,) * (vec.dim() - 2)
    ux, uy = u[:, 0].view(shape), u[:, 1].view(shape)
    return torch.stack([ux * vec[..., 0] + uy * vec[..., 1], -uy * vec[..., 0] + ux * vec[..., 1]], dim=-1)


def from_frame(vec: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`to_frame`."""
    shape = (u.shape[0],) + (1,) * (vec.dim() - 2)
    ux, uy = u[:, 0].view(shape), u[:, 1].view(shape)
    return torch.stack([ux * vec[..., 0] - uy * vec[..., 1], uy * vec[..., 0] + ux * vec[..., 1]], dim=-1)


class EgoLSTM(nn.Module):
    """Ego-frame, speed-normalised LSTM with social pooling, predicting corrections to constant velocity."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        if config.kind != "ego_lstm":
            raise ConfigError(f"EgoLSTM needs model.kind 'ego_lstm', got {config.kind!r}")
        self.config = config
        c = config
        self.input_embed = nn.Linear(2, c.embed)
        self.encoder = nn.LSTM(c.embed, c.hidden, batch_first=True)
        self.pool_embed = nn.Linear(c.grid * c.grid * (c.hidden + 2), c.embed)
        self.decoder = nn.Sequential(nn.Linear(c.hidden + c.embed, c.decoder_hidden), nn.ReLU(),
                                     nn.Linear(c.decoder_hidden, 2 * c.pred_len))
        nn.init.zeros_(self.decoder[-1].weight)
        nn.init.zeros_(self.decoder[-1].bias)

    def forward(self, obs: torch.Tensor, pairs: tuple[torch.Tensor, torch.Tensor],
                mask: torch.Tensor | None = None) -> torch.Tensor:
        """Predicted positions (N, pred_len, 2); ``mask`` (N, obs_len) limits pooling to neighbours seen last."""
        c = self.config
        ii, jj = pairs
        n = obs.shape[0]
        u, scale, v = ego_frames(obs, c.min_speed if c.speed_norm else 0.0)
        disp = to_frame(obs[:, 1:] - obs[:, :-1], u) / scale.view(n, 1, 1)
        _, (h, _) = self.encoder(torch.relu(self.input_embed(disp)))
        h = h[0]
        last = obs[:, -1]
        rel = to_frame(last[jj] - last[ii], u[ii])
        cells, inside = grid_cells(rel, c.grid, c.neighborhood)
        if mask is not None:
            inside = inside & mask[jj, -1] & mask[ii, -1]
        msg = torch.cat([h[jj], to_frame(v[jj] - v[ii], u[ii])], dim=1)
        a = torch.relu(self.pool_embed(social_pool(cells, inside, ii, msg, n, c.grid)))
        delta = self.decoder(torch.cat([h, a], dim=1)).view(n, c.pred_len, 2)
        steps = torch.arange(1, c.pred_len + 1, dtype=obs.dtype, device=obs.device).view(1, -1, 1)
        cv = steps * to_frame(v, u).unsqueeze(1) / scale.view(n, 1, 1)
        return last.unsqueeze(1) + from_frame((cv + delta) * scale.view(n, 1, 1), u)


def build_model(config: ModelConfig) -> nn.Module:
    """The network for ``config.kind``."""
    if config.kind == "social_lstm":
        return SocialLSTM(config)
    return EgoLSTM(config)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


