"""scripts/study_exit_irl.py: MaxEnt over paths to the grid's exits, against enumeration of every path."""

from __future__ import annotations

import importlib
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]


def _study():
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        return importlib.import_module("study_exit_irl")
    finally:
        sys.path.remove(str(ROOT / "scripts"))


def _problem(rows: int = 2, cols: int = 3, seed: int = 0):
    rng = np.random.default_rng(seed)
    cost = torch.from_numpy(rng.uniform(0, 2, (1, rows, cols)))
    exits = torch.zeros(1, rows, cols, dtype=torch.bool)
    exits[0, 0, -1] = exits[0, -1, 0] = True
    rest = torch.from_numpy(rng.uniform(0, 3, (1, rows, cols)))
    return cost, exits, rest


def _paths(rows: int, cols: int, start: int, max_moves: int):
    """Every cell path from ``start`` of at most ``max_moves`` moves on the grid (4 neighbours)."""
    def step(cell):
        r, c = divmod(cell, cols)
        return [(r + dr) * cols + c + dc for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
                if 0 <= r + dr < rows and 0 <= c + dc < cols]
    paths = [[start]]
    frontier = [[start]]
    for _ in range(max_moves):
        frontier = [p + [n] for p in frontier for n in step(p[-1])]
        paths += frontier
    return paths


def _path_cost(path, c, exits, rest) -> float:
    return sum(c[s] + 1 for s in path[:-1]) + c[path[-1]] + 1 + rest[path[-1]]


def test_soft_cost_to_go_is_minus_log_of_the_sum_over_every_path():
    study = _study()
    cost, exits, rest = _problem()
    moves = 4
    to_go = study.soft_to_go(cost, exits, rest, moves)[0][-1]
    c, e, r = cost.reshape(-1).numpy(), exits.reshape(-1).numpy(), rest.reshape(-1).numpy()
    for start in range(6):
        leaving = [p for p in _paths(2, 3, start, moves) if e[p[-1]]]
        expected = -math.log(sum(math.exp(-_path_cost(p, c, e, r)) for p in leaving))
        assert abs(float(to_go[0, start]) - expected) < 1e-9


def test_path_probabilities_sum_to_one_and_first_moves_are_their_marginal():
    """Over every path that leaves within the model's horizon (rows + cols moves), the likelihoods sum to 1; the
    first-move likelihood of a path is the total probability of the paths that begin with that move."""
    study = _study()
    cost, exits, rest = _problem(2, 2, seed=1)
    exits = torch.tensor([[[False, True], [True, False]]])
    leaving = [p for p in _paths(2, 2, 0, 4) if exits.reshape(-1)[p[-1]]]
    longest = max(map(len, leaving))
    padded = torch.tensor([p + [-1] * (longest - len(p)) for p in leaving])
    n = len(leaving)
    samples = study.ExitSamples(torch.zeros(n, 1, 2, 2), padded, exits.expand(n, -1, -1), rest.expand(n, -1, -1))
    ll, counted = study.log_likelihoods(cost.expand(n, -1, -1), samples)
    assert abs(float(ll.exp().sum()) - 1.0) < 1e-9
    assert (counted == torch.tensor([len(p) for p in leaving])).all()
    first, _ = study.log_likelihoods(cost.expand(n, -1, -1), samples, first_moves=1)
    for k, p in enumerate(leaving):
        if len(p) > 1:
            same_start = [j for j, q in enumerate(leaving) if len(q) > 1 and q[1] == p[1]]
            assert abs(float(first[k].exp()) - float(ll[same_start].exp().sum())) < 1e-9


def test_likelihood_gradient_matches_finite_differences():
    study = _study()
    cost, exits, rest = _problem(2, 3, seed=2)
    path = torch.tensor([[3, 4, 1, 2]])  # (1, 0) -> (1, 1) -> (0, 1) -> (0, 2), an exit
    samples = study.ExitSamples(torch.zeros(1, 1, 2, 3), path, exits, rest)
    assert torch.autograd.gradcheck(lambda c: study.log_likelihoods(c, samples)[0], (cost.clone().requires_grad_(),))


def test_neighbours_leave_the_grid_to_the_blocked_state():
    nb = _study().neighbours(2, 3).numpy()
    assert nb.shape == (6, 4)
    assert list(nb[0]) == [6, 3, 6, 1]  # up off the grid, down to (1, 0), left off, right to (0, 1)
    assert list(nb[5]) == [2, 6, 4, 6]


def test_the_planner_plans_the_learned_cost_to_the_exit_toward_the_goal(tmp_path):
    """With every cell's cost the same, the cheapest way out is straight ahead to the far edge (the rest of the way
    to a goal far ahead is shortest there), and the plan is a path of single moves."""
    study = _study()
    from solonav.features import FeatureInput, FeatureStack, GridPose, LocalGrid
    from solonav.features.layers import LAYERS
    from solonav.irl.model import save_reward_model
    from solonav.irl.reward_net import RewardNet, RewardNetConfig
    from solonav.planning.local_planner import LocalPlannerConfig

    grid = LocalGrid(7, 7, 0.5, 3)
    stack = FeatureStack(grid, [LAYERS[name]() for name in study.LAYER_NAMES])
    net = RewardNet(RewardNetConfig(in_channels=len(stack.spec.channels)))
    with torch.no_grad():
        for parameter in net.parameters():
            parameter.zero_()
    save_reward_model(tmp_path / "flat.pt", net, stack.spec)
    planner = study.exit_cost_planner(str(tmp_path / "flat.pt"), LocalPlannerConfig(), True)
    goal = np.array([10.0, 0.0])
    inputs = FeatureInput(GridPose(0.0, 0.0, 0.0), 0.0, goal[None])
    _, reward, plan = planner.plan(inputs, goal, 1.0)
    assert np.allclose(reward, -math.log(2))  # softplus(0)
    assert plan.path[0] == grid.robot_cell and plan.path[-1] == (0, grid.robot_cell[1])
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in itertools.pairwise(plan.path))


def test_samples_every_step_pair_each_move_with_its_own_map(tmp_path):
    """A robot driving straight at its goal at 1 m/s: cut every 0.5 s on cells of 0.5 m, each sample is one cell
    forward from the robot's cell, on the map of that moment; the paper's cut runs on to the grid's far edge."""
    from solonav.features import FeatureStack, LocalGrid
    from solonav.features.layers import LAYERS
    from solonav.sim.recording import DemoDataset
    from tests.sim.test_recording import straight_record

    study = _study()
    grid = LocalGrid(7, 7, 0.5, 3)
    stack = FeatureStack(grid, [LAYERS[name]() for name in study.LAYER_NAMES])
    dataset = DemoDataset.open(tmp_path / "ds", create=True)
    dataset.add(straight_record(steps=12, jolt_at=None), "train")
    robot, ahead = grid.robot_state, grid.robot_state - grid.cols
    every = study.cut(dataset, stack, "train", every=0.5)
    assert every.paths.tolist() == [[robot, ahead]] * 6
    people = stack.spec.channels.index("arrival_conflict")
    # the person stands 2.1 m ahead of the start: 1.6 m ahead at the second sample, 0.6 m at the fourth
    assert every.features[1, people].min() == -1 and not torch.equal(every.features[1], every.features[3])
    paper = study.cut(dataset, stack, "train")
    assert paper.paths[0].tolist() == [robot - k * grid.cols for k in range(grid.robot_row + 1)]
