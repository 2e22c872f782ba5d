"""MaxEnt IRL on the planner's own MDP: learn a per-cell cost whose soft cheapest paths to the grid's exits explain
the demonstrations, then plan on it as learned. A study, not a shipped method (docs/planning.md, "What the
learning sees").

    python scripts/study_exit_irl.py train DATA OUT.pt [--steps 300] [--moves K | --every 0.25] \
        --rows 31 --behind 15 --resolution 0.2
    python scripts/study_exit_irl.py eval OUT.pt [--episodes 100] [--invisible] [--planner JSON] [--kp KP]

The model: each cell costs ``c = softplus(net(phi))`` (the reward net of ``solonav train``, five layers), each of the
four moves 1, and a path ends by leaving through an exit (a cell on the grid's edge, or the goal's cell) at the
rest of the way to the goal, one per cell. The probability of a cell path from the robot's cell is
``exp(-cost) / Z`` over every path that leaves within ``rows + cols`` moves (:func:`soft_to_go` is ``-log Z`` for
every start). Training maximises the likelihood of the demonstrations' cell paths (the paper's cut: features at a
grid's entry, path to its exit; ``--moves K``: only their first K moves; ``--every S``: a grid every S seconds,
each scored by the moves until the next, so each move is paired with the map it was made on). ``eval`` plans the
hard version of the same problem (cheapest path to an exit on c + 1 per move), with and without the check, on the
validation cases.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_handset_grid import LAYER_NAMES, add_planner_arguments, planner_from_args  # noqa: E402

from solonav.eval.benchmark import world_config  # noqa: E402
from solonav.eval.metrics import aggregate  # noqa: E402
from solonav.eval.runner import EpisodeSpec, run_episodes  # noqa: E402
from solonav.eval.tables import fmt  # noqa: E402
from solonav.features import FeatureStack, LocalGrid  # noqa: E402
from solonav.features.grid import grid_segments  # noqa: E402
from solonav.features.layers import LAYERS  # noqa: E402
from solonav.features.stack import FeatureSpec  # noqa: E402
from solonav.irl.model import load_reward_model, save_reward_model  # noqa: E402
from solonav.irl.reward_net import RewardNet, RewardNetConfig  # noqa: E402
from solonav.irl.samples import cells_along, segment_inputs, time_step  # noqa: E402
from solonav.mdp.planning import GridPlan, _descend, _exit_to_go  # noqa: E402
from solonav.planning.local_planner import SoloPlanner  # noqa: E402
from solonav.sim.recording import DemoDataset  # noqa: E402

MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))
BLOCKED = 1e4  # the cost of going off the grid, and of leaving where there is no exit


def neighbours(rows: int, cols: int) -> torch.Tensor:
    """[S, 4] the state each move reaches; S (one past the last state) off the grid."""
    r, c = np.divmod(np.arange(rows * cols), cols)
    out = [np.where((0 <= r + dr) & (r + dr < rows) & (0 <= c + dc) & (c + dc < cols), (r + dr) * cols + c + dc,
                    rows * cols) for dr, dc in MOVES]
    return torch.from_numpy(np.stack(out, 1))


def exit_maps(grid: LocalGrid, pose, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exits (the grid's edge, and the goal's cell if it is on the grid) and the rest of the way from each cell
    to the goal, in cells."""
    exits = np.zeros(grid.shape, dtype=bool)
    exits[0] = exits[-1] = exits[:, 0] = exits[:, -1] = True
    cell = grid.local_to_cell(pose.to_local(np.asarray(goal, dtype=float)[None]))[0]
    if grid.inside(cell[None])[0]:
        exits[tuple(cell)] = True
    rest = np.linalg.norm(grid.cell_centers_world(pose) - goal, axis=-1).reshape(grid.shape) / grid.resolution
    return exits, rest


def soft_to_go(cost: torch.Tensor, exits: torch.Tensor, rest: torch.Tensor, moves: int
               ) -> tuple[torch.Tensor, torch.Tensor]:
    """G[m] [moves + 1, B, S]: -log of the sum over every path from each cell that leaves within m moves of
    exp(-its cost); and the cost of leaving from each cell [B, S]. A path's cost: each cell's cost, 1 per move,
    and at its exit the cell's cost, 1 and the rest of the way (what the planner's exit objective charges, at step
    cost 1)."""
    batch = cost.shape[0]
    c = cost.reshape(batch, -1)
    nb = neighbours(*cost.shape[-2:])
    leave = torch.where(exits.reshape(batch, -1), c + 1 + rest.reshape(batch, -1), torch.full_like(c, BLOCKED))
    to_go = [leave]
    for _ in range(moves):
        padded = torch.cat([to_go[-1], c.new_full((batch, 1), BLOCKED)], 1)
        through = c - torch.logsumexp(-(padded[:, nb] + 1), -1)
        to_go.append(-torch.logaddexp(-leave, -through))
    return torch.stack(to_go), leave


