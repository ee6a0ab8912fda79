"""Player logs rebuilt from a match's game record (`.rcg`) and command log (`.rcl`).

Nobody recorded what the players of a logged match saw; the server's own records hold every
object's state each cycle and every command each player sent. Replaying each recorded state
through the pitch's vision (`understudy.pitch.vision.see_message`) on the server's see schedule, and
interleaving the player's commands from the `.rcl`, gives one `.lsf` per player that the rest of
the pipeline (summary, pairing, import, evaluate) reads like a recorded one.

The schedule, as rcssserver (protocol < 18) runs it: the simulator steps every `simulator_step`
ms (100), sending every player its `sense_body` right after the step; every quarter of
`send_step` (37.5 ms, on the server's 10 ms timer: 40, 80, 120, 150, 190, ... ms in each 300 ms
period) it offers each player a see, and a player takes every `n`-th offer (n = 4 for a normal,
2 for a narrow, 8 for a wide view, halved in low quality), counting from its connection. So a
normal view sees in 2 of every 3 cycles; which two depends on the 10 ms slot in which the
player's `init` arrived, which the `.rcl` (stamped per cycle) does not tell. By default the most
probable slot of the connection cycle is taken; `arrivals` (or `fit_arrival` against a recorded
log) fixes it. From protocol 18 a synchronous see follows every `n`-th step (n = 1, 2, 3).

Cycles are counted as the server counts them: stalled cycles (before kick-off, goal and half-time
pauses: `T,S` in the `.rcl`) are steps too. The `.rcg` holds a frame per stalled cycle only during
goal pauses; before the first one the state comes from the players' `move` commands with the
`turn`s of the `.rcl` applied, noise-free, and in the half-time pause from the frames either side
of it (`game_steps`).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Final

from understudy.cases.lsf import LsfWriter
from understudy.cases.rcg import GameLog, ParamsRecord, PlayerInfo, PlayModeRecord, ShowRecord
from understudy.cases.rcl import ClientCommand, CommandLog, RefereeDecision
from understudy.pitch.params import (
    PlayerParams,
    PlayerType,
    ServerParams,
    player_param_message,
    player_type_message,
    server_param_message,
)
from understudy.pitch.see_timer import TIMER_MS, SeeTimer, see_interval
from understudy.pitch.sensors import change_player_type_message, referee_message, sense_body_message
from understudy.pitch.vision import (
    BallState,
    PlayerState,
    Snapshot,
    ViewMode,
    VisionParams,
    see_message,
)
from understudy.pitch.world import KICK_OFF_CLEAR_DISTANCE, Body, CommandRefused, World
from understudy.protocol import BODY_KINDS, ProtocolError
from understudy.protocol.messages import ParamValue, PlayerParam, ServerParam
from understudy.protocol.messages import PlayerType as PlayerTypeMessage
from understudy.soccer.angles import norm_deg

__all__ = [
    "GameParams",
    "PlayerLog",
    "SeeClock",
    "Step",
    "connections",
    "fit_arrival",
    "fit_arrivals",
    "from_game",
    "game_steps",
    "schedules",
]


@dataclass(frozen=True, slots=True)
class GameParams:
    """What the game record says about the server: its parameters and player types."""

    server: dict[str, ParamValue] = field(default_factory=dict)
    player: dict[str, ParamValue] = field(default_factory=dict)
    types: tuple[dict[str, ParamValue], ...] = ()

    def number(self, name: str, default: float) -> float:
        v = self.server.get(name, default)
        return v if isinstance(v, float) else default

    def vision(self, version: int) -> VisionParams:
        """The vision constants this server used for a client of `version`."""
        return VisionParams.for_version(
            version,
            quantize_step=self.number("quantize_step", 0.1),
            quantize_step_l=self.number("quantize_step_l", 0.01),
            visible_angle=self.number("visible_angle", 90.0),
            visible_distance=self.number("visible_distance", 3.0),
        )

    def server_params(self) -> ServerParams:
        return ServerParams(**_known(self.server, ServerParams()))

    def player_params(self) -> PlayerParams:
        return PlayerParams(**_known(self.player, PlayerParams()))

    def player_types(self) -> list[PlayerType]:
        """The logged player types (a record lacking a field this version needs is left out)."""
        names = {f.name for f in fields(PlayerType)}
        out = []
        for t in self.types:
            try:
                pt = PlayerType(
                    **{
                        k: (int(v) if k == "id" else v)  # type: ignore[arg-type]
                        for k, v in t.items()
                        if k in names
                    }
                )
            except TypeError:
                continue
            out.append(pt)
        return out

    def init_messages(self, version: int) -> list[str]:
        """server_param, player_param and player_type messages as sent to a `version` client."""
        out = [
            server_param_message(self.server_params(), version),
            player_param_message(self.player_params(), version),
        ]
        return out + [player_type_message(pt, version) for pt in self.player_types()]


def _known(
    values: dict[str, ParamValue], table: ServerParams | PlayerParams
) -> dict[str, ParamValue]:
    out: dict[str, ParamValue] = {}
    for k, v in values.items():
        if k not in table:
            continue
        default = table[k]
        if isinstance(default, int) and isinstance(v, float) and v.is_integer():
            out[k] = int(v)
        elif isinstance(default, str) == isinstance(v, str):
            out[k] = v
    return out


@dataclass(frozen=True, slots=True)
class Step:
    """One simulator step: its label (time, stoppage), its global index, the state after it
    (`frame` False when carried from an earlier frame), the referee's decisions in it and the
    commands received after it."""

    time: int
    stoppage: int
    index: int
    snapshot: Snapshot | None
    info: dict[tuple[str, int], PlayerInfo]
    frame: bool
    referee: tuple[str, ...]
    commands: tuple[ClientCommand, ...]


def _blocks(
    items: Iterable[ShowRecord | ClientCommand | RefereeDecision],
) -> Iterator[tuple[int, list[ShowRecord | ClientCommand | RefereeDecision]]]:
    block: list[ShowRecord | ClientCommand | RefereeDecision] = []
    current: int | None = None
    for item in items:
        if current is not None and item.time != current:
            yield current, block
            block = []
        current = item.time
        block.append(item)
    if current is not None:
        yield current, block


def _merge(
    rcg: Iterator[ShowRecord], rcl: Iterator[ClientCommand | RefereeDecision]
) -> Iterator[ShowRecord | ClientCommand | RefereeDecision]:
    """Both streams in time order; at equal times the frames first."""
    a, b = next(rcg, None), next(rcl, None)
    while a is not None or b is not None:
        if b is None or (a is not None and a.time <= b.time):
            assert a is not None
            yield a
            a = next(rcg, None)
        else:
            yield b
            b = next(rcl, None)


class _Replay:
    """The state of stalled cycles the record has no frame for: the last frame, with the moves
    and turns the players sent since (the only commands the server executes while stopped)."""

    def __init__(self) -> None:
        self.players: dict[tuple[str, int], PlayerState] = {}
        self.last: Snapshot | None = None

    def frame(self, snap: Snapshot) -> None:
        self.last = snap
        self.players = {(p.side, p.unum): p for p in snap.players}

    def connect(self, side: str, unum: int, team: str) -> None:
        if (side, unum) not in self.players:
            # where the server puts a new player until it moves: off the pitch, by number
            x = -3.0 * unum if side == "l" else 3.0 * unum
            self.players[(side, unum)] = PlayerState(side, unum, team, x, -37.0)

    def command(self, side: str, c: ClientCommand) -> None:
        p = self.players.get((side, c.unum or 0))
        if p is None or not c.command.args:
            return
        args = [a for a in c.command.args if isinstance(a, float)]
        if c.command.kind == "move" and len(args) >= 2:
            x, y = (args[0], args[1]) if side == "l" else (-args[0], -args[1])
            self.players[(side, c.unum or 0)] = replace(p, x=x, y=y, vx=0.0, vy=0.0)
        elif c.command.kind == "turn" and args:
            moment = max(-180.0, min(180.0, args[0]))
            self.players[(side, c.unum or 0)] = replace(p, body=norm_deg(p.body + moment))

    def snapshot(self, time: int) -> Snapshot:
        ball = self.last.ball if self.last is not None else BallState(0.0, 0.0)
        return Snapshot(time, ball, tuple(self.players.values()))


@dataclass
class _GameStream:
    """Reads the two records in step order, learning parameters and sides on the way."""

    rcg: str | Path
    rcl: str | Path | None
    params: GameParams = field(default_factory=GameParams)
    sides: dict[str, str] = field(default_factory=dict)  # team -> side
    errors: list[ProtocolError] = field(default_factory=list)
    playmodes: list[tuple[int, str]] = field(default_factory=list)

    def steps(self) -> Iterator[Step]:
        game = GameLog(self.rcg)
        log = CommandLog(self.rcl) if self.rcl is not None else None
        records = iter(game)
        types: list[dict[str, ParamValue]] = []
        server: dict[str, ParamValue] = {}
        player: dict[str, ParamValue] = {}
        first: ShowRecord | None = None
        for r in records:
            if isinstance(r, ParamsRecord):
                if isinstance(r.params, ServerParam):
                    server = dict(r.params.values)
                elif isinstance(r.params, PlayerParam):
                    player = dict(r.params.values)
                elif isinstance(r.params, PlayerTypeMessage):
                    types.append(dict(r.params.values))
            elif isinstance(r, PlayModeRecord):
                self.playmodes.append((r.time, r.mode))
            elif isinstance(r, ShowRecord):
                first = r
                break
        self.params = GameParams(server, player, tuple(types))
        self.sides = {name: side for side, name in game.teams.items() if name}

        def shows() -> Iterator[ShowRecord]:
            if first is not None:
                yield first
            for rec in records:
                if isinstance(rec, ShowRecord):
                    yield rec
                elif isinstance(rec, PlayModeRecord):
                    self.playmodes.append((rec.time, rec.mode))

        try:
            yield from game_steps(
                _merge(shows(), iter(log) if log is not None else iter(())),
                self.sides,
                self.params,
            )
        finally:
            self.errors = game.errors + (log.errors if log is not None else [])


def _lookahead(
    blocks: Iterator[tuple[int, list[ShowRecord | ClientCommand | RefereeDecision]]],
) -> Iterator[tuple[int, list[ShowRecord | ClientCommand | RefereeDecision], ShowRecord | None]]:
    """Each block with the first frame of the block after it."""
    current = next(blocks, None)
    while current is not None:
        following = next(blocks, None)
        nxt = (
            None
            if following is None
            else next((b for b in following[1] if isinstance(b, ShowRecord)), None)
        )
        yield current[0], current[1], nxt
        current = following


def _unturned(
    base: Snapshot,
    time: int,
    turns: dict[tuple[str, int], float],
    info: dict[tuple[str, int], PlayerInfo],
    params: GameParams,
) -> Snapshot:
    """The state before the step that led to `base`, a step that began at rest (the first
    after a kick-off: the server holds everything still before it): each object one velocity
    back (`base`'s velocity is the step's move times the decay), the step's turns undone."""

    def decay(key: tuple[str, int]) -> float:
        i = info.get(key)
        t = params.types[i.type_id] if i is not None and i.type_id < len(params.types) else {}
        v = t.get("player_decay", params.number("player_decay", 0.4))
        return v if isinstance(v, float) and v > 0 else 0.4

    players = []
    for p in base.players:
        d = decay((p.side, p.unum))
        players.append(
            replace(
                p,
                x=p.x - p.vx / d,
                y=p.y - p.vy / d,
                body=norm_deg(p.body - turns.get((p.side, p.unum), 0.0)),
                vx=0.0,
                vy=0.0,
            )
        )
    b = base.ball
    bd = params.number("ball_decay", 0.94) or 0.94
    ball = BallState(b.x - b.vx / bd, b.y - b.vy / bd)
    return Snapshot(time, ball, tuple(players))


