"""Step 6, play: the imitators against the originals in real time, shadowed."""

from __future__ import annotations

import socket

from services.processes import free_port
from understudy.cli.demo.processes import json_out, wait_exit
from understudy.cli.demo.run import DemoRun, fmt, read_json
from understudy.report.demo import CASE_BASE, IMITATORS, ORIGINALS, imitation_summary
from understudy.retrieve.weights import Weights

__all__ = ["play"]


def play(run: DemoRun, url: str, shadow_url: str, learned: Weights) -> None:
    run.step("play")
    s = run.s
    target, pitch = run.target("pitch-play", run.out / "play-match.json", s.play_cycles, fast=False)
    logs = run.out / "logs"
    env = {"UNDERSTUDY_TOKEN": run.token}
    listen = f"127.0.0.1:{free_port(socket.SOCK_DGRAM)}"
    # the weights inline: the service looks a named set up in the database per query
    common = [
        "--case-base",
        CASE_BASE,
        "--weights",
        ",".join(repr(v) for v in learned.values),
        "--k",
        str(s.k),
        "--report-every",
        "3600",
    ]
    shadow = run.procs.start(
        "shadow-proxy",
        [
            "proxy",
            "shadow",
            "--server",
            target,
            "--listen",
            listen,
            "--out",
            str(logs / "shadow"),
            "--stats",
            str(run.out / "shadow.json"),
            "--retrieval",
            shadow_url,
            *common,
        ],
        env=env,
    )
    run.procs.wait_line(shadow, "listening on")
    imitators = run.procs.start(
        "imitators",
        [
            "proxy",
            "play",
            "--server",
            target,
            "--team",
            IMITATORS,
            "--players",
            str(s.players),
            "--moves-from",
            str(logs / "record" / f"{ORIGINALS}_{{unum}}.lsf"),
            "--log-dir",
            str(logs / "play"),
            "--stats",
            str(run.out / "play.json"),
            # a query may take what is left of its cycle (less a margin), not just 50 ms
            "--query-timeout-ms",
            "90",
            "--retrieval",
            url,
            *common,
        ],
        env=env,
    )
    run.procs.wait_files(logs / "play", s.players, imitators)
    originals = run.procs.start(
        f"agents-{ORIGINALS}-shadowed",
        ["agent", "krislet", "--server", listen, "--team", ORIGINALS, "--num", str(s.players)],
    )
    run.say(
        f"server {target}; {s.players} imitators ({IMITATORS}) join it directly, "
        f"{s.players} Krislets through the shadow proxy on {listen}"
    )
    run.follow_match(
        logs / "shadow" / f"{ORIGINALS}_1.lsf",
        [pitch] if pitch else [imitators, originals],
        "playing the match",
        s.play_cycles,
    )
    wait_exit(originals, 60)
    wait_exit(imitators, 60)
    run.procs.stop(shadow)
    if imitators.popen.returncode not in (0, None):
        raise run.procs.dead(imitators, "playing")
    play = read_json(run.out / "play.json")
    shadow_stats = read_json(run.out / "shadow.json")
    if pitch is not None:
        match = read_json(run.out / "play-match.json")
    else:
        imitated = [
            {"team": IMITATORS, "commands": p.get("actions")} for p in play.get("players", [])
        ]
        match = {
            "score": play.get("score"),
            "teams": [IMITATORS, ORIGINALS],
            "cycles": None,
            "players": imitated + json_out(originals),
        }
    summary = imitation_summary(match, play, shadow_stats)
    run.figures["imitation"] = summary
    score, teams = summary["score"], summary["teams"]
    if score:
        run.say(
            f"[bold]{teams[0]} {score[0]} - {score[1]} {teams[1]}[/bold] after "
            f"{summary['cycles'] or '?'} cycles"
        )
    q, sh = summary["imitators"], summary["shadow"]
    run.say(
        f"imitators: {q['sees']:,} sees, {q['queries']:,} queries, p99 "
        f"{fmt(q['p99_ms_max'], '{:.1f}')} ms (slowest player), "
        f"{q['deadline_misses']} deadline misses, {q['fallbacks']} fallbacks"
    )
    for team, mix in summary["mix"].items():
        total = sum(mix.values()) or 1
        run.say(f"{team} action mix: " + ", ".join(f"{k} {v / total:.1%}" for k, v in mix.items()))
    run.say(
        f"shadow agreement with the real {ORIGINALS} players: accuracy "
        f"{fmt(sh['accuracy'], '{:.1%}')} over {sh['scored']:,} sees, mean global F "
        f"{fmt(sh['global_f_mean'], '{:.4f}')}"
    )
