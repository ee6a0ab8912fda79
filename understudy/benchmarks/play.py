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

from services.agent_proxy.app import JOINED
from services.agent_proxy.puppet import builtin
from understudy.benchmarks.wakeup import WakeupProbe
from understudy.play.compare import team_figures
from understudy.retrieve.weights import Weights

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data" / "krislet-classic"
ADMIN = "bench-play-admin"


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "understudy.cli.main", *args]


def shared_logs(unum: int) -> list[Path]:
    """Player `unum`'s logs in the shared Krislet games (all three)."""
    return [SHARED / f"game{g}" / f"Carleton_{unum}.lsf.gz" for g in (1, 2, 3)]


def _fill(
    db: str,
    players: int,
    cases: int | None,
    log: Callable[[str], None],
    sources: Callable[[int], list[Path]] = shared_logs,
) -> str:
    from understudy.store.engine import migrate
    from understudy.store.logfiles import parse_log
    from understudy.store.repository import Store

    migrate(db)

    async def fill() -> str:
        store = Store.from_url(db)
        try:
            team = await store.create_team("bench")
            for unum in range(1, players + 1):
                rows = [r for path in sources(unum) for r in parse_log(path).rows]
                if cases is not None:
                    rows = [rows[i % len(rows)] for i in range(cases)]
                cb = await store.create_case_base(team.id, f"Carleton_{unum}")
                await store.add_cases(cb.id, f"Carleton_{unum} ({len(sources(unum))} logs)", rows)
                log(f"case base Carleton_{unum}: {len(rows)} cases")
            return await store.issue_token("bench", "bench play")
        finally:
            await store.close()

    return asyncio.run(fill())


def _pitch(
    port: int,
    summary: Path,
    cycles: int,
    players: int,
    *,
    fast: bool = False,
    noise: bool = False,
    game_log: Path | None = None,
) -> subprocess.Popen[bytes]:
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
            *(["--fast"] if fast else []),
            *(["--noise"] if noise else []),
            *(["--game-log", str(game_log)] if game_log is not None else []),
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


