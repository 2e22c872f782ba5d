"""Study: T-MEDIRL / MEDIRL on the time-expanded grid (docs/studies/space_time_irl.md), a prototype outside the
library. Demonstrations are cut into timed cell paths (one cell per step of one cell's travel at v_pref, waits
included, diagonal moves allowed) through slices of constant-velocity predicted features, and the reward network
is trained on them with ``solonav.mdp.space_time`` (MaxEnt over move-or-wait paths) plus, optionally, the ranking
loss on the timed returns; ``eval`` runs a model with the space-time objective on CrowdNav's validation cases, with
and without the safety check.

    python scripts/space_time_irl.py train --data out/irl60/demos --out out/st/st_dirl.pt --ranking-weight 0
    python scripts/space_time_irl.py eval --model out/st/st_dirl.pt [--invisible]
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from dataclasses import replace

import numpy as np
import torch

from solonav.eval.metrics import aggregate
from solonav.eval.runner import EpisodeSpec, run_episodes
from solonav.features import FeatureStack
from solonav.features.grid import grid_segments
from solonav.features.stack import FeatureSpec
from solonav.irl.medirl import ranking_loss
from solonav.irl.model import load_reward_model, save_reward_model
from solonav.irl.reward_net import RewardNet, RewardNetConfig
from solonav.irl.samples import load_samples, segment_inputs
from solonav.mdp import GridMDP
from solonav.mdp.space_time import timed_path_log_likelihoods, timed_path_returns
from solonav.planning.local_planner import DEFAULT_MODELS, LocalPlannerConfig, solo_policy
from solonav.sim.recording import DemoDataset
from solonav.sim.robot import RobotConfig
from solonav.sim.world import WorldConfig

GAMMA = 0.95  # the ranking returns' discount per step, as TrainConfig.return_gamma
KEYS = ("success_rate", "collision_rate", "timeout_rate", "nav_time", "invasion_rate", "svcr", "safety_override_rate")


def timed_samples(dataset: DemoDataset, stack: FeatureStack, split: str, labels: dict) -> list[tuple]:
    """(features [K, C, H, W], timed cell path [K], SVCR) per grid segment of the split: the robot's cell every
    step until it leaves the grid (or makes a move no action makes), the features with the people moved ahead at
    constant velocity from the segment's start, as the planner sees them."""
    grid = stack.grid
    succ = GridMDP(grid.rows, grid.cols, diagonals=True).successors()
    out = []
    for rec in dataset.episodes(split):
        dt = float(rec.meta.get("world", {}).get("time_step", 0.25))
        v_pref = float(rec.meta.get("world", {}).get("robot", {}).get("v_pref", 1.0))
        every = max(1, round(grid.resolution / v_pref / dt))
        for seg in grid_segments(grid, rec.robot_pos, rec.robot_goal, rec.robot_heading, "goal"):
            key = (rec.episode_id, seg.start)
            if key not in labels:
                continue
            cells = grid.world_to_cell(rec.robot_pos[np.arange(seg.start, seg.end, every)], seg.pose)
            inside = grid.inside(cells)
            states = grid.state_of(cells[: int(np.argmin(inside)) if not inside.all() else len(cells)])
            keep = 1
            while keep < len(states) and states[keep] in succ[states[keep - 1]]:
                keep += 1
            states = states[:keep]
            if len(states) < 2:
                continue
            features = stack.compute_ahead(segment_inputs(rec, seg), [k * every * dt for k in range(len(states))])
            out.append((features, states, labels[key]))
    return out


def batch(samples: list[tuple]) -> tuple[torch.Tensor, ...]:
    """Features [B, K, C, H, W] (the last slice repeated past a path's end), paths [B, K] (-1 after), lengths and
    labels."""
    longest = max(len(s[1]) for s in samples)
    feats = np.zeros((len(samples), longest, *samples[0][0].shape[1:]), np.float32)
    paths = np.full((len(samples), longest), -1, np.int64)
    for i, (f, p, _) in enumerate(samples):
        feats[i, : len(p)], feats[i, len(p):], paths[i, : len(p)] = f, f[-1], p
    return (torch.from_numpy(feats), torch.from_numpy(paths), torch.tensor([len(s[1]) for s in samples]),
            torch.tensor([s[2] for s in samples], dtype=torch.float64))


def rewards(net: RewardNet, feats: torch.Tensor) -> torch.Tensor:
    b, k = feats.shape[:2]
    return net(feats.reshape(b * k, *feats.shape[2:])).reshape(b, k, *feats.shape[-2:]).double()


