"""Worker process pools whose workers end with their parent, however the parent ends.

A ``multiprocessing`` pool's worker only notices its parent is gone when it next talks to it, after its current
chunk of tasks: a parent killed with ``kill -9`` left its workers computing on, as orphans, for as long as that
took. :func:`worker_pool`'s workers are told by the kernel (Linux ``PR_SET_PDEATHSIG``) to die with the parent;
where that is not available, a watchdog thread in each worker checks the parent every half second.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import multiprocessing.pool
import os
import signal
import sys
import threading
import time
from collections.abc import Callable

PR_SET_PDEATHSIG = 1  # linux/prctl.h
WATCH_INTERVAL = 0.5  # s: how often the watchdog (where PR_SET_PDEATHSIG is missing) checks the parent


def context() -> mp.context.BaseContext:
    """The start method of solonav's workers: fork where the platform has it (cheap, inherits loaded models)."""
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


def _death_signal_set() -> bool:
    """Ask the kernel to SIGKILL this process when its parent ends; False where it cannot (not Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent: int) -> None:
    """End this process as soon as its parent is no longer ``parent`` (it died; the worker was adopted)."""
    while os.getppid() == parent:
        time.sleep(WATCH_INTERVAL)
    os._exit(1)


def end_with_parent(parent: int) -> None:
    """Make this (worker) process end when process ``parent`` does: at once if it already has."""
    armed = _death_signal_set()
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent,), name="solonav-parent-watch", daemon=True).start()


def _init_worker(parent: int, initializer: Callable | None, initargs: tuple) -> None:
    end_with_parent(parent)
    if initializer is not None:
        initializer(*initargs)


def worker_pool(processes: int, initializer: Callable | None = None,
                initargs: tuple = ()) -> multiprocessing.pool.Pool:
    """A process pool (see :func:`context`) whose workers end with this process, even when it is killed."""
    return context().Pool(processes, initializer=_init_worker, initargs=(os.getpid(), initializer, initargs))


__all__ = ["context", "end_with_parent", "worker_pool"]
