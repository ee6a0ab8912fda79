"""`understudy bench play`: imitators against Krislets on the pitch in real time, every part its
own process, and the original Krislet team in the same setting for comparison; with
`rcssserver`, the same matches on a real rcssserver (`understudy.benchmarks.servers`).

Case bases: one per uniform number, `Carleton_{unum}`, from that player's logs in the shared
Krislet games (all three), repeated up to `--cases` when given. The retrieval service is a real
`understudy serve retrieval` process on SQLite (a worker per core, indexes preloaded); the
server, the Krislets (`understudy agent krislet`) and the imitators (`understudy proxy play`)
are processes too. Every player writes its `.lsf` log, from which its kicks toward its own goal
are counted (`understudy.evaluate.own_goal`); the imitators' see phases group their fallbacks
(`fallbacks_by_see_phase`).
"""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from functools import partial
from pathlib import Path
from typing import Any, Final

import httpx

from services.agent_proxy.puppet import builtin
from services.processes import release, start_bound
from understudy.benchmarks.servers import PitchServer, RcssServer, ServerFactory
from understudy.benchmarks.servers import understudy_args as _cli
from understudy.benchmarks.wakeup import WakeupProbe
from understudy.cases.pairing import Pairing
from understudy.evaluate.own_goal import own_goal_kicks
from understudy.play.agents.runner import JOINED
from understudy.play.compare import paired_differences, team_figures
from understudy.retrieve.weights import Weights

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data" / "krislet-classic"
ADMIN = "bench-play-admin"
BASES: Final = {"player": "Carleton_{unum}", "team": "Carleton"}
"""The imitators' case bases: one per uniform number, or one of every player's logs."""
_KICK_COUNTS: Final = ("kicks", "toward_own_goal", "toward_own_goal_in_play")
PHASE_BIN_MS: Final = 10
"""See phases are grouped to this (rcssserver's timer step: its sees go out on its ticks)."""


def shared_logs(unum: int) -> list[Path]:
    """Player `unum`'s logs in the shared Krislet games (all three)."""
    return [SHARED / f"game{g}" / f"Carleton_{unum}.lsf.gz" for g in (1, 2, 3)]


def logs_in(folder: Path) -> Callable[[int], list[Path]]:
    """Player `unum`'s logs under `folder` (`TEAM_UNUM.lsf` or `.lsf.gz`, in any subfolder)."""

    def sources(unum: int) -> list[Path]:
        found = sorted(
            p for p in folder.rglob(f"*_{unum}.lsf*") if p.name.endswith((".lsf", ".lsf.gz"))
        )
        if not found:
            raise ValueError(f"no log of player {unum} under {folder} (TEAM_{unum}.lsf)")
        return found

    return sources


def kick_off_moves(sources: Callable[[int], list[Path]]) -> list[Path]:
    """The originals' logs the imitators take their kick-off moves from (`{unum}` in the name),
    one pattern per log of player 1's: match m takes the m-th (round robin). Krislet moves to a
    random spot of its half, so the original team starts from new spots every match; one
    recorded set for every match would keep the same two imitators on their goal line each time
    (their distance to the ball, over a match, is their starting spot's)."""
    return [p.with_name(p.name.replace("_1.lsf", "_{unum}.lsf", 1)) for p in sources(1)]


def originals(logs: Path | None) -> tuple[Callable[[int], list[Path]], list[Path]]:
    """The originals' logs per uniform number (the shared games, or those under `logs`) and
    the patterns of the logs their kick-off moves come from, one a match in turn."""
    sources = shared_logs if logs is None else logs_in(logs)
    return sources, kick_off_moves(sources)


def venue(
    rcssserver: Path | None, cycles: int, log: Callable[[str], None]
) -> tuple[ServerFactory, int]:
    """Where the matches are played (the pitch, or a real rcssserver binary) and their length:
    a real server counts a half in whole seconds."""
    if rcssserver is None:
        return PitchServer, cycles
    whole = 20 * RcssServer.half_seconds(cycles)
    if whole != cycles:
        log(f"rcssserver counts a half in whole seconds: {whole} cycles")
    return partial(RcssServer, rcssserver), whole


