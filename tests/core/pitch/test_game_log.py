"""The pitch's game logs: what the writer puts in the .rcg and .rcl, read back by the project's
own readers, and their shape against the real server's logs (issue 18, item 1)."""

from __future__ import annotations

import gzip
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.conftest import shared_path
from understudy.cases.rcg import GameLog, ParamsRecord, PlayModeRecord, ShowRecord, TeamRecord
from understudy.cases.rcl import ClientCommand, CommandLog, RefereeDecision
from understudy.pitch.game_log import GameLogWriter, log_name, rcg_playmode, show_line
from understudy.pitch.params import ServerParams
from understudy.pitch.world import Body, World
from understudy.protocol import parse_command

ROOT = Path(__file__).resolve().parents[3]
_NAME = re.compile(r"\d{14}-A_\d+-vs-B_\d+\.rc[gl]")


class Match:
    """A world and its writer, driven as the server drives them: commands, a step, a cycle."""

    def __init__(self, folder: Path, *, exact: bool = True, half_time: float = 3.0) -> None:
        self.world = World(ServerParams(half_time=half_time))
        w = self.world
        self.log = GameLogWriter(folder, w.params, w.player_params, w.types, exact=exact)
        self.states: dict[int, list[tuple[float, ...]]] = {}  # frames' player states by time

    def join(self, team: str, goalie: bool = False) -> Body:
        b = self.world.add_player(team, 9, goalie)
        self.log.received(team, b.unum, f"(init {team} (version 9))")
        return b

    def send(self, b: Body, text: str) -> None:
        self.log.received(b.team, b.unum, text)
        self.world.command(b, parse_command(text))

    def step(self) -> None:
        w = self.world
        began = w.play_mode
        w.step()
        self.log.cycle(w)
        # the server logs a frame after every step but those before the kick-off (the pitch's
        # kick-off ends such a step) and the ones after time_over's
        if "before_kick_off" not in (began, w.play_mode) and began != "time_over":
            self.states.setdefault(w.time, []).append(
                tuple(
                    v
                    for b in sorted(w.players.values(), key=lambda b: (b.side, b.unum))
                    for v in (b.x, b.y, b.vx, b.vy, b.body, b.neck)
                )
            )


def _played(folder: Path, *, exact: bool = True, cycles: int = 80) -> tuple[Match, Path, Path]:
    """A short match: two on the left (one a goalie), one on the right, moves before the
    kick-off, then dashes, turns and kicks until `cycles` steps have run."""
    m = Match(folder, exact=exact)
    a1, a2, b1 = m.join("A", goalie=True), m.join("A"), m.join("B")
    m.send(a1, "(move -50 0)")
    m.send(a2, "(move -0.5 0)")
    m.send(b1, "(move -20 5)")
    for i in range(cycles):
        m.send(a2, "(kick 100 0)" if i % 7 == 0 else "(dash 80)")
        m.send(b1, "(turn 30)" if i % 3 else "(dash 60 20)")
        if i == 40:
            m.send(a1, "(pointto 10 30)")
        m.step()
    rcg, rcl = m.log.close(m.world)
    return m, rcg, rcl


def test_logs_are_named_as_the_server_names_them(tmp_path: Path) -> None:
    m, rcg, rcl = _played(tmp_path)
    assert _NAME.fullmatch(rcg.name) and _NAME.fullmatch(rcl.name)
    assert rcg.stem == rcl.stem
    score = m.world.score
    assert rcg.stem.endswith(f"-A_{score['l']}-vs-B_{score['r']}")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([rcg.name, rcl.name])
    assert log_name(World(), 0.0, ".rcg").endswith("-null-vs-null.rcg")


