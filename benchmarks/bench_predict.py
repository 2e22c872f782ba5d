"""Benchmark: trajectory prediction for 20 people on one core, and training time per epoch.

    .venv/bin/python benchmarks/bench_predict.py [--json] [--fold hotel] [--no-train]

Inference: ``Predictor.predict`` on one scene of 20 people (8 observed steps -> 12 predicted), median over many
calls, numpy in and out, one torch thread. Target: under 2 ms for the shipped models. Reference computed in the same
run: the same Social-LSTM evaluated one person and one neighbour at a time (the obvious per-person loop).
Training: one epoch over a fold's train split (rotation augmentation, batches of 64 windows), per model.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

from solonav.predict.data import load_split
from solonav.predict.models import ModelConfig, build_model, social_lstm_reference
from solonav.predict.predictor import ConstantVelocity, TorchPredictor, get_predictor
from solonav.predict.train import TrainConfig, train_model


def scene(n: int, rng: np.random.Generator) -> np.ndarray:
    start = rng.uniform(-4, 4, (n, 1, 2))
    vel = rng.uniform(-0.5, 0.5, (n, 1, 2))
    return start + vel * np.arange(8)[None, :, None] + rng.normal(0, 0.02, (n, 8, 2))


def time_call(fn, repeat: int) -> float:
    """Median seconds per call."""
    fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def predictor_or_fresh(kind: str):
    try:
        return get_predictor(kind, "all"), "shipped"
    except Exception:  # noqa: BLE001 - no shipped weights yet: same cost with fresh weights
        torch.manual_seed(0)
        return TorchPredictor(build_model(ModelConfig(kind=kind))), "untrained"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--people", type=int, default=20)
    parser.add_argument("--fold", default="hotel", help="fold whose train split times one epoch")
    parser.add_argument("--no-train", action="store_true", help="skip the training-epoch timing")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    hist = scene(args.people, rng)
    results: dict = {"people": args.people, "threads": torch.get_num_threads(), "inference_ms": {}}
    results["inference_ms"]["cv"] = 1e3 * time_call(lambda: ConstantVelocity().predict(hist), 2000)
    for kind in ("social_lstm", "ego_lstm"):
        p, origin = predictor_or_fresh(kind)
        results["inference_ms"][kind] = 1e3 * time_call(lambda p=p: p.predict(hist), 300)
        results.setdefault("weights", {})[kind] = origin
        if kind == "social_lstm":
            slow = time_call(lambda p=p: social_lstm_reference(p.model, hist).numpy(), 5)
            np.testing.assert_allclose(social_lstm_reference(p.model, hist).numpy(), p.predict(hist), atol=1e-4)
            results["inference_ms"]["social_lstm_per_person_loop"] = 1e3 * slow
            results["speedup_vs_loop"] = slow / (results["inference_ms"][kind] / 1e3)
    if not args.no_train:
        tr, va = load_split(None, args.fold, "train"), load_split(None, args.fold, "val")
        va = va.subset(np.arange(min(50, va.n_windows)))
        results["train_epoch_s"] = {}
        for kind in ("social_lstm", "ego_lstm"):
            res = train_model(ModelConfig(kind=kind), TrainConfig(epochs=1), tr, va)
            results["train_epoch_s"][kind] = res.history[0]["epoch_time_s"]
        results["train_fold"] = args.fold
        results["train_windows"] = tr.n_windows
        results["train_tracks"] = tr.n_tracks
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"inference, {args.people} people, 1 thread (median ms per predict call):")
    for k, v in results["inference_ms"].items():
        print(f"  {k:<30} {v:8.3f} ms")
    print(f"  vectorised Social-LSTM vs per-person loop: {results['speedup_vs_loop']:.0f}x faster")
    if "train_epoch_s" in results:
        print(f"training, one epoch over {args.fold}/train ({results['train_windows']} windows, "
              f"{results['train_tracks']} tracks):")
        for k, v in results["train_epoch_s"].items():
            print(f"  {k:<30} {v:8.2f} s")


if __name__ == "__main__":
    main()
