"""``solonav benchmark``: Tables II and III and Figure 5 of the paper, every method on the same CrowdNav cases."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from solonav.utils.validation import ConfigError


def register(sub) -> None:
    from solonav.eval.benchmark import SCENARIOS, SETTINGS, default_methods

    p = sub.add_parser("benchmark", help="Tables II and III and Figure 5: every method on the same CrowdNav cases",
                       description="Run every method on the same CrowdNav cases (resumable: finished episodes "
                                   "are kept in OUT/episodes) and write table2.md/.csv, table3.md/.csv and "
                                   "figure5.png into OUT.")
    p.add_argument("--out", default="out/benchmark", help="results folder")
    p.add_argument("--episodes", type=int, default=500, help="cases per scenario and setting")
    p.add_argument("--split", choices=("val", "test"), default="test")
    p.add_argument("--methods", default=",".join(default_methods()), help="comma-separated method keys")
    p.add_argument("--settings", default=",".join(SETTINGS))
    p.add_argument("--scenarios", default=",".join(SCENARIOS))
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run the episodes as Ray tasks: 'local' starts Ray here, else a cluster address "
                        "(needs the [distributed] extra)")
    p.add_argument("--figure-index", type=int, default=0, help="Figure 5's case")
    p.add_argument("--demo-cases", type=int, default=200, help="Table III: test cases per demonstrator")
    p.add_argument("--no-table3", action="store_true", help="skip Table III (no demonstrations recorded)")
    p.add_argument("--fresh", action="store_true", help="delete the results of earlier runs in --out first")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_benchmark)


def cmd_benchmark(args: argparse.Namespace) -> int:
    from solonav.eval.benchmark import (
        SCENARIOS,
        SETTINGS,
        BenchmarkConfig,
        default_methods,
        parse_list,
        run_benchmark,
    )

    if args.demo_cases < 1:
        raise ConfigError(f"--demo-cases must be >= 1, got {args.demo_cases}")
    config = BenchmarkConfig(out=args.out, episodes=args.episodes, split=args.split,
                             methods=parse_list("--methods", args.methods, default_methods()),
                             settings=parse_list("--settings", args.settings, SETTINGS),
                             scenarios=parse_list("--scenarios", args.scenarios, SCENARIOS),
                             workers=args.workers, ray_address=args.ray, figure_index=args.figure_index,
                             demo_cases=args.demo_cases, table3=not args.no_table3)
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
    print((out / "table2.md").read_text())
    if config.table3:
        print((out / "table3.md").read_text())
    if "figure5" in summary:
        print(f"wrote {summary['figure5']}")
    print(f"episodes run {summary['episodes_run']}, reused {summary['episodes_reused']}, "
          f"wall time {summary['wall_time_s']} s; results in {out}")
    return 0
