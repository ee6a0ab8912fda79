"""Whether a process is still running (Linux /proc), for tests that check none is left behind."""

from __future__ import annotations

from collections.abc import Iterable

from services.processes import proc_stat
from tests.waiting import until_sync


def running(pid: int) -> bool:
    """Whether the process exists and is not a zombie (an exited child that init has not yet
    reaped is not left running)."""
    try:
        state = proc_stat(pid)[0]
    except OSError:
        return False
    return state != "Z"


def until_gone(pids: Iterable[int], message: str, timeout: float = 15.0) -> None:
    """Wait until none of these processes runs, bounded by `timeout` (failing with `message`)."""
    waiting = list(pids)
    until_sync(lambda: not any(running(p) for p in waiting), timeout, message)
