"""rcssserver's text game log (`.rcg`, ULG4, ULG5, ULG6; gzip allowed), streamed.

The server writes a header line (`ULG5`), its `server_param`, `player_param` and `player_type`
messages, then for every cycle a `(show T ...)` frame (ball and players: position, velocity,
body and neck angles quantised to 0.0001 m / 0.001°, view mode, stamina and command counters)
and `(playmode T mode)`, `(team T left right sl sr)` and `(msg T board "text")` records when
they change. ULG4 lacks the stamina capacity, ULG6 adds the focus point `(fp d a)`; all three are
read by one grammar. During a goal pause the server logs a frame per stalled cycle with the same
T; before kick-off and during the half-time pause it logs none.

`GameLog` yields typed records; a malformed line is collected in `errors` (with its line number)
and skipped. `read_snapshots` is the vision's view: every distinct time's first frame.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from understudy.cases.limits import GAME_LIMITS, LogLimits, note_malformed, read_lines
from understudy.pitch.game_log import COUNT_NAMES, GOALIE, KICK, TACKLE
from understudy.pitch.vision import BallState, PlayerState, Snapshot, ViewMode
from understudy.protocol import ProtocolError, parse_message
from understudy.protocol.messages import PlayerParam, PlayerType, ServerParam

__all__ = [
    "SUPPORTED_VERSIONS",
    "GameLog",
    "MsgRecord",
    "ParamsRecord",
    "PlayModeRecord",
    "PlayerInfo",
    "RcgFormatError",
    "ShowRecord",
    "TeamRecord",
    "read_snapshots",
]

SUPPORTED_VERSIONS: Final = (4, 5, 6)

_BALL: Final = re.compile(r"\(\(b\) (\S+) (\S+) (\S+) (\S+)\)")
_PLAYER_START: Final = re.compile(r"\(\((l|r) (\d+)\)")
_GROUP: Final = re.compile(r"\((\w+)((?: [^()\s]+)*)\)")
_TEAM: Final = re.compile(r"\(team (\d+) (\S+) (\S+) (\d+) (\d+)")
_PLAYMODE: Final = re.compile(r"\(playmode (\d+) (\S+)\)")
_MSG: Final = re.compile(r'\(msg (\d+) (\d+) "(.*)"\)\s*$')

_WIDTHS: Final = {"narrow": 0.5, "normal": 1.0, "wide": 2.0}


class RcgFormatError(ValueError):
    """A game log this reader cannot read at all (missing or unsupported header)."""


@dataclass(frozen=True, slots=True)
class ParamsRecord:
    """`server_param`, `player_param` or one `player_type`, as the protocol parses them."""

    line: int
    params: ServerParam | PlayerParam | PlayerType


@dataclass(frozen=True, slots=True)
class PlayModeRecord:
    line: int
    time: int
    mode: str


@dataclass(frozen=True, slots=True)
class TeamRecord:
    line: int
    time: int
    left: str
    right: str
    score_left: int
    score_right: int


@dataclass(frozen=True, slots=True)
class MsgRecord:
    line: int
    time: int
    board: int
    text: str


@dataclass(frozen=True, slots=True)
class PlayerInfo:
    """What a frame tells about a player beyond the vision's state."""

    type_id: int
    state: int
    view: ViewMode
    visible_angle: float
    stamina: float | None = None
    effort: float | None = None
    recovery: float | None = None
    capacity: float | None = None
    counts: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class ShowRecord:
    """One frame: the vision's snapshot plus each player's record, keyed by (side, unum).

    `stall` numbers the frames logged for the same time (0 for the first).
    """

    line: int
    time: int
    stall: int
    snapshot: Snapshot
    info: dict[tuple[str, int], PlayerInfo]


Record = ParamsRecord | PlayModeRecord | TeamRecord | MsgRecord | ShowRecord


def _view(quality: str, angle: float, visible_angle: float) -> ViewMode:
    ratio = angle / visible_angle if visible_angle > 0 else 1.0
    width = min(_WIDTHS, key=lambda w: abs(_WIDTHS[w] - ratio))
    return ViewMode(width, "high" if quality == "h" else "low")


