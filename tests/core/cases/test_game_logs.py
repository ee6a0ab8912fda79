"""Game record and command log readers, and player logs rebuilt from them (issue 8)."""

from __future__ import annotations

import gzip
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import shared_path
from understudy.cases.compare_sees import compare_sees
from understudy.cases.from_game import GameParams, SeeClock, fit_arrivals, from_game, game_steps
from understudy.cases.pairing import read_cases
from understudy.cases.rcg import GameLog, ParamsRecord, RcgFormatError, ShowRecord, read_snapshots
from understudy.cases.rcl import ClientCommand, CommandLog, RefereeDecision
from understudy.pitch.game_log import GameLogWriter
from understudy.pitch.params import ServerParams
from understudy.pitch.world import Body, World
from understudy.protocol import parse_command
from understudy.protocol.messages import ParamValue, PlayerParam, ServerParam

MATCH = "rcss19-krislet-match2"
UNTIL = 420  # cycles of the match the rebuild tests use (kick-off, a goal pause, play)


def _truncated(src: Path, dst: Path, keep_line: object) -> Path:
    with gzip.open(src, "rt") as f, dst.open("w") as out:
        for line in f:
            if keep_line(line):  # type: ignore[operator]
                out.write(line)
    return dst


@pytest.fixture(scope="module")
def short_match(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The real match's first UNTIL cycles: its .rcg and .rcl, cut."""
    base = shared_path(MATCH)
    d = tmp_path_factory.mktemp("match")

    def rcg_line(line: str) -> bool:
        parts = line.split(maxsplit=2)
        return not (len(parts) > 1 and parts[1].isdigit() and int(parts[1]) > UNTIL)

    rcg = _truncated(base / "match.rcg.gz", d / "short.rcg", rcg_line)
    rcl = _truncated(
        base / "match.rcl.gz", d / "short.rcl", lambda line: int(line.split(",", 1)[0]) <= UNTIL
    )
    return rcg, rcl


def test_rcg_reader_uses_the_records_parameters_and_frames() -> None:
    log = GameLog(shared_path(MATCH, "match.rcg.gz"))
    params = []
    shows = 0
    stalled = 0
    for r in log:
        if isinstance(r, ParamsRecord):
            params.append(r.params)
        elif isinstance(r, ShowRecord):
            shows += 1
            stalled += r.stall > 0
            if r.time > 320:
                break
    assert log.version == 6 and not log.errors
    assert len(params) == 2 + 18  # server_param, player_param, 18 player types
    assert params[0].values["half_time"] == 150.0
    assert stalled == 50  # the goal pause at 303 is logged frame by frame
    assert shows == 321 + 50  # times 1..321, the last read to stop


def test_rcg_reader_reports_malformed_lines_and_reads_older_formats(tmp_path: Path) -> None:
    ulg4 = tmp_path / "old.rcg"
    ulg4.write_text(
        "ULG4\n(team 1 A B 0 0)\n"
        "(show 1 ((b) 1 2 0.1 0) ((l 1) 0 0x9 -10 0 0 0 45 10 (v l 45) (s 4000 1 1) "
        "(c 1 2 3 0 1 0 0 0 0 0 0)) ((r 1) 0 0 0 0 0 0 0 0 (v h 90) (s 8000 1 1) "
        "(c 0 0 0 0 0 0 0 0 0 0 0)))\n"
        "(show 2 ((l 1) 0 0x1 0 0))\n(show x)\n(bogus 3)\n"
    )
    log = GameLog(ulg4)
    shows = [r for r in log if isinstance(r, ShowRecord)]
    assert len(shows) == 1
    p = shows[0].snapshot.players
    assert len(p) == 1 and p[0].goalie and p[0].team == "A" and p[0].neck == 10
    info = shows[0].info[("l", 1)]
    assert info.view.width == "narrow" and info.view.quality == "low"
    assert info.stamina == 4000 and info.capacity is None and info.counts["turn"] == 3
    assert [e.line for e in log.errors] == [4, 5, 6]
    binary = tmp_path / "bin.rcg"
    binary.write_bytes(b"ULG\x03\x00\x01")
    with pytest.raises(RcgFormatError, match="line 1"):
        list(GameLog(binary))


def test_read_snapshots_gives_each_time_once() -> None:
    it = read_snapshots(shared_path(MATCH, "match.rcg.gz"))
    times = [next(it).time for _ in range(310)]
    it.close()  # type: ignore[attr-defined]
    assert times == list(range(1, 311))


def test_rcl_reader(tmp_path: Path) -> None:
    log = CommandLog(shared_path(MATCH, "match.rcl.gz"))
    items = []
    for item in log:
        items.append(item)
        if len(items) == 400:
            break
    first = items[0]
    assert isinstance(first, ClientCommand)
    assert (first.time, first.stoppage, first.team, first.unum) == (0, 11, "TeamA", 1)
    assert first.command.kind == "init"
    assert any(isinstance(i, RefereeDecision) and i.message == "kick_off_l" for i in items)
    bad = tmp_path / "bad.rcl"
    bad.write_text(
        "1,0\tRecv T_1: (dash 10)\nnonsense\n2\tRecv T_1: (dash\n3\tRecv T_Coach: (say hi)\n"
    )
    cl = CommandLog(bad)
    got = list(cl)
    assert [(c.time, c.unum) for c in got if isinstance(c, ClientCommand)] == [(1, 1), (3, None)]
    assert [e.line for e in cl.errors] == [2, 3]
    # rcssserver logs a datagram a line: Pyrus2D's cycle of commands is one
    many = tmp_path / "many.rcl"
    many.write_text("0,64\tRecv P_2: (turn 60.00)(change_view wide)(turn_neck 0.0)(done) x\n")
    cl = CommandLog(many)
    kinds = [c.command.kind for c in cl if isinstance(c, ClientCommand)]
    assert kinds == ["turn", "change_view", "turn_neck", "done"]
    assert [e.line for e in cl.errors] == [1]  # the junk after them, reported


def test_see_schedule_is_two_cycles_in_three() -> None:
    clock = SeeClock(arrival_ms=10)
    clock.connect(11)
    sees = [len(clock.sees(g, "normal", "high")) for g in range(11, 41)]
    assert sum(sees) == 20 and max(sees) == 1
    assert [s for g, s in zip(range(11, 41), sees, strict=True) if g % 3 == 2] == [0] * 10
    narrow = SeeClock(arrival_ms=10)
    narrow.connect(0)
    assert sum(len(narrow.sees(g, "narrow", "high")) for g in range(0, 30)) == 39


@pytest.mark.parametrize("player", ["TeamA_1", "TeamB_2"])
def test_rebuilt_sees_match_the_recorded_ones(
    short_match: tuple[Path, Path], tmp_path: Path, player: str
) -> None:
    rcg, rcl = short_match
    real = shared_path(MATCH, "players", f"{player}.lsf.gz")
    arrivals = fit_arrivals(rcg, rcl, {player: real})
    [log] = from_game(rcg, rcl, tmp_path, player=player, arrivals=arrivals)
    c = compare_sees(real, log.path, from_time=1, until_time=UNTIL - 1)
    assert c.real_sees > 250 and c.twins == c.real_sees
    assert c.same_objects_fraction >= 0.99
    assert c.values_equal_fraction >= 0.95
    assert c.values_within_step_fraction >= c.values_equal_fraction
    # and the rebuilt log pairs into cases like a recorded one
    cases, summary = read_cases(log.path)
    assert summary.player is not None and str(summary.player) == player
    assert summary.malformed == 0
    recorded = [k for k in read_cases(real)[0] if k.scene.time < UNTIL]
    mine = [k for k in cases if k.scene.time < UNTIL]
    assert abs(len(mine) - len(recorded)) <= 0.02 * len(recorded)


def test_from_game_cli_json(short_match: tuple[Path, Path], tmp_path: Path) -> None:
    rcg, rcl = short_match
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "understudy.cli.main",
            "logs",
            "from-game",
            str(rcg),
            str(rcl),
            "--out",
            str(tmp_path),
            "--team",
            "TeamB",
            "--no-infer-phase",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    rows = json.loads(run.stdout)
    assert [(r["team"], r["unum"]) for r in rows] == [("TeamB", u) for u in range(1, 6)]
    assert all(Path(r["path"]).exists() and r["sees"] > 250 and r["commands"] > 100 for r in rows)
    assert set(rows[0]) == {"team", "unum", "path", "sees", "commands", "phase", "phase_evidence"}
    assert {r["phase_evidence"]["how"] for r in rows} == {"likely"}
    # by default each phase is read off the records, with the trials that chose it
    run = subprocess.run(
        [sys.executable, "-m", "understudy.cli.main", "logs", "from-game", str(rcg), str(rcl),
         "--out", str(tmp_path / "one"), "--player", "TeamB_1", "--json"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    [row] = json.loads(run.stdout)
    trials = row["phase_evidence"]["trials"]
    assert row["phase_evidence"]["how"] == "inferred" and len(trials) >= 2
    assert row["phase"] in max(trials, key=lambda t: t["explained"])["slots"]


def test_import_from_game(short_match: tuple[Path, Path], database_url: str) -> None:
    from typer.testing import CliRunner

    from understudy.cli.main import app

    rcg, rcl = short_match
    db = ["--database-url", database_url]
    r = CliRunner().invoke(
        app,
        [
            "import",
            "--from-game",
            str(rcg),
            str(rcl),
            "--player",
            "TeamA_2",
            "--case-base",
            "game",
            "--jobs",
            "1",
            *db,
        ],
    )
    assert r.exit_code == 0, r.output
    assert "imported TeamA_2.lsf" in r.output and "committed" in r.output
    shown = json.loads(CliRunner().invoke(app, ["casebase", "show", "game", *db]).output)
    assert shown["cases"] > 200


def _pitch_log(
    folder: Path,
) -> tuple[Path, Path, dict[tuple[int, int], dict[tuple[str, int], tuple[float, ...]]]]:
    """A short pitch match through half time, its game logs, and the true state after every
    step by its label: at the second half's kick-off two players collide and one is pushed out
    of the circle, one turns while it still moves from the first half, and two send a second
    body command in one step (dropped)."""
    w = World(ServerParams(half_time=3))
    log = GameLogWriter(folder, w.params, w.player_params, w.types)
    truth: dict[tuple[int, int], dict[tuple[str, int], tuple[float, ...]]] = {}
    bodies: dict[str, Body] = {}

    def send(key: str, text: str) -> None:
        b = bodies[key]
        log.received(b.team, b.unum, text)
        w.command(b, parse_command(text))

    for key, team in (("a1", "A"), ("a2", "A"), ("a3", "A"), ("b1", "B"), ("b2", "B")):
        bodies[key] = w.add_player(team, 9)
        log.received(team, bodies[key].unum, f"(init {team} (version 9))")
    send("a1", "(move -30 -20)")
    send("a2", "(move -0.75 20)")
    send("a3", "(move -9.5 0)")
    send("b2", "(move -0.75 -20)")  # the right side's own coordinates: (0.75, 20)
    half = w.half_cycles
    while not w.finished and w.time < half + 5:
        mode = w.play_mode
        if w.time < half and mode != "before_kick_off":
            send("a1", "(dash 40)")
        if w.time == 1:
            send("b2", "(turn 180)")
        if w.time == half:  # the pause, and after the kick-off that ends it
            for key in ("a2", "a3", "b2"):
                send(key, "(dash 100)")
            if log.label.stoppage == 0:
                send("a1", "(turn 60)")  # sent after the step into half time, still moving
            if log.label.stoppage == 5:
                # a late answer beside the next: the server executes the first body command
                send("b1", "(turn 30)")
                send("b1", "(turn 30)")
                send("a3", "(turn 45)")  # after its dash
        w.step()
        log.cycle(w)
        truth[(log.label.time, log.label.stoppage)] = {
            (b.side, b.unum): (b.x, b.y, b.body, b.vx, b.vy) for b in w.players.values()
        }
    rcg, rcl = log.close(w)
    return rcg, rcl, truth


def test_a_pause_without_frames_is_rebuilt_from_the_frames_either_side(tmp_path: Path) -> None:
    rcg, rcl, truth = _pitch_log(tmp_path)
    records = list(GameLog(rcg))
    server: dict[str, ParamValue] = {}
    player: dict[str, ParamValue] = {}
    types: list[dict[str, ParamValue]] = []
    for r in records:
        if isinstance(r, ParamsRecord):
            if isinstance(r.params, ServerParam):
                server = dict(r.params.values)
            elif isinstance(r.params, PlayerParam):
                player = dict(r.params.values)
            else:
                types.append(dict(r.params.values))
    shows = [r for r in records if isinstance(r, ShowRecord)]
    items = sorted(
        [*shows, *CommandLog(rcl)], key=lambda r: (r.time, not isinstance(r, ShowRecord))
    )
    half = int(server["half_time"] * 10)
    after = next(s for s in shows if s.time == half + 1)
    assert after.info[("l", 2)].state & 0x800 and after.info[("r", 2)].state & 0x800  # collided
    ball = after.snapshot.ball
    a3 = after.snapshot.player("l", 3)
    # pushed out of the centre circle, to its edge plus its own size (rcssserver's referee)
    assert math.hypot(a3.x - ball.x, a3.y - ball.y) == pytest.approx(9.15 + 0.3)
    steps = [
        s
        for s in game_steps(items, {"A": "l", "B": "r"}, GameParams(server, player, tuple(types)))
        if s.time == half
    ]
    assert len(steps) > 20 and not any(s.frame for s in steps)
    for s in steps:
        assert s.snapshot is not None
        true = truth[(s.time, s.stoppage)]
        for p in s.snapshot.players:
            assert (p.x, p.y, p.body, p.vx, p.vy) == pytest.approx(true[(p.side, p.unum)], abs=1e-9)