def _krislets(port: int, team: str, n: int, seed: int = 0) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        _cli(
            "agent",
            "krislet",
            "--server",
            f"127.0.0.1:{port}",
            "--team",
            team,
            "--num",
            str(n),
            "--seed",
            str(seed),
        ),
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
    matches: int = 1,
    fast: bool = False,
    puppet: bool = True,
    reuse: str = "adapted",
    late: str = "send",
    game_logs: Path | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Figures of `matches` matches of imitators (with `weights`, by default the expert Krislet
    weights, each with the built-in Krislet as its puppet) against Krislets and, with
    `baseline`, as many of the original Krislet team against the same Krislets; in real time
    (the first match's latency figures are `imitation`), or with `fast` in synch mode. The
    pitch's movement noise and the agents' seeds differ from match to match, the same for both
    teams; `teams` has the match-level comparison (`team_figures`). With `game_logs` each
    match's pitch writes its `.rcg` and `.rcl` under it (`m1/imitation/`, `m1/original/`, ...)."""
    from services.processes import running_server
    from understudy.learn.expert import expert_weights

    weights = weights or expert_weights("krislet")
    result: dict[str, Any] = {
        "players": players,
        "cycles": cycles,
        "matches": matches,
        "mode": "fast" if fast else "real time",
        "weights": weights.to_mapping(),
        "reuse": reuse,
        "late": late,
    }
    imitation: list[dict[str, Any]] = []
    original: list[dict[str, Any]] = []
    fidelity: list[dict[str, Any]] = []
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
            for m in range(matches):
                noise = matches > 1
                games = game_logs / f"m{m + 1}" if game_logs is not None else None
                figures, summary, stats = _imitation_match(
                    tmp / f"m{m}", url, token, weights, players, cycles, fast, noise, puppet, m,
                    log, reuse=reuse, late=late,
                    game_log=games / "imitation" if games is not None else None,
                )  # fmt: skip
                if m == 0:
                    result["imitation"] = figures
                imitation.append(summary)
                if "live_fidelity" in stats:
                    fidelity.append(stats["live_fidelity"])
                if baseline:
                    summary = _original_match(
                        tmp / f"m{m}", players, cycles, fast, noise, m, log,
                        game_log=games / "original" if games is not None else None,
                    )  # fmt: skip
                    if m == 0:
                        result["original"] = {
                            "score": summary["score"],
                            "teams": summary["teams"],
                            "original_mix": _mix(summary["players"], "Carleton"),
                            "opponent_mix": _mix(summary["players"], "Krislets"),
                        }
                    original.append(summary)
    result["teams"] = {"imitators": team_figures(imitation, "Understudy", fidelity)}
    if original:
        result["teams"]["original"] = team_figures(original, "Carleton")
    return result


def _imitation_match(
    tmp: Path,
    url: str,
    token: str,
    weights: Weights,
    players: int,
    cycles: int,
    fast: bool,
    noise: bool,
    puppet: bool,
    seed: int,
    log: Callable[[str], None],
    *,
    moves: Path = SHARED / "game1" / "Carleton_{unum}.lsf.gz",
    aggregate: str | None = None,
    reuse: str = "adapted",
    late: str = "send",
    game_log: Path | None = None,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """One match of the imitators against Krislets: (figures, pitch summary, proxy stats);
    `moves` is the originals' logs for the kick-off moves, `aggregate` goes to `proxy play`,
    `game_log` is where the pitch writes its game logs."""
    from services.processes import free_port

    tmp.mkdir(parents=True, exist_ok=True)
    port = free_port()
    pitch = _pitch(
        port, tmp / "imitation.json", cycles, 2 * players, fast=fast, noise=noise, game_log=game_log
    )
    _wait_udp(port)
    # its progress goes to a file: a pipe read only at the end would block the player once a
    # long match's reports and warnings filled it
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
            "--reuse",
            reuse,
            "--late",
            late,
            "--moves-from",
            str(moves),
            "--stats",
            str(tmp / "play.json"),
            "--report-every",
            "60",
            *(["--puppet", builtin(), "--puppet-logs", str(tmp / "puppets")] if puppet else []),
            *(["--aggregate", aggregate] if aggregate is not None else []),
        ),
        cwd=ROOT,
        env={**os.environ, "UNDERSTUDY_TOKEN": token},
        stdout=subprocess.DEVNULL,
        stderr=play_err,
    )
    _wait_joined(tmp / "play.err", play)
    opponents = _krislets(port, "Krislets", players, seed=1000 + seed)
    log(f"imitation match {seed + 1} running ({cycles} cycles{', fast' if fast else ''})")
    if fast:
        probe = None
        pitch.wait()
    else:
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
    figures = {
        "score": summary["score"],
        "teams": summary["teams"],
        "sees": sees,
        "deadline_misses": misses,
        "misses_per_1000_sees": 1000 * misses / sees if sees else None,
        "late_sent": sum(p["late_sent"] for p in stats["players"]),
        "fallbacks": sum(p["fallbacks"] for p in stats["players"]),
        "p50_ms_max": max(p["p50_ms"] or 0 for p in stats["players"]),
        "p99_ms_max": max(p["p99_ms"] or 0 for p in stats["players"]),
        "machine_wakeup": probe.result.to_json() if probe is not None and probe.result else None,
        "imitator_mix": _mix(summary["players"], "Understudy"),
        "opponent_mix": _mix(summary["players"], "Krislets"),
        "live_fidelity": stats.get("live_fidelity"),
        "players": stats["players"],
    }
    shown = ("score", "sees", "late_sent", "fallbacks", "live_fidelity")
    log(json.dumps({k: figures[k] for k in shown}))
    return figures, summary, stats


def _wait_joined(err: Path, play: subprocess.Popen[bytes]) -> None:
    """Until the proxy says its players have joined (with puppets, seconds: each program
    starts first), so that they play on the left."""
    deadline = time.monotonic() + 120
    while JOINED not in err.read_text(errors="replace"):
        if play.poll() is not None or time.monotonic() > deadline:
            return  # the caller reports the proxy's failure
        time.sleep(0.05)  # polling for a condition, bounded by the deadline


def _original_match(
    tmp: Path,
    players: int,
    cycles: int,
    fast: bool,
    noise: bool,
    seed: int,
    log: Callable[[str], None],
    *,
    game_log: Path | None = None,
) -> dict[str, Any]:
    """One match of the original Krislet team against the same Krislets: its pitch summary."""
    from services.processes import free_port

    port = free_port()
    pitch = _pitch(
        port, tmp / "original.json", cycles, 2 * players, fast=fast, noise=noise, game_log=game_log
    )
    _wait_udp(port)
    originals = _krislets(port, "Carleton", players, seed=seed)
    time.sleep(0.5)  # they join first, so they play on the left
    opponents = _krislets(port, "Krislets", players, seed=1000 + seed)
    log(f"original Krislet match {seed + 1} running")
    pitch.wait()
    originals.wait(60)
    opponents.wait(60)
    summary: dict[str, Any] = json.loads((tmp / "original.json").read_text())
    return summary
