"""Each saved checkpoint of a value-network training (``solonav baselines train ... --snapshots``) on the same cases.

    python scripts/study_checkpoints.py out/cadrl.pt [--split test --episodes 500] [--visible] [--lookahead cv]

For every ``OUT_epN.pt`` beside OUT.pt it runs ``solonav eval --policy crowdnav-rl --model OUT_epN.pt --json`` and
prints one Markdown row per checkpoint: the training's own validation of it (from its record), then success,
collision, timeout and time on the cases asked for. CrowdNav keeps a training's last weights; ours keeps the best
on validation; this shows what that choice is worth on other cases.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from solonav.baselines.training import snapshot_paths
from solonav.eval.tables import fmt


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("weights", type=Path, help="the run's --out file; its snapshots lie beside it")
    parser.add_argument("--split", default="test")
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--visible", action="store_true")
    parser.add_argument("--lookahead", default="cv")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--from-episode", type=int, default=0, help="skip the snapshots before this RL episode")
    args = parser.parse_args()
    snapshots = [(episode, path) for episode, path in snapshot_paths(args.weights) if episode >= args.from_episode]
    if not snapshots:
        raise SystemExit(f"no snapshots {args.weights.stem}_epN{args.weights.suffix} in {args.weights.parent}")
    solonav = Path(sys.executable).with_name("solonav")
    setting = "visible" if args.visible else "invisible"
    print(f"{args.episodes} {args.split} cases, robot {setting}, lookahead {args.lookahead}\n")
    print("| RL episode | training validation: success / time | success | collision | timeout | time (s) |")
    print("|---|---|---|---|---|---|")
    for episode, path in snapshots:
        own = json.loads(path.with_suffix(".json").read_text())["reinforcement_learning"]["snapshot"]
        command = [str(solonav), "eval", "--policy", "crowdnav-rl", "--model", str(path), "--split", args.split,
                   "--episodes", str(args.episodes), "--lookahead", args.lookahead, "--json"]
        command += ["--visible"] * args.visible + (["--workers", str(args.workers)] if args.workers else [])
        result = json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)
        print(f"| {episode} | {own['success']:.2f} / {fmt(own['time'], 2)} s | {result['success_rate']:.3f} | "
              f"{result['collision_rate']:.3f} | {result['timeout_rate']:.3f} | {fmt(result['nav_time'], 2)} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
