"""The server's game logs, written by the pitch: the `.rcg` (ULG6 text) and the `.rcl`.

As rcssserver 19 writes them by default (`game_log_version 6`, text logging on):

- the game log opens with `ULG6`, the `server_param`, `player_param` and `player_type` lines,
  then after every simulator step, unless the match is before its kick-off (time_over: once),
  a `(playmode T mode)` line when the play mode changed, a `(team T left right sl sr)` line
  when a name or the score did, and the `(show T ...)` frame: the ball, then all 22 player
  slots (left 1..11, right 1..11; a slot nobody plays is logged disabled, off the pitch).
  The server quantises positions and velocities to 0.0001 m and angles to 0.001° and prints
  numbers as C++ prints a double (`%g`). At the end `(msg T 1 "(result ...)")` and a last
  `team` line.
- the command log has one `T,S<TAB>Recv Team_unum: text` line per datagram a player sent and
  one `T,S<TAB>(referee mode)` line per referee decision, stamped with the step after which it
  came: time T and S, the steps since the clock last moved (before kick-off, goal pauses).
- both are written as `incomplete.rcg` / `incomplete.rcl` and renamed at the end to
  `YYYYmmddHHMMSS-Left_sl-vs-Right_sr.rcg` (`.rcl`), the start time's local date.

Bounded cost: a step's lines are joined and written with one call per file, then flushed, so a
killed pitch leaves `incomplete.*` holding every whole step before it (a readable prefix).

One deliberate difference in the numbers, not the shape: by default the pitch prints
positions, velocities and angles exactly (the shortest text of each double), because its game
log is also the record `logs from-game` rebuilds the players' sees from, and at the server's
precision about one see value in 200 lands on the other side of a rounding step (the body
angle's 0.0005° moves a direction across a whole degree). `exact=False` quantises as the server.

Where the pitch differs from rcssserver the log says what the pitch did, with two choices: the
pitch kicks off at the end of a stalled step, where rcssserver kicks off between steps, so that
step logs no frame (as in rcssserver, the first frame after a kick-off is time + 1); and the
pitch keeps only the direction an arm points in (`World`), so the logged arm target is a point
`ARM_REACH` metres along it, from which the direction reads back within 1e-6°.
"""

from __future__ import annotations

import math
import os
import re
import time as clock
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Final, TextIO

from understudy.pitch.params import (
    LOGGER_VERSION,
    PlayerParams,
    PlayerType,
    ServerParams,
    player_param_message,
    player_type_message,
    server_param_message,
)
from understudy.pitch.vision import quantize, view_angle
from understudy.pitch.world import Body, World
from understudy.soccer.field import PITCH_HALF_WIDTH

__all__ = [
    "ARM_REACH",
    "COUNT_NAMES",
    "GOALIE",
    "KICK",
    "MAX_UNUM",
    "STAND",
    "TACKLE",
    "GameLogWriter",
    "Label",
    "log_name",
    "player_flags",
    "rcg_playmode",
    "show_line",
    "team_line",
]

RCG_HEADER: Final = "ULG6"
MSG_BOARD: Final = 1
MAX_UNUM: Final = 11
ARM_REACH: Final = 100.0
"""Metres along the arm's direction to the logged arm target (the pitch keeps no distance)."""
_PREC: Final = 0.0001  # rcssserver's PREC (m) and DPREC (degrees) for the show lines
_DPREC: Final = 0.001
_INCOMPLETE: Final = "incomplete"
_DATE: Final = "%Y%m%d%H%M%S-"
_RESULT_DATE: Final = "%Y%m%d%H%M"
_GOAL: Final = re.compile(r"(goal_[lr])_\d+")
_WHOLE: Final = re.compile(r"(?<=\d)\.0(?=[ )])")  # the `.0` repr gives a whole number

