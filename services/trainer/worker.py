"""A trainer worker: claim a job, run the GA in a thread, heartbeat, write the weight set.

The GA runs in a thread; the event loop heartbeats every `heartbeat_s`, carrying the latest
progress, and learns there whether the job was cancelled or its lease lost. Either sets the
run's stop flag, which the GA asks between chunks of individuals, so it stops inside a
generation. SIGTERM (the supervisor stopping it) stops the worker the same way and puts its job
back in the queue. Before each claim the worker reaps jobs whose worker died.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import socket
import threading
import traceback
import uuid
from dataclasses import dataclass, field

from understudy.learn.ga import GASettings, Progress
from understudy.learn.training import Cases, Plan, train
from understudy.retrieve.similarity import Similarity
from understudy.retrieve.weights import Weights
from understudy.store.jobs import JobInfo, JobProgress, Jobs
from understudy.store.loader import decode_rows
from understudy.store.repository import Store

__all__ = ["Worker", "plan_of"]


def plan_of(request: dict[str, object]) -> Plan:
    """The training plan a stored job request describes (validated when it was submitted)."""
    split = request["split"]
    sim = request.get("similarity") or {}
    ga = dict(request.get("ga") or {})  # type: ignore[call-overload]
    ga["seed"] = request.get("seed", 0)
    assert isinstance(split, dict) and isinstance(sim, dict)
    return Plan(
        base=int(split["base"]),
        validation=int(split["validation"]),
        test=int(split["test"]),
        ga=GASettings.from_mapping(ga),
        similarity=Similarity(**sim),
    )


@dataclass
class _Run:
    latest: Progress | None = None
    history: list[float] = field(default_factory=list)
    stop: bool = False
    lost: bool = False
    cancelled: bool = False
    lock: threading.Lock = field(default_factory=threading.Lock)

    def progress(self, p: Progress) -> None:
        with self.lock:
            self.latest = p
            self.history.append(p.best)

    def stopped(self) -> bool:
        return self.stop  # one read of a bool: no lock needed


class Worker:
    """Claims and runs jobs until `stop()`."""

    def __init__(
        self,
        store: Store,
        *,
        heartbeat_s: float = 1.0,
        lease_s: float = 30.0,
        poll_s: float = 0.5,
        name: str | None = None,
    ) -> None:
        self.store = store
        self.jobs = Jobs(store.engine)
        self.heartbeat_s = heartbeat_s
        self.lease_s = lease_s
        self.poll_s = poll_s
        self.name = name or f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:6]}"
        self._stopping = asyncio.Event()
        self._current: _Run | None = None

    def stop(self) -> None:
        """Stop: the running job (if any) stops inside its generation and is queued again."""
        self._stopping.set()
        run = self._current
        if run is not None:
            with run.lock:
                run.stop = True

    async def run(self) -> None:
        """The loop: reap, claim, run; sleep when there is nothing to do."""
        while not self._stopping.is_set():
            if not await self.run_one():
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._stopping.wait(), self.poll_s)

    async def run_one(self) -> bool:
        """Reap, then claim and run one job; False when there was none."""
        await self.jobs.reap(self.lease_s)
        job = await self.jobs.claim(self.name)
        if job is None:
            return False
        await self._run(job)
        return True

    async def _run(self, job: JobInfo) -> None:
        # stopped between the claim and now: the job goes straight back
        run = self._current = _Run(stop=self._stopping.is_set())
        try:
            await self._run_with(job, run)
        finally:
            self._current = None

    async def _run_with(self, job: JobInfo, run: _Run) -> None:
        beat = asyncio.create_task(self._heartbeat(job, run))
        try:
            plan = plan_of(job.request)
            cases = await self._cases(job.case_base_id)
            test = (
                None if job.test_case_base_id is None else await self._cases(job.test_case_base_id)
            )
            compare = {"equal": Weights.equal()}
            trained = await asyncio.to_thread(
                train, cases, test, plan, compare, run.progress, run.stopped
            )
        except Exception as e:  # any failure of the job is the job's, not the worker's
            beat.cancel()
            reason = f"{type(e).__name__}: {e}"
            if not isinstance(e, ValueError):
                reason += "\n" + traceback.format_exc(limit=5)
            await self.jobs.end(job.id, self.name, "failed", reason)
            return
        finally:
            beat.cancel()
        if run.lost:
            return  # requeued under us: the new owner writes the result
        if trained.ga.stop_reason == "cancelled":
            if run.cancelled:
                await self.jobs.end(job.id, self.name, "cancelled", "cancelled while running")
            else:  # stopped with its worker
                await self.jobs.release(job.id, self.name)
            return
        metrics = {n: m.to_json() for n, m in trained.test_metrics.items()}
        result = {
            "weights": trained.weights.to_mapping(),
            "validation_fitness": trained.ga.fitness,
            "generations": trained.ga.generations,
            "stop_reason": trained.ga.stop_reason,
            "best_per_generation": list(trained.ga.best_per_generation),
            "mean_per_generation": list(trained.ga.mean_per_generation),
            "test_metrics": metrics,
            "elapsed_s": trained.ga.elapsed_s,
        }
        ws_metrics = {
            "test": metrics["learned"],
            "validation_fitness": trained.ga.fitness,
            "provenance": {
                "job_id": job.id,
                "case_base": await self.jobs.case_base_name(job.case_base_id),
                "test_case_base": None
                if job.test_case_base_id is None
                else await self.jobs.case_base_name(job.test_case_base_id),
                "plan": plan.to_json(),
                "worker": self.name,
            },
        }
        w = trained.weights
        await self.jobs.succeed(job, self.name, (*w.values, *w.features), ws_metrics, result)

    async def _cases(self, case_base_id: int) -> Cases:
        # parsing the stored sees takes seconds: off the loop, so the heartbeat goes on
        version, rows = await self.store.case_rows(case_base_id)
        loaded = await asyncio.to_thread(decode_rows, version, rows)
        return Cases(loaded.scenes, loaded.actions, loaded.contexts)

    async def _heartbeat(self, job: JobInfo, run: _Run) -> None:
        while True:
            await asyncio.sleep(self.heartbeat_s)
            with run.lock:
                p = run.latest
                history = tuple(run.history)
            progress = None if p is None else JobProgress(p.generation, p.best, p.eta_s, history)
            mine, cancel = await self.jobs.heartbeat(job.id, self.name, progress)
            if not mine or cancel:
                with run.lock:
                    run.stop = True
                    run.lost = not mine
                    run.cancelled = cancel


async def serve_worker(
    database_url: str, *, heartbeat_s: float, lease_s: float, poll_s: float
) -> None:
    """One worker process's life: run until SIGTERM or SIGINT (which put its job back in the
    queue) or until cancelled."""
    store = Store.from_url(database_url)
    worker = Worker(store, heartbeat_s=heartbeat_s, lease_s=lease_s, poll_s=poll_s)
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, worker.stop)
    try:
        await worker.run()
    finally:
        await store.close()


def main() -> None:
    """`python -m services.trainer.worker`: one worker on UNDERSTUDY_DATABASE_URL."""
    from services.trainer.settings import Settings

    s = Settings()
    asyncio.run(
        serve_worker(s.database_url, heartbeat_s=s.heartbeat_s, lease_s=s.lease_s, poll_s=s.poll_s)
    )


if __name__ == "__main__":
    main()
