"""Step 6, play: the imitators against the originals in real time, shadowed, each imitator with
the built-in Krislet as its puppet (live fidelity); then both teams at match level, several
fast matches each against the sparring team, the first of each uploaded to the retrieval
service (`POST /matches`) so that `/ui/matches` replays them."""

from __future__ import annotations

import socket
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import httpx

from services.agent_proxy.puppet import builtin
from services.processes import free_port, release
from understudy.cli.demo.processes import json_out, wait_exit
from understudy.cli.demo.run import DemoRun, fmt, read_json
from understudy.play.agents.runner import JOINED
from understudy.play.compare import team_figures
from understudy.report.demo import CASE_BASE, IMITATORS, ORIGINALS, SPARRING, imitation_summary
from understudy.retrieve.weights import Weights

__all__ = ["aggregate_folder", "games_folder", "match_name", "play"]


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
            *_imitators(run, target, run.out / "play.json", "puppets", url, common),
            "--log-dir",
            str(logs / "play"),
            # a query may take what is left of its cycle (less a margin), not just 50 ms
            "--query-timeout-ms",
            "90",
        ],
        env=env,
    )
    run.procs.wait_files(logs / "play", s.players, imitators, timeout=120)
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
    lf = summary.get("live_fidelity")
    if lf:
        run.say(
            f"live fidelity against the built-in Krislet as puppet, on the imitators' own sees: "
            f"kind {fmt(lf['kind'], '{:.1%}')}, kind and parameters "
            f"{fmt(lf['kind_params'], '{:.1%}')} over {lf['paired']:,} sees"
        )
    if s.matches and s.server is None:
        match_level(run, url, common, env)


def _imitators(
    run: DemoRun,
    target: str,
    stats: Path,
    puppets: str,
    url: str,
    common: list[str],
    aggregate: Path | None = None,
) -> list[str]:
    """`proxy play` for the imitators, each with the built-in Krislet as its puppet (its answers
    written into `aggregate`, a folder, for the report's replay), keeping its original's pace."""
    return [
        "proxy",
        "play",
        "--server",
        target,
        "--team",
        IMITATORS,
        "--players",
        str(run.s.players),
        "--moves-from",
        str(run.out / "logs" / "record" / f"{ORIGINALS}_{{unum}}.lsf"),
        "--pace",
        "auto",  # each keeps its original's pace, learned from the same recorded log
        "--stats",
        str(stats),
        "--puppet",
        builtin(),
        "--puppet-logs",
        str(run.out / "processes" / puppets),
        "--retrieval",
        url,
        *(["--aggregate", str(aggregate)] if aggregate is not None else []),
        *common,
    ]


