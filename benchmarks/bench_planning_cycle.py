"""Benchmark: one SoLo planning cycle, and batched soft value iteration + SVF throughput.

1. Planning cycle (single core): all feature layers from a 360-beam scan and 20 tracked people, the reward
   network's forward pass, finite-horizon value iteration and the cell path; median latency on 3 x 3 (1 m),
   31 x 31 (0.1 m) and 64 x 64 (0.05 m) grids. Targets: < 0.5 ms at 3 x 3, < 10 ms at 64 x 64. Reference in
   the same run: the same cycle through torch (reward net in torch, the batched successor-table solver). Also the
   exit objective's cycle (the planner's default) and the space-time objective's (features and reward for every
   slice of 4 s ahead, one slice per cell at 1 m/s), with its ratio to the exit cycle.
2. Training throughput: soft value iteration + expected SVF on 32 x 32 maps, batch 64 (maps per second),
   against the same computation with a dense S x A x S transition tensor.

    .venv/bin/python benchmarks/bench_planning_cycle.py [--json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # single core, set before numpy loads
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from solonav.features import FeatureStack, LocalGrid, inputs_from_observation  # noqa: E402
from solonav.irl.reward_net import NumpyRewardFunction, RewardNet  # noqa: E402
from solonav.mdp import GridMDP, best_path, expected_svf, hard_value_iteration, soft_value_iteration  # noqa: E402
from solonav.mdp.planning import plan_in_space_time, plan_on_grid, plan_to_exit  # noqa: E402
from solonav.sim import ActionXY, TrackerConfig, World, WorldConfig, make_scene  # noqa: E402

GRIDS = ((3, 1.0), (31, 0.1), (64, 0.05))
SPACE_TIME_HORIZON = 4.0  # s: LocalPlannerConfig.time_horizon's default


def crowded_observation():
    world = World(WorldConfig(tracker=TrackerConfig(range=20.0)))
    obs = world.reset(make_scene("circle_crossing", "test", 0, human_num=20, circle_radius=6.0))
    for _ in range(8):
        obs = world.step(ActionXY(0.0, 0.8)).observation
    assert len(obs.scan.ranges) == 360 and len(obs.people) == 20
    return obs


def median_ms(fn, repeats: int) -> float:
    fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(samples)


def measure_grid(size: int, res: float, net: RewardNet, obs, repeats: int) -> dict:
    grid = LocalGrid(size, size, res)
    stack = FeatureStack(grid)
    mdp = GridMDP(size, size)
    succ = mdp.successors_torch()
    fast_net = NumpyRewardFunction(net)

    def fast() -> list:
        phi = stack.compute(inputs_from_observation(obs))
        return plan_on_grid(fast_net(phi), grid.robot_cell).path

    def reference() -> list:
        phi = stack.compute(inputs_from_observation(obs))
        with torch.inference_mode():
            reward = net(torch.from_numpy(phi)).double()
            solution = hard_value_iteration(mdp, reward, gamma=1.0, horizon=size + size, successors=succ)
        return best_path(mdp, solution, grid.robot_state)

    exits = np.zeros((size, size), dtype=bool)
    exits[0] = True  # the planner's default objective: the cheapest path to the far edge

    def exit_cycle() -> list:
        phi = stack.compute(inputs_from_observation(obs))
        return plan_to_exit(fast_net(phi), grid.robot_cell, exits).path

    slices = round(SPACE_TIME_HORIZON / res)  # one slice per cell's travel at 1 m/s

    def space_time_cycle() -> list:
        inputs = inputs_from_observation(obs)
        rewards = np.stack([fast_net(phi) for phi in stack.compute_ahead(inputs, [k * res for k in range(slices + 1)])])
        return plan_in_space_time(rewards, grid.robot_cell, exits).path

    assert [r * size + c for r, c in fast()] == reference(), "fast and reference planners disagree"
    assert exit_cycle()[-1][0] == 0, "the exit plan does not reach the far edge"
    features_ms = median_ms(lambda: stack.compute(inputs_from_observation(obs)), repeats)
    cycle_ms = median_ms(fast, repeats)
    exit_ms = median_ms(exit_cycle, repeats)
    ref_ms = median_ms(reference, max(5, repeats // 4))
    space_time_ms = median_ms(space_time_cycle, max(5, repeats // 20))
    return {"grid": f"{size}x{size}", "resolution_m": res, "features_ms": features_ms, "cycle_ms": cycle_ms,
            "reference_cycle_ms": ref_ms, "speedup": ref_ms / cycle_ms, "exit_cycle_ms": exit_ms,
            "space_time_slices": slices + 1, "space_time_cycle_ms": space_time_ms,
            "space_time_vs_exit": space_time_ms / exit_ms}


def planning_cycle(repeats: int) -> list[dict]:
    torch.manual_seed(0)
    net = RewardNet()
    obs = crowded_observation()
    return [measure_grid(size, res, net, obs, repeats) for size, res in GRIDS]


def dense_soft_vi_svf(dense: torch.Tensor, reward: torch.Tensor, start: torch.Tensor, horizon: int) -> torch.Tensor:
    """The same soft VI + SVF with a dense S x A x S one-hot transition tensor."""
    value = reward
    log_pis = []
    for _ in range(horizon):
        q = reward.unsqueeze(-1) + torch.einsum("sap,bp->bsa", dense, value)
        value = torch.logsumexp(q, dim=-1)
        log_pis.append(q - value.unsqueeze(-1))
    log_pis.reverse()
    dist = torch.zeros_like(reward)
    dist[torch.arange(len(start)), start] = 1.0
    total = dist
    for t in range(horizon):
        dist = torch.einsum("bsa,sap->bp", dist.unsqueeze(-1) * log_pis[t].exp(), dense)
        total = total + dist
    return total


def throughput(batch: int = 64, size: int = 32, horizon: int = 32) -> dict:
    mdp = GridMDP(size, size)
    succ = mdp.successors_torch()
    reward = torch.randn(batch, size * size, generator=torch.Generator().manual_seed(0)) * 0.5
    start = torch.full((batch,), (size - 1) * size + size // 2)
    dense = torch.zeros(mdp.n_states, mdp.n_actions, mdp.n_states)
    dense[torch.arange(mdp.n_states)[:, None], torch.arange(mdp.n_actions)[None], succ] = 1.0

    def ours() -> torch.Tensor:
        policy = soft_value_iteration(mdp, reward.reshape(batch, size, size), horizon=horizon, successors=succ)
        return expected_svf(mdp, policy, start, successors=succ)

    ours_out = ours()
    ref_out = dense_soft_vi_svf(dense, reward, start, horizon)
    assert torch.allclose(ours_out, ref_out, atol=1e-3), "dense reference disagrees"
    ours_s = median_ms(ours, 5) / 1e3
    ref_s = median_ms(lambda: dense_soft_vi_svf(dense, reward, start, horizon), 3) / 1e3
    return {"grid": f"{size}x{size}", "batch": batch, "horizon": horizon, "maps_per_s": batch / ours_s,
            "dense_maps_per_s": batch / ref_s, "speedup_vs_dense": ref_s / ours_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    report = {"planning_cycle": planning_cycle(args.repeats), "soft_vi_svf": throughput()}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print("planning cycle (features + reward net + value iteration + path), single core, median:")
    for r in report["planning_cycle"]:
        print(f"  {r['grid']:>6} @ {r['resolution_m']:.2f} m: {r['cycle_ms']:7.3f} ms "
              f"(features {r['features_ms']:.3f} ms); torch reference {r['reference_cycle_ms']:.3f} ms "
              f"-> {r['speedup']:.1f}x; with the exit objective (the planner's default) {r['exit_cycle_ms']:.3f} ms; "
              f"space-time objective ({r['space_time_slices']} slices) {r['space_time_cycle_ms']:.3f} ms, "
              f"{r['space_time_vs_exit']:.1f}x the exit cycle")
    t = report["soft_vi_svf"]
    print(f"soft VI + SVF, {t['grid']}, batch {t['batch']}, horizon {t['horizon']}: {t['maps_per_s']:.0f} maps/s; "
          f"dense S x A x S reference {t['dense_maps_per_s']:.1f} maps/s -> {t['speedup_vs_dense']:.1f}x")


if __name__ == "__main__":
    main()
