"""A match's replay: what a monitor draws of it, per cycle, read from its game logs.

From the `.rcg` (`understudy.cases.rcg`): each cycle's ball and players (side, number, goalie,
position, body direction, neck angle, view width), the play mode and the score; from the
`.rcl` (optional), the commands each player sent that cycle; from puppets' aggregate logs
(optional, `proxy play --aggregate`), the original's body command for each of an imitator's
sees, with whether the imitator's own body command that cycle agrees with it
(`understudy.reuse.agreement.agree`).

One frame per simulated time: a goal pause's stalled frames repeat a time and are left out
(the time's first frame is kept), so a cycle names one frame. A command is shown on the frame
of the cycle whose `T` the command log stamps it with (sent during that cycle; it takes effect
in the next).

`to_json` writes it compact: positions in integer centimetres and angles in integer degrees,
each series as differences from the frame before (most are small), mode and score as the
frames where they change. A 6,000-cycle match of 22 players takes about 2 MB (`decode` reads
it back; the browser's player, `services/retrieval/static/replay.js`, does the same).
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from html import escape
from pathlib import Path
from typing import Any, Final

from understudy.cases.limits import GAME_LIMITS, LogLimits
from understudy.cases.pairing import read_cases
from understudy.cases.rcg import GameLog, PlayModeRecord, RcgFormatError, ShowRecord, TeamRecord
from understudy.cases.rcl import ClientCommand, CommandLog
from understudy.play.fidelity import BODY_KINDS
from understudy.protocol import Command, ProtocolError, parse_command
from understudy.reuse.agreement import agree

__all__ = [
    "FORMAT",
    "MAX_COMMAND_CHARS",
    "MAX_FRAMES",
    "MAX_PLAYERS",
    "SCRIPT",
    "STYLE",
    "PlayerTrack",
    "Replay",
    "ReplayError",
    "build_replay",
    "decode",
    "embed",
    "player_assets",
    "to_dict",
    "to_json",
]

FORMAT: Final = 1
SCRIPT: Final = Path(__file__).with_name("replay.js")
"""The browser's player, one file: the service serves it, the report carries it inline."""
STYLE: Final = Path(__file__).with_name("replay.css")
MAX_FRAMES: Final = 20_000
"""The most cycles a replay holds: a match with extra time and penalties is ~8,000."""
MAX_PLAYERS: Final = 24
"""Eleven a side and a spare each: any more is not a match rcssserver plays."""
MAX_COMMAND_CHARS: Final = 200
"""What one player's commands of one cycle are cut to (a flooding client sends hundreds)."""


# what gzip raises on a truncated or corrupt file (the readers take gzip by its magic bytes)
_CORRUPT: Final = (EOFError, OSError, zlib.error)


class ReplayError(ValueError):
    """A game log a replay cannot be made of; the message names the file and the line."""


@dataclass(frozen=True, slots=True)
class PlayerTrack:
    """One player over the frames: `None` where it is not on the field.

    `commands` and `originals` are (frame, text) and (frame, text, agrees) for the frames that
    have one; `body` is the body direction, `neck` the neck angle relative to it (degrees),
    `view` the view cone's width (degrees)."""

    side: str
    unum: int
    goalie: bool
    x: tuple[float | None, ...]
    y: tuple[float | None, ...]
    body: tuple[float | None, ...]
    neck: tuple[float | None, ...]
    view: tuple[float | None, ...]
    commands: tuple[tuple[int, str], ...] = ()
    originals: tuple[tuple[int, str, bool], ...] = ()


@dataclass(frozen=True, slots=True)
class Replay:
    """A match frame by frame: `times[i]` is frame i's cycle."""

    left: str
    right: str
    times: tuple[int, ...]
    ball: tuple[tuple[float, float], ...]
    players: tuple[PlayerTrack, ...]
    modes: tuple[tuple[int, str], ...]  # (frame, play mode) where it changes
    scores: tuple[tuple[int, int, int], ...]  # (frame, left, right) where it changes

    def frame_of(self, time: int) -> int | None:
        """The frame of cycle `time`, None when the log has none."""
        for i, t in enumerate(self.times):
            if t == time:
                return i
        return None


