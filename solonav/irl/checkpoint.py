"""Training checkpoints (weights, optimizer state, step, the metrics log so far) and the metrics log file."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import torch

from solonav.utils.io import atomic_path, atomic_write_text
from solonav.utils.validation import ConfigError
from solonav.utils.weights import load_state_into, load_weights_file


def save_checkpoint(path: Path, net: torch.nn.Module, optimizer: torch.optim.Optimizer, step: int, log: list,
                    config: Any, digest: str) -> None:
    """Everything a resumed run needs to continue as an uninterrupted one would (written atomically)."""
    with atomic_path(path) as tmp:
        torch.save({"model": net.state_dict(), "optimizer": optimizer.state_dict(), "step": step, "log": log,
                    "config": config.to_dict(), "data_digest": digest}, tmp)


def load_checkpoint(path: Path, net: torch.nn.Module, optimizer: torch.optim.Optimizer, config: Any,
                    digest: str) -> tuple[int, list[dict]]:
    """Restore ``net`` and ``optimizer`` from ``path``; the step reached and the log so far. A checkpoint of
    another configuration or dataset, or an incomplete one, is refused by name."""
    state = load_weights_file(path, "training checkpoint")
    if not isinstance(state, dict) or state.get("config") != config.to_dict() or state.get("data_digest") != digest:
        raise ConfigError(f"{path}: checkpoint was made with another configuration or dataset; "
                          "delete it or train without --resume")
    load_state_into(net, state.get("model"), path, "training checkpoint")
    try:
        optimizer.load_state_dict(state["optimizer"])
        return int(state["step"]), list(state["log"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: incomplete training checkpoint ({type(exc).__name__}: {exc}); "
                          "delete it or train without --resume") from None


def write_log(path: Path, log: list[dict]) -> None:
    """The per-step metrics as CSV (columns in order of first appearance)."""
    keys: list[str] = []
    for row in log:
        keys += [k for k in row if k not in keys]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=keys)
    writer.writeheader()
    writer.writerows(log)
    atomic_write_text(path, buffer.getvalue())


class Reporter:
    """Where every step's metrics go besides the log: TensorBoard scalars (``train/...``, ``val/...``) and a
    progress bar. A resumed run's TensorBoard writer purges the steps after its checkpoint."""

    def __init__(self, total: int, start_step: int, tensorboard: str | Path | None, progress: bool,
                 desc: str) -> None:
        self.writer = _tensorboard_writer(tensorboard, start_step) if tensorboard is not None else None
        self.bar = None
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=start_step, desc=desc, unit="step")

    def step(self, row: dict) -> None:
        if self.writer is not None:
            for key, value in row.items():
                if key != "step":
                    self.writer.add_scalar(f"val/{key[4:]}" if key.startswith("val_") else f"train/{key}", value,
                                           row["step"])
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(loss=f"{row['loss']:.3f}", rank=f"{row['ranking']:.3f}")

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        if self.writer is not None:
            self.writer.close()


def _tensorboard_writer(folder: str | Path, start_step: int):
    """A TensorBoard SummaryWriter on ``folder``; after a resume at ``start_step`` it purges later steps."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise ConfigError("tensorboard logging needs the tensorboard package: pip install 'solonav[tensorboard]'"
                          ) from None
    return SummaryWriter(str(folder), purge_step=start_step + 1 if start_step else None)
