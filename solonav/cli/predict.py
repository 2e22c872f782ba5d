"""``solonav predict``: train, evaluate, tabulate and draw the pedestrian trajectory predictors on ETH/UCY.

    solonav predict train --fold eth [--model social_lstm] [--epochs 20] [--seed 0] [--out PATH.pt]
    solonav predict eval  [--model M] --fold eth|all [--json]     # no --model: the shipped default, held out
    solonav predict table [--models cv,linear,social_lstm,ego_lstm] [--protocol sgan|all|both]
    solonav predict plot  --fold eth [--model cv,social_lstm] [--window K] [--out out/predict.png]

``M`` is ``cv``, ``linear``, a model kind (its shipped weights for the fold) or a ``.pt`` file.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

from solonav.utils.validation import ConfigError

_MODEL_DEFAULTS = {"social_lstm": {"embed": 32, "hidden": 64, "grid": 4, "neighborhood": 4.0},
                   "ego_lstm": {"embed": 32, "hidden": 64, "grid": 4, "neighborhood": 4.0}}


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``predict`` command (with train / eval / table / plot) to a ``add_subparsers()`` object."""
    from solonav.predict.data import ALL_RECORDINGS, FOLDS
    from solonav.predict.models import MODEL_KINDS

    folds = (*FOLDS, ALL_RECORDINGS)
    top = subparsers.add_parser("predict", help="pedestrian trajectory prediction on ETH/UCY (train, eval, table)",
                                description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = top.add_subparsers(dest="predict_command", required=True)

    p = sub.add_parser("train", help="train a model on a fold's train split, select on its val split")
    p.add_argument("--fold", required=True, choices=folds, help="leave-one-out fold, or 'all' (every recording)")
    p.add_argument("--model", default="social_lstm", choices=MODEL_KINDS)
    p.add_argument("--data", default=None, help="ETH/UCY folder (default ../shared/data/ethucy)")
    p.add_argument("--epochs", type=int, default=20)
    p.add_argument("--batch", type=int, default=64, help="windows per batch")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--embed", type=int, default=None)
    p.add_argument("--hidden", type=int, default=None)
    p.add_argument("--grid", type=int, default=None, help="social pooling grid cells per side")
    p.add_argument("--neighborhood", type=float, default=None, help="pooling square side (m)")
    p.add_argument("--no-rotate", action="store_true", help="no random-rotation augmentation")
    p.add_argument("--flip", action="store_true", help="mirror half the windows at random (augmentation)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--out", default=None, help="weights .pt (record .json beside it); default out/predict/KIND-FOLD.pt")
    p.add_argument("--checkpoint", default=None,
                   help="checkpoint .pt, rewritten every epoch (default out/predict/NAME.ckpt.pt)")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    p.add_argument("--json", action="store_true", help="print the record as JSON")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("eval", help="ADE/FDE of a model on a fold's test split (both protocols)")
    p.add_argument("--model", default=None, help="cv, linear, a model kind (shipped weights) or a .pt file; "
                   "default: the shipped default kind, trained without the fold's test scene")
    p.add_argument("--fold", required=True, choices=(*FOLDS, "all"), help="a fold, or 'all': every fold + average")
    p.add_argument("--split", default="test", choices=("train", "val", "test"))
    p.add_argument("--data", default=None)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("table", help="the published rows beside ours, every fold and the average (Markdown)")
    p.add_argument("--models", default="cv,linear,social_lstm,ego_lstm", help="comma-separated, as eval's --model")
    p.add_argument("--protocol", default="both", choices=("sgan", "all", "both"))
    p.add_argument("--data", default=None)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", action="store_true", help="print the numbers as JSON instead")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("plot", help="picture of observed, true and predicted tracks of one test window")
    p.add_argument("--fold", required=True, choices=FOLDS)
    p.add_argument("--model", default="cv,social_lstm,ego_lstm", help="comma-separated, as eval's --model")
    p.add_argument("--window", type=int, default=None,
                   help="index among the fold's test windows (default: the busiest one with <= 8 people)")
    p.add_argument("--data", default=None)
    p.add_argument("--out", default="out/predict.png")
    p.set_defaults(func=cmd_plot)
    return top


def _threads(args: argparse.Namespace) -> None:
    import torch

    if args.threads < 1:
        raise ConfigError(f"--threads must be >= 1, got {args.threads}")
    torch.set_num_threads(args.threads)


def _model_config(args: argparse.Namespace):
    from solonav.predict.models import ModelConfig

    sizes = dict(_MODEL_DEFAULTS[args.model])
    for key in sizes:
        if getattr(args, key) is not None:
            sizes[key] = getattr(args, key)
    return ModelConfig(kind=args.model, **sizes)


def _train_command(args: argparse.Namespace, mc, out: Path) -> str:
    parts = ["solonav", "predict", "train", "--fold", args.fold, "--model", args.model, "--epochs", str(args.epochs),
             "--batch", str(args.batch), "--lr", repr(args.lr), "--seed", str(args.seed), "--embed", str(mc.embed),
             "--hidden", str(mc.hidden), "--grid", str(mc.grid), "--neighborhood", repr(mc.neighborhood),
             "--threads", str(args.threads), "--out", str(out)]
    if args.no_rotate:
        parts.append("--no-rotate")
    if args.flip:
        parts.append("--flip")
    if args.data is not None:
        parts += ["--data", str(args.data)]
    return shlex.join(parts)


def cmd_train(args: argparse.Namespace) -> int:
    import torch

    from solonav.predict.data import ALL_RECORDINGS, data_digest, load_windows, resolve_data_root, split_files
    from solonav.predict.evaluate import evaluate_windows
    from solonav.predict.models import count_parameters
    from solonav.predict.predictor import TorchPredictor, save_model
    from solonav.predict.train import TrainConfig, train_model

    _threads(args)
    mc = _model_config(args)
    tc = TrainConfig(epochs=args.epochs, batch_windows=args.batch, lr=args.lr, seed=args.seed,
                     rotate=not args.no_rotate, flip=args.flip)
    root = resolve_data_root(args.data)
    out = Path(args.out) if args.out else Path("out") / "predict" / f"{args.model}-{args.fold}.pt"
    if out.suffix != ".pt":
        raise ConfigError(f"--out must end in .pt, got {str(out)!r}")
    ckpt = Path(args.checkpoint) if args.checkpoint else Path("out") / "predict" / f"{out.stem}.ckpt.pt"
    files = {s: split_files(root, args.fold, s) for s in ("train", "val")}
    if args.fold != ALL_RECORDINGS:
        files["test"] = split_files(root, args.fold, "test")
    sets = {s: load_windows(f, mc.obs_len, mc.pred_len) for s, f in files.items()}
    log = (lambda s: print(s, file=sys.stderr, flush=True)) if not args.json else None
    progress, close = _train_progress(args, tc.epochs)
    result = train_model(mc, tc, sets["train"], sets["val"], checkpoint=ckpt, resume=args.resume,
                         progress=progress, log=None if progress else log)
    close()
    predictor = TorchPredictor(result.model)
    metrics = {"val": evaluate_windows(predictor, sets["val"])}
    if "test" in sets:
        metrics["test"] = evaluate_windows(predictor, sets["test"])
    epoch_times = [h["epoch_time_s"] for h in result.history]
    record = {
        "name": out.stem, "kind": mc.kind, "fold": args.fold,
        "held_out_scene": args.fold if args.fold != ALL_RECORDINGS else None,
        "command": _train_command(args, mc, out),
        "data": {"root_name": root.name, "digest": data_digest([p for s in ("train", "val") for p in files[s]]),
                 "train": [p.name for p in files["train"]], "val": [p.name for p in files["val"]],
                 "test": [p.name for p in files.get("test", [])],
                 "counts": {s: ws.summary() for s, ws in sets.items()}},
        "seed": tc.seed, "epochs": tc.epochs, "best_epoch": result.best_epoch, "train_config": tc.to_dict(),
        "parameters": count_parameters(result.model), "threads": args.threads, "torch": torch.__version__,
        "wall_time_s": round(result.wall_time_s, 2),
        "epoch_time_s": round(sum(epoch_times) / len(epoch_times), 2) if epoch_times else None,
        "metrics": metrics,
        "history": result.history,
        "note": ("trained on the train splits of every recording (raw/train), selected on raw/val: not held out "
                 "from any fold's test scene" if args.fold == ALL_RECORDINGS else
                 f"trained on {args.fold}/train (the other scenes), selected on {args.fold}/val, tested on "
                 f"{args.fold}/test (never seen)"),
    }
    save_model(result.model, out, record)
    if ckpt.is_file():
        ckpt.unlink()
    if args.json:
        print(json.dumps({k: v for k, v in record.items() if k != "history"}, indent=2))
    else:
        v = metrics["val"]["sgan"]
        line = (f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB) after {result.wall_time_s:.0f} s; best epoch "
                f"{result.best_epoch}: val ADE/FDE {v['ade']:.3f}/{v['fde']:.3f}")
        if "test" in metrics:
            t = metrics["test"]["sgan"]
            line += f"; test ({args.fold}) ADE/FDE {t['ade']:.3f}/{t['fde']:.3f}"
        print(line)
    return 0