def build_replay(
    rcg: str | Path,
    rcl: str | Path | None = None,
    originals: Iterable[tuple[str | Path, str]] = (),
    *,
    limits: LogLimits = GAME_LIMITS,
    max_frames: int = MAX_FRAMES,
    source: str | None = None,
    rcl_source: str | None = None,
) -> Replay:
    """The replay of a game log (and its command log, and puppets' aggregate logs, each with
    the name to give in errors); raises
    ReplayError at the first malformed line or past a cap (`LogTooLarge` past the log caps).
    `source`/`rcl_source` name the files in errors (an upload's own names)."""
    name = source or str(rcg)
    log = GameLog(rcg, limits=limits, source=name)
    times: list[int] = []
    ball: list[tuple[float, float]] = []
    rows: dict[tuple[str, int], list[tuple[float, float, float, float, float] | None]] = {}
    goalies: set[tuple[str, int]] = set()
    modes: list[tuple[int, str]] = []
    scores: list[tuple[int, int, int]] = []
    mode, score = "", (0, 0)
    try:
        for record in log:
            if log.errors:
                break
            if isinstance(record, PlayModeRecord):
                mode = record.mode
            elif isinstance(record, TeamRecord):
                score = (record.score_left, record.score_right)
            elif isinstance(record, ShowRecord) and record.stall == 0:
                if times and record.time <= times[-1]:
                    raise ReplayError(
                        f"{name}: line {record.line}: cycle {record.time} after {times[-1]}"
                    )
                frame = len(times)
                if frame >= max_frames:
                    raise ReplayError(
                        f"{name}: line {record.line}: more than {max_frames:,} cycles"
                        " (the replay's cap)"
                    )
                times.append(record.time)
                ball.append((record.snapshot.ball.x, record.snapshot.ball.y))
                if not modes or modes[-1][1] != mode:
                    modes.append((frame, mode))
                if not scores or scores[-1][1:] != score:
                    scores.append((frame, *score))
                on_field = {(p.side, p.unum): p for p in record.snapshot.players}
                for key, info in record.info.items():
                    if key not in rows:
                        if len(rows) >= MAX_PLAYERS:
                            raise ReplayError(
                                f"{name}: line {record.line}: more than {MAX_PLAYERS} players"
                            )
                        rows[key] = [None] * frame
                    p = on_field.get(key)
                    if p is None:
                        rows[key].append(None)
                        continue
                    if p.goalie:
                        goalies.add(key)
                    rows[key].append((p.x, p.y, p.body, p.neck, info.visible_angle))
                for track in rows.values():
                    if len(track) <= frame:
                        track.append(None)
    except RcgFormatError as e:
        raise ReplayError(str(e)) from None
    except _CORRUPT as e:
        raise ReplayError(f"{name}: truncated or corrupt file: {e}") from None
    if log.errors:
        raise ReplayError(f"malformed game log: {log.errors[0]}")
    if not times:
        raise ReplayError(f"{name}: no show frames: not a match's game log")
    teams = {"l": log.teams["l"], "r": log.teams["r"]}
    frame_of = {t: i for i, t in enumerate(times)}
    commands = (
        _commands(rcl, rcl_source or str(rcl), teams, frame_of, limits) if rcl is not None else {}
    )
    puppet = _originals(originals, frame_of, commands)
    players = []
    for key in sorted(rows, key=lambda k: (k[0] != "l", k[1])):
        track = rows[key]
        if all(r is None for r in track):
            continue  # a slot nobody played: the server logs all 22
        said = commands.get(key, {})
        x, y, body, neck, view = (
            tuple(None if r is None else r[i] for r in track) for i in range(5)
        )
        players.append(
            PlayerTrack(
                key[0],
                key[1],
                key in goalies,
                x,
                y,
                body,
                neck,
                view,
                commands=tuple((f, " ".join(said[f])[:MAX_COMMAND_CHARS]) for f in sorted(said)),
                originals=tuple(puppet.get(key, ())),
            )
        )
    return Replay(
        teams["l"], teams["r"], tuple(times), tuple(ball), tuple(players), tuple(modes),
        tuple(scores),
    )  # fmt: skip


_Commands = dict[tuple[str, int], dict[int, list[str]]]


