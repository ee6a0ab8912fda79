"""The processes an import parses logs in, which can never outlive it or hold what it holds.

A forked worker inherits its parent's open database connection: when the parent is killed in
the middle of an import, workers that live on keep that connection, and with it the import's
open transaction and its lock on the case base, "idle in transaction" until someone kills them.
So the workers are started fresh (spawn: nothing is inherited but the pipes to them) and each
asks the kernel to kill it when its parent dies, however the parent dies.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor

__all__ = ["die_with_parent", "parse_pool"]

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Have the kernel SIGKILL this process when its parent dies (Linux; elsewhere a no-op);
    exits at once when the parent `parent` is already gone. Safe between fork and exec."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:
        os._exit(1)


def parse_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of `workers` processes for `Store.import_logs`, spawned (they inherit no
    connection) and bound to this process's life. Create and use it from one long-lived thread
    (the event loop's): the kernel ties each worker to the thread that started it."""
    return ProcessPoolExecutor(
        workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=die_with_parent,
        initargs=(os.getpid(),),
    )