def _fill(
    db: str,
    players: int,
    cases: int | None,
    log: Callable[[str], None],
    sources: Callable[[int], list[Path]] = shared_logs,
    name: str = "Carleton_{unum}",
    pairing: Pairing = Pairing.EACH_COMMAND,
) -> str:
    """A migrated store at `db` with a team and, per uniform number, case base `name` of that
    player's logs (`sources`, their cases under `pairing`), repeated up to `cases` when given;
    the team's token. A `name` without `{unum}` is one case base of every player's logs."""
    from understudy.store.engine import migrate
    from understudy.store.logfiles import parse_log
    from understudy.store.repository import Store

    migrate(db)

    async def fill() -> str:
        store = Store.from_url(db)
        try:
            team = await store.create_team("bench")
            bases: dict[str, list[Path]] = {}
            for unum in range(1, players + 1):
                bases.setdefault(name.format(unum=unum), []).extend(sources(unum))
            for base, paths in bases.items():
                rows = [r for path in paths for r in parse_log(path, pairing=pairing).rows]
                if cases is not None:
                    rows = [rows[i % len(rows)] for i in range(cases)]
                cb = await store.create_case_base(team.id, base)
                await store.add_cases(cb.id, f"{base} ({len(paths)} logs)", rows)
                log(f"case base {base}: {len(rows)} cases")
            return await store.issue_token("bench", "bench play")
        finally:
            await store.close()

    return asyncio.run(fill())


def _krislets(
    port: int, team: str, n: int, log_dir: Path, seed: int = 0, *, hold: bool = False
) -> subprocess.Popen[bytes]:
    """`n` built-in Krislets of `team`; with `hold` they start but join only once
    `services.processes.release`d.
    Their stderr goes to `log_dir/<team>.err`, where they say when all have joined."""
    log_dir.mkdir(parents=True, exist_ok=True)
    with (log_dir / f"{team}.err").open("w") as err:
        return start_bound(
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
                "--log-dir",
                str(log_dir),
                *(["--hold"] if hold else []),
            ),
            cwd=ROOT,
            stdin=subprocess.PIPE if hold else subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=err,
        )  # bound, as every process of a bench: a bench killed in its midst leaves none


def _mix(players: list[dict[str, Any]], team: str) -> dict[str, int]:
    c: Counter[str] = Counter()
    for p in players:
        if p["team"] == team:
            c.update(p["play_commands"])
    return {k: v for k, v in sorted(c.items()) if k in ("dash", "turn", "kick", "move")}


def team_own_goal_kicks(logs: Iterable[Path]) -> dict[str, dict[str, int]]:
    """Per team (a log is named `<team>_<unum>.lsf`), its kicks, those toward its own goal, and
    of those the ones in play_on."""
    out: dict[str, dict[str, int]] = {}
    for log in sorted(logs):
        team = log.name.split(".")[0].rsplit("_", 1)[0]
        k = own_goal_kicks(log)
        t = out.setdefault(team, dict.fromkeys(_KICK_COUNTS, 0))
        t["kicks"] += k.kicks
        t["toward_own_goal"] += k.toward_own_goal
        t["toward_own_goal_in_play"] += k.toward_own_goal_in_play
    return out