def test_the_rcg_reader_reads_every_line_and_the_exact_state(tmp_path: Path) -> None:
    m, rcg, _ = _played(tmp_path)
    game = GameLog(rcg)
    records = list(game)
    assert game.version == 6 and not game.errors
    params = [r for r in records if isinstance(r, ParamsRecord)]
    assert [type(r.params).__name__ for r in params[:2]] == ["ServerParam", "PlayerParam"]
    assert len(params) == 2 + len(m.world.types)
    assert params[0].params.values["half_time"] == 3.0
    shows = [r for r in records if isinstance(r, ShowRecord)]
    assert shows and shows[0].time == 1  # nothing before the kick-off; then time + 1
    assert [s.time for s in shows if s.stall == 0] == sorted(m.states)
    for s in shows:
        players = sorted(s.snapshot.players, key=lambda p: (p.side, p.unum))
        got = tuple(v for p in players for v in (p.x, p.y, p.vx, p.vy, p.body, p.neck))
        assert got == m.states[s.time][s.stall]  # the doubles the pitch held, exactly
        assert len(s.info) == 22  # every slot, played or not
        assert s.info[("l", 5)].state == 0 and s.info[("l", 1)].state & 0x8  # the goalie
    last = shows[-1]
    a2 = last.info[("l", 2)]
    assert a2.type_id == m.world.players[("l", 2)].type.id
    assert a2.counts["dash"] == m.world.players[("l", 2)].counts["dash"]
    assert a2.stamina == pytest.approx(m.world.players[("l", 2)].stamina, rel=1e-5)
    pointer = last.snapshot.player("l", 1)
    assert pointer.pointing is not None
    assert pointer.pointing == pytest.approx(m.world.players[("l", 1)].pointing, abs=1e-6)
    kinds = [type(r).__name__ for r in records if not isinstance(r, ParamsRecord | ShowRecord)]
    assert kinds[:2] == ["PlayModeRecord", "TeamRecord"] and kinds[-2:] == [
        "MsgRecord",
        "TeamRecord",
    ]
    modes = [r.mode for r in records if isinstance(r, PlayModeRecord)]
    assert modes[0] == "kick_off_l" and "play_on" in modes
    teams = [r for r in records if isinstance(r, TeamRecord)]
    assert (teams[-1].left, teams[-1].right) == ("A", "B")


def test_at_the_servers_precision_the_numbers_are_quantised(tmp_path: Path) -> None:
    m, rcg, _ = _played(tmp_path, exact=False)
    shows = [r for r in GameLog(rcg) if isinstance(r, ShowRecord)]
    for s in shows[::10]:
        players = sorted(s.snapshot.players, key=lambda p: (p.side, p.unum))
        for p, exact in zip(players, _chunks(m.states[s.time][s.stall]), strict=True):
            assert p.x == pytest.approx(exact[0], abs=0.00005)
            assert p.body == pytest.approx(exact[4], abs=0.0005)
            assert round(p.x * 10000) == pytest.approx(p.x * 10000, abs=1e-6)
    text = rcg.read_text().splitlines()
    show = next(line for line in text if line.startswith("(show "))
    assert all(len(n.split(".")[-1]) <= 4 for n in re.findall(r"-?\d+\.\d+", show.split("(v")[0]))


def _chunks(values: tuple[float, ...]) -> Iterator[tuple[float, ...]]:
    for i in range(0, len(values), 6):
        yield values[i : i + 6]


def test_the_rcl_reader_reads_commands_and_referee_stamped_by_step(tmp_path: Path) -> None:
    m, _, rcl = _played(tmp_path)
    log = CommandLog(rcl)
    items = list(log)
    assert not log.errors
    commands = [i for i in items if isinstance(i, ClientCommand)]
    inits = [c for c in commands if c.command.kind == "init"]
    assert [(c.team, c.unum, c.time, c.stoppage) for c in inits] == [
        ("A", 1, 0, 0),
        ("A", 2, 0, 0),
        ("B", 1, 0, 0),
    ]
    # a command sent after the k-th step before the kick-off is stamped 0,k
    dashes = [
        c
        for c in commands
        if (c.team, c.unum, c.time) == ("A", 2, 0) and c.command.kind in ("dash", "kick")
    ]
    assert [c.stoppage for c in dashes[:4]] == [0, 1, 2, 3]
    referee = [i for i in items if isinstance(i, RefereeDecision)]
    kick_off = referee[0]
    assert kick_off.message == "kick_off_l" and kick_off.time == 0
    assert kick_off.stoppage == int(m.world.params.num("kick_off_wait"))
    # the set play taken by a kick is stamped with the step after which the kick came
    play_on = next(r for r in referee if r.message == "play_on")
    kick = next(c for c in commands if c.command.kind == "kick" and c.time >= 1)
    assert (play_on.time, play_on.stoppage) == (kick.time, kick.stoppage)
    stamps = [(i.time, i.stoppage) for i in items]
    assert stamps == sorted(stamps)


