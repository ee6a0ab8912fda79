"""`understudy bench play`: imitators against Krislets on the pitch in real time, every part its
own process, and the original Krislet team in the same setting for comparison.

Case bases: one per uniform number, `Carleton_{unum}`, from that player's logs in the shared
Krislet games (all three), repeated up to `--cases` when given. The retrieval service is a real
`understudy serve retrieval` process on SQLite (a worker per core, indexes preloaded); the
pitch (`understudy pitch`), the Krislets (`understudy agent krislet`) and the imitators
(`understudy proxy play`) are processes too.
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx

from understudy.benchmarks.wakeup import WakeupProbe
from understudy.retrieve.weights import Weights

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data" / "krislet-classic"
ADMIN = "bench-play-admin"


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "understudy.cli.main", *args]


def _fill(db: str, players: int, cases: int | None, log: Callable[[str], None]) -> str:
    from understudy.store.engine import migrate
    from understudy.store.logfiles import parse_log
    from understudy.store.repository import Store

    migrate(db)

    async def fill() -> str:
        store = Store.from_url(db)
        try:
            team = await store.create_team("bench")
            for unum in range(1, players + 1):
                rows = [
                    r
                    for g in (1, 2, 3)
                    for r in parse_log(SHARED / f"game{g}" / f"Carleton_{unum}.lsf.gz").rows
                ]
                if cases is not None:
                    rows = [rows[i % len(rows)] for i in range(cases)]
                cb = await store.create_case_base(team.id, f"Carleton_{unum}")
                await store.add_cases(cb.id, f"Carleton_{unum} (games 1-3)", rows)
                log(f"case base Carleton_{unum}: {len(rows)} cases")
            return await store.issue_token("bench", "bench play")
        finally:
            await store.close()

    return asyncio.run(fill())


def _pitch(port: int, summary: Path, cycles: int, players: int) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        _cli(
            "pitch",
            "--port",
            str(port),
            "--players",
            str(players),
            "--cycles",
            str(cycles),
            "--summary",
            str(summary),
        ),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _wait_udp(port: int) -> None:
    """Until the pitch answers on its port (a malformed init gets an error back)."""
    import socket

    deadline = time.monotonic() + 30
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(0.2)
        while time.monotonic() < deadline:
            s.sendto(b"(hello)", ("127.0.0.1", port))
            try:
                s.recvfrom(4096)
                return
            except (TimeoutError, ConnectionRefusedError):
                continue
    raise RuntimeError("the pitch did not come up")


def _krislets(port: int, team: str, n: int) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        _cli("agent", "krislet", "--server", f"127.0.0.1:{port}", "--team", team, "--num", str(n)),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _mix(players: list[dict[str, Any]], team: str) -> dict[str, int]:
    c: Counter[str] = Counter()
    for p in players:
        if p["team"] == team:
            c.update(p["commands"])
    return {k: v for k, v in sorted(c.items()) if k in ("dash", "turn", "kick", "move")}


def run_bench(
    *,
    players: int = 5,
    cycles: int = 6000,
    cases: int | None = None,
    baseline: bool = True,
    weights: Weights | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Figures of one real-time match of imitators (with `weights`, by default the expert
    Krislet weights) against Krislets (and, with `baseline`, of the original Krislet team
    against the same Krislets)."""
    from services.processes import free_port, running_server
    from understudy.learn.expert import expert_weights

    weights = weights or expert_weights("krislet")
    result: dict[str, Any] = {"players": players, "cycles": cycles, "weights": weights.to_mapping()}
    with tempfile.TemporaryDirectory(prefix="understudy-bench-play-") as tmp_dir:
        tmp = Path(tmp_dir)
        db = f"sqlite+aiosqlite:///{tmp}/bench.db"
        token = _fill(db, players, cases, log)
        # one worker per core, each with every index built before it serves: the imitators'
        # sees come at the same moment of the cycle, so their queries arrive together
        with running_server(
            db, ADMIN, workers=os.cpu_count() or 1, preload=True, timeout=600
        ) as url:
            for unum in range(1, players + 1):  # every case base answers before the match
                t = time.perf_counter()
                r = httpx.post(
                    url + "/retrieve",
                    headers={"Authorization": f"Bearer {token}"},
                    json={
                        "case_base": f"Carleton_{unum}",
                        "team": "Understudy",
                        "weights": list(weights.values),
                        "see": "(see 0 ((b) 10 0) ((f c) 5 -3))",
                    },
                    timeout=600,
                )
                r.raise_for_status()
                log(f"index Carleton_{unum} ready in {time.perf_counter() - t:.1f} s")
            port = free_port()
            pitch = _pitch(port, tmp / "imitation.json", cycles, 2 * players)
            _wait_udp(port)
            moves = SHARED / "game1" / "Carleton_{unum}.lsf.gz"
            # its progress goes to a file: a pipe read only at the end would block the
            # player once a long match's reports and warnings filled it
            play_err = (tmp / "play.err").open("w")
            play = subprocess.Popen(
                _cli(
                    "proxy",
                    "play",
                    "--server",
                    f"127.0.0.1:{port}",
                    "--team",
                    "Understudy",
                    "--players",
                    str(players),
                    "--retrieval",
                    url,
                    "--case-base",
                    "Carleton_{unum}",
                    "--weights",
                    str(weights),
                    "--moves-from",
                    str(moves),
                    "--stats",
                    str(tmp / "play.json"),
                    "--report-every",
                    "60",
                ),
                cwd=ROOT,
                env={**os.environ, "UNDERSTUDY_TOKEN": token},
                stdout=subprocess.DEVNULL,
                stderr=play_err,
            )
            time.sleep(0.5)  # the imitators join first, so they play on the left
            opponents = _krislets(port, "Krislets", players)
            log(f"imitation match running ({cycles} cycles of 100 ms)")
            with WakeupProbe(cycles * 0.1) as probe:
                pitch.wait()
            play.wait(60)
            play_err.close()
            opponents.wait(60)
            if play.returncode != 0:
                err = (tmp / "play.err").read_text()
                raise RuntimeError(f"proxy play failed: {err[-2000:]}")
        summary = json.loads((tmp / "imitation.json").read_text())
        stats = json.loads((tmp / "play.json").read_text())
        sees = sum(p["sees"] for p in stats["players"])
        misses = sum(p["deadline_misses"] for p in stats["players"])
        result["imitation"] = {
            "score": summary["score"],
            "teams": summary["teams"],
            "sees": sees,
            "deadline_misses": misses,
            "misses_per_1000_sees": 1000 * misses / sees if sees else None,
            "fallbacks": sum(p["fallbacks"] for p in stats["players"]),
            "p50_ms_max": max(p["p50_ms"] or 0 for p in stats["players"]),
            "p99_ms_max": max(p["p99_ms"] or 0 for p in stats["players"]),
            "machine_wakeup": probe.result.to_json() if probe.result else None,
            "imitator_mix": _mix(summary["players"], "Understudy"),
            "opponent_mix": _mix(summary["players"], "Krislets"),
            "players": stats["players"],
        }
        log(json.dumps(result["imitation"]["players"]))
        if baseline:
            port = free_port()
            pitch = _pitch(port, tmp / "original.json", cycles, 2 * players)
            _wait_udp(port)
            originals = _krislets(port, "Carleton", players)
            time.sleep(0.5)
            opponents = _krislets(port, "Krislets", players)
            log("original Krislet match running")
            pitch.wait()
            originals.wait(60)
            opponents.wait(60)
            summary = json.loads((tmp / "original.json").read_text())
            result["original"] = {
                "score": summary["score"],
                "teams": summary["teams"],
                "original_mix": _mix(summary["players"], "Carleton"),
                "opponent_mix": _mix(summary["players"], "Krislets"),
            }
    return result