def fallbacks_by_see_phase(players: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The imitators' fallbacks grouped by their see phase (`proxy play --stats` players, each
    with `see_phase_ms` and `see_period_ms`), rounded to `PHASE_BIN_MS` (modulo the period: 48
    ms of 50 is 0): per phase the players, their sees, their fallbacks and the fallbacks' share
    of the sees.

    >>> fallbacks_by_see_phase([{"see_phase_ms": 21.3, "sees": 100, "fallbacks": 5},
    ...                         {"see_phase_ms": 19.0, "sees": 100, "fallbacks": 1}])
    {'20': {'players': 2, 'sees': 200, 'fallbacks': 6, 'share': 0.03}}
    """
    groups: dict[int, dict[str, Any]] = {}
    for p in players:
        phase = p.get("see_phase_ms")
        period = round(p.get("see_period_ms") or 1e9)
        key = -1 if phase is None else PHASE_BIN_MS * round(phase / PHASE_BIN_MS) % period
        g = groups.setdefault(key, {"players": 0, "sees": 0, "fallbacks": 0})
        g["players"] += 1
        g["sees"] += p["sees"]
        g["fallbacks"] += p["fallbacks"]
    for g in groups.values():
        g["share"] = round(g["fallbacks"] / g["sees"], 4) if g["sees"] else None
    return {("unknown" if k < 0 else str(k)): g for k, g in sorted(groups.items())}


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
    vote: str = "ranked",
    late: str = "send",
    rcssserver: Path | None = None,
    keep: Path | None = None,
    game_logs: Path | None = None,
    bases: str = "player",
    logs: Path | None = None,
    pace: str = "auto",
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Figures of `matches` matches of imitators (with `weights`, by default the expert Krislet
    weights, each with the built-in Krislet as its puppet) against Krislets and, with
    `baseline`, as many of the original Krislet team against the same Krislets; in real time
    (the first match's latency figures are `imitation`), or with `fast` in synch mode; on the
    pitch, or with `rcssserver` (a binary) on a real server started for each match; with
    `keep`, each match's folder (every player's log, the proxy's stats, the server's logs) is
    copied there at the end. The pitch's movement noise and the agents' seeds differ from match
    to match, the same for both teams; with `baseline` the original team plays each match
    first and the imitators take their kick-off moves from its logs, so the two teams start
    from the same spots (without, the moves of the originals' logs in turn). `teams` has the
    match-level comparison (`team_figures`), `paired` the teams' differences match by match
    (`paired_differences`). With `game_logs` each
    match's pitch writes its `.rcg` and `.rcl` under it (`m1/imitation/`, `m1/original/`, ...).
    `bases`: `player`, each imitator answers from its uniform number's logs (`Carleton_N`), or
    `team`, all from one base of every player's logs (`Carleton`). `logs`, a folder of player
    logs (`TEAM_UNUM.lsf`, say the built-in Krislet's recorded on the pitch), takes the shared
    games' place: the bases, and the kick-off moves, come from them. `pace` is the imitators'
    (`proxy play --pace`): by default each keeps its original's, learned from the log its
    kick-off move comes from (with `baseline`, the built-in Krislet's of the same match)."""
    from services.processes import running_server
    from understudy.learn.expert import expert_weights

    weights = weights or expert_weights("krislet")
    server, cycles = venue(rcssserver, cycles, log)
    result: dict[str, Any] = {
        "server": "pitch" if rcssserver is None else f"rcssserver {rcssserver}",
        "players": players,
        "cycles": cycles,
        "matches": matches,
        "mode": "fast" if fast else "real time",
        "weights": {**weights.to_mapping(), **weights.feature_mapping()},
        "reuse": reuse,
        "vote": vote,
        "late": late,
        "bases": bases,
        "logs": "shared Krislet games" if logs is None else str(logs),
        "pace": pace,
        "kick_off_spots": (
            "the original team's of the same match" if baseline else "the originals' logs in turn"
        ),
    }
    if bases not in BASES:
        raise ValueError(f"bases are one of {', '.join(BASES)}, not {bases!r}")
    pattern = BASES[bases]
    imitation: list[dict[str, Any]] = []
    original: list[dict[str, Any]] = []
    fidelity: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="understudy-bench-play-") as tmp_dir:
        tmp = Path(tmp_dir)
        db = f"sqlite+aiosqlite:///{tmp}/bench.db"
        sources, moves = originals(logs)
        token = _fill(db, players, cases, log, sources, name=pattern)
        # one worker per core, each with every index built before it serves: the imitators'
        # sees come at the same moment of the cycle, so their queries arrive together
        with running_server(
            db, ADMIN, workers=os.cpu_count() or 1, preload=True, timeout=600
        ) as url:
            # every case base answers before the match
            for name in dict.fromkeys(pattern.format(unum=u) for u in range(1, players + 1)):
                t = time.perf_counter()
                r = httpx.post(
                    url + "/retrieve",
                    headers={"Authorization": f"Bearer {token}"},
                    json={
                        "case_base": name,
                        "team": "Understudy",
                        "weights": [*weights.values, *weights.features],
                        "see": "(see 0 ((b) 10 0) ((f c) 5 -3))",
                    },
                    timeout=600,
                )
                r.raise_for_status()
                log(f"index {name} ready in {time.perf_counter() - t:.1f} s")
                r = httpx.get(
                    url + f"/case-bases/{name}",
                    headers={"Authorization": f"Bearer {token}"},
                    timeout=60,
                )
                r.raise_for_status()
                result.setdefault("case_bases", {})[name] = r.json()["cases"]
            for m in range(matches):
                noise = matches > 1
                games = game_logs / f"m{m + 1}" if game_logs is not None else None
                spots = moves[m % len(moves)]
                if baseline:
                    # the original team plays first, and the imitators then start from its
                    # kick-off spots: the two matches differ in the team alone
                    summary = _original_match(
                        tmp / f"m{m}", players, cycles, fast, noise, m, log, server=server,
                        game_log=games / "original" if games is not None else None,
                    )  # fmt: skip
                    if m == 0:
                        result["original"] = {
                            "score": summary["score"],
                            "teams": summary["teams"],
                            "original_mix": _mix(summary["players"], "Carleton"),
                            "opponent_mix": _mix(summary["players"], "Krislets"),
                            "own_goal_kicks": summary["own_goal_kicks"],
                        }
                    original.append(summary)
                    spots = tmp / f"m{m}" / "original-logs" / "Carleton_{unum}.lsf"
                figures, summary, stats = _imitation_match(
                    tmp / f"m{m}", url, token, weights, players, cycles, fast, noise, puppet, m,
                    log, reuse=reuse, vote=vote, late=late, server=server,
                    game_log=games / "imitation" if games is not None else None,
                    case_base=pattern, moves=spots, pace=pace,
                )  # fmt: skip
                if m == 0:
                    result["imitation"] = figures
                imitation.append(summary)
                if "live_fidelity" in stats:
                    fidelity.append(stats["live_fidelity"])
                if keep is not None:
                    shutil.copytree(tmp / f"m{m}", keep / f"m{m}", dirs_exist_ok=True)
    result["teams"] = {"imitators": team_figures(imitation, "Understudy", fidelity)}
    if original:
        result["teams"]["original"] = team_figures(original, "Carleton")
        result["paired"] = paired_differences(
            list(zip(imitation, original, strict=True)), "Understudy", "Carleton"
        )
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
    vote: str = "ranked",
    late: str = "send",
    server: ServerFactory = PitchServer,
    game_log: Path | None = None,
    case_base: str = "Carleton_{unum}",
    original: str = "krislet",
    pace: str = "1",
    program: str | None = None,
    proxy_args: Sequence[str] = (),
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """One match of the imitators (each answering from `case_base`, with the built-in agent
    `original` as its puppet, or the one `program` starts: `proxy play --puppet`; more
    `proxy play` options in `proxy_args`) against Krislets: (figures, server summary, proxy
    stats);
    `moves` is the originals' logs for the kick-off moves (and with `pace` auto their pace),
    `aggregate` and `pace` go to `proxy play`,
    `server` plays it (the pitch by default), writing its game logs into `game_log`."""
    tmp.mkdir(parents=True, exist_ok=True)
    logs = tmp / "imitation-logs"
    venue_of = server(tmp, "imitation", cycles, 2 * players, fast, noise, game_log)
    with venue_of as venue, _Children() as kids:
        # the opponents start with the imitators and join right after them: a synch-mode server
        # steps as fast as the joined answer, so a team that waited alone for its opponents to
        # start dashed there for hundreds of cycles, more the faster it answers
        opponents = kids.add(
            _krislets(venue.port, "Krislets", players, logs, seed=1000 + seed, hold=True)
        )
        # its progress goes to a file: a pipe read only at the end would block the player once
        # a long match's reports and warnings filled it
        play_err = (tmp / "play.err").open("w")
        play = kids.add(
            start_bound(
                _cli(
                    "proxy",
                    "play",
                    "--server",
                    f"127.0.0.1:{venue.port}",
                    "--team",
                    "Understudy",
                    "--players",
                    str(players),
                    "--retrieval",
                    url,
                    "--case-base",
                    case_base,
                    "--weights",
                    str(weights),
                    "--reuse",
                    reuse,
                    "--vote",
                    vote,
                    "--late",
                    late,
                    "--moves-from",
                    str(moves),
                    "--pace",
                    pace,
                    "--stats",
                    str(tmp / "play.json"),
                    "--report-every",
                    "60",
                    "--log-dir",
                    str(logs),
                    *(
                        [
                            "--puppet",
                            program or builtin(original),
                            "--puppet-logs",
                            str(tmp / "puppets"),
                        ]
                        if puppet
                        else []
                    ),
                    *(["--aggregate", aggregate] if aggregate is not None else []),
                    *proxy_args,
                ),
                cwd=ROOT,
                env={**os.environ, "UNDERSTUDY_TOKEN": token},
                stdout=subprocess.DEVNULL,
                stderr=play_err,
            )
        )
        _wait_joined(tmp / "play.err", play)
        release(opponents)
        venue.kick_off(2 * players)
        log(f"imitation match {seed + 1} running ({cycles} cycles{', fast' if fast else ''})")
        if fast:
            probe = None
            venue.wait()
        else:
            with WakeupProbe(cycles * 0.1) as probe:
                venue.wait()
        play.wait(60)
        play_err.close()
        opponents.wait(60)
        if play.returncode != 0:
            err = (tmp / "play.err").read_text()
            raise RuntimeError(f"proxy play failed: {err[-2000:]}")
        summary = venue.summary()
    summary["own_goal_kicks"] = team_own_goal_kicks(logs.glob("*.lsf"))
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
        "fallbacks_by_see_phase": fallbacks_by_see_phase(stats["players"]),
        "p50_ms_max": max(p["p50_ms"] or 0 for p in stats["players"]),
        "p99_ms_max": max(p["p99_ms"] or 0 for p in stats["players"]),
        "machine_wakeup": probe.result.to_json() if probe is not None and probe.result else None,
        "imitator_mix": _mix(summary["players"], "Understudy"),
        "opponent_mix": _mix(summary["players"], "Krislets"),
        "own_goal_kicks": summary["own_goal_kicks"],
        "live_fidelity": stats.get("live_fidelity"),
        "players": stats["players"],
    }
    shown = ("score", "sees", "late_sent", "fallbacks", "live_fidelity")
    log(json.dumps({k: figures[k] for k in shown}))
    return figures, summary, stats