_COLLIDED: Final = 0x400 | 0x800  # the server's BALL_COLLIDE and PLAYER_COLLIDE state bits


def _stepped(
    frame: ShowRecord,
    commands: Iterable[ClientCommand],
    sides: dict[str, str],
    params: GameParams,
) -> Snapshot:
    """The state one step after `frame`, its players' commands applied, by the pitch's physics
    (noise-free, play on): what a time without frames began with (the step into half time)."""
    sp = params.server_params()
    world = World(sp, params.player_params())
    types = {t.id: t for t in params.player_types()} or {t.id: t for t in world.types}
    default = types.get(0, PlayerType.default(sp))
    world.time = frame.time
    world.play_mode = "play_on"
    snap = frame.snapshot
    world.ball = [snap.ball.x, snap.ball.y, snap.ball.vx, snap.ball.vy]
    for name, side in sides.items():
        world.teams[side] = name
    for p in snap.players:
        i = frame.info.get((p.side, p.unum))
        b = Body(
            p.side,
            p.unum,
            p.team,
            9.0,
            p.goalie,
            types.get(i.type_id, default) if i is not None else default,
            p.x,
            p.y,
            p.vx,
            p.vy,
            body=p.body,
            neck=p.neck,
        )
        if i is not None:
            for name in ("stamina", "effort", "recovery", "capacity"):
                v = getattr(i, name)
                if v is not None:
                    setattr(b, name, v)
        world.players[(p.side, p.unum)] = b
    for c in commands:
        sender = world.players.get((sides.get(c.team, ""), c.unum or 0))
        if sender is not None and c.command.kind in _STEP_COMMANDS:
            try:
                world.command(sender, c.command)
            except CommandRefused:
                continue
    world.step()
    players = tuple(replace(b.state(), team=b.team) for b in world.players.values())
    bx, by, bvx, bvy = world.ball
    return Snapshot(frame.time + 1, BallState(bx, by, bvx, bvy), players)


