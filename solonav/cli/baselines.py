"""``solonav baselines train``: CrowdNav's training of a value network (CADRL, LSTM-RL, SARL), IL from ORCA then RL
(:mod:`solonav.baselines.crowdnav_train`). The only command line of the trainer."""

from __future__ import annotations

import argparse
import json
import os
import shlex


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``baselines`` and its ``train`` subcommand to ``subparsers`` (the main parser's ``add_subparsers()``)."""
    baselines = subparsers.add_parser("baselines", help="CrowdNav's value-network baselines: train CADRL, LSTM-RL, "
                                                        "SARL")
    sub = baselines.add_subparsers(dest="baselines_command", required=True)
    p = sub.add_parser("train", help="train a CrowdNav value network: IL from ORCA, then RL",
                       description="Train a CrowdNav value network: imitation learning from ORCA episodes, then RL "
                                   "(or, with --continue-from, more RL from saved weights). The weights (.pt) get a "
                                   "JSON record beside them, with this command line.")
    p.add_argument("kind", help="the value network: cadrl, lstm_rl or sarl (solonav.baselines.value_nets)")
    p.add_argument("--il-episodes", type=int, default=3000)
    p.add_argument("--il-epochs", type=int, default=50)
    p.add_argument("--il-lr", type=float, default=0.01)
    p.add_argument("--rl-episodes", type=int, default=10_000, help="0: imitation learning only")
    p.add_argument("--epsilon-start", type=float, default=0.5)
    p.add_argument("--epsilon-decay", type=float, default=4000)
    p.add_argument("--continue-from", default=None, metavar="WEIGHTS",
                   help="more RL from these weights (no IL); their record is extended")
    p.add_argument("--evaluation-interval", type=int, default=1000)
    p.add_argument("--validation-cases", type=int, default=100, help="validation cases per evaluation")
    p.add_argument("--lookahead", default="oracle",
                   help="how RL's lookahead moves the humans: cv (constant velocity) or oracle (the simulator; "
                        "CrowdNav trained with it)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=None,
                   help="torch threads of the learner (default: 1 with --sequential, else the cores)")
    p.add_argument("--workers", type=int, default=None,
                   help="rollout worker processes (default: the cores; 0 or 1: this process)")
    p.set_defaults(workers_minimum=0)
    p.add_argument("--ray", default=None, metavar="local|ADDRESS",
                   help="rollout workers as Ray actors: 'local' starts Ray here, else a cluster address")
    p.add_argument("--episodes-per-round", type=int, default=10,
                   help="episodes stepped together between learning steps (CrowdNav's sample_episodes: 1); must "
                        "divide the target update interval (50) and --evaluation-interval")
    p.add_argument("--compile", action=argparse.BooleanOptionalAction, default=True,
                   help="the SGD step through torch.compile (default on)")
    p.add_argument("--sequential", action="store_true",
                   help="CrowdNav's loop exactly: one episode at a time in this process, eager SGD, one thread "
                        "(overrides --workers, --ray, --episodes-per-round, --compile)")
    p.add_argument("--visible", action="store_true",
                   help="the robot visible to the humans in IL, RL and validation, the ORCA demonstrator's safety "
                        "space 0 (CrowdNav's robot visible = true, the setting of its visible rows); with "
                        "--continue-from the weights' own setting is kept and must agree")
    p.add_argument("--out", default=None, help="weights file (.pt); a .json record is written beside it")
    p.add_argument("--il-on-memory", action="store_true",
                   help="fit IL on what the replay memory keeps of the IL pairs (the last 100000, its capacity), as "
                        "CrowdNav's train.py does; default: on all of them")
    p.add_argument("--batches-without-replacement", action="store_true",
                   help="RL's SGD batches of distinct replay pairs, as CrowdNav's shuffled DataLoader draws them; "
                        "default: uniform with replacement (the shipped weights' setting)")
    p.add_argument("--snapshots", action="store_true",
                   help="also save the weights of every validation beside --out as OUT_epN.pt (the kept weights "
                        "are the best; CrowdNav keeps its last)")
    p.set_defaults(func=cmd_train, command_parser=p)
    return baselines


def command_line(parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """The command that reproduces ``args``: ``parser``'s program with every argument written out (defaults too,
    so the record does not depend on later defaults; options left unset are left out)."""
    words = shlex.split(parser.prog)
    for action in parser._actions:  # noqa: SLF001 - argparse has no public list of its arguments
        value = getattr(args, action.dest, None)
        if isinstance(action, argparse._HelpAction) or value is None:  # noqa: SLF001
            continue
        if isinstance(action, argparse.BooleanOptionalAction):
            words.append(action.option_strings[0] if value else action.option_strings[-1])
            continue
        if action.nargs == 0:  # store_true: the flag when set
            words += [action.option_strings[0]] if value else []
            continue
        text = str(int(value)) if isinstance(value, float) and value.is_integer() else str(value)
        words += [text] if not action.option_strings else [action.option_strings[-1], text]
    return shlex.join(words)


def cmd_train(args: argparse.Namespace) -> int:
    """``solonav baselines train``: train (or continue training) one value network and print its summary."""
    import torch

    from solonav.baselines.crowdnav_rl import LOOKAHEADS
    from solonav.baselines.crowdnav_train import RLConfig
    from solonav.baselines.training import Parallel, continue_training, train_baseline
    from solonav.baselines.value_nets import VALUE_NETWORKS
    from solonav.utils.validation import ConfigError, check_in

    VALUE_NETWORKS.info(args.kind)  # an unknown kind or lookahead is refused by name before any work
    check_in("--lookahead", args.lookahead, LOOKAHEADS)
    if args.sequential:
        parallel = Parallel()
        threads = args.threads or 1
    else:
        workers = (os.cpu_count() or 1) if args.workers is None else args.workers
        parallel = Parallel(workers, args.ray, args.episodes_per_round, args.compile)
        threads = args.threads or os.cpu_count() or 1
    torch.set_num_threads(threads)
    rl = RLConfig(episodes=args.rl_episodes, epsilon_start=args.epsilon_start, epsilon_decay=args.epsilon_decay,
                  evaluation_interval=args.evaluation_interval, validation_cases=args.validation_cases,
                  batch_replacement=not args.batches_without_replacement)
    command = command_line(args.command_parser, args)
    log = lambda m: print(m, flush=True)  # noqa: E731
    if args.continue_from and args.il_on_memory:
        raise ConfigError("--il-on-memory is an IL setting; --continue-from runs RL only")
    if args.snapshots and (args.out is None or args.continue_from):
        raise ConfigError("--snapshots needs --out and a fresh training (not --continue-from): "
                          f"--out {args.out}, --continue-from {args.continue_from}")
    if args.continue_from:
        _, record = continue_training(args.continue_from, args.out, rl, args.lookahead, args.seed, log, command,
                                      parallel, visible=args.visible or None)
        print(json.dumps({"command": record["command"], "kept": record["continued"][-1]["kept"]}, indent=2))
        return 0
    _, record, _ = train_baseline(args.kind, args.out, args.il_episodes, args.il_epochs, args.il_lr, rl,
                                  args.lookahead, args.seed, log=log, command=command, parallel=parallel,
                                  visible=args.visible, snapshots=args.snapshots,
                                  il_on_memory=args.il_on_memory)
    summary = {k: v for k, v in record.items() if k not in ("imitation_learning", "reinforcement_learning")}
    summary["kept"] = record.get("reinforcement_learning", {}).get("kept")
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0
