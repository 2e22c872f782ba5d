"""Benchmark: the social force crowd's steps per second with 5, 20 and 100 people, against ORCA.

Each size runs the hall scene (``make_scene("hall", "train", 0, human_num=N)``: walls, pillars, tables, a
counter with its queue, walking groups) in a :class:`World` whose people wander (new goal on arrival) around a
robot standing at its start. The crowd model's own time (``velocities`` plus ``after_step``: everything the
world asks of it in a step) is measured with ``time.perf_counter`` over at least ``--steps`` steps and
``--seconds`` seconds in ``--rounds`` rounds, after a warm-up; the best and the median round are printed, and
whole world steps per second (the world's own checks included; sensors are lazy) beside them. The CrowdNav ORCA
crowd (one RVO2 simulation per person) runs the same scenes in the same process as the reference, and the ratio
of the two crowd rates is printed.

    .venv/bin/python benchmarks/bench_social_force.py [--sizes 5 20 100] [--seconds 3] [--rounds 5]
        [--max-substep 0.05] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from solonav.sim.forces import SocialForceParams
from solonav.sim.humans import HumanPolicy, make_human_policy
from solonav.sim.robot import ActionXY
from solonav.sim.scenarios import make_scene
from solonav.sim.world import HumanConfig, World, WorldConfig


class TimedPolicy:
    """Wraps a crowd model and adds up the time the world spends in it."""

    def __init__(self, inner: HumanPolicy) -> None:
        self.inner = inner
        self.seconds = 0.0
        self.calls = 0

    def reset(self, world: World) -> None:
        self.inner.reset(world)

    def velocities(self, world: World) -> np.ndarray:
        t0 = time.perf_counter()
        out = self.inner.velocities(world)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return out

    def after_step(self, world: World) -> None:
        update = getattr(self.inner, "after_step", None)
        if update is not None:
            t0 = time.perf_counter()
            update(world)
            self.seconds += time.perf_counter() - t0


def measure(policy: str, humans: int, min_steps: int, min_seconds: float, rounds: int, warmup: int = 20,
            **options) -> dict:
    """Crowd and world steps per second for ``policy`` in the hall with ``humans`` people.

    The run is cut into ``rounds`` rounds of at least ``min_steps / rounds`` steps and ``min_seconds / rounds``
    seconds each; the rate of every round is kept, and the best and the median are reported (the best is the
    least disturbed by other work on the machine, the median the typical).
    """
    scene = make_scene("hall", "train", 0, human_num=humans)
    config = WorldConfig(time_limit=1e6, humans=HumanConfig(policy=policy, new_goal_on_arrival=True))
    timed = TimedPolicy(make_human_policy(policy, **options))
    world = World(config, human_policy=timed)
    world.reset(scene)
    command = ActionXY(0.0, 0.0)

    def step() -> float:
        if world.done:  # someone walked into the standing robot: start over, outside the clock
            world.reset(scene)
        t0 = time.perf_counter()
        world.step(command)
        return time.perf_counter() - t0

    for _ in range(warmup):
        step()
    crowd_rates, world_rates, total_steps, total_crowd = [], [], 0, 0.0
    for _ in range(rounds):
        timed.seconds = 0.0
        world_seconds, steps = 0.0, 0
        while steps < max(1, min_steps // rounds) or world_seconds < min_seconds / rounds:
            world_seconds += step()
            steps += 1
        crowd_rates.append(steps / timed.seconds)
        world_rates.append(steps / world_seconds)
        total_steps += steps
        total_crowd += timed.seconds
    if not np.all(np.isfinite(world.human_pos)):
        raise RuntimeError(f"{policy} with {humans} people produced non-finite positions")
    return {"policy": policy, "humans": humans, "steps": total_steps, "crowd_seconds": total_crowd,
            "crowd_steps_per_s": max(crowd_rates), "crowd_steps_per_s_median": float(np.median(crowd_rates)),
            "world_steps_per_s": max(world_rates), "world_steps_per_s_median": float(np.median(world_rates))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 100])
    parser.add_argument("--seconds", type=float, default=3.0, help="least time measured per size and model")
    parser.add_argument("--steps", type=int, default=500, help="least social force steps per size")
    parser.add_argument("--rounds", type=int, default=5, help="rounds per size and model (best and median kept)")
    parser.add_argument("--max-substep", type=float, default=None,
                        help=f"social force sub-step (s), default {SocialForceParams().max_substep}")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    options = {} if args.max_substep is None else {"max_substep": args.max_substep}
    substep = options.get("max_substep", SocialForceParams().max_substep)
    rows = []
    for n in args.sizes:
        sf = measure("social_force", n, args.steps, args.seconds, args.rounds, **options)
        orca = measure("orca", n, args.rounds * 4, args.seconds, args.rounds)
        rows.append({"humans": n, "social_force": sf, "orca": orca,
                     "speedup": sf["crowd_steps_per_s"] / orca["crowd_steps_per_s"],
                     "speedup_median": sf["crowd_steps_per_s_median"] / orca["crowd_steps_per_s_median"]})
    machine = {"python": platform.python_version(), "numpy": np.__version__, "cpus": os.cpu_count(),
               "processor": platform.processor() or platform.machine(),
               "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}
    if args.json:
        print(json.dumps({"machine": machine, "max_substep": substep, "results": rows}, indent=2))
        return
    load = f", load average {machine['load_average'][0]:.1f}" if machine["load_average"] else ""
    print(f"hall scene, world time step 0.25 s, social force sub-step {substep} s; {machine['cpus']} CPUs{load}, "
          f"numpy {machine['numpy']}; steps per second, best (median) of {args.rounds} rounds")
    print(f"{'humans':>6}  {'social force crowd':>20} {'(world)':>8}  {'ORCA crowd':>18} {'(world)':>8}  "
          f"{'SF / ORCA':>9}")
    for row in rows:
        sf, orca = row["social_force"], row["orca"]
        print(f"{row['humans']:>6}  {sf['crowd_steps_per_s']:>9.0f} ({sf['crowd_steps_per_s_median']:>7.0f}) "
              f"{sf['world_steps_per_s']:>8.0f}  {orca['crowd_steps_per_s']:>8.1f} "
              f"({orca['crowd_steps_per_s_median']:>7.1f}) {orca['world_steps_per_s']:>8.1f}  "
              f"{row['speedup']:>8.1f}x")
    target = [r for r in rows if r["humans"] == 100]
    if target:
        best = target[0]["social_force"]["crowd_steps_per_s"]
        median = target[0]["social_force"]["crowd_steps_per_s_median"]
        verdict = "met" if median >= 1000 else ("met at best" if best >= 1000 else "NOT met")
        print(f"target >= 1000 social force steps/s at 100 people: best {best:.0f}, median {median:.0f} ({verdict})")


if __name__ == "__main__":
    main()