def _commands(
    rcl: str | Path,
    name: str,
    teams: dict[str, str],
    frame_of: dict[int, int],
    limits: LogLimits,
) -> _Commands:
    side_of = {team: side for side, team in teams.items() if team}
    log = CommandLog(rcl, limits=limits, source=name)
    out: _Commands = {}
    try:
        for item in log:
            if log.errors:
                break
            if not isinstance(item, ClientCommand) or item.unum is None:
                continue
            side = side_of.get(item.team)
            frame = frame_of.get(item.time)
            if side is None or frame is None or item.command.kind in ("init", "done"):
                continue
            said = out.setdefault((side, item.unum), {}).setdefault(frame, [])
            if sum(len(s) + 1 for s in said) <= MAX_COMMAND_CHARS:
                said.append(item.text)
    except _CORRUPT as e:
        raise ReplayError(f"{name}: truncated or corrupt file: {e}") from None
    if log.errors:
        raise ReplayError(f"malformed command log: {log.errors[0]}")
    return out


def _body(texts: Sequence[str]) -> Command | None:
    for text in texts:
        try:
            cmd = parse_command(text)
        except ProtocolError:
            continue
        if cmd.kind in BODY_KINDS:
            return cmd
    return None


def _originals(
    paths: Iterable[tuple[str | Path, str]], frame_of: dict[int, int], commands: _Commands
) -> dict[tuple[str, int], list[tuple[int, str, bool]]]:
    """Each puppet's answer per see of its imitator, by the imitator's (side, number)."""
    out: dict[tuple[str, int], list[tuple[int, str, bool]]] = {}
    for path, name in paths:
        try:
            cases, summary = read_cases(path, source=name)
        except _CORRUPT as e:
            raise ReplayError(f"{name}: truncated or corrupt file: {e}") from None
        player = summary.player
        if summary.malformed_lines:
            line = summary.malformed_lines[0]
            raise ReplayError(f"{name}: line {line}: malformed (not a protocol message)")
        if player is None or player.side is None or player.unum is None:
            raise ReplayError(f"{name}: no init reply: not a puppet's aggregate log")
        key = (player.side, player.unum)
        said = commands.get(key, {})
        by_frame: dict[int, tuple[int, str, bool]] = {}
        for case in cases:
            frame = frame_of.get(case.scene.time)
            if frame is None or frame in by_frame:
                continue  # the first answer to a cycle's first see is the one scored
            own = _body(said.get(frame, ()))
            by_frame[frame] = (
                frame,
                case.action.text()[:MAX_COMMAND_CHARS],
                own is not None and agree(case.action, own),
            )
        out[key] = [by_frame[f] for f in sorted(by_frame)]
    return out


def _cm(v: float | None) -> int | None:
    return None if v is None else round(v * 100)


def _deg(v: float | None) -> int | None:
    return None if v is None else round(v)


def _deltas(values: Sequence[int | None]) -> list[int]:
    """Differences from the value before; a missing value repeats the last one (delta 0)."""
    out, last = [], 0
    for v in values:
        if v is None:
            out.append(0)
            continue
        out.append(v - last)
        last = v
    return out


def _absent(values: Sequence[object | None]) -> list[list[int]]:
    """The [first, end) frame ranges where a value is missing."""
    runs: list[list[int]] = []
    for i, v in enumerate(values):
        if v is None:
            if runs and runs[-1][1] == i:
                runs[-1][1] = i + 1
            else:
                runs.append([i, i + 1])
    return runs


def _changes(values: Sequence[int | None]) -> list[list[int]]:
    """[frame, value] where the value changes (a missing one kept as the last)."""
    out: list[list[int]] = []
    for i, v in enumerate(values):
        if v is not None and (not out or out[-1][1] != v):
            out.append([i, v])
    return out


def to_dict(replay: Replay) -> dict[str, Any]:
    """The replay as compact JSON values: integer centimetres and degrees, delta-coded; each
    distinct command text once (`texts`), a player's commands as flat (frame delta, text index)
    pairs and its original's as (frame delta, text index, agrees) triples."""
    texts: dict[str, int] = {}

    def text(t: str) -> int:
        return texts.setdefault(t, len(texts))

    players = []
    for p in replay.players:
        commands: list[int] = []
        last = 0
        for f, t in p.commands:
            commands += [f - last, text(t)]
            last = f
        originals: list[int] = []
        last = 0
        for f, t, a in p.originals:
            originals += [f - last, text(t), int(a)]
            last = f
        players.append(
            {
                "s": p.side,
                "n": p.unum,
                "g": int(p.goalie),
                "off": _absent(p.x),
                "x": _deltas([_cm(v) for v in p.x]),
                "y": _deltas([_cm(v) for v in p.y]),
                "b": _deltas([_deg(v) for v in p.body]),
                "h": _changes([_deg(v) for v in p.neck]),
                "w": _changes([_deg(v) for v in p.view]),
                "c": commands,
                "o": originals,
            }
        )
    return {
        "format": FORMAT,
        "teams": [replay.left, replay.right],
        "t": _deltas(list(replay.times)),
        "bx": _deltas([_cm(x) for x, _ in replay.ball]),
        "by": _deltas([_cm(y) for _, y in replay.ball]),
        "modes": [list(m) for m in replay.modes],
        "scores": [list(s) for s in replay.scores],
        "texts": list(texts),
        "players": players,
    }