# rcssserver's player state bits (types.h), and the order of a show entry's command counts: the
# game log reader (`understudy.cases.rcg`) reads them with these
STAND: Final = 0x1
KICK: Final = 0x2
GOALIE: Final = 0x8
BALL_COLLIDE: Final = 0x400
PLAYER_COLLIDE: Final = 0x800
TACKLE: Final = 0x1000
COUNT_NAMES: Final = (
    "kick",
    "dash",
    "turn",
    "catch",
    "move",
    "turn_neck",
    "change_view",
    "say",
    "tackle",
    "pointto",
    "attentionto",
    "change_focus",
)


@dataclass(frozen=True, slots=True)
class Label:
    """A step as the `.rcl` stamps it: simulator time and the stalled steps at that time."""

    time: int
    stoppage: int

    def __str__(self) -> str:
        return f"{self.time},{self.stoppage}"


def _q(v: float, q: float = _PREC) -> str:
    return f"{quantize(v, q):g}"


def _exact(v: float) -> str:
    """The shortest text that reads back as the same double, without a trailing `.0`."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def _numbers(exact: bool) -> tuple[Callable[[float], str], Callable[[float], str]]:
    """How a show line prints distances and angles: as the server (0.0001 m, 0.001°) or exact."""
    if exact:
        return _exact, _exact
    return _q, lambda v: _q(v, _DPREC)


def rcg_playmode(mode: str) -> str:
    """The play mode as the game log names it: a goal without its count.

    >>> rcg_playmode('goal_l_2'), rcg_playmode('kick_off_r')
    ('goal_l', 'kick_off_r')
    """
    m = _GOAL.fullmatch(mode)
    return m.group(1) if m else mode


def player_flags(b: Body) -> int:
    """rcssserver's state bits of a player on the pitch after a step."""
    flags = STAND
    if b.goalie:
        flags |= GOALIE
    if b.tackle_cycles > 0:
        flags |= TACKLE
    elif b.kicked:
        flags |= KICK
    if "ball" in b.collided:
        flags |= BALL_COLLIDE
    if "player" in b.collided:
        flags |= PLAYER_COLLIDE
    return flags


def _player(side: str, unum: int, b: Body, visible_angle: float, exact: bool) -> str:
    """One slot of a show line: `((l 3) type flags x y vx vy body neck [tx ty] (v ..) ...)`,
    `tx ty` the arm's target when it points."""
    arm: tuple[float, ...] = ()
    if b.pointing is not None:
        th = math.radians(b.pointing)
        arm = (b.x + ARM_REACH * math.cos(th), b.y + ARM_REACH * math.sin(th))
    if exact:
        # repr: the shortest exact text (show_line strips the `.0` of whole numbers)
        state = f"{b.x!r} {b.y!r} {b.vx!r} {b.vy!r} {b.body!r} {b.neck!r}"
        state += "".join(f" {v!r}" for v in arm)
    else:
        m, a = _numbers(False)
        state = " ".join([*map(m, (b.x, b.y, b.vx, b.vy)), a(b.body), a(b.neck), *map(m, arm)])
    return (
        f" (({side} {unum}) {b.type.id} {player_flags(b):#x} {state}{_view(b, visible_angle)}"
        f" (s {b.stamina:g} {b.effort:g} {b.recovery:g} {b.capacity:g})"
        f" (c {_counts(b)}))"
    )


def _view(b: Body, visible_angle: float) -> str:
    return _view_text(b.view.width, b.view.quality, int(b.version), visible_angle)


@lru_cache(maxsize=64)
def _view_text(width: str, quality: str, version: int, visible_angle: float) -> str:
    angle = view_angle(width, version, visible_angle)
    return f" (v {'h' if quality == 'high' else 'l'} {_q(angle, _DPREC)}) (fp 0 0)"


def _counts(b: Body) -> str:
    c = b.counts
    return " ".join([str(c.get(k, 0)) for k in COUNT_NAMES])  # .get: no Counter.__missing__ call