@dataclasses.dataclass
class ExitSamples:
    features: torch.Tensor  # [B, C, H, W]
    paths: torch.Tensor  # [B, L], -1 past the end; each path ends at its first exit cell
    exits: torch.Tensor  # [B, H, W]
    rest: torch.Tensor  # [B, H, W]

    def take(self, index: np.ndarray) -> ExitSamples:
        paths = self.paths[index]
        longest = int((paths >= 0).sum(1).max())
        return ExitSamples(self.features[index], paths[:, :longest], self.exits[index], self.rest[index])


def cut(dataset: DemoDataset, stack: FeatureStack, split: str, every: float = 0.0) -> ExitSamples:
    """The samples of ``split``, each path cut at its first exit cell. ``every`` 0: the paper's cut (features at a
    grid's entry, path to its exit; a path that ends inside the grid elsewhere, an episode that ended there, is
    left out); ``every`` S seconds: a grid every S seconds (``grid_segments(every=...)``), whose paths are the start
    of a path (scored by their moves)."""
    features, paths, exits, rests = [], [], [], []
    for record in dataset.episodes(split):
        frames = round(every / time_step(record))
        for segment in grid_segments(stack.grid, record.robot_pos, record.robot_goal, every=frames):
            path = np.array(cells_along(stack.grid, segment.pose, record.robot_pos[segment.start:segment.end + 1]))
            exit_mask, rest = exit_maps(stack.grid, segment.pose, record.robot_goal)
            if len(path) < 2 or (not frames and not exit_mask.reshape(-1)[path[-1]]):
                continue
            on_exit = np.flatnonzero(exit_mask.reshape(-1)[path])
            features.append(stack.compute(segment_inputs(record, segment)).astype(np.float32))
            paths.append(path[:on_exit[0] + 1] if len(on_exit) else path)
            exits.append(exit_mask)
            rests.append(rest.astype(np.float32))
    if not paths:
        raise SystemExit(f"{dataset.root} has no {split} samples")
    padded = np.full((len(paths), max(map(len, paths))), -1)
    for k, path in enumerate(paths):
        padded[k, :len(path)] = path
    return ExitSamples(torch.from_numpy(np.stack(features)), torch.from_numpy(padded),
                       torch.from_numpy(np.stack(exits)), torch.from_numpy(np.stack(rests)))


def log_likelihoods(cost: torch.Tensor, samples: ExitSamples, first_moves: int = 0
                    ) -> tuple[torch.Tensor, torch.Tensor]:
    """log P of each sample's path [B] (``first_moves`` > 0: of its first moves only) and the moves counted [B],
    under the paths that leave within ``rows + cols`` moves."""
    batch = len(samples.paths)
    horizon = sum(cost.shape[-2:])
    to_go, leave = soft_to_go(cost, samples.exits, samples.rest, horizon)
    c = cost.reshape(batch, -1)
    count = (samples.paths >= 0).sum(1) - 1
    cells = samples.paths.clamp(min=0)
    t = torch.arange(cells.shape[1] - 1)[None]
    budget = (horizon - t).clamp(min=1)  # the moves left before step t
    here, there = cells[:, :-1], cells[:, 1:]
    g_here = to_go[budget, torch.arange(batch)[:, None], here]
    g_there = to_go[budget - 1, torch.arange(batch)[:, None], there]
    step = -(c.gather(1, here) + 1 + g_there) + g_here  # log pi_t(there | here)
    if first_moves:
        counted = torch.clamp(count, max=first_moves)
        return (step * (t < counted[:, None])).sum(1), counted
    rows = torch.arange(batch)
    last = cells[rows, count]
    leaving = -leave[rows, last] + to_go[horizon - count, rows, last]  # log P(leave now | at the last cell)
    return (step * (t < count[:, None])).sum(1) + leaving, count + 1


