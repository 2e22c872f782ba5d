"""Benchmark: CrowdNav's 500 circle-crossing test episodes with the ORCA robot.

Prints wall time and steps per second, serially and with worker processes, for both CrowdNav settings, and two
ratios: against the raw RVO2 work alone (every ORCA call the episodes make, replayed in this process with no
world logic: the floor any implementation on pyrvo must pay) and against CrowdNav's own code, which takes about
3 s for the invisible setting on this 2-core machine (the figure given in the issue; CrowdNav is not installed
here, so it cannot be run in the same process).

    .venv/bin/python benchmarks/bench_episodes.py [--episodes 500] [--json]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import time

import pyrvo

from solonav.baselines import ORCARobot
from solonav.eval import EpisodeSpec, aggregate, run_episodes
from solonav.sim.robot import RobotConfig
from solonav.sim.world import WorldConfig

CROWDNAV_SECONDS = 3.0


def rvo2_floor(agent_steps: int, agents_per_sim: int = 6) -> float:
    """Seconds for ``agent_steps`` bare ORCA updates (set every agent, one doStep, read one velocity)."""
    sim = pyrvo.RVOSimulator(0.25, 10, 10, 5, 5, 0.3, 1.0)
    for i in range(agents_per_sim):
        sim.add_agent((float(i), 0.0), 10, 10, 5, 5, 0.31, 1.0, (0.0, 0.0))
    t0 = time.perf_counter()
    for k in range(agent_steps):
        for i in range(agents_per_sim):
            sim.set_agent_position(i, (float(i), 0.001 * (k % 7)))
            sim.set_agent_velocity(i, (0.1, 0.2))
        sim.set_agent_pref_velocity(0, (1.0, 0.0))
        sim.do_step()
        sim.get_agent_velocity(0)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    specs = [EpisodeSpec("circle_crossing", "test", i) for i in range(args.episodes)]
    rows = []
    for visible, safety in ((False, 0.0), (True, 0.15)):
        config = WorldConfig(robot=RobotConfig(visible=visible))
        for workers in (1, os.cpu_count() or 1):
            t0 = time.perf_counter()
            results = run_episodes(functools.partial(ORCARobot, safety), specs, config, workers=workers)
            wall = time.perf_counter() - t0
            summary = aggregate([r.metrics for r in results])
            steps = sum(r.metrics.steps for r in results)
            rows.append({"visible": visible, "safety_space": safety, "workers": workers, "wall_s": wall,
                         "steps": steps, "steps_per_s": steps / wall, "success_rate": summary["success_rate"],
                         "nav_time": summary["nav_time"]})
    serial_invisible = rows[0]
    # Each step runs one ORCA update per human (5) and one for the robot.
    floor = rvo2_floor(serial_invisible["steps"] * 6)
    report = {"rows": rows, "rvo2_floor_s": floor,
              "ratio_vs_rvo2_floor": serial_invisible["wall_s"] / floor,
              "crowdnav_reference_s": CROWDNAV_SECONDS,
              "speedup_vs_crowdnav_serial": CROWDNAV_SECONDS / serial_invisible["wall_s"],
              "speedup_vs_crowdnav_parallel": CROWDNAV_SECONDS / rows[1]["wall_s"]}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"{'visible':>8} {'safety':>7} {'workers':>8} {'wall s':>8} {'steps':>7} {'steps/s':>9} {'success':>8} "
          f"{'time s':>7}")
    for r in rows:
        print(f"{r['visible']!s:>8} {r['safety_space']:>7.2f} {r['workers']:>8} {r['wall_s']:>8.2f} {r['steps']:>7} "
              f"{r['steps_per_s']:>9.0f} {r['success_rate']:>8.3f} {r['nav_time']:>7.2f}")
    print(f"bare RVO2 work of the serial invisible run: {floor:.2f} s "
          f"(our run is {report['ratio_vs_rvo2_floor']:.2f}x that floor)")
    print(f"CrowdNav's own code: ~{CROWDNAV_SECONDS:.0f} s -> ours is {report['speedup_vs_crowdnav_serial']:.2f}x "
          f"faster serially, {report['speedup_vs_crowdnav_parallel']:.2f}x with {rows[1]['workers']} workers")


if __name__ == "__main__":
    main()