_STEP_COMMANDS: Final = frozenset({"dash", "turn", "kick", "turn_neck", "tackle", "catch"})


def _inertia(
    stepped: Snapshot, nxt: ShowRecord, params: GameParams
) -> dict[tuple[str, int], float]:
    """Each player's `inertia_moment * speed` in the stepped state: how much a turn shrinks."""
    types = {t.id: t for t in params.player_types()}
    default = params.number("inertia_moment", 5.0)
    out = {}
    for p in stepped.players:
        i = nxt.info.get((p.side, p.unum))
        t = types.get(i.type_id) if i is not None else None
        moment = t.inertia_moment if t is not None else default
        out[(p.side, p.unum)] = moment * math.hypot(p.vx, p.vy)
    return out


def _mended(
    back: Snapshot,
    stepped: Snapshot | None,
    nxt: ShowRecord,
    stall: int,
    params: GameParams,
) -> Snapshot:
    """`back` (the next frame one step back) where it is exact, the stepped state where the next
    frame shows a collision or a push out of the kick-off circle (both lose where the player
    was); the stepped velocities in the step into the pause (stall 0), at rest after it."""
    if stepped is None:
        return back
    ahead = {(p.side, p.unum): p for p in stepped.players}
    ball = nxt.snapshot.ball
    margin = params.number("offside_kick_margin", 9.15)
    # the referee's own clearing before a kick-off (the pitch's, as rcssserver's): to the
    # centre circle's edge plus the player's size, or back onto the centre line
    size = params.number("player_size", 0.3)
    cleared = KICK_OFF_CLEAR_DISTANCE + size
    players = []
    for p in back.players:
        s = ahead.get((p.side, p.unum))
        i = nxt.info.get((p.side, p.unum))
        q = next(o for o in nxt.snapshot.players if (o.side, o.unum) == (p.side, p.unum))
        gap = math.hypot(q.x - ball.x, q.y - ball.y)
        pushed = min(abs(gap - margin), abs(gap - cleared), abs(abs(q.x) - size)) < 1e-3
        if s is not None and ((i is not None and i.state & _COLLIDED) or pushed):
            p = replace(p, x=s.x, y=s.y)
        if s is not None and stall == 0:
            p = replace(p, vx=s.vx, vy=s.vy)
        players.append(p)
    return Snapshot(back.time, back.ball, tuple(players))


