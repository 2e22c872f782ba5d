"""Soak test of the benchmark's resume: killed with kill -9 at 20 random moments and resumed each time, it ends
with exactly the episodes of an uninterrupted run, and no killed run leaves a worker behind."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.utils.test_workers import alive, children

EPISODES = 120  # per group; two groups (ORCA and social force, circle crossing, robot invisible)
KILLS = 20


def _command(out: Path) -> list[str]:
    return [sys.executable, "-m", "solonav.cli.main", "benchmark", "--out", str(out), "--episodes", str(EPISODES),
            "--methods", "orca,social-force", "--settings", "invisible", "--scenarios", "circle_crossing",
            "--no-table3", "--workers", "2", "--quiet", "--json"]


def _lines(out: Path) -> int:
    """The lines (headers and episodes) of every group file so far."""
    return sum(len(p.read_bytes().splitlines()) for p in (out / "episodes").glob("*.jsonl"))


def _episodes(out: Path) -> dict[str, list]:
    """Each group file's header and rows, without the timing (plan_time differs from run to run)."""
    groups = {}
    for path in sorted((out / "episodes").glob("*.jsonl")):
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        groups[path.name] = [rows[0]] + [{k: v for k, v in r.items() if k != "plan_time"} for r in rows[1:]]
    return groups


@pytest.mark.slow
def test_benchmark_killed_at_20_random_moments_ends_like_an_uninterrupted_run(tmp_path):
    root = Path(__file__).resolve().parents[2]
    reference = tmp_path / "reference"
    subprocess.run(_command(reference), cwd=root, check=True, capture_output=True)
    rng = random.Random(17)
    out = tmp_path / "killed"
    kills = 0
    while kills < KILLS:
        before = _lines(out)
        # The moment: 1 to 6 lines into this run (or its start-up, for 0), then up to 10 ms more.
        wait_for, delay = rng.randint(0, 6), rng.uniform(0.0, 0.01)
        run = subprocess.Popen(_command(out), cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 60
        while wait_for and run.poll() is None and time.monotonic() < deadline and _lines(out) < before + wait_for:
            time.sleep(0.005)
        time.sleep(delay)
        workers = children(run.pid)
        run.send_signal(signal.SIGKILL)
        assert run.wait(timeout=30) == -signal.SIGKILL, f"run {kills + 1} ended before its kill: the work is too small"
        kills += 1
        gone_by = time.monotonic() + 3
        while any(alive(w) for w in workers) and time.monotonic() < gone_by:
            time.sleep(0.02)
        assert not any(alive(w) for w in workers), f"kill {kills}: workers outlived the benchmark"
    assert _lines(out) < 2 * (EPISODES + 1), "the kills left nothing for the last run to do"
    final = subprocess.run(_command(out), cwd=root, check=True, capture_output=True, text=True)
    summary = json.loads(final.stdout)
    assert summary["episodes_run"] > 0 and summary["episodes_run"] + summary["episodes_reused"] == 2 * EPISODES
    assert _episodes(out) == _episodes(reference)
    for rows in _episodes(out).values():
        assert [r["index"] for r in rows[1:]] == list(range(EPISODES))  # each episode once, none lost or doubled
    assert (out / "table2.md").is_file() and (out / "figure5.png").is_file()
