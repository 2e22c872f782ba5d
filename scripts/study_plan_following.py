"""Does the robot drive where the plan goes? The hand-set planner's plans against the cells it then reaches.

    python scripts/study_plan_following.py --rows 31 --behind 15 --resolution 0.2 \
        --weights '{"arrival_conflict": -8}' [--planner '{"lookahead": 1.2, "diagonals": true}'] [--kp 4] \
        [--split train --episodes 10] [--invisible]

At every step of each episode (the safety check on), on that step's own ``arrival_conflict`` map: the fraction of
the plan's next five cells marked as conflicts, and the fraction of the cells the robot actually reaches in the
next four steps (1 s) so marked, against the whole grid's. A plan that avoids the conflicts, followed by a robot
that drives through them, says the controller (or the replanning) undoes what the cost asked. For
docs/planning.md, "Following the plan".
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_handset_grid import CONFLICT, add_planner_arguments, planner, planner_from_args  # noqa: E402

from solonav.sim.scenarios import make_scene  # noqa: E402
from solonav.sim.world import World, scenario_world_config  # noqa: E402

PLAN_CELLS = 5  # the plan's cells after the robot's own
FOLLOW_STEPS = 4  # the steps after this one whose cells are compared (1 s at CrowdNav's 0.25 s)


def conflict_fractions(weights: dict, grid, config, split: str, episodes: int, visible: bool) -> dict[str, float]:
    """Mean fractions, over every step of ``episodes`` cases: plan cells, reached cells and grid cells in conflict."""
    world_config = scenario_world_config("circle_crossing")
    world_config = dataclasses.replace(world_config, robot=dataclasses.replace(world_config.robot, visible=visible))
    planned, reached, everywhere = [], [], []
    for index in range(episodes):
        policy = planner(weights, grid, True, config)
        channel = policy.stack.spec.channels.index("arrival_conflict")
        world = World(world_config)
        observation = world.reset(make_scene("circle_crossing", split, index))
        policy.reset(world.episode_info(False))
        steps = []
        while not world.done:
            command = policy.act(observation)
            step = policy.last
            steps.append((step.features[channel] < CONFLICT, step.plan.path, step.inputs.pose))
            observation = world.step(command).observation
        positions = world.trajectory().robot_pos
        for t, (conflict, path, pose) in enumerate(steps):
            if len(path) > 1:
                planned.append(np.mean([conflict[cell] for cell in path[1:1 + PLAN_CELLS]]))
            cells = grid.world_to_cell(positions[t + 1:t + 1 + FOLLOW_STEPS], pose)
            cells = cells[grid.inside(cells)]
            if len(cells):
                reached.append(conflict[cells[:, 0], cells[:, 1]].mean())
            everywhere.append(conflict.mean())
    return {"plan": float(np.mean(planned)), "reached": float(np.mean(reached)), "grid": float(np.mean(everywhere))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_planner_arguments(parser)
    parser.add_argument("--invisible", action="store_true", help="the robot invisible to the people")
    parser.add_argument("--split", default="train")
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args()
    weights, grid, config = planner_from_args(args)
    f = conflict_fractions(weights, grid, config, args.split, args.episodes, not args.invisible)
    print(f"conflict cells: plan's next {PLAN_CELLS} {f['plan']:.3f}, reached in the next {FOLLOW_STEPS} steps "
          f"{f['reached']:.3f}, whole grid {f['grid']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
