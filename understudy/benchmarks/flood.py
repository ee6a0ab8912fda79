"""The batch flood: one team floods `/retrieve/batch` while another team's single-query client
measures its latency, first alone, then beside the flood.

A real retrieval process (one worker: both teams on one event loop, the case the flood could
stall), each team with its own case base of the same Krislet cases (`serve.krislet_rows`),
queries from another match (`serve.rcss19_queries`). The single-query client is
`serve.load`'s: one keep-alive client at `rate` requests a second, open loop (latency counts
from when a request was due, so a stalled server shows it). The flood is `flooders` keep-alive
clients sending the same batch back to back for as long as the single client measures: by
default they never wait on `Retry-After` (a hostile or careless client); `polite` ones do.
The defaults are the batch that stalled the service before it had a budget (1,024 sees at
k=64 under optimal matching on 20,000 cases: 16 s a batch on the loop); `batch=64` is one
within the default budget, which runs (about a second a batch).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import statistics
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

from services.keepalive import KeepAlive
from services.processes import running_server
from understudy.benchmarks.serve import (
    ADMIN,
    krislet_rows,
    load,
    rcss19_queries,
    store_case_bases,
)
from understudy.store.engine import migrate

__all__ = ["run_flood"]

VICTIM, FLOOD = "single", "flood"


def _batch_body(queries: Sequence[dict[str, Any]], size: int, k: int, matching: str) -> bytes:
    chosen = [queries[i % len(queries)] for i in range(size)]
    return json.dumps(
        {"case_base": "bench", "k": k, "matching": matching, "queries": chosen}
    ).encode()


async def _flood(
    url: str, token: str, body: bytes, flooders: int, stop: asyncio.Event, polite: bool
) -> dict[str, Any]:
    """`flooders` clients posting `body` back to back until `stop` (`polite` ones waiting as
    long as a 429's `Retry-After` says): the count of each status and the seconds each
    answered batch took."""
    statuses: Counter[str] = Counter()
    answered: list[float] = []
    conns = [KeepAlive.to(url) for _ in range(flooders)]
    host = f"{conns[0].host}:{conns[0].port}".encode()
    head = [
        (b"Host", host),
        (b"Content-Type", b"application/json"),
        (b"Authorization", f"Bearer {token}".encode()),
    ]

    async def flooder(conn: KeepAlive) -> None:
        while not stop.is_set():
            t = time.perf_counter()
            try:
                status, headers, _ = await conn.request("POST", b"/retrieve/batch", head, body)
            except OSError:
                statuses["failed"] += 1
                continue
            statuses[str(status)] += 1
            if status == 200:
                answered.append(time.perf_counter() - t)
            elif status == 429 and polite:
                wait = dict((k.lower(), v) for k, v in headers).get(b"retry-after", b"1")
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), float(wait))
                await conn.close()  # the server may have closed it meanwhile (keep-alive)

    tasks = [asyncio.create_task(flooder(c)) for c in conns]
    await stop.wait()
    for t in tasks:  # a batch still in the server's hands is dropped with its connection
        t.cancel()
    for t in tasks:
        with contextlib.suppress(asyncio.CancelledError):
            await t
    await asyncio.gather(*(c.close() for c in conns))
    return {
        "statuses": dict(statuses),
        "answered": len(answered),
        "refused_429": statuses["429"],
        "refused_413": statuses["413"],
        "batch_p50_s": statistics.median(answered) if answered else None,
    }


async def _beside_flood(
    url: str,
    tokens: dict[str, str],
    queries: Sequence[dict[str, Any]],
    body: bytes,
    flooders: int,
    seconds: float,
    rate: float,
    polite: bool,
) -> tuple[dict[str, Any], dict[str, Any]]:
    stop = asyncio.Event()
    flood = asyncio.create_task(_flood(url, tokens[FLOOD], body, flooders, stop, polite))
    try:
        single = await load(url, tokens[VICTIM], queries, 1, seconds, rate)
    finally:
        stop.set()
    return dict(single), await flood


def run_flood(
    *,
    cases: int = 20_000,
    batch: int = 1024,
    k: int = 64,
    matching: str = "optimal",
    flooders: int = 4,
    seconds: float = 10.0,
    rate: float = 20.0,
    polite: bool = False,
    env: dict[str, str] | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Figures: {"idle": {...}, "flooded": {...}, "flood": {...}, ...}: the single-query
    client's p50_ms, p99_ms, max_ms, requests and errors alone and beside the flood; the
    flood's count of each status (`refused_429`, `refused_413`), the batches answered and
    their median seconds. `env` sets the server's `UNDERSTUDY_*` settings (its budget and
    per-team limit, say)."""
    with tempfile.TemporaryDirectory(prefix="understudy-flood-") as tmp:
        db = f"sqlite+aiosqlite:///{tmp}/flood.db"
        migrate(db)
        rows = krislet_rows(cases, log)
        tokens = asyncio.run(store_case_bases(db, rows, [VICTIM, FLOOD]))
        queries = rcss19_queries()
        body = _batch_body(queries, batch, k, matching)
        with running_server(db, ADMIN, env=env, timeout=600) as url:
            # each team's index is built and the kernels compiled (or read from Numba's cache)
            # before anything is measured: one small batch of each matching from each team
            for team in (VICTIM, FLOOD):
                for m in ("greedy", "optimal"):
                    warm = asyncio.run(
                        _flood_once(url, tokens[team], _batch_body(queries, 2, k, m))
                    )
                    if warm != 200:
                        raise RuntimeError(f"warming up: a small batch of {team!r} got {warm}")
            idle = asyncio.run(load(url, tokens[VICTIM], queries, 1, seconds, rate))
            log(f"idle: {idle}")
            flooded, flood = asyncio.run(
                _beside_flood(url, tokens, queries, body, flooders, seconds, rate, polite)
            )
            log(f"beside the flood: {flooded}; the flood: {flood}")
    return {
        "idle": dict(idle),
        "flooded": flooded,
        "flood": flood,
        "p99_ratio": flooded["p99_ms"] / idle["p99_ms"] if idle["p99_ms"] else None,
        "cases": cases,
        "batch": batch,
        "k": k,
        "matching": matching,
        "flooders": flooders,
        "polite": polite,
        "seconds": seconds,
        "rate": rate,
        "batch_bytes": len(body),
        "load_average": os.getloadavg()[0],
    }


async def _flood_once(url: str, token: str, body: bytes) -> int:
    conn = KeepAlive.to(url, {"Authorization": f"Bearer {token}"})
    try:
        status, _ = await conn.post("/retrieve/batch", body)
        return status
    finally:
        await conn.close()
