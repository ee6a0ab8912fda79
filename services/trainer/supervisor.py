"""The trainer's worker processes, kept by the API process beside them.

Each worker is a `python -m services.trainer.worker` bound to the API process (`start_bound`:
its own process group, killed by the kernel when the API process dies, even by SIGKILL).
Stopping the API stops them (SIGTERM: each puts its job back in the queue, SIGKILL after a
grace). One that dies is started again, at once if it had lived a while, otherwise later each
time (from 0.5 s up to a minute), so a worker that cannot start does not spin. The supervisor
also reaps: a job whose worker died is requeued a lease after its last heartbeat even when
every worker is busy or none runs here (`workers = 0`, the workers elsewhere).

Weighed against a job-queue library: procrastinate (the best kept of them for Python asyncio)
runs on Postgres only, and the trainer's default database is SQLite; the claim loop in
`understudy.store.jobs` is one conditional UPDATE per step and works on both.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

from services.processes import start_bound, stop_group
from services.trainer.settings import Settings
from understudy.store.jobs import Jobs

__all__ = ["WORKER", "Supervisor"]

WORKER = (sys.executable, "-m", "services.trainer.worker")
YOUNG_S = 10.0  # a worker that dies younger than this is restarted later each time
FIRST_DELAY_S = 0.5
MAX_DELAY_S = 60.0
STOP_GRACE_S = 5.0  # a worker stops inside a chunk of its GA: far less, unless it was loading


@dataclass
class _Slot:
    proc: subprocess.Popen[bytes] | None = None
    started: float = 0.0
    young_deaths: int = 0  # in a row
    due: float = 0.0  # when to start it again


class Supervisor:
    """`settings.workers` worker processes: started, restarted when one dies, stopped."""

    def __init__(self, settings: Settings, command: Sequence[str] = WORKER) -> None:
        self.settings = settings
        self.command = list(command)
        self.restarts = 0
        self._slots = [_Slot() for _ in range(settings.workers)]

    def start(self) -> None:
        """Start every worker; call it from the thread that lives as long as they should (the
        event loop's), which the kernel binds them to."""
        for slot in self._slots:
            self._start(slot)

    def _start(self, slot: _Slot) -> None:
        env = {**os.environ, **self.settings.environment()}
        slot.proc = start_bound(self.command, stdout=None, stderr=None, env=env)
        slot.started = time.monotonic()

    def check(self) -> None:
        """Start again each worker that died, once its delay has passed."""
        now = time.monotonic()
        for slot in self._slots:
            p = slot.proc
            if p is not None and p.poll() is None:
                continue
            if p is not None:  # found dead just now
                young = now - slot.started < YOUNG_S
                slot.young_deaths = slot.young_deaths + 1 if young else 0
                n = slot.young_deaths
                delay = 0.0 if n == 0 else min(MAX_DELAY_S, FIRST_DELAY_S * 2 ** (n - 1))
                slot.due, slot.proc = now + delay, None
                print(
                    f"trainer: worker {p.pid} exited with {p.returncode}; starting another in "
                    f"{delay:g} s",
                    file=sys.stderr,
                )
            if now >= slot.due:
                try:
                    self._start(slot)
                except OSError as e:  # no process to be had now (fork failed): next round
                    print(f"trainer: cannot start a worker: {e}", file=sys.stderr)
                    continue
                self.restarts += 1

    def pids(self) -> list[int]:
        return [s.proc.pid for s in self._slots if s.proc is not None]

    def health(self) -> dict[str, int]:
        """How many workers are alive, of how many, and how often one was started again."""
        alive = sum(s.proc is not None and s.proc.poll() is None for s in self._slots)
        return {"alive": alive, "wanted": len(self._slots), "restarts": self.restarts}

    async def watch(self, jobs: Jobs) -> None:
        """Until cancelled: restart dead workers every `poll_s`, reap every half lease."""
        s = self.settings
        next_reap = 0.0
        while True:
            self.check()
            if time.monotonic() >= next_reap:
                next_reap = time.monotonic() + s.lease_s / 2
                try:
                    await jobs.reap(s.lease_s)
                except Exception as e:  # the database is away: the next round tries again
                    print(f"trainer: reaping jobs failed: {e}", file=sys.stderr)
            await asyncio.sleep(s.poll_s)

    def stop(self) -> None:
        """Stop every worker (SIGTERM to all, then SIGKILL to those still there after the
        grace); returns once they have exited."""
        procs = [s.proc for s in self._slots if s.proc is not None]
        for p in procs:  # all at once, so they stop together
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            stop_group(p, STOP_GRACE_S)
