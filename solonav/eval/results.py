"""The benchmark's results files: one JSON-lines file per (scenario, setting, method) group, a header line saying
what produced it, then one line per finished episode, appended as it finishes; what an interrupted run finished is
read back, a torn last line dropped, and a file of another configuration refused by name."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from solonav.eval.metrics import EpisodeMetrics
from solonav.eval.runner import EpisodeResult
from solonav.utils.io import atomic_write_text
from solonav.utils.validation import ConfigError


def file_digest(path: str | os.PathLike | None) -> str | None:
    """The first 16 hex digits of a file's SHA-256 (None for no file): the model weights a results header names."""
    if path is None:
        return None
    p = Path(path)
    if not p.is_file():
        return None
    return hashlib.sha256(p.read_bytes()).hexdigest()[:16]


def stored_header(path: Path) -> dict | None:
    """The header a group's results file was written with (None: no file, or no readable header)."""
    try:
        with path.open("rb") as f:
            first = json.loads(f.readline())
    except (OSError, json.JSONDecodeError):
        return None
    return first.get("header") if isinstance(first, dict) else None


@dataclass
class GroupFile:
    """One group's JSON-lines results file: a header line, then one line per episode."""

    path: Path
    header: dict
    episodes: dict[int, dict] = field(default_factory=dict)

    @classmethod
    def open(cls, path: Path, header: dict) -> GroupFile:
        """Read what an earlier run finished (dropping a torn last line); refuse a file of another method."""
        group = cls(path, header)
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, json.dumps({"header": header}) + "\n")
            return group
        good = 0
        with path.open("rb") as f:
            data = f.read()
        lines = data.split(b"\n")
        for number, raw in enumerate(lines):
            if not raw.strip():
                continue
            try:
                row = json.loads(raw)
            except json.JSONDecodeError:
                if number >= len(lines) - 2:  # a line torn by a kill: forget it
                    break
                raise ConfigError(f"{path}: line {number + 1} is not JSON; delete the file to rerun "
                                  "the group") from None
            if number == 0:
                _check_format(path, row.get("header"), header)
                if row.get("header") != header:
                    raise ConfigError(f"{path} holds results of another configuration ({row.get('header')}); "
                                      f"now: {header}. Delete it (or use --fresh) to rerun")
            else:
                group.episodes[int(row["index"])] = row
            good += len(raw) + 1
        if good < len(data):
            with path.open("r+b") as f:  # cut the torn tail, so appends start on a fresh line
                f.truncate(good)
        return group

    def append(self, row: dict) -> None:
        with self.path.open("a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.episodes[int(row["index"])] = row


def _check_format(path: Path, found, header: dict) -> None:
    """Refuse a file written in another format of the episode lines (older files lack fields the tables read)."""
    found_format = found.get("format") if isinstance(found, dict) else None
    if "format" in header and found_format != header["format"]:
        raise ConfigError(f"{path} was written in results format {found_format} (now {header['format']}: its "
                          "episode lines lack fields the tables read). Delete it (or use --fresh) to rerun")


def result_row(result: EpisodeResult) -> dict:
    """An episode's line in its group file: its case index, metrics and mean planning time."""
    metrics = result.metrics.to_dict()
    if not math.isfinite(metrics["min_separation"]):
        metrics["min_separation"] = None
    return {"index": result.spec.index, **metrics, "plan_time": result.plan_time}


def row_metrics(row: dict) -> EpisodeMetrics:
    """The metrics of a group file's line (an infinite separation was written as null)."""
    fields = {f.name for f in dataclasses.fields(EpisodeMetrics)}
    values = {k: v for k, v in row.items() if k in fields}
    if values.get("min_separation") is None:
        values["min_separation"] = math.inf
    return EpisodeMetrics(**values)


__all__ = ["GroupFile", "file_digest", "result_row", "row_metrics"]