def returns(mdp: GridMDP, r: torch.Tensor, paths: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    discount = (GAMMA ** torch.arange(r.shape[1], dtype=r.dtype))[None, :, None, None]
    return timed_path_returns(mdp, r * discount, paths, lengths)


def scores(net: RewardNet, mdp: GridMDP, val: tuple) -> tuple[float, float]:
    """Validation NLL per move and ranking accuracy over all pairs with different labels."""
    with torch.no_grad():
        r = rewards(net, val[0])
        nll = float(-timed_path_log_likelihoods(mdp, r, val[1], val[2]).sum() / (val[2] - 1).sum())
        ret = returns(mdp, r, val[1], val[2]).numpy()
    y = val[3].numpy()
    i, j = np.triu_indices(len(y), 1)
    differ = y[i] != y[j]
    return nll, float(((ret[i] > ret[j]) == (y[i] < y[j]))[differ].mean())


def train(args: argparse.Namespace) -> None:
    torch.set_num_threads(1)
    _, record = load_reward_model(DEFAULT_MODELS["solo"])  # the shipped model's layers; its grid unless given
    spec = FeatureSpec.from_dict(record["feature_spec"])
    if args.rows is not None:
        spec = replace(spec, rows=args.rows, cols=args.rows, resolution=args.resolution)
    stack = FeatureStack.from_spec(spec)
    mdp = GridMDP(stack.grid.rows, stack.grid.cols, diagonals=True)
    dataset = DemoDataset.open(args.data)
    t0 = time.time()
    plain = load_samples(dataset, stack, splits=("train", "val"))  # the time-free cut: its SVCR labels
    labels = {(s.episode_id, s.t_start): s.svcr for split in plain.values() for s in split}
    train_s, val_s = (timed_samples(dataset, stack, split, labels) for split in ("train", "val"))
    print(f"timed samples: {len(train_s)} train, {len(val_s)} val, mean "
          f"{np.mean([len(s[1]) for s in train_s]):.2f} cells ({time.time() - t0:.0f} s)", flush=True)
    torch.manual_seed(args.seed)
    net = RewardNet(RewardNetConfig(in_channels=len(spec.channels), hidden=(32, 32)))
    optimizer = torch.optim.Adam(net.parameters(), lr=args.lr, weight_decay=1e-4)
    y = np.array([s[2] for s in train_s])
    val = batch(val_s)
    for step in range(args.steps):
        rng = np.random.default_rng([args.seed, step])
        pairs = []
        while len(pairs) < 16:
            a, b = rng.integers(len(train_s), size=2)
            if y[a] != y[b]:
                pairs.append((a, b))
        members, inverse = np.unique(np.array(pairs).reshape(-1), return_inverse=True)
        feats, paths, lengths, labels_b = batch([train_s[k] for k in members])
        r = rewards(net, feats)
        nll = -timed_path_log_likelihoods(mdp, r, paths, lengths).mean()
        ret = returns(mdp, r, paths, lengths)
        idx = torch.from_numpy(inverse.reshape(-1, 2))
        rank = ranking_loss(ret[idx[:, 0]], ret[idx[:, 1]], labels_b[idx[:, 0]], labels_b[idx[:, 1]])
        loss = nll + args.ranking_weight * rank
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if (step + 1) % 250 == 0:
            print(f"step {step + 1}: nll {nll.item():.3f} ranking {rank.item():.3f}; val nll/move, ranking "
                  f"accuracy {scores(net, mdp, val)} ({time.time() - t0:.0f} s)", flush=True)
    nll, accuracy = scores(net, mdp, val)
    metrics = {"val_nll_per_move": nll, "val_ranking_accuracy": accuracy, "space_time": True, "diagonals": True,
               "train_samples": len(train_s), "ranking_weight": args.ranking_weight, "steps": args.steps}
    save_reward_model(args.out, net, spec, metrics=metrics, command="python scripts/space_time_irl.py train "
                      f"--data {args.data} --out {args.out} --steps {args.steps} --ranking-weight "
                      f"{args.ranking_weight} --lr {args.lr} --seed {args.seed}"
                      + (f" --rows {args.rows} --resolution {args.resolution}" if args.rows else ""))
    print(json.dumps({"out": args.out, **metrics}))


def policy(model: str, safety: bool):
    config = LocalPlannerConfig(objective="space_time", diagonals=True)
    return solo_policy(model, safety=safety, config=config)


def evaluate(args: argparse.Namespace) -> None:
    specs = [EpisodeSpec("circle_crossing", "val", i) for i in range(args.episodes)]
    config = WorldConfig(robot=RobotConfig(visible=not args.invisible))
    out = {"model": args.model, "visible": not args.invisible}
    for label, safety in (("check", True), ("no_check", False)):
        results = run_episodes(functools.partial(policy, args.model, safety), specs, config, workers=args.workers)
        summary = aggregate([r.metrics for r in results])
        out[label] = {k: summary[k] for k in KEYS}
    print(json.dumps(out))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train")
    t.add_argument("--data", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--steps", type=int, default=1500)
    t.add_argument("--ranking-weight", type=float, default=100.0, help="0: plain MEDIRL")
    t.add_argument("--lr", type=float, default=3e-3)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--rows", type=int, default=None, help="a square grid of this many cells (default: shipped)")
    t.add_argument("--resolution", type=float, default=1.0, help="its cell size (m), with --rows")
    e = sub.add_parser("eval")
    e.add_argument("--model", required=True)
    e.add_argument("--episodes", type=int, default=100)
    e.add_argument("--invisible", action="store_true")
    e.add_argument("--workers", type=int, default=1)
    args = p.parse_args()
    train(args) if args.command == "train" else evaluate(args)


if __name__ == "__main__":
    main()
