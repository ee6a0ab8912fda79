"""`understudy bench serve`: the service under a match's load and at full speed.

A real uvicorn process (`understudy serve retrieval`, one worker per core) on a free local
port, a case base built from the shared Krislet logs (repeated to the size asked for), queries
from a different match (the rcssserver 19 logs), and a load generator over HTTP keep-alive:
`clients` concurrent clients at `rate` requests per second each (22 players at 10 Hz is one
match), then the same clients back to back, as fast as the server answers.

The load generator shares the machine with the server, so it is kept cheap: each client is one
HTTP/1.1 keep-alive connection on asyncio streams sending pre-encoded requests and reading the
status and the Content-Length framed body (httpx cost about 2 ms of CPU a request here, as much
as the server's own work, which on two cores starved the server it was measuring).
"""

from __future__ import annotations

import asyncio
import json
import os
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import httpx

from services.keepalive import KeepAlive
from services.processes import cpu_seconds, running_server
from understudy.benchmarks.wakeup import WakeupProbe
from understudy.cases.pairing import read_cases
from understudy.store.engine import migrate
from understudy.store.logfiles import CaseTuple, parse_log
from understudy.store.repository import Store

__all__ = ["krislet_rows", "load", "rcss19_queries", "run_bench", "store_case_bases"]

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data"
ADMIN = "bench-admin-token"


def krislet_rows(n: int, log: Callable[[str], None]) -> list[CaseTuple]:
    """`n` case rows from the shared Krislet logs, parsed in order and repeated to the size."""
    logs = sorted((SHARED / "krislet-classic").glob("game*/*.lsf.gz"))
    if not logs:
        raise RuntimeError(f"the shared Krislet logs are absent ({SHARED})")
    base: list[CaseTuple] = []
    used = 0
    with ProcessPoolExecutor(min(2, os.cpu_count() or 1)) as pool:
        for parsed in pool.map(parse_log, logs):  # in order; stops once there are enough
            base += parsed.rows
            used += 1
            if len(base) >= n:
                break
    log(f"parsed {len(base)} cases from {used} logs")
    return [base[i % len(base)] for i in range(n)]


async def store_case_bases(
    db: str, rows: Sequence[CaseTuple], teams: Sequence[str]
) -> dict[str, str]:
    """Each team, created with a case base `bench` holding `rows` (a migrated database): a
    token of each, by team."""
    store = Store.from_url(db)
    try:
        tokens = {}
        for name in teams:
            team = await store.create_team(name)
            cb = await store.create_case_base(team.id, "bench")
            await store.add_cases(cb.id, "krislet-classic (repeated)", rows)
            tokens[name] = await store.issue_token(name, "bench")
        return tokens
    finally:
        await store.close()


def rcss19_queries() -> list[dict[str, Any]]:
    """Query bodies (`see`, `team` and `side`) from another match than the case base's: every
    tenth see of four rcssserver 19 players."""
    out: list[dict[str, Any]] = []
    for p in sorted((SHARED / "rcss19-krislet-match2" / "players").glob("*.lsf.gz"))[:4]:
        cases, summary = read_cases(p)
        team, side = (summary.player.team, summary.player.side) if summary.player else (None, None)
        out += [{"see": c.see_text, "team": team, "side": side} for c in cases[::10]]
    return out


async def load(
    url: str,
    token: str,
    queries: Sequence[dict[str, Any]],
    clients: int,
    seconds: float,
    rate: float | None,
    case_base: str = "bench",
) -> dict[str, float | int]:
    """`clients` keep-alive clients POSTing /retrieve (k=5) for `seconds`, each at `rate`
    requests per second (open loop: latency counts from when a request was due) or back to
    back (None): p50_ms, p99_ms, max_ms, rps, errors (a failed exchange or a status other
    than 200), requests."""
    latencies: list[float] = []
    errors = 0
    bodies = [json.dumps({"case_base": case_base, "k": 5, **q}).encode() for q in queries]
    conns = [KeepAlive.to(url, {"Authorization": f"Bearer {token}"}) for _ in range(clients)]
    start = time.perf_counter()
    end = start + seconds

    async def client(c: int) -> None:
        nonlocal errors
        i = c
        sent = 0
        while True:
            due = None if rate is None else start + c / (clients * rate) + sent / rate
            now = time.perf_counter()
            if due is not None and due > now:
                await asyncio.sleep(due - now)
            t = time.perf_counter()
            if t >= end:
                return
            try:
                status, _ = await asyncio.wait_for(
                    conns[c].post("/retrieve", bodies[i % len(bodies)]), 30
                )
                ok = status == 200
            except (OSError, TimeoutError):
                ok = False
            latencies.append(time.perf_counter() - (t if due is None else due))
            errors += not ok
            sent += 1
            i += clients

    try:
        await asyncio.gather(*(client(c) for c in range(clients)))
    finally:
        await asyncio.gather(*(c.close() for c in conns))
    elapsed = time.perf_counter() - start
    latencies.sort()
    q = (
        statistics.quantiles(latencies, n=100, method="inclusive")
        if len(latencies) > 1
        else latencies * 99
    )
    return {
        "p50_ms": q[49] * 1e3,
        "p99_ms": q[98] * 1e3,
        "rps": len(latencies) / elapsed,
        "errors": errors,
        "requests": len(latencies),
        "max_ms": latencies[-1] * 1e3 if latencies else 0.0,
    }


