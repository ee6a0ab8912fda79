"""Step 1, record: reference Krislets play a match through the record proxy."""

from __future__ import annotations

import socket
from typing import Any

from services.processes import free_port
from understudy.cli.demo.processes import DemoFailed, Proc, json_out, wait_exit
from understudy.cli.demo.run import DemoRun, read_json
from understudy.report.demo import ORIGINALS, SPARRING

__all__ = ["record"]


def record(run: DemoRun) -> list[dict[str, Any]]:
    run.step("record")
    logs = run.out / "logs" / "record"
    target, pitch = run.target(
        "pitch-record", run.out / "record-match.json", run.s.cycles, fast=True
    )
    listen = f"127.0.0.1:{free_port(socket.SOCK_DGRAM)}"
    proxy = run.procs.start(
        "record-proxy",
        ["proxy", "record", "--server", target, "--listen", listen, "--out", str(logs)],
    )
    run.procs.wait_line(proxy, "listening on")
    run.say(f"server {target}; record proxy on {listen}, logs to {logs}")
    teams: list[Proc] = []
    for team in (ORIGINALS, SPARRING):  # the originals join first: the left side
        a = run.procs.start(
            f"agents-{team}",
            [
                "agent",
                "krislet",
                "--server",
                listen,
                "--team",
                team,
                "--num",
                str(run.s.players),
            ],
        )
        run.procs.wait_files(logs, len(teams) * run.s.players + run.s.players, a)
        teams.append(a)
    run.follow_match(
        logs / f"{ORIGINALS}_1.lsf",
        [pitch] if pitch else teams,
        "recording the match",
        run.s.cycles,
    )
    for a in teams:
        wait_exit(a, 60)
    run.procs.stop(proxy)
    players = [r for a in teams for r in json_out(a)]
    files = sorted(logs.glob("*.lsf"))
    if len(files) < 2 * run.s.players:
        raise DemoFailed(
            f"the record proxy wrote {len(files)} logs, not {2 * run.s.players} ({proxy.log})"
        )
    match = read_json(run.out / "record-match.json") if pitch else {}
    run.figures["record"] = {
        "score": match.get("score"), "teams": match.get("teams") or [ORIGINALS, SPARRING],
        "cycles": match.get("cycles", run.s.cycles), "logs": len(files),
        "players": players}  # fmt: skip
    score = match.get("score")
    run.say(f"{ORIGINALS} {score[0]} - {score[1]} {SPARRING}" if score else "match over")
    run.say(f"{len(files)} logs, {sum(f.stat().st_size for f in files) / 1e6:.1f} MB")
    return players
