"""Timed samples: demonstrations on the time-expanded grid, for learning the reward that the space-time planning
objective (``LocalPlannerConfig(objective="space_time")``) plans on (``TrainConfig(space_time=True)``,
``solonav train --space-time``; docs/irl.md).

A time-free sample (:func:`~solonav.irl.samples.load_samples`) is one feature map and the cells the robot crossed.
Its timed version keeps the label and provenance and has instead:

- the robot's cell every step of one cell's travel at v_pref, waits included, diagonal moves allowed, until the
  robot leaves the grid (or makes a move no action makes);
- one feature map per step, the people moved ahead at constant velocity from the segment's start, as the planner
  predicts them.

Features are [K, C, H, W] for a path of K cells. The loss is the timed paths' negative log-likelihood under MaxEnt
over move-or-wait sequences (:mod:`solonav.mdp.space_time`), and the ranking term compares the timed returns.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from solonav.features import FeatureStack
from solonav.features.grid import grid_segments
from solonav.irl.samples import DemoSample, segment_inputs, split_episodes
from solonav.mdp import GridMDP
from solonav.mdp.space_time import timed_path_log_likelihoods, timed_path_returns
from solonav.utils.validation import ConfigError

PLANNER = {"objective": "space_time", "diagonals": True}  # what a timed model's record tells the planner


def space_time_mdp(rows: int, cols: int) -> GridMDP:
    """The moves of a timed path: wait, the four neighbours and the four diagonals."""
    return GridMDP(rows, cols, diagonals=True)


def step_seconds(resolution: float, v_pref: float, time_step: float) -> tuple[int, float]:
    """Frames per timed step (one cell's travel at ``v_pref``, in whole frames of ``time_step``) and its seconds.

    The planner's slices are one cell's travel exactly (``resolution / v_pref``), so a grid whose travel is not a
    whole number of frames is refused: its timed samples would be learned on other slices than it plans on."""
    travel = resolution / v_pref
    every = round(travel / time_step)
    if every < 1 or abs(every * time_step - travel) > 1e-6:
        raise ConfigError(f"space-time samples need one cell's travel (resolution {resolution} m / v_pref {v_pref} "
                          f"m/s = {travel:g} s) to be a whole number of the recording's {time_step} s steps")
    return every, every * time_step


def timed_samples(dataset, stack: FeatureStack, samples: dict[str, list[DemoSample]],
                  records: dict[str, list] | None = None) -> dict[str, list[DemoSample]]:
    """The timed version of every time-free sample of ``samples`` (per split, as :func:`load_samples` cut them on
    ``stack`` with ``frame="goal"``), in the same order; a segment whose timed path has fewer than 2 cells is left
    out. ``records``: the splits' episodes already read (as :func:`load_samples` takes them)."""
    grid = stack.grid
    succ = space_time_mdp(grid.rows, grid.cols).successors()
    out: dict[str, list[DemoSample]] = {}
    for split, plain in samples.items():
        wanted = {(s.episode_id, s.t_start): s for s in plain}
        found: dict[tuple, DemoSample] = {}
        for rec in split_episodes(dataset, split, records) if wanted else ():
            world = rec.meta.get("world", {})
            every, seconds = step_seconds(grid.resolution, float(world.get("robot", {}).get("v_pref", 1.0)),
                                          float(world.get("time_step", 0.25)))
            for seg in grid_segments(grid, rec.robot_pos, rec.robot_goal, rec.robot_heading, "goal"):
                sample = wanted.get((rec.episode_id, seg.start))
                if sample is None:
                    continue
                cells = grid.world_to_cell(rec.robot_pos[np.arange(seg.start, seg.end, every)], seg.pose)
                inside = grid.inside(cells)
                states = grid.state_of(cells[: len(cells) if inside.all() else int(np.argmin(inside))])
                keep = 1
                while keep < len(states) and states[keep] in succ[states[keep - 1]]:
                    keep += 1
                if keep < 2:
                    continue
                features = stack.compute_ahead(segment_inputs(rec, seg), [k * seconds for k in range(keep)])
                found[(rec.episode_id, seg.start)] = replace(sample, features=features.astype(np.float32),
                                                             path=np.asarray(states[:keep], dtype=np.int64))
        out[split] = [found[key] for key in wanted if key in found]
    return out


def timed_rewards(net, features: torch.Tensor) -> torch.Tensor:
    """The reward network on every slice: features [B, K, C, H, W] -> rewards [B, K, H, W]."""
    b, k = features.shape[:2]
    return net(features.reshape(b * k, *features.shape[2:])).reshape(b, k, *features.shape[-2:])


def timed_returns(mdp: GridMDP, reward: torch.Tensor, batch, gamma: float) -> torch.Tensor:
    """sum_t gamma^t r[t, s_t] along each sample's timed path [B] (differentiable in the reward)."""
    discount = gamma ** torch.arange(reward.shape[1], dtype=reward.dtype)
    return timed_path_returns(mdp, reward * discount[None, :, None, None], batch.paths, batch.lengths)


def timed_log_likelihoods(mdp: GridMDP, reward: torch.Tensor, batch) -> torch.Tensor:
    """log P(timed path) [B] under MaxEnt over move-or-wait sequences of the same length from the same start."""
    return timed_path_log_likelihoods(mdp, reward, batch.paths, batch.lengths)


__all__ = ["PLANNER", "space_time_mdp", "step_seconds", "timed_log_likelihoods", "timed_returns", "timed_rewards",
           "timed_samples"]