def _fast_match(
    run: DemoRun, n: int, team: str, url: str, common: list[str], env: dict[str, str]
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Match `n` of `team` (the imitators, or the originals) against the sparring Krislets in
    fast mode, with the pitch's noise: its summary, and the imitators' live fidelity."""
    s, logs = run.s, run.out / "logs"
    name = match_name(team, n)
    summary_path = run.out / "matches" / f"{name}.json"
    summary_path.parent.mkdir(parents=True, exist_ok=True)
    target, pitch = run.target(f"pitch-{name}", summary_path, s.match_cycles, True, noise=True)
    assert pitch is not None
    stats_path = run.out / "matches" / f"{name}-play.json"
    # the sparring team starts with the team and joins right after it: a synch-mode pitch
    # steps as fast as the joined answer, so a team left waiting alone for its opponents'
    # program dashes there, the more the faster it answers (`bench play` does the same)
    opponents = run.procs.start(
        f"agents-{SPARRING}-{name}",
        [*_krislets(target, SPARRING, s.players, 1000 + 100 * n), "--hold"],
        stdin=True,
    )
    if team == IMITATORS:
        side = run.procs.start(
            f"imitators-{name}",
            _imitators(
                run, target, stats_path, f"puppets-{name}", url, common, aggregate_folder(run, n)
            ),
            env=env,
        )
        run.procs.wait_line(side, JOINED, timeout=120)
    else:
        joined = logs / "matches" / name
        side = run.procs.start(
            f"agents-{name}",
            [*_krislets(target, team, s.players, 100 * n), "--log-dir", str(joined)],
        )
        run.procs.wait_line(side, JOINED)  # they join first: the left side
    release(opponents.popen)
    run.follow_match(summary_path, [pitch], f"{name}: fast match", s.match_cycles)
    wait_exit(side, 60)
    wait_exit(opponents, 60)
    fidelity = read_json(stats_path).get("live_fidelity") if team == IMITATORS else None
    return read_json(summary_path), fidelity


def match_name(team: str, n: int) -> str:
    """Fast match `n` of `team` (the imitators or the originals), as its files are named."""
    return f"{'imitators' if team == IMITATORS else 'originals'}-{n}"


def aggregate_folder(run: DemoRun, n: int) -> Path:
    """Where the imitators' puppets write their answers in fast match `n` (one log a player)."""
    return run.out / "logs" / "aggregate" / match_name(IMITATORS, n)


def games_folder(run: DemoRun, team: str, n: int) -> Path:
    """The game logs of fast match `n` of `team` (`DemoRun.target` writes them there)."""
    return run.out / "games" / f"pitch-{match_name(team, n)}"


def _krislets(target: str, team: str, n: int, seed: int) -> list[str]:
    where = ["--server", target, "--team", team]
    return ["agent", "krislet", *where, "--num", str(n), "--seed", str(seed)]


def match_level(run: DemoRun, url: str, common: list[str], env: dict[str, str]) -> None:
    """Both teams against the same sparring team over `matches` fast matches each."""
    s = run.s
    figures: dict[str, Any] = {"matches": s.matches, "cycles": s.match_cycles, "opponent": SPARRING}
    for team, key in ((IMITATORS, "imitators"), (ORIGINALS, "original")):
        summaries, fidelity = [], []
        for n in range(s.matches):
            summary, f = _fast_match(run, n, team, url, common, env)
            summaries.append(summary)
            if f:
                fidelity.append(f)
        figures[key] = {"team": team, **team_figures(summaries, team, fidelity)}
    run.figures["match_level"] = figures
    figures["uploaded"] = [_upload(run, url, team) for team in (ORIGINALS, IMITATORS)]
    for key in ("imitators", "original"):
        t = figures[key]
        gf, ga = t["goals_for"], t["goals_against"]
        run.say(
            f"{t['team']} against {SPARRING} over {s.matches} fast matches: goals for "
            f"{_interval(gf)}, against {_interval(ga)}; "
            + ", ".join(f"{k} {v:.1%}" for k, v in t["mix"].items())
            + f"; within 1 m of the ball {fmt(t['near_ball_share'], '{:.1%}')}, "
            f"kicks per player {fmt(t['kicks_per_player'], '{:.2f}')}"
        )


def _upload(run: DemoRun, url: str, team: str) -> dict[str, Any]:
    """Fast match 0 of `team`, uploaded to the service (with the imitators' puppets' answers):
    its id and page, or why it could not be."""
    rcgs = sorted(games_folder(run, team, 0).glob("*.rcg"))
    if not rcgs:
        return {"team": team, "error": "the pitch wrote no game log"}
    rcl = rcgs[0].with_suffix(".rcl")
    originals = sorted(aggregate_folder(run, 0).glob("*.lsf")) if team == IMITATORS else []
    with ExitStack() as files:
        parts = [("rcg", (rcgs[0].name, files.enter_context(rcgs[0].open("rb"))))]
        if rcl.exists():
            parts.append(("rcl", (rcl.name, files.enter_context(rcl.open("rb")))))
        parts += [("originals", (p.name, files.enter_context(p.open("rb")))) for p in originals]
        r = httpx.post(
            url + "/matches",
            headers={"Authorization": f"Bearer {run.token}"},
            files=parts,
            data={"label": f"demo: {team} against {SPARRING}, fast match 1"},
            timeout=120,
        )
    if r.status_code != 201:
        run.say(f"the service kept no replay of {rcgs[0].name}: {r.status_code} {r.text[:200]}")
        return {"team": team, "error": f"{r.status_code}: {r.text[:200]}"}
    match_id = r.json()["id"]
    return {"team": team, "id": match_id, "page": f"{url}/ui/matches/{match_id}"}


def _interval(g: dict[str, Any]) -> str:
    if g["low"] is None:
        return f"{g['mean']}"
    return f"{g['mean']:.2f} [{g['low']:.2f}, {g['high']:.2f}]"
