"""Imitation during a match: the agent proxy's logic that is not transport.

- `CycleClock`: where the server's cycle stands, from the player's side, and the time a command
  answering the latest see still has. A `sense_body` opens every cycle, so the clock counts them:
  a command answers its see in time when no later `sense_body` arrived before it was sent.
- `Pacer`: at most one body command every `every` cycles, answering the latest see: the
  original's pace (`understudy.cases.pace`).
- `PlayState`: the referee's play mode, goals, half time and time over, from `hear`.
- `safe_command`: what a player does when its imitation answer is missing (or late, with
  `LatePolicy.FALLBACK`).
- `answer_commands`: the commands of one answer datagram, the body command and the extras the
  retrieval service returned beside it (bounded: one of each kind, `MAX_ANSWER_BYTES`).
- `LatePolicy`: what a player does with an answer that would land after the cycle ends.
- `Moves`, `original_moves`: where an original moved when the referee let it (before the
  kick-off, at half time, after a goal), read from its log.
- `PlayerStats`: per player, sees, queries, see→command latency, deadline misses, late answers
  sent, fallbacks, the action mix and its see phase (`see_phase`), and with a puppet its live
  fidelity (`understudy.play.fidelity`); `to_json()` is the stable shape of `understudy proxy
  play --stats`.
- `see_phase`: where in the server's cycle a player's sees arrive (rcssserver fixes it per
  player when it connects).
- `ShadowScore`: the imitator's prediction for each see against the command the real player
  sent next (the pairing of `understudy.cases.pairing`: a command answers the most recent
  see), scored with `understudy.evaluate.metrics.score`.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from fractions import Fraction
from pathlib import Path
from typing import Final, Generic, TypeVar

import numpy as np

from understudy.cases.lsf import LogReader
from understudy.cases.pairing import Pairing
from understudy.evaluate.metrics import Metrics, score
from understudy.play.fidelity import LiveFidelity
from understudy.protocol import ACTION_KINDS, BODY_KINDS, Command, Hear, Init, format_command
from understudy.soccer.scene import ObjectType, Scene

__all__ = [
    "DEFAULT_FORMATION",
    "EXTRA_KINDS",
    "MAX_ANSWER_BYTES",
    "SAFE_TURN",
    "CycleClock",
    "LatePolicy",
    "Moves",
    "Occasion",
    "Pacer",
    "PlayState",
    "PlayerStats",
    "ShadowScore",
    "answer_commands",
    "formation_move",
    "original_moves",
    "percentiles_ms",
    "safe_command",
    "see_period",
    "see_phase",
]

T = TypeVar("T")

SAFE_TURN: Final = 30.0
"""Degrees the safe command turns by when no ball is in sight."""

EXTRA_KINDS: Final = frozenset(ACTION_KINDS) - BODY_KINDS
"""What may go beside the body command in an answer: turn_neck, change_view, attentionto, say,
pointto (`Case.extras`)."""

MAX_ANSWER_BYTES: Final = 1024
"""The most an answer datagram holds. rcssserver reads up to 8,192 bytes a datagram; a Pyrus2D
answer of five commands is about 100 bytes and a say is at most `say_msg_size` (10) characters
of message, so this only stops an answer no player sends."""


def answer_commands(command: Command, extras: Iterable[Command]) -> tuple[Command, ...]:
    """The commands of one answer datagram: `command`, then the first extra of each kind of
    `EXTRA_KINDS` (the server carries out one of each a cycle) that keeps the datagram's text
    within MAX_ANSWER_BYTES; anything else is left out."""
    out = [command]
    kinds: set[str] = set()
    size = len(format_command(command).encode())
    for c in extras:
        if c.kind not in EXTRA_KINDS or c.kind in kinds:
            continue
        n = len(format_command(c).encode())
        if size + n > MAX_ANSWER_BYTES:
            continue
        kinds.add(c.kind)
        size += n
        out.append(c)
    return tuple(out)


_MAX_SEE_PATTERN: Final = 4  # narrow view: a see every 3/4 of a cycle, the finest pattern
_BALL_TOLERANCE: Final = 10.0  # degrees off the ball before the safe command turns to it

MOVE_MODES: Final = ("before_kick_off", "goal_")
# what `original_moves` needs of a log is its commands, the init reply and the referee
_NOT_READ_FOR_MOVES: Final = frozenset({"see", "sense_body", "server_param", "player_param"})


@dataclass
class CycleClock:
    """The server's cycle as the player sees it.

    In real time a cycle lasts `step_s` from its `sense_body`; in synch (fast) mode the server
    waits for every client's `(done)` (or its think timeout), so a command has `synch_budget_s`
    from the cycle's start. A see that comes after the player's `(done)` is one the server sends
    once the dones are in, right before it steps (rcssserver's synch timer: the sees due after
    `synch_offset`): whatever answers it lands in the next cycle, so it has a whole budget, and
    the next `(done)` waits for it. `cycles` counts the sense_bodies received: a command
    answering a see that arrived in cycle `c` is late when `cycles > c` at the moment it is
    sent. `started` is when the latest one arrived (rcssserver sends it at the cycle's start).

    >>> c = CycleClock(step_s=0.1)
    >>> c.sense_body(10.0)
    >>> round(c.time_left(10.03), 3), c.cycles, round(c.into_cycle(10.03), 3)
    (0.07, 1, 0.03)
    >>> c.think(10.002)
    >>> c.done()
    >>> round(c.time_left(10.039), 3)  # a see after the done: the next cycle's budget
    0.04
    """

    step_s: float = 0.1
    synch_budget_s: float = 0.04
    synch: bool = False
    cycles: int = 0
    deadline: float | None = None
    started: float | None = None
    done_sent: bool = False

    def sense_body(self, now: float) -> None:
        """A new cycle started at `now` (local monotonic seconds)."""
        self.cycles += 1
        self.started = now
        self.done_sent = False
        self.deadline = now + (self.synch_budget_s if self.synch else self.step_s)

    def done(self) -> None:
        """The player sent this cycle's `(done)` (synch mode)."""
        self.done_sent = True

    @property
    def landing(self) -> int:
        """The cycle a command sent now lands in: the next after this cycle's `(done)`."""
        return self.cycles + (1 if self.synch and self.done_sent else 0)

    def into_cycle(self, now: float) -> float | None:
        """Seconds since the latest sense_body (None before the first)."""
        return None if self.started is None else now - self.started

    def think(self, now: float) -> None:
        """The server asked for this cycle's commands (synch mode)."""
        if not self.synch:
            self.synch = True
            if self.deadline is not None:
                self.deadline = min(self.deadline, now + self.synch_budget_s)

    def time_left(self, now: float) -> float:
        """Seconds until the next cycle starts (a full step before the first sense_body)."""
        if self.deadline is None or (self.synch and self.done_sent):
            return self.synch_budget_s if self.synch else self.step_s
        return self.deadline - now


@dataclass
class Pacer(Generic[T]):
    """The original's pace kept live: with `every` above 1 each see is held, the latest
    replacing an older one, and answered at a cycle's start (`due`) once `every` cycles have
    passed since the last body command; `every=1` answers every see as it comes (a see-driven
    original's pace, and the default).

    An original that leaves sees unanswered decides on a timer of its own, not as a see comes:
    the built-in Krislet as each cycle starts, on the latest see; a Java Krislet every 200 ms,
    in no step with the server, to which the cycle's start is as near as any moment and nearer
    than a see's arrival. Answered on arrival, the imitator acted a cycle before its original
    would, on sees the original never answers (live, in real time, half of them went unpaired
    with its puppet's). The ones a later see replaced go unanswered, as that original leaves
    them.

    A `steady` original (`understudy.cases.pace.Pace.steady`: a timer's pace) acts when its time
    comes whether a new see came or not: there the latest see is answered again, with what the
    player knows now (its body sense, its last command), and at pace 1 a see that comes in a
    cycle already answered waits for the next. (The imitator keeps it so in synch mode only,
    where a cycle's sees are in by its `(think)`.)

    Cycles are the ones the commands land in (`CycleClock.cycles`, one more for a see after the
    `(done)` in synch mode, where a cycle's start is its `(think)`).

    >>> p: Pacer[str] = Pacer(every=2)
    >>> p.see("see A", 1), p.due(1), p.answering(1)
    (None, 'see A', None)
    >>> p.see("see B", 2), p.see("see C", 2), p.due(2), p.due(3)  # C replaces B, due at 3
    (None, None, None, 'see C')
    >>> p.answering(3), p.due(4), p.see("see D", 4), p.due(5)
    (None, None, None, 'see D')
    >>> every: Pacer[str] = Pacer()
    >>> every.see("see A", 1), every.answering(1), every.see("see B", 1)
    ('see A', None, 'see B')
    >>> timer: Pacer[str] = Pacer(steady=True)  # Pyrus2D: every cycle, a see every second
    >>> timer.see("see A", 1), timer.answering(1), timer.due(2)  # no see at 2: A again
    ('see A', None, 'see A')
    >>> timer.answering(2), timer.see("see B", 2), timer.due(3)  # B came late in cycle 2
    (None, None, 'see B')
    """

    every: int = 1
    steady: bool = False
    last: int | None = None  # the cycle the last body command landed in
    held: T | None = None
    latest: T | None = None  # the last see answered (a steady original's to answer again)

    def __post_init__(self) -> None:
        if self.every < 1:
            raise ValueError(f"a pace is at least 1 cycle, not {self.every}")

    def _ready(self, cycle: int) -> bool:
        return self.last is None or cycle - self.last >= self.every

    def see(self, see: T, cycle: int) -> T | None:
        """A see as it comes in `cycle`: itself to answer now (every see, at pace 1), or None
        (held for `due`)."""
        if self.every == 1 and not (self.steady and self.last == cycle):
            self.latest = see
            return see
        self.held = see
        return None

    def due(self, cycle: int) -> T | None:
        """At a new cycle: the see to answer now, if its time has come (the held one, or for a
        steady original the latest again)."""
        if not self._ready(cycle):
            return None
        if self.held is None:
            return self.latest if self.steady else None
        see, self.held = self.held, None
        self.latest = see
        return see

    def answering(self, cycle: int) -> None:
        """A see is being answered, by a body command landing in `cycle`."""
        self.last = cycle


class Occasion(StrEnum):
    """A pause in which the server takes a `move`: before the first kick-off, before the
    second half's, and after a goal."""

    START = "start"
    HALF_TIME = "half_time"
    AFTER_GOAL = "after_goal"


@dataclass
class PlayState:
    """What the referee said: the play mode, the score, half time and time over.

    >>> s = PlayState()
    >>> s.referee("goal_l_1"), s.score, s.move_allowed
    (<Occasion.AFTER_GOAL: 'after_goal'>, {'l': 1, 'r': 0}, True)
    >>> s.referee("play_on"), s.move_allowed
    (None, False)
    """

    play_mode: str = "before_kick_off"
    score: dict[str, int] = field(default_factory=lambda: {"l": 0, "r": 0})
    half_times: int = 0
    over: bool = False

    @property
    def move_allowed(self) -> bool:
        """The server takes `move` only before kick-off and in the pause after a goal."""
        return self.play_mode.startswith(MOVE_MODES)

    def referee(self, message: str) -> Occasion | None:
        """Take a referee message; the occasion when a pause for moving begins with it."""
        before = self.move_allowed
        self.play_mode = message
        if message.startswith("goal_"):
            parts = message.split("_")
            if len(parts) == 3 and parts[1] in self.score and parts[2].isdigit():
                self.score[parts[1]] = int(parts[2])
        elif message == "half_time":
            self.half_times += 1
        elif message == "time_over":
            self.over = True
        if not self.move_allowed:
            return None
        if message.startswith("goal_"):
            return Occasion.AFTER_GOAL
        # before_kick_off again: the only way back to it is half time
        return None if before else Occasion.HALF_TIME


class LatePolicy(StrEnum):
    """What a player does, in real time, when the retrieval answer may land after the cycle ends.

    `SEND` waits for the answer up to the query timeout even past the cycle's end and sends it
    (the server applies it in the cycle it arrives in, as the original's own timer often does);
    `FALLBACK` sends the safe command when the cycle's time is up. Synch mode always falls back:
    its `(done)` may not wait.
    """

    SEND = "send"
    FALLBACK = "fallback"


def safe_command(scene: Scene | None) -> Command:
    """The command sent when the imitation answer is missing (or late, with `FALLBACK`): look
    for the ball, turn to it, run to it. It never kicks (a blind kick can score for the other
    side).

    - no see yet, or no ball in it: `(turn 30)`;
    - the ball more than 10° off: turn by its direction;
    - otherwise: dash toward it, power 10 × distance clipped to [20, 100].

    >>> safe_command(None)
    Command(kind='turn', args=(30.0,))
    """
    if scene is not None:
        for o in scene.objects:
            if o.type is ObjectType.BALL and not o.close and o.distance is not None:
                if abs(o.direction) > _BALL_TOLERANCE:
                    return Command("turn", (float(o.direction),))
                return Command("dash", (float(min(100.0, max(20.0, 10.0 * o.distance))),))
    return Command("turn", (SAFE_TURN,))


DEFAULT_FORMATION: Final[dict[int, tuple[float, float]]] = {
    1: (-50.0, 0.0),
    2: (-35.0, -20.0),
    3: (-35.0, -7.0),
    4: (-35.0, 7.0),
    5: (-35.0, 20.0),
    6: (-20.0, -20.0),
    7: (-20.0, 0.0),
    8: (-20.0, 20.0),
    9: (-8.0, -15.0),
    10: (-8.0, 0.0),
    11: (-8.0, 15.0),
}
"""A plain 4-3-3 in the server's own-half coordinates (x < 0), by uniform number."""


def formation_move(unum: int) -> Command:
    """The `move` to the default formation's position of a uniform number."""
    x, y = DEFAULT_FORMATION.get(unum, (-10.0, 0.0))
    return Command("move", (x, y))


@dataclass(frozen=True, slots=True)
class Moves:
    """Where an original moved when the referee let it: `start`, before the first kick-off,
    and `later`, for each other occasion its log met, its first move then (None: it stayed).

    >>> spot = Command("move", (-20.0, 5.0))
    >>> m = Moves(spot, ((Occasion.AFTER_GOAL, None),))
    >>> m.at(Occasion.AFTER_GOAL) is None, m.at(Occasion.HALF_TIME) == spot
    (True, True)
    """

    start: Command
    later: tuple[tuple[Occasion, Command | None], ...] = ()

    def at(self, occasion: Occasion) -> Command | None:
        """The move for `occasion`; one the log never met takes the kick-off spot."""
        for o, cmd in self.later:
            if o is occasion:
                return cmd
        return self.start


def original_moves(log: str | Path) -> Moves | None:
    """The moves of the player of a log (`Moves`), or None when it never moved.

    Krislet moves once, before the first kick-off, and keeps chasing the ball from wherever a
    goal left it; a team with a formation, Pyrus2D, moves back to its spot in every pause. An
    imitator that moves in every pause would stand back at its kick-off spot after each goal
    while the original plays on from the middle of the field."""
    state = PlayState()
    occasion: Occasion | None = Occasion.START
    met: dict[Occasion, Command | None] = {}
    for e in LogReader(log, skim=_NOT_READ_FOR_MOVES):
        item = e.item
        if isinstance(item, Init):
            state.play_mode = item.play_mode
            occasion = Occasion.START if state.move_allowed else None
        elif isinstance(item, Hear) and item.sender == "referee":
            began = state.referee(item.message)
            if began is not None:
                occasion = began
            elif not state.move_allowed:
                occasion = None
        if occasion is not None:
            met.setdefault(occasion, None)
            if isinstance(item, Command) and item.kind == "move" and met[occasion] is None:
                met[occasion] = item
    start = met.pop(Occasion.START, None) or next((m for m in met.values() if m), None)
    if start is None:
        return None
    return Moves(start, tuple(met.items()))


def percentiles_ms(latencies_s: Iterable[float]) -> tuple[float | None, float | None]:
    """p50 and p99 of latencies in seconds, as milliseconds (None when there are none).

    >>> percentiles_ms([0.001, 0.002, 0.003])
    (2.0, 2.98)
    """
    a = np.fromiter(latencies_s, dtype=np.float64)
    if a.size == 0:
        return None, None
    p50, p99 = np.percentile(a, [50, 99]) * 1e3
    return round(float(p50), 3), round(float(p99), 3)


def see_period(gaps_ms: Sequence[float], step_ms: float) -> float:
    """The period, in ms, with which the pattern of a player's sees repeats inside the cycle:
    the step over the denominator (at most 4) of the see interval (the median of `gaps_ms`) as
    a fraction of the step; the step itself without gaps.

    >>> see_period([152.0, 153.0, 150.0], 100.0), see_period([75.0], 100.0), see_period([], 100.0)
    (50.0, 25.0, 100.0)
    """
    ratio = Fraction(float(np.median(gaps_ms)) / step_ms) if gaps_ms else Fraction(1)
    return step_ms / max(1, ratio.limit_denominator(_MAX_SEE_PATTERN).denominator)


def see_phase(
    offsets_ms: Sequence[float], gaps_ms: Sequence[float], step_ms: float
) -> float | None:
    """The phase of a player's sees in the server's cycle, in ms: the median of their offsets
    into the cycle, taken modulo the period with which the pattern of sees repeats inside a
    cycle (`see_period`): sees every 150 ms in 100 ms cycles (3/2 of a cycle) arrive at x and
    x + 50 ms in turn, a period of 50 ms. The interval is
    measured, not assumed: rcssserver's sees drift a few ms off 150 on its 10 ms timer. The
    median is circular (around the offsets' circular mean), so a phase near 0 whose sees
    scatter either side of the period's end stays near 0. None without offsets.

    >>> see_phase([21.0, 71.5, 20.0, 70.0, 22.0], [153.0, 150.2, 156.9], 100.0)
    21.0
    >>> see_phase([49.0, 1.0, 50.5, 0.5, 2.0], [150.0], 100.0)
    0.5
    """
    if not offsets_ms:
        return None
    period = see_period(gaps_ms, step_ms)
    a = np.asarray(offsets_ms, dtype=np.float64) % period
    angle = 2 * math.pi * a / period
    centre = math.atan2(float(np.sin(angle).mean()), float(np.cos(angle).mean()))
    centre = centre * period / (2 * math.pi)
    unwrapped = centre + (a - centre + period / 2) % period - period / 2
    return round(float(np.median(unwrapped)) % period, 1)


@dataclass
class PlayerStats:
    """One imitating player's figures.

    `queries` counts retrieval requests; every see is `answered` by one command, either the
    service's answer or the safe command (a fallback, counted by reason), but for the `paced`
    ones: held to keep the original's pace (`pace`, `Pacer`) and replaced by a later see before
    their turn came, as the original leaves them unanswered; `again` more answer the latest see
    a second time (a steady original's pace, when no new see came). A deadline miss is a
    command sent after the next cycle had started; `late_sent` counts those that were the
    service's answer all the same (not fallbacks). `see_offsets_ms` holds each see's offset
    into its cycle (from the latest sense_body), `see_gaps_ms` the time between consecutive
    sees: their `see_phase` is in the JSON.
    """

    team: str
    unum: int | None = None
    sees: int = 0
    queries: int = 0
    answered: int = 0
    pace: int = 1
    paced: int = 0
    again: int = 0  # a steady original's latest see answered again, no new one having come
    deadline_misses: int = 0
    late_sent: int = 0
    fallbacks: Counter[str] = field(default_factory=Counter)
    actions: Counter[str] = field(default_factory=Counter)
    extras: Counter[str] = field(default_factory=Counter)  # sent beside the body command
    server_errors: Counter[str] = field(default_factory=Counter)
    malformed: int = 0
    latencies_s: list[float] = field(default_factory=list)
    live_fidelity: LiveFidelity | None = None
    see_offsets_ms: list[float] = field(default_factory=list)
    see_gaps_ms: list[float] = field(default_factory=list)
    step_ms: float = 100.0
    _last_see: float | None = field(default=None, init=False, repr=False)

    def see_arrived(self, now: float, into_cycle: float | None) -> None:
        """A see arrived at `now` (seconds), `into_cycle` seconds after its cycle began."""
        if into_cycle is not None:
            self.see_offsets_ms.append(1e3 * into_cycle)
        if self._last_see is not None:
            self.see_gaps_ms.append(1e3 * (now - self._last_see))
        self._last_see = now

    def answer(
        self,
        latency_s: float,
        command: Command,
        *,
        late: bool,
        fallback: str | None = None,
        extras: Sequence[Command] = (),
    ) -> None:
        """A see got its command (and the `extras` sent beside it) after `latency_s`;
        `fallback` names why it was the safe one."""
        self.answered += 1
        self.latencies_s.append(latency_s)
        self.actions[command.kind] += 1
        self.extras.update(c.kind for c in extras)
        self.deadline_misses += late
        if fallback is not None:
            self.fallbacks[fallback] += 1
        elif late:
            self.late_sent += 1

    def to_json(self) -> dict[str, object]:
        p50, p99 = percentiles_ms(self.latencies_s)
        fidelity = {} if self.live_fidelity is None else {"live_fidelity": self.live_fidelity}
        return {
            "team": self.team,
            "unum": self.unum,
            "sees": self.sees,
            "queries": self.queries,
            "answered": self.answered,
            "pace": self.pace,
            "paced": self.paced,
            "again": self.again,
            "p50_ms": p50,
            "p99_ms": p99,
            "deadline_misses": self.deadline_misses,
            "late_sent": self.late_sent,
            "fallbacks": sum(self.fallbacks.values()),
            "fallback_reasons": dict(self.fallbacks),
            "see_phase_ms": see_phase(self.see_offsets_ms, self.see_gaps_ms, self.step_ms),
            "see_period_ms": see_period(self.see_gaps_ms, self.step_ms),
            "actions": dict(self.actions),
            "extras": dict(self.extras),
            "server_errors": dict(self.server_errors),
            "malformed": self.malformed,
            **{k: v.to_json() for k, v in fidelity.items()},
        }


class ShadowScore:
    """The imitator's answer for each see against what the real player did next.

    Pairing as `understudy.cases.pairing`: an action command answers the most recent see; commands
    before the first see pair with nothing; with `Pairing.FIRST_COMMAND` only the first action
    after a see counts, with `Pairing.ANSWER` the first datagram's body command (`datagram`).
    Only commands of `kinds` are scored (as in `evaluate`). Predictions may arrive after the
    command they are scored against; a pair whose prediction never came is counted in
    `unpredicted` and left out of the score.

    >>> s = ShadowScore()
    >>> see = s.see()
    >>> s.command(Command("dash", (50.0,)))
    >>> s.predicted(see, "dash")
    >>> s.metrics().accuracy
    1.0
    """

    def __init__(
        self,
        kinds: Collection[str] | None = ("kick", "dash", "turn"),
        pairing: Pairing = Pairing.EACH_COMMAND,
    ) -> None:
        self.kinds = frozenset(ACTION_KINDS if kinds is None else kinds)
        self.pairing = pairing
        self.predictions: dict[int, str] = {}
        self.pairs: list[tuple[int, str]] = []  # (see number, actual kind)
        self._sees = 0
        self._answered = True

    @property
    def sees(self) -> int:
        return self._sees

    def see(self) -> int:
        """A see arrived; its number, for `predicted`."""
        self._sees += 1
        self._answered = False
        return self._sees

    def predicted(self, see: int, kind: str) -> None:
        self.predictions[see] = kind

    def datagram(self, cmds: Sequence[Command]) -> None:
        """The player sent these commands in one datagram: under `Pairing.ANSWER` the first
        datagram with an action after a see answers it, by its first body command."""
        if self.pairing is not Pairing.ANSWER:
            for cmd in cmds:
                self.command(cmd)
            return
        if self._sees == 0 or self._answered or not any(c.kind in ACTION_KINDS for c in cmds):
            return
        self._answered = True
        body = next((c.kind for c in cmds if c.kind in BODY_KINDS), None)
        if body is not None and body in self.kinds:
            self.pairs.append((self._sees, body))

    def command(self, cmd: Command) -> None:
        """The player sent a command (a datagram of its own)."""
        if self.pairing is Pairing.ANSWER:
            self.datagram((cmd,))
            return
        if cmd.kind not in ACTION_KINDS or self._sees == 0:
            return
        if self._answered and self.pairing is Pairing.FIRST_COMMAND:
            return
        self._answered = True
        if cmd.kind in self.kinds:
            self.pairs.append((self._sees, cmd.kind))

    @property
    def unpredicted(self) -> int:
        return sum(1 for s, _ in self.pairs if s not in self.predictions)

    def scored(self) -> tuple[list[str], list[str]]:
        """(actual, predicted) kinds of the pairs that have a prediction."""
        actual, predicted = [], []
        for s, kind in self.pairs:
            p = self.predictions.get(s)
            if p is not None:
                actual.append(kind)
                predicted.append(p)
        return actual, predicted

    def metrics(self) -> Metrics:
        return score(*self.scored())