def _executed(commands: list[ClientCommand]) -> list[ClientCommand]:
    """The commands the server carries out: of a player's body commands after one step, only
    the first (a late answer landing beside the next one leaves the second unexecuted)."""
    moved: set[tuple[str, int | None, int]] = set()
    out = []
    for c in commands:
        if c.command.kind in BODY_KINDS:
            key = (c.team, c.unum, c.stoppage)
            if key in moved:
                continue
            moved.add(key)
        out.append(c)
    return out


def game_steps(
    items: Iterable[ShowRecord | ClientCommand | RefereeDecision],
    sides: dict[str, str],
    params: GameParams | None = None,
) -> Iterator[Step]:
    """The simulator steps of a match, from its frames and commands merged in time order.

    A time's steps are its stoppages 0..S, S the highest stoppage of a frame or a command at that
    time (a referee decision stamped after the last step, as the kick-off ending a goal pause
    is, marks no step of its own). A stalled time without frames (the half-time pause, where the
    server holds everything still) takes the next frame one step back (`params` gives the
    decays), without the turns sent after each step, but for a player the next frame shows
    collided or pushed out of the kick-off circle: that one stands where the last frame, stepped
    once by the pitch's physics, puts it. Before the first frame the players stand where their
    `move` put them, turned by their turns.
    """
    index = 0
    replay = _Replay()
    game = params if params is not None else GameParams()
    info: dict[tuple[str, int], PlayerInfo] = {}
    last_frame: ShowRecord | None = None
    after_last: tuple[ClientCommand, ...] = ()  # the commands sent after the last frame's step
    for time, block, nxt in _lookahead(_blocks(items)):
        frames = [b for b in block if isinstance(b, ShowRecord)]
        cmds = [b for b in block if isinstance(b, ClientCommand) and b.unum is not None]
        refs = [b for b in block if isinstance(b, RefereeDecision)]
        last = max([f.stall for f in frames] + [c.stoppage for c in cmds] + [0])
        by_stall = {f.stall: f for f in frames}
        executed = _executed(cmds)
        carried_out = {id(c) for c in executed}  # by identity: a player may repeat a command
        backwards = not frames and replay.last is not None and nxt is not None
        stepped = (
            _stepped(last_frame, after_last, sides, game)
            if backwards and last_frame is not None
            else None
        )
        inertia = _inertia(stepped, nxt, game) if stepped is not None and nxt is not None else {}
        for s in range(last + 1):
            f = by_stall.get(s)
            snap: Snapshot | None
            if f is not None:
                replay.frame(f.snapshot)
                snap, info = f.snapshot, f.info
            elif backwards and nxt is not None:
                later: dict[tuple[str, int], float] = {}
                for c in executed:
                    side = sides.get(c.team)
                    if c.stoppage >= s and c.command.kind == "turn" and side is not None:
                        arg = c.command.args[0] if c.command.args else 0.0
                        if isinstance(arg, float):
                            key = (side, c.unum or 0)
                            turned = max(-180.0, min(180.0, arg))
                            if c.stoppage == 0:
                                # sent after the step into the pause, it turned the player
                                # while it still moved: by less, as the inertia says
                                turned /= 1.0 + inertia.get(key, 0.0)
                            later[key] = later.get(key, 0.0) + turned
                info = nxt.info
                back = _unturned(nxt.snapshot, time, later, info, game)
                snap = _mended(back, stepped, nxt, s, game)
            else:
                snap = replay.snapshot(time) if replay.players else None
            here = tuple(c for c in cmds if c.stoppage == s)
            said = tuple(
                r.message for r in refs if r.stoppage == s or (s == last and r.stoppage > last)
            )
            g = s if time == 0 else index
            if f is not None:
                last_frame, after_last = f, here
            yield Step(time, s, g, snap, info, f is not None, said, here)
            for c in here:
                side = sides.get(c.team)
                if side is None or c.unum is None or id(c) not in carried_out:
                    continue
                if c.command.kind == "init":
                    replay.connect(side, c.unum, c.team)
                else:
                    replay.command(side, c)
            index = g + 1