def train(args: argparse.Namespace) -> None:
    _, grid, _ = planner_from_args(args)
    torch.set_num_threads(1)  # the same command, the same model (more threads sum in another order)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    stack = FeatureStack(grid, [LAYERS[name]() for name in LAYER_NAMES])
    dataset = DemoDataset.open(args.data)
    train_set, val_set = cut(dataset, stack, "train", args.every), cut(dataset, stack, "val", args.every)
    moves = args.moves or (train_set.paths.shape[1] if args.every else 0)  # a step's path is the start of a path
    print(f"{len(train_set.paths)} training, {len(val_set.paths)} validation samples", flush=True)
    net = RewardNet(RewardNetConfig(in_channels=len(stack.spec.channels)))
    optimizer = torch.optim.Adam(net.parameters(), lr=3e-3, weight_decay=1e-4)
    start = time.time()
    for _ in range(args.steps):
        batch = train_set.take(rng.choice(len(train_set.paths), 32))
        ll, counted = log_likelihoods(F.softplus(net(batch.features)), batch, moves)
        loss = -ll.sum() / counted.sum()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        ll, counted = log_likelihoods(F.softplus(net(val_set.features)), val_set, moves)
        channel = stack.spec.channels.index("arrival_conflict")
        on, off = val_set.features.clone(), val_set.features.clone()
        on[:, channel], off[:, channel] = -1.0, 0.0
        conflict, clear = F.softplus(net(on)).mean().item(), F.softplus(net(off)).mean().item()
    metrics = {"val_nll_per_move": float(-ll.sum() / counted.sum()), "cell_cost_conflict": conflict,
               "cell_cost_clear": clear, "train_seconds": time.time() - start, "steps": args.steps,
               "moves": args.moves, "every": args.every, "data_digest": dataset.digest()}
    save_reward_model(args.out, net, stack.spec, metrics=metrics, command="python " + " ".join(sys.argv))
    print(f"validation NLL per move {metrics['val_nll_per_move']:.4f}; mean cell cost with every cell a conflict "
          f"{conflict:.3f}, with none {clear:.3f} (a move costs 1); {metrics['train_seconds']:.0f} s")


class ExitCostPlanner(SoloPlanner):
    """The SoLo planner on the learned cost as learned: cheapest path to an exit on c + 1 per move, the rest of
    the way at 1 per cell (no normalisation, no other step cost)."""

    def plan(self, inputs, waypoint, speed):
        features = self.stack.compute(inputs)
        cost = np.logaddexp(0.0, np.asarray(self.reward_fn(features), dtype=float))  # softplus of the net's output
        exits, rest = exit_maps(self.grid, inputs.pose, waypoint)
        moves = [(dr, dc, 1.0) for dr, dc in MOVES]
        to_go, leave = _exit_to_go(np.round(cost, 9), exits, np.round(rest, 9), 1.0, moves)
        return features, -cost, GridPlan(to_go[None], _descend(to_go, leave, exits, self.grid.robot_cell, moves))


def exit_cost_planner(path: str, config, safety: bool) -> ExitCostPlanner:
    net, record = load_reward_model(path)
    config = dataclasses.replace(config, safety=dataclasses.replace(config.safety, enabled=safety))
    return ExitCostPlanner(net, FeatureSpec.from_dict(record["feature_spec"]), config=config, name="solo-exit-irl")


def evaluate(args: argparse.Namespace) -> None:
    _, _, config = planner_from_args(args)
    setting = "invisible" if args.invisible else "visible"
    specs = [EpisodeSpec("circle_crossing", "val", i) for i in range(args.episodes)]
    figures = []
    for safety in (True, False):
        results = run_episodes(functools.partial(exit_cost_planner, args.model, config, safety), specs,
                               world_config(setting), workers=args.workers, audit_safety=not safety)
        a = aggregate([r.metrics for r in results])
        figures.append(f"{fmt(a['success_rate'], 2)} / {fmt(a['nav_time'], 2)} s / {fmt(a['invasion_rate'])} / "
                       f"{fmt(a['svcr'])} / {fmt(a['safety_override_rate' if safety else 'safety_audit_rate'], 2)}")
    print("| model | robot | check: success / time / invasion / SVCR / overrides | no check: ... / audit |")
    print("|---|---|---|---|")
    print(f"| {args.model} | {setting} | {figures[0]} | {figures[1]} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_train = sub.add_parser("train")
    p_train.add_argument("data")
    p_train.add_argument("out")
    p_train.add_argument("--steps", type=int, default=300)
    p_train.add_argument("--moves", type=int, default=0, help="only the first K moves' likelihood (0: the path)")
    p_train.add_argument("--every", type=float, default=0.0, metavar="SECONDS",
                         help="a sample every SECONDS (0.25: every step) instead of one per grid")
    p_train.add_argument("--seed", type=int, default=0)
    p_eval = sub.add_parser("eval")
    p_eval.add_argument("model")
    p_eval.add_argument("--episodes", type=int, default=100)
    p_eval.add_argument("--invisible", action="store_true")
    p_eval.add_argument("--workers", type=int, default=2)
    for p in (p_train, p_eval):
        add_planner_arguments(p)
    args = parser.parse_args()
    train(args) if args.command == "train" else evaluate(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