def _train_progress(args: argparse.Namespace, epochs: int):
    """A tqdm bar over all batches of all epochs when stderr is a terminal; else (None, no-op)."""
    if args.json or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=None, desc="train", unit="batch", dynamic_ncols=True)

    def progress(epoch: int, batch: int, n_batches: int, loss: float) -> None:
        if bar.total is None:
            bar.total = n_batches * epochs
            bar.n = epoch * n_batches  # resumed runs start part way
        bar.set_postfix_str(f"epoch {epoch + 1}/{epochs} loss {loss:.3f}", refresh=False)
        bar.update(1)

    return progress, bar.close


def _held_out(predictor, fold: str) -> bool | None:
    record = getattr(predictor, "record", None)
    if record is None:
        return True  # analytic baselines see nothing but the observed track
    trained = record.get("fold")
    return None if trained is None else trained == fold


def _eval_fold(model: str | None, fold: str, args: argparse.Namespace) -> dict:
    from solonav.predict.evaluate import evaluate_fold
    from solonav.predict.predictor import get_predictor

    predictor = get_predictor(model, fold, obs_len=8, pred_len=12, dt=0.4)
    t0 = time.perf_counter()
    result = evaluate_fold(predictor, fold, args.data, getattr(args, "split", "test"))
    result.update(model=predictor.name, fold=fold, held_out=_held_out(predictor, fold),
                  weights=str(getattr(predictor, "path", None) or "") or None,
                  eval_time_s=round(time.perf_counter() - t0, 3))
    if result["held_out"] is False:
        print(f"warning: {result['weights']} was trained on fold {predictor.record.get('fold')!r}, so {fold}'s test "
              f"scene is not held out", file=sys.stderr)
    return result