@dataclass
class SeeClock:
    """When the server sends one player its sees (see the module docstring).

    `arrival_ms` is when the player's `init` reached the server, in ms after the step it
    arrived in.
    """

    sim_step: int = 100
    send_step: int = 150
    version: int = 9
    arrival_ms: int | None = None
    _connected: int | None = None
    _count: int = 0
    _ticks: tuple[tuple[int, int], ...] = ()
    _period_steps: int = 3

    def __post_init__(self) -> None:
        timer = SeeTimer(self.sim_step, self.send_step)
        self._period_steps = timer.period // self.sim_step
        self._ticks = tuple(divmod(t, self.sim_step) for t in timer.period_offers())

    @staticmethod
    def likely_arrival(step: int, sim_step: int = 100, send_step: int = 150) -> int:
        """The arrival slot (ms after `step`) whose see phase is the most probable one: the
        first slot of the schedule the most slots give."""
        return max(schedules(step, sim_step, send_step), key=len)[0]

    def connect(self, step: int) -> None:
        """The player's `init` arrived in the window after global step `step`."""
        self._connected = step
        self._count = 0

    def sees(self, step: int, width: str, quality: str) -> list[int]:
        """The see offsets (ms after `step`) the player gets in the window after `step`."""
        if self._connected is None or step < self._connected:
            return []
        if self.version >= 18:
            n = see_interval(width, quality, synch=True)
            if step == self._connected:
                return []
            self._count += 1
            if self._count >= n:
                self._count = 0
                return [30]
            return []
        n = see_interval(width, quality, synch=False)
        arrival = (
            self.arrival_ms
            if self.arrival_ms is not None
            else self.likely_arrival(self._connected, self.sim_step, self.send_step)
        )
        out = []
        for s, offset in self._ticks:
            if s != step % self._period_steps:
                continue
            if step == self._connected and offset < arrival:
                continue  # before the player was there
            self._count += 1
            if self._count >= n:
                self._count = 0
                out.append(offset)
        return out