def test_a_goal_pause_logs_a_frame_per_stalled_step_and_the_goal_by_side(
    tmp_path: Path,
) -> None:
    m = Match(tmp_path)
    a, _ = m.join("A"), m.join("B")
    m.send(a, "(move -0.5 0)")
    while m.world.play_mode == "before_kick_off":
        m.step()
    m.step()  # a frame before the goal
    m.world.ball = [52.0, 0.0, 2.0, 0.0]  # on its way into the right goal
    m.step()
    assert m.world.play_mode == "goal_l_1"
    for _ in range(60):
        m.step()
    m.log.close(m.world)
    records = list(GameLog(next(tmp_path.glob("*.rcg"))))
    modes = [(r.time, r.mode) for r in records if isinstance(r, PlayModeRecord)]
    goal_time = next(t for t, mode in modes if mode == "goal_l")
    assert rcg_playmode("goal_l_1") == "goal_l"
    stalls = [r.stall for r in records if isinstance(r, ShowRecord) and r.time == goal_time]
    assert stalls == list(range(len(stalls))) and len(stalls) > 50
    teams = [r for r in records if isinstance(r, TeamRecord)]
    assert (teams[1].time, teams[1].score_left) == (goal_time, 1)


def test_a_player_who_left_is_logged_disabled_in_its_slot(tmp_path: Path) -> None:
    w = World(ServerParams(half_time=3))
    a, _ = w.add_player("A", 9), w.add_player("B", 9)
    w.kick_off()
    w.step()
    w.remove_player("l", 1)
    line = show_line(w, {("l", 1): a})
    slot = re.search(r"\(\(l 1\) (\S+) (\S+) (\S+) (\S+)", line)
    assert slot is not None and slot.groups() == ("0", "0", "-3", "-37")


_KILLED = """
import os, signal, sys
from understudy.pitch.game_log import GameLogWriter
from understudy.pitch.params import ServerParams
from understudy.pitch.world import World
from understudy.protocol import parse_command
w = World(ServerParams(half_time=3))
log = GameLogWriter(sys.argv[1], w.params, w.player_params, w.types)
a, b = w.add_player("A", 9), w.add_player("B", 9)
for _ in range(45):
    log.received("A", 1, "(dash 50)")
    w.command(a, parse_command("(dash 50)"))
    w.step()
    log.cycle(w)
print(w.time, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_killed_pitch_leaves_a_readable_prefix(tmp_path: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-c", _KILLED, str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == -signal.SIGKILL
    last = int(run.stdout.split()[-1])
    game = GameLog(tmp_path / "incomplete.rcg")
    shows = [r for r in game if isinstance(r, ShowRecord)]
    assert not game.errors and shows and shows[-1].time == last
    log = CommandLog(tmp_path / "incomplete.rcl")
    assert not log.errors and sum(1 for _ in log) == 45 + 1  # the dashes and the kick-off


# -- the shape of the real server's logs ---------------------------------------------------

_NUMBER = re.compile(r"(?<![\w\"])-?(?:0x[0-9a-f]+|\d+(?:\.\d+)?(?:e[-+]\d+)?)(?![\w\"])")


def line_kind(line: str) -> str:
    """`ULG6`, `server_param`, `show`, `msg`, ... for a .rcg line."""
    return line.split(maxsplit=1)[0].lstrip("(")


def kinds_in_order(lines: list[str]) -> list[str]:
    """The line kinds with runs folded: `show show show` is one `show`."""
    out: list[str] = []
    for line in lines:
        k = line_kind(line)
        if not out or out[-1] != k:
            out.append(k)
    return out


def show_fields(line: str) -> list[str]:
    """Each entry of a show line with its numbers replaced by N: the fields it carries."""
    entries = re.findall(r"\(\(b\)[^)]*\)|\(\([lr] \d+\)(?:[^()]|\([^()]*\))*\)", line)
    return [_NUMBER.sub("N", e) for e in entries]


def _pointing(entry: str) -> bool:
    """A player entry with the arm's target: 1 + 10 numbers before its view mode."""
    return entry.startswith("((") and entry.split(" (v ")[0].count("N") == 11