def to_json(replay: Replay) -> str:
    """The replay's compact JSON text (`to_dict`, no spaces)."""
    return json.dumps(to_dict(replay), separators=(",", ":"), ensure_ascii=False)


def _undelta(deltas: Sequence[int]) -> list[int]:
    out, total = [], 0
    for d in deltas:
        total += d
        out.append(total)
    return out


def _unchange(changes: Sequence[Sequence[int]], n: int) -> list[int | None]:
    out: list[int | None] = [None] * n
    value: int | None = None
    at = 0
    for i in range(n):
        while at < len(changes) and changes[at][0] == i:
            value = changes[at][1]
            at += 1
        out[i] = value
    return out


def _keep(
    values: Sequence[int] | Sequence[int | None], off: list[bool], scale: float
) -> tuple[float | None, ...]:
    return tuple(None if o or v is None else v / scale for v, o in zip(values, off, strict=True))


def decode(data: dict[str, Any]) -> Replay:
    """A replay read back from `to_dict`'s values, at their resolution (cm, degrees)."""
    if data.get("format") != FORMAT:
        raise ReplayError(f"replay format {data.get('format')!r}, not {FORMAT}")
    times = _undelta(data["t"])
    n = len(times)
    bx, by = _undelta(data["bx"]), _undelta(data["by"])
    texts = data["texts"]
    players = []
    for p in data["players"]:
        off = [False] * n
        for a, b in p["off"]:
            off[a:b] = [True] * (b - a)

        players.append(
            PlayerTrack(
                p["s"],
                p["n"],
                bool(p["g"]),
                _keep(_undelta(p["x"]), off, 100),
                _keep(_undelta(p["y"]), off, 100),
                _keep(_undelta(p["b"]), off, 1),
                _keep(_unchange(p["h"], n), off, 1),
                _keep(_unchange(p["w"], n), off, 1),
                tuple(zip(_undelta(p["c"][0::2]), (texts[i] for i in p["c"][1::2]), strict=True)),
                tuple(
                    zip(
                        _undelta(p["o"][0::3]),
                        (texts[i] for i in p["o"][1::3]),
                        (bool(a) for a in p["o"][2::3]),
                        strict=True,
                    )
                ),
            )
        )
    return Replay(
        data["teams"][0],
        data["teams"][1],
        tuple(times),
        tuple((x / 100, y / 100) for x, y in zip(bx, by, strict=True)),
        tuple(players),
        tuple((f, m) for f, m in data["modes"]),
        tuple((f, a, b) for f, a, b in data["scores"]),
    )


def _inline(text: str) -> str:
    """Text safe inside a <script> or <style> element: nothing in it can close the element."""
    return text.replace("</", "<\\/")


def player_assets() -> str:
    """The player's style and script, inline, for a page that opens from disk (once a page)."""
    return (
        f"<style>{_inline(STYLE.read_text(encoding='utf-8'))}</style>"
        f"<script>{_inline(SCRIPT.read_text(encoding='utf-8'))}</script>"
    )


def embed(replays: Sequence[tuple[str, Replay]], key: str) -> str:
    """One player for `replays` (label, replay) side by side, their JSON inline: the HTML of a
    page that carries `player_assets()`. `key` makes its elements' ids unique on the page."""
    parts = []
    for i, (label, replay) in enumerate(replays):
        # JSON's "<" only sits in strings, where \u003c reads back the same
        data = to_json(replay).replace("<", "\\u003c")
        parts.append(
            f'<script type="application/json" id="replay-{escape(key)}-{i}">{data}</script>'
            f'<div data-inline="replay-{escape(key)}-{i}" data-label="{escape(label)}">'
            "loading the replay…</div>"
        )
    return f'<div class="replay-group" id="replay-{escape(key)}">{"".join(parts)}</div>'