def schedules(connect: int, sim_step: int = 100, send_step: int = 150) -> list[tuple[int, ...]]:
    """The arrival slots (ms into the connection step) grouped by the see schedule they give,
    in slot order.

    >>> schedules(11)
    [(10, 20, 30), (40, 50, 60, 70), (80, 90, 100)]
    """
    groups: dict[tuple[tuple[int, ...], ...], list[int]] = {}
    period = SeeTimer(sim_step, send_step).period // sim_step
    for a in range(TIMER_MS, sim_step + 1, TIMER_MS):
        c = SeeClock(sim_step, send_step, 9, a)
        c.connect(connect)
        # two whole periods of the see pattern after the connection step fix the schedule
        pattern = tuple(
            tuple(c.sees(g, "normal", "high")) for g in range(connect, connect + 1 + 8 * period)
        )
        groups.setdefault(pattern, []).append(a)
    return [tuple(g) for g in groups.values()]


@dataclass(frozen=True, slots=True)
class PlayerLog:
    """One written log: whose, where, and how many sees and commands it holds."""

    team: str
    unum: int
    side: str
    path: Path
    sees: int
    commands: int
    sense_bodies: int

    def to_json(self) -> dict[str, object]:
        return {
            "team": self.team,
            "unum": self.unum,
            "path": str(self.path),
            "sees": self.sees,
            "commands": self.commands,
        }


@dataclass
class _Viewer:
    team: str
    side: str
    unum: int
    version: int
    writer: LsfWriter
    path: Path
    clock: SeeClock
    vision: VisionParams
    sees: int = 0
    commands: int = 0
    sense_bodies: int = 0
    types: dict[tuple[str, int], int] = field(default_factory=dict)


def _wanted(team: str, unum: int, only_team: str | None, only_player: str | None) -> bool:
    if only_team is not None and team != only_team:
        return False
    return only_player is None or only_player == f"{team}_{unum}"


def _init_version(c: ClientCommand, default: int) -> int:
    for a in c.command.args:
        if isinstance(a, tuple) and len(a) == 2 and a[0] == "version":
            try:
                return int(float(a[1]))
            except (TypeError, ValueError):
                return default
    return default


def _playmode_at(playmodes: list[tuple[int, str]], time: int) -> str:
    mode = "before_kick_off"
    for t, m in playmodes:
        if t > time:
            break
        mode = m
    return mode


