"""Whether a process is still running (Linux /proc), for tests that check none is left behind."""

from __future__ import annotations

from services.processes import proc_stat


def running(pid: int) -> bool:
    """Whether the process exists and is not a zombie (an exited child that init has not yet
    reaped is not left running)."""
    try:
        state = proc_stat(pid)[0]
    except OSError:
        return False
    return state != "Z"
