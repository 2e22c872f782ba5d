"""Worker processes end with their parent: a command killed with kill -9 leaves no worker computing on."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from solonav.utils.workers import worker_pool


def children(pid: int) -> set[int]:
    """The child processes of ``pid`` (from /proc, every thread's list)."""
    out = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out.update(int(c) for c in (task / "children").read_text().split())
        except OSError:
            pass
    return out


def alive(pid: int) -> bool:
    """Whether ``pid`` still runs (a zombie, dead but not yet reaped, does not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def kill_and_watch(command: list[str], cwd: Path, workers: int = 2, settle: float = 1.0,
                   within: float = 3.0) -> set[int]:
    """Start ``command``, wait for its ``workers`` worker processes, kill -9 it and return the workers still
    alive ``within`` seconds later."""
    parent = subprocess.Popen(command, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while len(children(parent.pid)) < workers:
            assert parent.poll() is None, parent.stderr.read().decode()
            assert time.monotonic() < deadline, "the workers never started"
            time.sleep(0.05)
        time.sleep(settle)  # the workers are inside their first chunk of episodes
        kids = children(parent.pid)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + within
        while any(alive(k) for k in kids) and time.monotonic() < deadline:
            time.sleep(0.05)
        return {k for k in kids if alive(k)}
    finally:
        if parent.poll() is None:
            parent.kill()


def _end(pids: set[int]) -> None:
    """Kill what a failing test left running."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

COMMANDS = {
    # ~1 s per episode with 20 people; chunks of 31 episodes per worker: minutes of orphaned work before the fix
    "eval": ["eval", "--policy", "sarl", "--humans", "20", "--episodes", "500", "--workers", "2", "--json"],
    "demos collect": ["demos", "collect", "--demonstrator", "careful", "--humans", "20", "--episodes", "800",
                      "--split", "train", "--workers", "2", "--quiet", "--out", "ds"],
}


@pytest.mark.parametrize("command", COMMANDS)
def test_workers_end_when_their_command_is_killed(tmp_path, command):
    survivors = kill_and_watch([sys.executable, "-m", "solonav.cli.main", *COMMANDS[command]], tmp_path)
    _end(survivors)
    assert not survivors, f"{command}: workers {sorted(survivors)} outlived their killed parent"


_POOL_PARENT = """
import sys, time
from solonav.utils import workers
if sys.argv[1] == "watchdog":  # as where the kernel has no parent-death signal (not Linux)
    workers._death_signal_set = lambda: False
with workers.worker_pool(2) as pool:
    pool.map(time.sleep, [60] * 2)
"""


@pytest.mark.parametrize("how", ["death signal", "watchdog"])
def test_worker_pool_workers_end_with_a_killed_parent(tmp_path, how):
    survivors = kill_and_watch([sys.executable, "-c", _POOL_PARENT, how], tmp_path, settle=0.3)
    _end(survivors)
    assert not survivors  # a plain multiprocessing pool's workers would sleep on for a minute


def test_worker_pool_runs_tasks_and_initializer():
    with worker_pool(2, initializer=_set, initargs=(7,)) as pool:
        assert pool.map(_get, range(4)) == [7, 8, 9, 10]


_STATE: dict = {}


def _set(value: int) -> None:
    _STATE["value"] = value


def _get(k: int) -> int:
    return _STATE["value"] + k