def from_game(
    rcg: str | Path,
    rcl: str | Path | None,
    out: str | Path,
    *,
    team: str | None = None,
    player: str | None = None,
    version: int | None = None,
    arrivals: dict[str, int] | None = None,
) -> list[PlayerLog]:
    """Write `TEAM_UNUM.lsf` under `out` for every player of the match (or the chosen ones).

    Players come from the `.rcl`'s `init` commands (with their protocol version, unless
    `version` overrides it); without a `.rcl`, every player on the field of the first frame, at
    `version` (default 9), with no commands. `arrivals` maps `TEAM_UNUM` to the ms after its
    connection step its `init` arrived (see `SeeClock`). Messages of one window go out in the
    server's order: sense_body, referee, the sees of the window's first half, the commands the
    player sent in the window, the sees of its second half (the `.rcl` does not say when in the
    window a command came, so this is the likelier order). A game or command log past its
    caps (`limits.GAME_LIMITS`) raises `LogTooLarge`, and the logs begun are removed.
    """
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    stream = _GameStream(rcg, rcl)
    viewers: dict[tuple[str, int], _Viewer] = {}
    chosen = arrivals or {}

    def open_viewer(
        name: str, side: str, unum: int, v: int, step: Step, init_text: str | None
    ) -> _Viewer:
        path = out_dir / f"{name}_{unum}.lsf"
        sp = stream.params
        clock = SeeClock(
            int(sp.number("simulator_step", 100)),
            int(sp.number("send_step", 150)),
            v,
            chosen.get(f"{name}_{unum}"),
        )
        clock.connect(step.index)
        view = step.info.get((side, unum))
        # the see offers after the init, in its own window, count towards the first see
        clock.sees(
            step.index, view.view.width if view else "normal", view.view.quality if view else "high"
        )
        w = _Viewer(name, side, unum, v, LsfWriter(path), path, clock, sp.vision(v))
        w.writer.write(init_text or f"(init {name} (version {v}))")
        w.writer.write(f"(init {side} {unum} {_playmode_at(stream.playmodes, step.time)})")
        w.writer.write_all(sp.init_messages(v))
        return w

    try:
        for step in stream.steps():
            if rcl is None and not viewers and step.snapshot is not None:
                for p in step.snapshot.players:
                    if _wanted(p.team, p.unum, team, player):
                        viewers[(p.side, p.unum)] = open_viewer(
                            p.team, p.side, p.unum, version or 9, step, None
                        )
            mine: dict[tuple[str, int], list[ClientCommand]] = {}
            for c in step.commands:
                side = stream.sides.get(c.team)
                if side is not None and c.unum is not None:
                    mine.setdefault((side, c.unum), []).append(c)
            for key, w in viewers.items():
                _emit(step, w, mine.get(key, []), stream.params)
            for key, cs in mine.items():
                if key in viewers or cs[0].command.kind != "init":
                    continue
                c = cs[0]
                if not _wanted(c.team, c.unum or 0, team, player):
                    continue
                v = version if version is not None else _init_version(c, 9)
                w = open_viewer(
                    c.team, key[0], key[1], v, step, c.text if version is None else None
                )
                viewers[key] = w
                for later in cs[1:]:
                    w.writer.write(later.text)
                    w.commands += 1
    except BaseException:
        # a refused or broken game record leaves no half-rebuilt logs behind
        for w in viewers.values():
            w.writer.close()
            w.path.unlink(missing_ok=True)
        raise
    finally:
        for w in viewers.values():
            w.writer.close()
    return [
        PlayerLog(w.team, w.unum, w.side, w.path, w.sees, w.commands, w.sense_bodies)
        for w in sorted(viewers.values(), key=lambda w: (w.side, w.unum))
    ]


def _emit(step: Step, w: _Viewer, commands: list[ClientCommand], params: GameParams) -> None:
    """What `w` gets and sends in the window after `step`."""
    snap = step.snapshot
    me = (
        None
        if snap is None
        else next((p for p in snap.players if p.side == w.side and p.unum == w.unum), None)
    )
    info = step.info.get((w.side, w.unum))
    if me is not None:
        w.writer.write(_sense_body(me, info, step.time, w.version))
        w.sense_bodies += 1
    for other, i2 in step.info.items():
        if i2.type_id != w.types.get(other, 0):
            w.types[other] = i2.type_id
            if other != (w.side, w.unum):
                w.writer.write(change_player_type_message(w.side, other[0], other[1], i2.type_id))
    for said in step.referee:
        w.writer.write(referee_message(step.time, said))
    view = info.view if info is not None else ViewMode()
    offsets = w.clock.sees(step.index, view.width, view.quality)
    half = params.number("simulator_step", 100) / 2
    see = (
        ""
        if me is None or snap is None
        else see_message(snap, (w.side, w.unum), w.version, view, w.vision)
    )
    for offset in offsets:
        if see and offset <= half:
            w.writer.write(see)
            w.sees += 1
    for c in commands:
        w.writer.write(c.text)
        w.commands += 1
    for offset in offsets:
        if see and offset > half:
            w.writer.write(see)
            w.sees += 1


