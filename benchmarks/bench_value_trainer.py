"""Benchmark: RL episodes per second of the fast value-network trainer against CrowdNav's loop, in one process.

Both trainers run the same RL episodes (training cases from 3000 on, CrowdNav's epsilon schedule from episode 0,
the replay memory starting with the same IL pairs, CrowdNav's 100 SGD batches of 100 after every episode) from the
same weights:

- ``sequential``: today's trainer (``solonav baselines train --sequential``: one episode at a time, eager SGD);
- ``fast``: ``solonav.baselines.vec_train`` with worker processes, rounds of episodes stepped together and the
  compiled SGD step (its compilation is paid in a warm-up run first, once per training).

Prints seconds, RL episodes per second, their ratio, the split between rollouts and learning, rollouts alone
(the simulator and the batched lookahead, no SGD), and the full schedule (IL 3000 episodes + 50 epochs, RL 10000
episodes, 21 validations of 100 cases) extrapolated from these figures.

    .venv/bin/python benchmarks/bench_value_trainer.py [--kind sarl] [--episodes 40] [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time

import torch

from solonav.baselines.crowdnav_rl import ValueNetworkPolicy
from solonav.baselines.crowdnav_train import (
    ReplayMemory,
    RLConfig,
    SGDStep,
    collect_il_data,
    fit_value_net,
    il_world_config,
    run_value_episode,
    train_rl,
    training_scenario_options,
)
from solonav.baselines.value_nets import make_value_net
from solonav.baselines.vec_train import (
    EpisodeTask,
    RolloutSetting,
    make_rollouts,
    train_rl_together,
    validate_together,
)
from solonav.sim.scenarios import make_scene
from solonav.sim.world import World


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kind", default="sarl")
    parser.add_argument("--episodes", type=int, default=40, help="RL episodes per trainer")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--episodes-per-round", type=int, default=10)
    parser.add_argument("--il-episodes", type=int, default=100, help="ORCA episodes for the starting weights")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    torch.set_num_threads(1)
    options = training_scenario_options(args.kind)
    setting = RolloutSetting(args.kind, scenario_options=tuple(options.items()))
    rollouts = make_rollouts(setting, args.workers)  # forked before any torch work in this process
    torch.manual_seed(0)
    start_net = make_value_net(args.kind)
    il = collect_il_data(args.il_episodes, scenario_options=options)
    fit_value_net(start_net, il.states, il.values, epochs=2)
    memory = ReplayMemory(100_000)
    memory.push(il.states, il.values)
    rl = RLConfig(episodes=args.episodes, validation_cases=0)
    figures: dict = {"kind": args.kind, "episodes": args.episodes, "workers": args.workers,
                     "episodes_per_round": args.episodes_per_round, "torch_threads": 1}

    net = copy.deepcopy(start_net)
    t = time.perf_counter()
    train_rl(net, rl, start=3000, memory=copy.deepcopy(memory), scenario_options=options)
    sequential = time.perf_counter() - t

    def fast() -> dict:
        return train_rl_together(copy.deepcopy(start_net), rollouts, rl, start=3000, memory=copy.deepcopy(memory),
                                 episodes_per_round=args.episodes_per_round, compile=True,
                                 dt_v_pref=0.25)

    t = time.perf_counter()
    warm = train_rl_together(net, rollouts, RLConfig(episodes=args.episodes_per_round, validation_cases=0),
                             start=3000, memory=copy.deepcopy(memory), episodes_per_round=args.episodes_per_round,
                             compile=True)
    figures["warm_up_seconds"] = round(time.perf_counter() - t, 1)
    del warm
    t = time.perf_counter()
    record = fast()
    fast_seconds = time.perf_counter() - t
    figures.update(sequential_seconds=round(sequential, 1), fast_seconds=round(fast_seconds, 1),
                   sequential_episodes_per_second=round(args.episodes / sequential, 3),
                   fast_episodes_per_second=round(args.episodes / fast_seconds, 3),
                   ratio=round(sequential / fast_seconds, 2), fast_split=record["timing"])

    # rollouts alone: CrowdNav's policy one episode at a time against the workers' batched rounds
    world, policy = World(il_world_config()), ValueNetworkPolicy(start_net, epsilon=0.3, lookahead="oracle")
    cases = range(3000, 3000 + args.episodes)
    t = time.perf_counter()
    for case in cases:
        run_value_episode(world, policy, make_scene("circle_crossing", "train", case, **options))
    rollout_sequential = time.perf_counter() - t
    t = time.perf_counter()
    for first in range(0, args.episodes, args.episodes_per_round):
        rollouts.run(start_net, [EpisodeTask("train", c, 0.3, 0) for c in cases[first:first + args.episodes_per_round]])
    rollout_fast = time.perf_counter() - t
    figures["rollouts_only"] = {"sequential_seconds": round(rollout_sequential, 2),
                                "fast_seconds": round(rollout_fast, 2),
                                "ratio": round(rollout_sequential / rollout_fast, 2)}
    t = time.perf_counter()
    validate_together(rollouts, start_net, 100)
    validation = time.perf_counter() - t
    step = SGDStep(copy.deepcopy(start_net), 0.01, compile=True)
    batches = [memory.sample(100, torch.Generator().manual_seed(i)) for i in range(50)]
    for batch in batches:
        step(*batch)
    t = time.perf_counter()
    for batch in batches:
        step(*batch)
    sgd_step = (time.perf_counter() - t) / len(batches)
    rollouts.close()
    il_steps = 50 * 1354  # 50 epochs of CrowdNav's ~135000 five-human IL pairs, batch 100
    full = 10_000 / (args.episodes / fast_seconds) + 21 * validation + il_steps * sgd_step + 3000 * 0.015
    figures.update(validation_seconds=round(validation, 1), sgd_step_ms=round(sgd_step * 1e3, 2),
                   sgd_share_of_fast=round(args.episodes * 100 * sgd_step / fast_seconds, 2),
                   full_schedule_minutes_estimate=round(full / 60, 1))
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"{args.kind}, {args.episodes} RL episodes each, {args.workers} workers, rounds of "
          f"{args.episodes_per_round}")
    print(f"  sequential (today's trainer): {sequential:7.1f} s  {figures['sequential_episodes_per_second']:.3f} "
          f"episodes/s")
    print(f"  fast (vec_train):             {fast_seconds:7.1f} s  {figures['fast_episodes_per_second']:.3f} "
          f"episodes/s  ratio {figures['ratio']:.2f}x  (compile warm-up {figures['warm_up_seconds']} s, once)")
    print(f"  fast split: rollouts {record['timing']['rollout_seconds']} s, learning "
          f"{record['timing']['learn_seconds']} s; one compiled SGD step {figures['sgd_step_ms']} ms "
          f"(SGD is {figures['sgd_share_of_fast']:.0%} of the fast trainer's time)")
    ro = figures["rollouts_only"]
    print(f"  rollouts alone: sequential {ro['sequential_seconds']} s, batched in workers {ro['fast_seconds']} s, "
          f"ratio {ro['ratio']:.2f}x; one validation (100 cases) {figures['validation_seconds']} s")
    print(f"  full schedule (IL 3000 + RL 10000 episodes, 21 validations), estimated: "
          f"{figures['full_schedule_minutes_estimate']} min")


if __name__ == "__main__":
    main()
