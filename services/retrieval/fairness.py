"""Long work off the event loop, shared fairly between teams.

Batches, and single queries whose estimated work (`understudy.retrieve.cost`) is over the
inline threshold, run in a few threads, never on the event loop: the k-NN kernel releases the
GIL (Numba, `nogil`) and the Python around it comes in short pieces (each query is answered
and serialised on its own), so the loop goes on answering every other request meanwhile.

A request is admitted first (`FairPool.admit`): each team may have `per_team` admitted
requests at once; past that it is refused (`Busy`, a 429) with the seconds after which to
try again (`retry_after`, from the pool's measured pace). A batch is admitted before its body is
read, so a refused one costs its headers, not the parsing of a megabyte of JSON. Admitted
requests waiting for a thread are taken team by team, the team served longest ago first (a
team with nothing admitted counts as never served), so a team that keeps the pool busy delays
another team by one of its requests at most, never by its whole queue.
"""

from __future__ import annotations

import asyncio
import functools
import itertools
import math
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import TracebackType
from typing import Any, TypeVar

__all__ = ["Admission", "Busy", "FairPool"]

T = TypeVar("T")

_FIRST_PACE_S = 20e-9  # seconds a unit of work until a request has run (understudy.retrieve.cost)
_MAX_RETRY_S = 60


class Busy(Exception):
    """A team has as many requests admitted as it may."""

    def __init__(self, admitted: int, limit: int) -> None:
        super().__init__(f"{admitted} requests under way, {limit} at once at most")
        self.admitted = admitted
        self.limit = limit


@dataclass(eq=False)
class _Job:
    admission: Admission
    work: int
    fn: Callable[[], Any]
    done: asyncio.Future[Any]
    seq: int
    started: bool = False
    elapsed_s: float = 0.0


class Admission:
    """A team's place in the pool, held from `FairPool.admit` until the request is done (a
    context manager); its work runs with `run`. A place whose work still runs in a thread
    when the request goes is kept until that work ends."""

    def __init__(self, pool: FairPool, team: int) -> None:
        self.pool = pool
        self.team = team
        self._running: _Job | None = None
        self._left = False
        self._released = False

    async def run(self, work: int, fn: Callable[[], T]) -> T:
        """`fn()` in a thread once the team's turn comes; `work` is its estimate."""
        return await self.pool._run(self, work, fn)

    def __enter__(self) -> Admission:
        return self

    def __exit__(
        self, _t: type[BaseException] | None, _e: BaseException | None, _tb: TracebackType | None
    ) -> None:
        self._left = True
        if self._running is None:
            self._release()

    def _release(self) -> None:
        if not self._released:
            self._released = True
            self.pool._release(self.team)


class FairPool:
    """`threads` threads running the work of many teams, `per_team` admitted requests of a
    team at once, the waiting ones taken team by team."""

    def __init__(self, threads: int, per_team: int) -> None:
        self.threads = threads
        self.per_team = per_team
        self._executor = ThreadPoolExecutor(threads, thread_name_prefix="retrieval-work")
        self._waiting: dict[int, deque[_Job]] = {}
        self._running: set[_Job] = set()
        self._admitted: dict[int, int] = {}
        self._served: dict[int, int] = {}  # team -> when it was last served (a sequence)
        self._seq = itertools.count()
        self._pace_s = _FIRST_PACE_S

    def admitted(self, team: int) -> int:
        """The team's admitted requests (running, waiting, or on their way)."""
        return self._admitted.get(team, 0)

    def admit(self, team: int) -> Admission:
        """A place for one of the team's requests; `Busy` when it has `per_team` already."""
        n = self.admitted(team)
        if n >= self.per_team:
            raise Busy(n, self.per_team)
        self._admitted[team] = n + 1
        return Admission(self, team)

    def close(self) -> None:
        """Wait for the work running now; drop what waits."""
        for queue in self._waiting.values():
            for job in queue:
                job.done.cancel()
        self._executor.shutdown(wait=True, cancel_futures=True)

    async def _run(self, admission: Admission, work: int, fn: Callable[[], T]) -> T:
        if admission._released or admission._running is not None:
            raise RuntimeError("an admission runs one piece of work at a time, while held")
        done = asyncio.get_running_loop().create_future()
        job = _Job(admission, work, fn, done, next(self._seq))
        self._waiting.setdefault(admission.team, deque()).append(job)
        done.add_done_callback(lambda _: self._dropped(job))
        self._dispatch()
        result: T = await done
        return result

    def _dispatch(self) -> None:
        while len(self._running) < self.threads and self._waiting:
            team = min(
                self._waiting, key=lambda t: (self._served.get(t, -1), self._waiting[t][0].seq)
            )
            queue = self._waiting[team]
            job = queue.popleft()
            if not queue:
                del self._waiting[team]
            self._served[team] = next(self._seq)
            job.started = True
            job.admission._running = job
            self._running.add(job)
            ran = asyncio.get_running_loop().run_in_executor(self._executor, _timed, job)
            ran.add_done_callback(functools.partial(self._finished, job))

    def _finished(self, job: _Job, ran: asyncio.Future[Any]) -> None:
        self._running.discard(job)
        job.admission._running = None
        if job.admission._left:  # its request went while the work ran
            job.admission._release()
        if not ran.cancelled() and ran.exception() is None:
            self._pace_s = 0.8 * self._pace_s + 0.2 * job.elapsed_s / max(1, job.work)
        if not job.done.done():
            if ran.cancelled():
                job.done.cancel()
            elif (e := ran.exception()) is not None:
                job.done.set_exception(e)
            else:
                job.done.set_result(ran.result())
        self._dispatch()

    def _dropped(self, job: _Job) -> None:
        """Work whose request went before its turn (cancelled) leaves the queue."""
        if job.started or not job.done.cancelled():
            return
        queue = self._waiting.get(job.admission.team)
        if queue is not None and job in queue:
            queue.remove(job)
            if not queue:
                del self._waiting[job.admission.team]

    def _release(self, team: int) -> None:
        left = self._admitted[team] - 1
        if left:
            self._admitted[team] = left
        else:  # nothing of the team's left: it counts as never served, and is forgotten
            del self._admitted[team]
            self._served.pop(team, None)

    def retry_after(self, team: int) -> int:
        """Whole seconds until the pool has run what runs now and what the team has waiting,
        at its measured pace (1 at least)."""
        ahead = sum(j.work for j in self._running)
        ahead += sum(j.work for j in self._waiting.get(team, ()))
        s = self._pace_s * ahead / self.threads
        return max(1, min(_MAX_RETRY_S, math.ceil(s)))


def _timed(job: _Job) -> Any:
    start = time.perf_counter()
    try:
        return job.fn()
    finally:
        job.elapsed_s = time.perf_counter() - start