def _sense_body(me: PlayerState, info: PlayerInfo | None, time: int, version: int) -> str:
    """The body sense from the recorded state (stamina, speed, neck, view and counters)."""
    body = Body(
        me.side,
        me.unum,
        me.team,
        float(version),
        me.goalie,
        _TYPE0,
        me.x,
        me.y,
        me.vx,
        me.vy,
        body=me.body,
        neck=me.neck,
        pointing=me.pointing,
    )
    if info is not None:
        body.view = info.view
        body.counts = Counter(info.counts)
        if info.stamina is not None:
            body.stamina = info.stamina
        if info.effort is not None:
            body.effort = info.effort
        if info.recovery is not None:
            body.recovery = info.recovery
        if info.capacity is not None:
            body.capacity = info.capacity
    return sense_body_message(body, time, version)


_TYPE0: Final = PlayerType.default(ServerParams())


def fit_arrival(
    real_sees: Iterable[tuple[int, int]],
    steps: Iterable[tuple[int, int, int]],
    connect: int,
    *,
    sim_step: int = 100,
    send_step: int = 150,
    version: int = 9,
) -> int:
    """The arrival slot (ms) whose schedule best reproduces a recorded log's see labels.

    `real_sees` are the (time, stoppage) labels of the recorded sees, `steps` the match's
    (time, stoppage, index) steps and `connect` the index of the player's connection step.
    """
    wanted = Counter(real_sees)
    labels = list(steps)
    best, best_hits = TIMER_MS, -1
    for a in range(TIMER_MS, sim_step + 1, TIMER_MS):
        clock = SeeClock(sim_step, send_step, version, a)
        clock.connect(connect)
        got: Counter[tuple[int, int]] = Counter()
        for t, s, g in labels:
            got[(t, s)] += len(clock.sees(g, "normal", "high"))
        hits = sum((got & wanted).values())
        if hits > best_hits:
            best, best_hits = a, hits
    return best


def connections(
    rcg: str | Path,
    rcl: str | Path,
    *,
    team: str | None = None,
    player: str | None = None,
    version: int | None = None,
) -> tuple[tuple[int, int], dict[str, tuple[int, int]]]:
    """The server's (simulator_step, send_step), and for each player (`TEAM_UNUM`, or only the
    chosen ones) the step its `init` came in and its protocol version (`version` overrides)."""
    stream = _GameStream(rcg, rcl)
    joined: dict[str, tuple[int, int]] = {}
    for step in stream.steps():
        for c in step.commands:
            name = f"{c.team}_{c.unum}"
            wanted = c.unum is not None and _wanted(c.team, c.unum, team, player)
            if c.command.kind == "init" and name not in joined and wanted:
                joined[name] = (step.index, version or _init_version(c, 9))
    sim = int(stream.params.number("simulator_step", 100))
    send = int(stream.params.number("send_step", 150))
    return (sim, send), joined


def fit_arrivals(rcg: str | Path, rcl: str | Path, recorded: dict[str, Path]) -> dict[str, int]:
    """Each recorded player's arrival slot, fitted to its recorded log (`TEAM_UNUM` -> path)."""
    from understudy.cases.compare_sees import labelled_sees

    stream = _GameStream(rcg, rcl)
    steps: list[tuple[int, int, int]] = []
    connect: dict[str, int] = {}
    for step in stream.steps():
        steps.append((step.time, step.stoppage, step.index))
        for c in step.commands:
            if c.command.kind == "init":
                connect.setdefault(f"{c.team}_{c.unum}", step.index)
    sim = int(stream.params.number("simulator_step", 100))
    send = int(stream.params.number("send_step", 150))
    out: dict[str, int] = {}
    for name, path in recorded.items():
        g = connect.get(name)
        if g is None:
            continue
        real = [label for label, _, _ in labelled_sees(path)]
        # a log counts the stalled steps before kick-off from its own first sense_body
        rel = [(t, s - (g + 1) if t == 0 else s, i) for t, s, i in steps]
        out[name] = fit_arrival(real, rel, g, sim_step=sim, send_step=send)
    return out