def rcl_shape(line: str) -> str:
    body = line.partition("\t")[2]
    if body.startswith("(referee "):
        return "T,S\t(referee MODE)"
    m = re.fullmatch(r"Recv \S+?_(?:\d+|Coach): \((\w+).*\)", body)
    return f"T,S\tRecv TEAM_UNUM: ({m.group(1)} ...)" if m else body


def _param_names(lines: list[str], kind: str) -> set[str]:
    return {n for x in lines if x.startswith(f"({kind} ") for n in re.findall(r"\((\w+) ", x)}


def _lines(path: Path) -> list[str]:
    text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
    return [line for line in text.splitlines() if line.strip()]


_ORDER = re.compile(
    r"ULG6 server_param player_param player_type"
    r"( playmode( team)? show)+( team show)*( playmode( team)? show)* msg team"
)


@pytest.fixture(scope="module")
def real_logs() -> tuple[list[str], list[str]]:
    base = shared_path("rcss19-krislet-match2")
    return _lines(base / "match.rcg.gz"), _lines(base / "match.rcl.gz")


def test_the_rcg_follows_the_real_servers_in_shape(
    tmp_path: Path, real_logs: tuple[list[str], list[str]]
) -> None:
    real, _ = real_logs
    _, rcg, _ = _played(tmp_path, exact=False)
    mine = _lines(rcg)
    # the same line kinds, in an order the same grammar describes
    assert _ORDER.fullmatch(" ".join(kinds_in_order(real)))
    assert _ORDER.fullmatch(" ".join(kinds_in_order(mine)))
    assert kinds_in_order(mine)[:7] == kinds_in_order(real)[:7]
    assert kinds_in_order(mine)[-3:] == kinds_in_order(real)[-3:]
    # a frame's lines come as the server's: playmode, then team, then the show
    assert [line_kind(x) for x in mine[21:24]] == [line_kind(x) for x in real[21:24]]
    # the same parameter names (the server logs them all, a few no client gets)
    for kind in ("server_param", "player_param", "player_type"):
        assert _param_names(mine, kind) == _param_names(real, kind)
    # every show entry carries the fields the server's do, in the same order of slots
    real_show = next(x for x in real if x.startswith("(show "))
    my_show = next(x for x in mine if x.startswith("(show "))
    real_fields, my_fields = show_fields(real_show), show_fields(my_show)
    assert len(real_fields) == len(my_fields) == 23
    assert my_fields == real_fields
    slots = [f"{side} {u}" for side in "lr" for u in range(1, 12)]
    assert (
        re.findall(r"\(\(([lr] \d+)\)", my_show)
        == re.findall(r"\(\(([lr] \d+)\)", real_show)
        == slots
    )
    # and so does every entry of every frame: a field's presence, not its numbers, differs
    real_entries = {e for x in real if x.startswith("(show ") for e in show_fields(x)}
    my_entries = {e for x in mine if x.startswith("(show ") for e in show_fields(x)}
    # (no player of the real match pointed: an arm's target is two more numbers, as logged by
    # rcssserver's serializePlayerArm)
    armless = {e.replace(" N N (v ", " (v ") if _pointing(e) else e for e in my_entries}
    assert armless <= real_entries and any(_pointing(e) for e in my_entries)
    # the result message and the last team line
    assert re.fullmatch(r'\(msg \d+ 1 "\(result \d{12} A_\d+-vs-B_\d+\)"\)', mine[-2])
    assert re.fullmatch(r'\(msg \d+ 1 "\(result \d{12} TeamA_\d+-vs-TeamB_\d+\)"\)', real[-2])


def test_the_rcl_follows_the_real_servers_in_shape(
    tmp_path: Path, real_logs: tuple[list[str], list[str]]
) -> None:
    _, real = real_logs
    _, _, rcl = _played(tmp_path)
    mine = _lines(rcl)
    stamp = re.compile(r"\d+,\d+\t.*")
    assert all(stamp.fullmatch(x) for x in real) and all(stamp.fullmatch(x) for x in mine)
    real_shapes = {rcl_shape(x) for x in real}
    assert {rcl_shape(x) for x in mine} <= real_shapes | {"T,S\tRecv TEAM_UNUM: (pointto ...)"}
    assert rcl_shape(mine[0]) == rcl_shape(real[0]) == "T,S\tRecv TEAM_UNUM: (init ...)"