def _off_field(side: str, unum: int, b: Body | None, sp: ServerParams, exact: bool) -> str:
    """A slot nobody plays, or a player that left: disabled, as rcssserver logs it, off the
    pitch below the near touch line by number (a player that left keeps its type and counts)."""
    m, _ = _numbers(exact)
    x, y = (-3.0 if side == "l" else 3.0) * unum, -PITCH_HALF_WIDTH - 3.0
    head = f" (({side} {unum}) {b.type.id if b is not None else 0} 0 {m(x)} {m(y)} 0 0 0 0"
    if b is not None:
        stamina = f"{b.stamina:g} {b.effort:g} {b.recovery:g} {b.capacity:g}"
        return f"{head}{_view(b, sp.num('visible_angle'))} (s {stamina}) (c {_counts(b)}))"
    return _empty_slot(
        head,
        sp.num("visible_angle"),
        (sp.num("stamina_max"), sp.num("effort_init"), 1.0, sp.num("stamina_capacity")),
    )


@lru_cache(maxsize=256)
def _empty_slot(head: str, visible_angle: float, stamina: tuple[float, ...]) -> str:
    counts = " ".join("0" for _ in COUNT_NAMES)
    return (
        f"{head} (v h {_q(visible_angle, _DPREC)}) (fp 0 0)"
        f" (s {' '.join(f'{v:g}' for v in stamina)}) (c {counts}))"
    )


def show_line(
    world: World,
    departed: Mapping[tuple[str, int], Body] | None = None,
    *,
    exact: bool = True,
) -> str:
    """The `(show T ...)` frame of the world as it is (no newline).

    `departed` are players that left (`bye`): logged disabled, keeping their type and counts.
    `exact` prints positions, velocities and angles so that they read back as the very doubles
    the pitch holds; without it they are quantised as the server's (0.0001 m, 0.001°).
    """
    sp = world.params
    visible = sp.num("visible_angle")
    bx, by, bvx, bvy = world.ball
    m, _ = _numbers(exact)
    ball = f"{bx!r} {by!r} {bvx!r} {bvy!r}" if exact else " ".join(map(m, world.ball))
    out = [f"(show {world.time} ((b) {ball})"]
    gone = departed or {}
    for side in ("l", "r"):
        for unum in range(1, MAX_UNUM + 1):
            b = world.players.get((side, unum))
            if b is not None:
                out.append(_player(side, unum, b, visible, exact))
            else:
                out.append(_off_field(side, unum, gone.get((side, unum)), sp, exact))
    out.append(")")
    line = "".join(out)
    return _WHOLE.sub("", line) if exact else line


def _names_score(world: World) -> tuple[str, str, int, int]:
    left, right = (world.teams[s] or "null" for s in ("l", "r"))
    return left, right, world.score["l"], world.score["r"]


def team_line(world: World) -> str:
    """`(team T left right score_l score_r)`; a side nobody took is `null`."""
    left, right, sl, sr = _names_score(world)
    return f"(team {world.time} {left} {right} {sl} {sr})"


def _team_score(world: World) -> str:
    parts = []
    for side in ("l", "r"):
        name = world.teams[side]
        parts.append("null" if name is None else f"{name}_{world.score[side]}")
    return "-vs-".join(parts)


def log_name(world: World, started: float, suffix: str) -> str:
    """The name rcssserver gives a finished log: `20260101120000-TeamA_1-vs-TeamB_0.rcg`."""
    return clock.strftime(_DATE, clock.localtime(started)) + _team_score(world) + suffix