@dataclass
class GameLog:
    """Streams a text game log's records; learns its `version`, teams and parameters on the way.

    `visible_angle` is the normal view cone the server announced (its server_param), used to
    name each frame's view width.
    """

    path: str | Path
    version: int | None = None
    errors: list[ProtocolError] = field(default_factory=list)
    teams: dict[str, str] = field(default_factory=lambda: {"l": "", "r": ""})
    visible_angle: float = 90.0
    limits: LogLimits = GAME_LIMITS
    source: str | None = None  # names the file in errors (default: its path)

    def __iter__(self) -> Iterator[Record]:
        source = str(self.path) if self.source is None else self.source
        last_time = -1
        stall = 0
        lines = read_lines(self.path, self.limits, source=source)
        header = next(lines, (1, ""))[1].strip()
        m = re.fullmatch(r"ULG(\d+)", header)
        if m is None:
            raise RcgFormatError(
                f"{source}: line 1: not a text game log (header "
                f"{header[:20]!r}; binary .rcg are not supported)"
            )
        self.version = int(m.group(1))
        if self.version not in SUPPORTED_VERSIONS:
            raise RcgFormatError(
                f"{source}: line 1: ULG{self.version} is not supported "
                f"(text ULG{', ULG'.join(map(str, SUPPORTED_VERSIONS))})"
            )
        for number, raw in lines:
            line = raw.strip()
            if not line:
                continue
            try:
                record = self._record(line, number)
            except ProtocolError as e:
                note_malformed(self.errors, e.located(source=source, line=number), self.limits)
                continue
            except ValueError as e:
                error = ProtocolError(str(e), line, 0, source=source, line=number)
                note_malformed(self.errors, error, self.limits)
                continue
            if record is None:
                continue
            if isinstance(record, ShowRecord):
                stall = stall + 1 if record.time == last_time else 0
                last_time = record.time
                if stall:
                    record = ShowRecord(
                        record.line, record.time, stall, record.snapshot, record.info
                    )
            yield record

    def _record(self, line: str, number: int) -> Record | None:
        if line.startswith("(show "):
            return self._show(line, number)
        if line.startswith(("(server_param", "(player_param", "(player_type")):
            msg = parse_message(line)
            if not isinstance(msg, ServerParam | PlayerParam | PlayerType):
                raise ProtocolError("unreadable parameter record", line, 0)
            if isinstance(msg, ServerParam):
                self.visible_angle = msg.number("visible_angle", self.visible_angle)
            return ParamsRecord(number, msg)
        if line.startswith("(playmode "):
            m = _PLAYMODE.match(line)
            if m is None:
                raise ProtocolError("malformed playmode record", line, 0)
            return PlayModeRecord(number, int(m.group(1)), m.group(2))
        if line.startswith("(team "):
            t = _TEAM.match(line)
            if t is None:
                raise ProtocolError("malformed team record", line, 0)
            left, right = (n if n != "null" else "" for n in (t.group(2), t.group(3)))
            self.teams = {"l": left, "r": right}
            return TeamRecord(
                number, int(t.group(1)), left, right, int(t.group(4)), int(t.group(5))
            )
        if line.startswith("(msg "):
            g = _MSG.match(line)
            if g is None:
                raise ProtocolError("malformed msg record", line, 0)
            return MsgRecord(number, int(g.group(1)), int(g.group(2)), g.group(3))
        if line.startswith(("(team_graphic", "(draw")):
            return None
        raise ProtocolError("unknown record", line, 0)

    def _show(self, line: str, number: int) -> ShowRecord:
        head = line.split(maxsplit=2)
        if len(head) < 3 or not head[1].isdigit():
            raise ProtocolError("show record without a time", line, 0)
        time = int(head[1])
        b = _BALL.search(line)
        if b is None:
            raise ProtocolError("show record without the ball", line, 0)
        ball = BallState(*(float(v) for v in b.groups()))
        starts = list(_PLAYER_START.finditer(line))
        players: list[PlayerState] = []
        info: dict[tuple[str, int], PlayerInfo] = {}
        for i, s in enumerate(starts):
            end = starts[i + 1].start() if i + 1 < len(starts) else len(line)
            state, extra = self._player(line, s, end)
            if state is not None:
                players.append(state)
            info[(s.group(1), int(s.group(2)))] = extra
        return ShowRecord(number, time, 0, Snapshot(time, ball, tuple(players)), info)

    def _player(
        self, line: str, start: re.Match[str], end: int
    ) -> tuple[PlayerState | None, PlayerInfo]:
        side, unum = start.group(1), int(start.group(2))
        body = line[start.end() : end]
        paren = body.find("(")
        nums = (body if paren < 0 else body[:paren]).split()
        if len(nums) < 2:
            raise ProtocolError(f"player {side} {unum}: no type and state", line, start.start())
        type_id, flags = int(nums[0]), int(nums[1], 0)
        groups = {g.group(1): g.group(2).split() for g in _GROUP.finditer(body)}
        v = groups.get("v", ["h", str(self.visible_angle)])
        view_angle = float(v[1])
        s = [float(x) for x in groups.get("s", [])]
        counts = {n: int(c) for n, c in zip(COUNT_NAMES, groups.get("c", []), strict=False)}
        stamina: list[float | None] = [*s, None, None, None, None]
        extra = PlayerInfo(
            type_id,
            flags,
            _view(v[0], view_angle, self.visible_angle),
            view_angle,
            stamina[0],
            stamina[1],
            stamina[2],
            stamina[3],
            counts=counts,
        )
        if flags == 0:
            return None, extra  # not on the field
        if len(nums) < 8:
            raise ProtocolError(
                f"player {side} {unum}: needs x y vx vy body neck", line, start.start()
            )
        x, y, vx, vy, body_dir, neck = (float(n) for n in nums[2:8])
        pointing = None
        if len(nums) >= 10:
            # rcssserver logs where the arm points: that point on the field (serializePlayerArm)
            tx, ty = float(nums[8]), float(nums[9])
            pointing = math.degrees(math.atan2(ty - y, tx - x))
        action = "t" if flags & TACKLE else "k" if flags & KICK else None
        return PlayerState(
            side,
            unum,
            self.teams[side],
            x,
            y,
            vx,
            vy,
            body_dir,
            neck,
            goalie=bool(flags & GOALIE),
            pointing=pointing,
            action=action,
        ), extra


def read_snapshots(path: str | Path) -> Iterator[Snapshot]:
    """Every distinct frame of a text game log, in time order (a stalled time's first frame)."""
    for record in GameLog(path):
        if isinstance(record, ShowRecord) and record.stall == 0:
            yield record.snapshot