def cmd_eval(args: argparse.Namespace) -> int:
    from solonav.predict.data import FOLDS
    from solonav.predict.evaluate import average

    _threads(args)
    if args.fold == "all":
        per_fold = {f: _eval_fold(args.model, f, args) for f in FOLDS}
        out = {"model": next(iter(per_fold.values()))["model"], "fold": "all", "split": args.split,
               "folds": per_fold, "average": average(per_fold)}
        out["ade"], out["fde"] = out["average"]["sgan"]["ade"], out["average"]["sgan"]["fde"]
    else:
        out = _eval_fold(args.model, args.fold, args)
        out["split"] = args.split
        out["ade"], out["fde"] = out["sgan"]["ade"], out["sgan"]["fde"]
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        rows = out["folds"].items() if args.fold == "all" else [(args.fold, out)]
        print(f"{'fold':<8} {'ADE':>7} {'FDE':>7} {'windows':>8} {'tracks':>7}   "
              f"{'ADE*':>7} {'FDE*':>7} {'tracks*':>8}")
        for fold, r in rows:
            s, a = r["sgan"], r["all"]
            print(f"{fold:<8} {s['ade']:7.3f} {s['fde']:7.3f} {s['windows']:8d} {s['tracks']:7d}   "
                  f"{a['ade']:7.3f} {a['fde']:7.3f} {a['tracks']:8d}")
        if args.fold == "all":
            s, a = out["average"]["sgan"], out["average"]["all"]
            print(f"{'AVG':<8} {s['ade']:7.3f} {s['fde']:7.3f} {'':>8} {'':>7}   {a['ade']:7.3f} {a['fde']:7.3f}")
        print("ADE/FDE (m) on Social GAN windows (>= 2 pedestrians); * on all windows.")
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    from solonav.predict.data import FOLDS
    from solonav.predict.evaluate import average, markdown_table

    _threads(args)
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    if not models:
        raise ConfigError("--models must name at least one model")
    ours: dict[str, dict] = {}
    for m in models:
        per_fold = {f: _eval_fold(m, f, args) for f in FOLDS}
        ours[per_fold[FOLDS[0]]["model"] if m in ("cv", "linear") else m] = per_fold
    if args.json:
        print(json.dumps({name: {"folds": pf, "average": average(pf)} for name, pf in ours.items()}, indent=2))
        return 0
    protocols = ("sgan", "all") if args.protocol == "both" else (args.protocol,)
    for k, protocol in enumerate(protocols):
        if k:
            print()
        print(markdown_table(ours, args.data, protocol))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    import numpy as np

    from solonav.predict.data import load_split
    from solonav.predict.plot import plot_window
    from solonav.predict.predictor import get_predictor

    ws = load_split(args.data, args.fold, "test").select()
    if args.window is None:
        sizes = np.where(ws.window_sizes <= 8, ws.window_sizes, 0)
        w = int(np.argmax(sizes))
    else:
        w = args.window
        if not 0 <= w < ws.n_windows:
            raise ConfigError(f"--window must be in [0, {ws.n_windows}) for {args.fold}'s test windows, got {w}")
    obs, fut = ws.window(w)
    obs, fut = obs.astype(np.float64), fut.astype(np.float64)
    preds = {}
    for m in [m.strip() for m in args.model.split(",") if m.strip()]:
        predictor = get_predictor(m, args.fold, obs_len=8, pred_len=12, dt=0.4)
        preds[predictor.name] = predictor.predict(obs)
    errs = ", ".join(f"{n} ADE {np.linalg.norm(p - fut, axis=-1).mean():.2f} m" for n, p in preds.items())
    name = Path(ws.files[ws.window_file[w]]).name
    title = f"{args.fold} test: {name}, frames from {ws.window_frame[w]:g} ({len(obs)} people)\n{errs}"
    out = plot_window(obs, fut, preds, args.out, title=title)
    print(f"wrote {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m solonav.cli.predict predict ...`` (as the shipped predictors' records say): the ``solonav
    predict`` commands, run as the ``solonav`` command runs them."""
    from solonav.cli.common import run_command

    parser = argparse.ArgumentParser(prog="solonav")
    register(parser.add_subparsers(dest="command", required=True))
    return run_command(parser, sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    sys.exit(main())
