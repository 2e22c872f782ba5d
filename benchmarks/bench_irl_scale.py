"""Benchmark: T-MEDIRL training on 100 000 samples within 2 GB, because the pairs are never listed.

Synthetic samples on a 9 x 9 grid of 6 channels (the default feature stack's), paths of 9-15 cells (a robot
crossing the grid) and SVCR-like labels with many ties (60 % zero, the rest a few sudden changes over the path
length), plus 20 % as many validation samples. It trains a few steps with ranking on (pairs drawn through
:class:`solonav.irl.pairs.PairIndex`, validation accuracy over all distinct pairs counted by
:func:`solonav.irl.pairs.concordant_pairs`) and prints the peak RSS of the process (``resource.getrusage``).

Reference, in a subprocess: the memory that listing every pair (:func:`solonav.irl.medirl.distinct_pairs`, what
training did before) takes at 8000 samples of the same labels: the peak of what it allocates (tracemalloc).

    .venv/bin/python benchmarks/bench_irl_scale.py [--samples 100000] [--steps 10] [--json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # single core, set before numpy loads
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

SIZE, CHANNELS = 9, 6
TARGET_GB = 2.0


def peak_rss_mb() -> float:
    """This process's peak resident set size so far (MB; Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def labels(n: int, rng: np.random.Generator) -> np.ndarray:
    """SVCR-like labels: 60 % without sudden changes, the rest 1-3 changes over a path of 9-15 m (many ties)."""
    counts = np.where(rng.random(n) < 0.6, 0, rng.integers(1, 4, n))
    return counts / rng.integers(9, 16, n)


def synthetic_samples(n: int, rng: np.random.Generator) -> list:
    """Random features and forward-going random paths from the bottom row's middle (each move up, left or
    right, never leaving the grid), 9-15 cells."""
    from solonav.irl.samples import DemoSample

    features = rng.normal(size=(n, CHANNELS, SIZE, SIZE)).astype(np.float32)
    svcr = labels(n, rng)
    out = []
    for k in range(n):
        row, col = SIZE - 1, SIZE // 2
        path = [row * SIZE + col]
        for _ in range(int(rng.integers(8, 15))):
            move = int(rng.integers(3)) if row > 0 else int(rng.integers(1, 3))
            if move == 0:
                row -= 1
            else:
                col = min(max(col + (1 if move == 1 else -1), 0), SIZE - 1)
            path.append(row * SIZE + col)
        out.append(DemoSample(features[k], np.array(path, dtype=np.int64), float(svcr[k]), case=f"c{k // 4}"))
    return out


def listed_pairs_reference(n: int, seed: int) -> dict:
    """distinct_pairs on ``n`` such labels in a fresh process: the peak of the memory it allocates (numpy reports
    its buffers to tracemalloc; the process's peak RSS would mostly be that of importing torch)."""
    code = ("import tracemalloc, numpy as np\n"
            "from benchmarks.bench_irl_scale import labels\n"
            "from solonav.irl.medirl import distinct_pairs\n"
            f"svcr = labels({n}, np.random.default_rng({seed}))\n"
            "tracemalloc.start()\n"
            "pairs = distinct_pairs(svcr)\n"
            "peak = tracemalloc.get_traced_memory()[1] / 2**20\n"
            "print(len(pairs), peak, pairs.nbytes / 2**20)\n")
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                          env={**os.environ, "PYTHONPATH": os.getcwd()})
    pairs, traced_mb, array_mb = done.stdout.split()
    return {"samples": n, "pairs": int(pairs), "peak_allocated_mb": round(float(traced_mb), 1),
            "pairs_array_mb": round(float(array_mb), 1),
            "seconds": round(time.perf_counter() - t0, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--reference-samples", type=int, default=8000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    import torch

    from solonav.irl.config import TrainConfig
    from solonav.irl.fit import generic_spec
    from solonav.irl.train import train

    torch.set_num_threads(1)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    train_set, val_set = synthetic_samples(args.samples, rng), synthetic_samples(args.samples // 5, rng)
    made = time.perf_counter() - t0
    rss_samples = peak_rss_mb()
    config = TrainConfig(steps=args.steps, eval_every=args.steps, hidden=(32, 32), seed=args.seed)
    t0 = time.perf_counter()
    result = train(train_set, val_set, generic_spec(CHANNELS, SIZE, SIZE), config, progress=False)
    trained = time.perf_counter() - t0
    peak = peak_rss_mb()
    figures = {
        "samples": args.samples, "val_samples": len(val_set), "grid": f"{SIZE}x{SIZE}", "channels": CHANNELS,
        "steps": args.steps, "train_pairs": result.metrics["train_pairs"], "val_pairs": result.metrics["val_pairs"],
        "val_ranking_accuracy": result.metrics["val_ranking_accuracy"],
        "seconds_samples": round(made, 1), "seconds_train_and_validate": round(trained, 1),
        "peak_rss_after_samples_mb": round(rss_samples, 1), "peak_rss_mb": round(peak, 1),
        "target_mb": TARGET_GB * 1024, "within_target": peak < TARGET_GB * 1024,
        "listed_pairs_reference": listed_pairs_reference(args.reference_samples, args.seed),
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    ref = figures["listed_pairs_reference"]
    print(f"{args.samples} samples ({SIZE}x{SIZE}, {CHANNELS} channels) + {len(val_set)} validation: "
          f"{figures['train_pairs']:,} training pairs, {figures['val_pairs']:,} validation pairs")
    print(f"  {args.steps} steps with ranking and validation over all pairs: {trained:.1f} s; "
          f"peak RSS {peak:.0f} MB ({rss_samples:.0f} MB after making the samples; target < {TARGET_GB:g} GB)")
    print(f"  reference: listing the pairs of {ref['samples']} samples ({ref['pairs']:,} pairs) allocates "
          f"{ref['peak_allocated_mb']:.0f} MB at its peak ({ref['pairs_array_mb']:.0f} MB the array kept), "
          f"{ref['seconds']:.1f} s in its process")


if __name__ == "__main__":
    main()