class GameLogWriter:
    """The `.rcg` and `.rcl` of one match in `folder`; `cycle(world)` after each step,
    `received(...)` for each datagram a player sent, `close(world)` at the end. `exact` (the
    default) logs the state losslessly, `exact=False` quantised as the server does."""

    def __init__(
        self,
        folder: str | Path,
        params: ServerParams,
        player_params: PlayerParams,
        types: Sequence[PlayerType],
        *,
        started: float | None = None,
        exact: bool = True,
    ) -> None:
        self.folder = Path(folder)
        self.exact = exact
        self.folder.mkdir(parents=True, exist_ok=True)
        self.started = clock.time() if started is None else started
        self.rcg_path = self.folder / f"{_INCOMPLETE}.rcg"
        self.rcl_path = self.folder / f"{_INCOMPLETE}.rcl"
        self._rcg: TextIO | None = self.rcg_path.open("w")
        self._rcl: TextIO | None = self.rcl_path.open("w")
        self.label = Label(0, 0)  # before the first step, as rcssserver stamps it
        self._previous = self.label
        self._mode_before = "before_kick_off"  # the play mode the next step begins in
        self._logged_mode: str | None = None
        self._logged_team: tuple[str, str, int, int] | None = None
        self._wrote_time_over = False
        self._pending: list[str] = []  # rcl lines since the last flush
        self.departed: dict[tuple[str, int], Body] = {}
        head = [
            RCG_HEADER,
            server_param_message(params, LOGGER_VERSION),
            player_param_message(player_params, LOGGER_VERSION),
            *(player_type_message(t, LOGGER_VERSION) for t in types),
        ]
        self._rcg.write("\n".join(head) + "\n")
        self._rcg.flush()

    def received(self, team: str, unum: int, text: str) -> None:
        """A datagram from player `unum` of `team`, as the server received it."""
        if self._rcl is not None:
            self._pending.append(f"{self.label}\tRecv {team}_{unum}: {text}\n")

    def left(self, body: Body) -> None:
        """A player said bye: its slot is logged disabled from now on."""
        self.departed[(body.side, body.unum)] = body

    def cycle(self, world: World) -> None:
        """After `world.step()`: the step's referee decisions, its frame, then a flush."""
        if self._rcg is None or self._rcl is None:
            return
        label = self.label
        stoppage = label.stoppage + 1 if world.time == label.time else 0
        self._previous, self.label = label, Label(world.time, stoppage)
        for t, mode in world.referee:
            # a decision a command caused (a set play taken) is stamped with the step the
            # command came after, as rcssserver stamps it on receipt
            at = self.label if t == self.label.time else self._previous
            self._pending.append(f"{at}\t(referee {mode})\n")
        lines: list[str] = []
        began, mode = self._mode_before, world.play_mode
        self._mode_before = mode
        in_play = "before_kick_off" not in (began, mode)
        if in_play and (mode != "time_over" or not self._wrote_time_over):
            self._wrote_time_over = mode == "time_over"
            lines = self._frame(world)
        if lines:
            self._rcg.write("".join(lines))
            self._rcg.flush()
        if self._pending:
            self._rcl.write("".join(self._pending))
            self._rcl.flush()
            self._pending = []

    def _frame(self, world: World) -> list[str]:
        out = []
        mode = rcg_playmode(world.play_mode)
        if mode != self._logged_mode:
            self._logged_mode = mode
            out.append(f"(playmode {world.time} {mode})\n")
        team = _names_score(world)
        if team != self._logged_team:
            self._logged_team = team
            out.append(team_line(world) + "\n")
        out.append(show_line(world, self.departed, exact=self.exact) + "\n")
        return out

    def close(self, world: World) -> tuple[Path, Path]:
        """The result message and the last team line, then both logs renamed; their paths."""
        if self._rcg is None or self._rcl is None:
            return self.rcg_path, self.rcl_path
        result = clock.strftime(_RESULT_DATE, clock.localtime(self.started))
        msg = f"(result {result} {_team_score(world)})"
        self._rcg.write(f'(msg {world.time} {MSG_BOARD} "{msg}")\n{team_line(world)}\n')
        self._rcl.write("".join(self._pending))
        self._pending = []
        self._rcg.close()
        self._rcl.close()
        self._rcg = self._rcl = None
        rcg = self.folder / log_name(world, self.started, ".rcg")
        rcl = self.folder / log_name(world, self.started, ".rcl")
        os.replace(self.rcg_path, rcg)
        os.replace(self.rcl_path, rcl)
        self.rcg_path, self.rcl_path = rcg, rcl
        return rcg, rcl
