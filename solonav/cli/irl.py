"""``solonav train`` and ``solonav eval-irl``: learn a reward from demonstrations and measure it."""

from __future__ import annotations

import argparse
import json
import shlex
import sys

from solonav.utils.validation import ConfigError


def register(sub) -> None:
    p = sub.add_parser("train", help="train a reward network (T-MEDIRL; --no-ranking for MEDIRL = SoLo DIRL)")
    p.add_argument("--data", required=True, help="demonstration dataset folder (solonav demos collect)")
    p.add_argument("--out", required=True, help="model file to write (.pt); its record goes to .json, log to .csv")
    p.add_argument("--no-ranking", action="store_true", help="MEDIRL only: the paper's SoLo DIRL")
    p.add_argument("--rows", type=int, default=3)
    p.add_argument("--cols", type=int, default=None)
    p.add_argument("--resolution", type=float, default=1.0, help="cell size (m); the paper trains 3x3 of 1 m")
    p.add_argument("--behind", type=int, default=0,
                   help="rows of the grid behind the robot (default 0: the paper's grid, all in front; e.g. --rows 61 "
                        "--cols 61 --behind 30 centres the robot)")
    p.add_argument("--layers", default=None,
                   help="comma-separated feature layers by registered name, in order (default: the paper's four, "
                        "goal_distance,obstacles,predicted_trajectories,social_distance; e.g. add arrival_conflict)")
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--pairs", type=int, default=16, help="pairs of demonstrations per step")
    p.add_argument("--ranking-weight", type=float, default=100.0,
                   help="weight of the ranking loss against the MEDIRL loss")
    p.add_argument("--lr", type=float, default=3e-3)
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--hidden", default="32,32", help="hidden layer sizes of the per-cell MLP")
    p.add_argument("--context", action="store_true",
                   help="each cell also sees the grid-wide mean of every feature (a per-scene reward level)")
    p.add_argument("--pairing", choices=("all", "case", "start"), default="all",
                   help="which training pairs the ranking loss draws: any two samples (the paper), two of the same "
                        "case, or the first segments of two demonstrations of one case (same start, T-REX style)")
    p.add_argument("--scene-bias", action="store_true",
                   help="add a per-scene reward level from the grid-wide feature means; the planner ignores it")
    p.add_argument("--ranking-gradient", choices=("autograd", "broadcast_down", "broadcast_up"), default="autograd",
                   help="autograd: the ranking loss's true gradient reaches the weights (ours); broadcast_down / "
                        "broadcast_up: the authors' code, its value added as a constant to every cell's reward "
                        "gradient, lowering / raising every reward (for reproducing the paper's SoLo T-DIRL)")
    p.add_argument("--space-time", action="store_true",
                   help="learn on the time-expanded grid (timed paths through the scene as predicted ahead, waits "
                        "and diagonal moves); the model tells the planner to plan in space-time (docs/irl.md)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--checkpoint-every", type=int, default=250)
    p.add_argument("--resume", action="store_true", help="continue from OUT.ckpt after an interruption")
    p.add_argument("--tensorboard", default=None, metavar="DIR",
                   help="also log every step's metrics to DIR for TensorBoard (pip install 'solonav[tensorboard]')")
    _label_argument(p, "ranks the training pairs")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("eval-irl", help="ranking accuracy and likelihood of held-out demonstrations")
    p.add_argument("--model", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test", choices=("train", "val", "test", "all"),
                   help="which demonstrations to rank (all: every split, e.g. a dataset recorded for testing only)")
    p.add_argument("--compare", action="append", default=[], metavar="MODEL",
                   help="another reward model (repeatable): adds each accuracy and the difference --model - MODEL, "
                        "with intervals from a paired bootstrap (see --cluster)")
    p.add_argument("--pairing", choices=("all", "case", "start"), default="all",
                   help="all: any two samples (the paper's accuracy); case: two samples of one case; start: the first "
                        "segments of two demonstrations of one case (same scene, different paths: behaviour only)")
    p.add_argument("--bootstrap", type=int, default=2000, help="bootstrap resamples for the intervals")
    p.add_argument("--cluster", choices=("case", "episode"), default="case",
                   help="what the bootstrap resamples: scenes (one CrowdNav case, every demonstrator) or episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    p.add_argument("--best-level", action="store_true",
                   help="rank with the constant added to each model's reward that ranks these pairs best (an oracle "
                        "for the level MEDIRL never sees, given to every model alike): what the reward's shape ranks")
    _label_argument(p, "ranks the pairs")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_eval_irl)

    p = sub.add_parser("sweep", help="train T-MEDIRL over a grid of settings, scored on validation pairs",
                       description="Every combination of the --grid values is trained and scored on the "
                                   "dataset's validation pairs; models go to OUT/trials, tables to OUT/sweep.md/.csv.")
    p.add_argument("--data", required=True, help="demonstration dataset folder")
    p.add_argument("--out", required=True, help="results folder")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2",
                   help="a swept setting (repeatable): ranking_weight, rows, cols, resolution, steps, lr, "
                        "weight_decay, pairs, seed, context, scene_bias, pairing, label, ranking_gradient, space_time")
    p.add_argument("--steps", type=int, default=1500, help="training steps of every trial (unless swept)")
    p.add_argument("--workers", type=int, default=None, help="trial processes (default: all cores)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run the trials with Ray Tune: 'local' or a cluster address (the [distributed] extra)")
    p.add_argument("--closed-loop", type=int, default=0, metavar="EPISODES",
                   help="also plan with every trial's model on the first EPISODES validation cases (robot visible) "
                        "and report success, time, SVCR, invasion and safety overrides, and the success without the "
                        "safety check (cl_* columns): ranking accuracy alone does not say how a reward plans")
    p.add_argument("--scenario", default="circle_crossing", help="scenario of the --closed-loop runs")
    p.add_argument("--sort-by", default="val_accuracy",
                   choices=("val_accuracy", "val_nll", "cl_success", "cl_time", "cl_svcr", "cl_invasion",
                            "cl_overrides", "cl_unchecked"),
                   help="order of the tables, best first (cl_*: with --closed-loop)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_sweep)


def _label_argument(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--label", choices=("svcr", "robot-caused", "operator"), default="svcr",
                        help=f"what {what}: the segment's SVCR (the paper's); the sudden changes the robot caused "
                             "per metre (the SVCR minus that of the same scene replayed without the robot); or the "
                             "operator's quality (each demonstrator's mean robot-caused rate over the split)")


def _stack(rows: int, cols: int, resolution: float, layers: str | None = None, behind: int = 0):
    """The feature stack on a rows x cols grid (``behind`` of its rows behind the robot): the default layers, or
    those ``layers`` names (each by its registered name, with its default parameters; an unknown name is refused,
    listing the known ones)."""
    from solonav.features import FeatureStack, LocalGrid
    from solonav.features.layers import LAYERS

    grid = LocalGrid(rows, cols, resolution, behind)
    if layers is None:
        return FeatureStack(grid)
    names = [name.strip() for name in layers.split(",") if name.strip()]
    if not names:
        raise ConfigError(f"--layers must name at least one feature layer, got {layers!r}")
    return FeatureStack(grid, [LAYERS[name]() for name in names])


def _hidden(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"--hidden must be comma-separated integers, got {text!r}") from None
    return sizes


def cmd_train(args: argparse.Namespace) -> int:
    import torch

    from solonav.irl.config import TrainConfig
    from solonav.irl.fit import train_on_dataset
    from solonav.utils.io import nan_to_null

    torch.set_num_threads(1)
    config = TrainConfig(steps=args.steps, pairs_per_step=args.pairs, lr=args.lr, weight_decay=args.weight_decay,
                         ranking=not args.no_ranking, ranking_weight=args.ranking_weight, hidden=_hidden(args.hidden),
                         context=args.context, scene_bias=args.scene_bias, pairing=args.pairing, seed=args.seed,
                         ranking_gradient=args.ranking_gradient, checkpoint_every=args.checkpoint_every,
                         space_time=args.space_time)
    command = "solonav " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else ""
    result = train_on_dataset(args.data, _stack(args.rows, args.cols or args.rows, args.resolution, args.layers,
                                                     args.behind),
                              config,
                              args.out, label=args.label, command=command, resume=args.resume,
                              progress=not args.quiet and sys.stderr.isatty(), tensorboard=args.tensorboard,
                              warn=lambda message: print(f"warning: {message}", file=sys.stderr))
    print(json.dumps(nan_to_null({"model": args.out, "ranking": config.ranking, **result.metrics}), indent=2))
    return 0


def cmd_eval_irl(args: argparse.Namespace) -> int:
    from solonav.irl.ranking import SPLITS, compare_ranked, format_interval, load_for_ranking, ranking_metrics
    from solonav.utils.io import nan_to_null

    splits = SPLITS if args.split == "all" else (args.split,)
    names = [args.model]
    for other in args.compare:
        if other in names:
            raise ConfigError(f"--compare: {other!r} is given twice (or is --model itself)")
        names.append(other)
    label = args.label.replace("-", "_")
    models = {name: load_for_ranking(name, args.data, splits, label=label) for name in names}
    out = {"label": label, **ranking_metrics(models[args.model])}
    boot = compare_ranked(models, cluster=args.cluster, pairing=args.pairing, resamples=args.bootstrap,
                          seed=args.seed, best_levels=args.best_level)
    mine = boot["models"][args.model]
    if args.best_level:
        out["reward_levels"] = boot["reward_levels"]
        out[f"ranking_accuracy_{args.pairing}_pairs_at_best_level"] = mine
    elif args.pairing == "all":
        out["ranking_accuracy_ci"] = mine["ci"]
    else:
        out[f"ranking_accuracy_{args.pairing}_pairs"] = mine
    out["bootstrap"] = {k: boot[k] for k in ("cluster", "clusters", "pairing", "resamples", "level", "seed", "note")
                        if k in boot}
    if args.compare:
        out["compared"] = {name: boot["models"][name] for name in args.compare}
        out["differences"] = boot["differences"]
    if args.json:
        print(json.dumps(nan_to_null(out), indent=2))
        return 0
    _print_eval(args, out, boot, mine, format_interval)
    return 0


def _print_eval(args: argparse.Namespace, out: dict, boot: dict, mine: dict, format_interval) -> None:
    """``solonav eval-irl``'s table: the figures, the demonstrators, each model's accuracy and the differences."""
    for key, value in out.items():
        if not isinstance(value, dict | list):
            print(f"{key:<28} {value}")
    rate = {"svcr": "mean SVCR", "robot_caused": "caused/m", "operator": "quality"}[out["label"]]
    print(f"{'demonstrator':<14} {'samples':>8} {rate:>10} {'value difference / spread':>26}")
    for name, figures in out["demonstrators"].items():
        print(f"{name:<14} {figures['samples']:>8} {figures['mean_svcr']:>10.3f} "
              f"{figures['value_difference_per_spread']:>26.3f}")
    level = round(100 * boot["level"])
    which = "all pairs" if args.pairing == "all" else f"{args.pairing} pairs"
    if args.best_level:
        which += ", every reward at its best constant level"
    clusters = f"{boot['clusters']} {boot['cluster']}{'s' if boot['clusters'] > 1 else ''}"
    print(f"{which}, {level} % intervals from a bootstrap over {clusters}:")
    if "note" in boot:
        print(f"  note: {boot['note']}")

    for name, figures in {args.model: mine, **out.get("compared", {})}.items():
        shift = f" (level {boot['reward_levels'][name]:+.3f})" if args.best_level else ""
        print(f"  {name}: accuracy {100 * figures['accuracy']:.1f} % {format_interval(figures['ci'])} "
              f"over {figures['pairs']} pairs{shift}")
    for name, figures in out.get("differences", {}).items():
        share = figures["share_positive"]
        print(f"  {name}: {100 * figures['value']:+.1f} points {format_interval(figures['ci'], '+')}"
              + ("" if share != share else f", positive in {100 * share:.2f} % of resamples"))


def cmd_sweep(args: argparse.Namespace) -> int:
    from solonav.eval.closed_loop import ClosedLoop
    from solonav.irl.sweep import parse_grid, run_sweep

    grid = parse_grid(args.grid)
    if args.closed_loop < 0:
        raise ConfigError(f"--closed-loop must be >= 0 episodes, got {args.closed_loop}")
    closed_loop = ClosedLoop(args.closed_loop, args.scenario) if args.closed_loop else None
    log = (lambda message: None) if args.json else (lambda message: print(message, file=sys.stderr))
    results = run_sweep(args.data, args.out, grid, base={"steps": args.steps}, ray_address=args.ray,
                        workers=args.workers, closed_loop=closed_loop, sort_by=args.sort_by, log=log)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        from pathlib import Path

        print((Path(args.out) / "sweep.md").read_text())
    return 0