class _Children:
    """The match's client processes: whatever still runs when the block ends (a failure, a
    Ctrl-C) is stopped."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[bytes]] = []

    def add(self, proc: subprocess.Popen[bytes]) -> subprocess.Popen[bytes]:
        self.procs.append(proc)
        return proc

    def __enter__(self) -> _Children:
        return self

    def __exit__(self, *_: object) -> None:
        from services.processes import stop

        for p in self.procs:
            stop(p)


def _wait_joined(err: Path, team: subprocess.Popen[bytes]) -> None:
    """Until a team's program says on `err` that its players have joined (the proxy, with
    puppets, takes seconds: each program starts first), so that they play on the left."""
    deadline = time.monotonic() + 120
    while JOINED not in err.read_text(errors="replace"):
        if team.poll() is not None or time.monotonic() > deadline:
            return  # the caller reports the failure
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
    server: ServerFactory = PitchServer,
    game_log: Path | None = None,
) -> dict[str, Any]:
    """One match of the original Krislet team against the same Krislets: its server summary,
    with the teams' kicks toward their own goals; its game logs go into `game_log`."""
    logs = tmp / "original-logs"
    venue_of = server(tmp, "original", cycles, 2 * players, fast, noise, game_log)
    with venue_of as venue, _Children() as kids:
        # as in the imitators' match: the opponents join right after the team, so both wait
        # for the kick-off alike
        opponents = kids.add(
            _krislets(venue.port, "Krislets", players, logs, seed=1000 + seed, hold=True)
        )
        originals = kids.add(_krislets(venue.port, "Carleton", players, logs, seed=seed))
        _wait_joined(logs / "Carleton.err", originals)  # they join first: they play on the left
        release(opponents)
        venue.kick_off(2 * players)
        log(f"original Krislet match {seed + 1} running")
        venue.wait()
        originals.wait(60)
        opponents.wait(60)
        summary = venue.summary()
    summary["own_goal_kicks"] = team_own_goal_kicks(logs.glob("*.lsf"))
    return summary