def _phase(
    url: str,
    token: str,
    queries: Sequence[dict[str, Any]],
    clients: int,
    seconds: float,
    rate: float | None,
    server: int,
) -> dict[str, Any]:
    """One load phase, with the CPU time each request cost the server and the load generator
    (on a busy machine wall-clock latency mostly measures the neighbours, these do not) and
    the machine's own wake-up latency meanwhile (`understudy.benchmarks.wakeup`)."""
    s0, c0 = cpu_seconds(server, children=True), time.process_time()
    with WakeupProbe(seconds) as probe:
        out: dict[str, Any] = {**asyncio.run(load(url, token, queries, clients, seconds, rate))}
    s1, c1 = cpu_seconds(server, children=True), time.process_time()
    n = max(1, int(out["requests"] or 0))
    out["server_cpu_ms_per_request"] = (
        (s1 - s0) / n * 1e3 if s0 is not None and s1 is not None else None
    )
    out["client_cpu_ms_per_request"] = (c1 - c0) / n * 1e3
    out["load_average"] = os.getloadavg()[0]
    out["machine_wakeup"] = probe.result.to_json() if probe.result else None
    return out


def run_bench(
    *,
    cases: int = 100_000,
    seconds: float = 10.0,
    clients: int = 22,
    rate: float = 10.0,
    workers: int | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Figures: {"one_match": {...}, "max": {...}, "cases": n}; each phase has p50_ms, p99_ms,
    rps, errors, the server's and the load generator's CPU ms per request and the load average.
    Latency in the match load counts from when a request was due, so a server that falls behind
    shows it. Unrecorded bursts warm the server up first (each worker builds its index before
    it serves; the kernel is compiled, or loaded from Numba's cache, on first use).
    `workers` defaults to one per core."""
    workers = workers or os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="understudy-bench-") as tmp:
        db = f"sqlite+aiosqlite:///{tmp}/bench.db"
        migrate(db)
        rows = krislet_rows(cases, log)
        token = asyncio.run(store_case_bases(db, rows, ["bench"]))["bench"]
        log(f"stored {len(rows)} cases")
        queries = rcss19_queries()
        pids: list[int] = []
        with running_server(
            db, ADMIN, workers=workers, preload=True, timeout=600, on_start=pids.append
        ) as url:
            t = time.perf_counter()
            r = httpx.post(
                url + "/retrieve",
                json={"case_base": "bench", **queries[0]},
                headers={"Authorization": f"Bearer {token}"},
                timeout=600,
            )
            r.raise_for_status()
            log(f"index built and first answer in {time.perf_counter() - t:.1f} s")
            # each worker built its index before serving (preload); the kernel's first calls
            # still compile or load from Numba's cache: warm up until a burst has no request
            # that waited for that
            for _ in range(10):
                warm = asyncio.run(load(url, token, queries, clients, 2.0, None))
                if warm["max_ms"] < 1000:
                    break
            one = _phase(url, token, queries, clients, seconds, rate, pids[0])
            log(f"one match: {one}")
            top = _phase(url, token, queries, clients, seconds, None, pids[0])
            log(f"max: {top}")
    return {
        "one_match": one,
        "max": top,
        "cases": len(rows),
        "clients": clients,
        "rate_per_client": rate,
        "seconds": seconds,
        "workers": workers,
    }
