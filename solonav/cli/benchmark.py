"""``solonav benchmark``: Tables II and III and Figure 5 of the paper, every method on the same CrowdNav cases; with
``--table4``, Table IV: the paper's methods in the recorded ETH/UCY crowds."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from solonav.utils.validation import ConfigError


def register(sub) -> None:
    from solonav.eval.benchmark import REPLAY_SCENARIOS, SCENARIOS, SETTINGS, TABLE4_METHODS

    p = sub.add_parser("benchmark", help="Tables II and III and Figure 5: every method on the same CrowdNav cases",
                       description="Run every method on the same CrowdNav cases (resumable: finished episodes "
                                   "are kept in OUT/episodes) and write table2.md/.csv, table3.md/.csv and "
                                   "figure5.png into OUT.")
    p.add_argument("--out", default="out/benchmark", help="results folder")
    p.add_argument("--episodes", type=int, default=None,
                   help="cases per scenario and setting (default 500; with --table4, 50 of each scene's 100)")
    p.add_argument("--split", choices=("val", "test"), default="test")
    p.add_argument("--methods", default=None,
                   help=f"comma-separated method keys (default all; with --table4 {','.join(TABLE4_METHODS)})")
    p.add_argument("--settings", default=None,
                   help=f"default {','.join(SETTINGS)}; with --table4 invisible (the pure replay; visible: the "
                        "recorded people avoid the robot by the social force)")
    p.add_argument("--scenarios", default=None,
                   help=f"default {','.join(SCENARIOS)}; with --table4 {','.join(REPLAY_SCENARIOS)}")
    p.add_argument("--table4", action="store_true",
                   help="Table IV: the recorded ETH/UCY crowds, writing table4.md/.csv into OUT (no Table III, "
                        "no Figure 5)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run the episodes as Ray tasks: 'local' starts Ray here, else a cluster address "
                        "(needs the [distributed] extra)")
    p.add_argument("--figure-index", type=int, default=0, help="Figure 5's case")
    p.add_argument("--demo-cases", type=int, default=200, help="Table III: test cases per demonstrator")
    p.add_argument("--no-table3", action="store_true", help="skip Table III (no demonstrations recorded)")
    p.add_argument("--fresh", action="store_true", help="delete the results of earlier runs in --out first")
    p.add_argument("--rerun-changed", action="store_true",
                   help="run again the groups whose stored configuration differs from now (retrained weights, "
                        "other options) instead of refusing them; the others are reused")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_benchmark)


def cmd_benchmark(args: argparse.Namespace) -> int:
    from solonav.eval.benchmark import (
        REPLAY_SCENARIOS,
        SCENARIOS,
        SETTINGS,
        TABLE4_METHODS,
        BenchmarkConfig,
        default_methods,
        parse_list,
        run_benchmark,
    )

    if args.demo_cases < 1:
        raise ConfigError(f"--demo-cases must be >= 1, got {args.demo_cases}")
    table4 = args.table4
    defaults = ((TABLE4_METHODS, ("invisible",), REPLAY_SCENARIOS, 50) if table4
                else (tuple(default_methods()), SETTINGS, SCENARIOS, 500))
    config = BenchmarkConfig(out=args.out, episodes=defaults[3] if args.episodes is None else args.episodes,
                             split=args.split,
                             methods=parse_list("--methods", args.methods or defaults[0], default_methods()),
                             settings=parse_list("--settings", args.settings or defaults[1], SETTINGS),
                             scenarios=parse_list("--scenarios", args.scenarios or defaults[2],
                                                  REPLAY_SCENARIOS if table4 else SCENARIOS + REPLAY_SCENARIOS),
                             workers=args.workers, ray_address=args.ray, figure_index=args.figure_index,
                             demo_cases=args.demo_cases, table3=not (args.no_table3 or table4),
                             rerun_changed=args.rerun_changed)
    out = Path(args.out)
    if args.fresh:
        for name in ("episodes", "demos"):
            shutil.rmtree(out / name, ignore_errors=True)
    log = (lambda message: print(message, file=sys.stderr)) if not args.json else (lambda message: None)
    summary = run_benchmark(config, progress=not args.quiet and not args.json and sys.stderr.isatty(), log=log)
    if args.json:
        from solonav.utils.io import nan_to_null

        print(json.dumps(nan_to_null(summary), indent=2))
        return 0
    scenes = {r["scenario"] for r in summary["rows"]}
    written = {"table2": bool(scenes & set(SCENARIOS)), "table3": "table3" in summary,
               "table4": bool(scenes & set(REPLAY_SCENARIOS))}
    for name in (name for name, done in written.items() if done):
        print((out / f"{name}.md").read_text())
    if "figure5" in summary:
        print(f"wrote {summary['figure5']}")
    print(f"episodes run {summary['episodes_run']}, reused {summary['episodes_reused']}, "
          f"wall time {summary['wall_time_s']} s; results in {out}")
    return 0
