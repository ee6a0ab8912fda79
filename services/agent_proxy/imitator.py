"""One imitating player on UDP: init, then for every see a retrieval query and a command in time.

The see's raw text goes to the retrieval service; the answer goes to the server as soon as it
comes, in one datagram: the body command and the extras the service returned beside it (neck,
view, attention, say: a case base imported with the answer pairing), as Pyrus2D sends them
(`extras=False`: the body command alone); a fallback goes alone. With `late=LatePolicy.SEND`
(the default) the query waits up to `query_timeout_s` even past the cycle's end, and an answer
landing in the next cycle is sent (counted `late_sent`); with `LatePolicy.FALLBACK`, and always
in synch mode, its timeout is the time left in the cycle less a margin, at most
`query_timeout_s`. A query that times out or fails, or answers a `move` (the server refuses it
in play), is replaced by `understudy.play.live.safe_command` and counted by reason; so is a see
with nothing in sight, which is not queried (the service refuses empty scenes). Before kick-off
and after goals the player sends its `move` where its original did (`Moves`: from its log, or
a formation position in every pause). In synch (fast) mode it answers every `(think)` with
`(done)` once the pending query is settled. With a pace above 1 (its plan's,
`understudy.play.live.Pacer`) every see is held, a later one replacing it, and the latest is
answered at a cycle's start once that many cycles have passed since the last answer: at the
`(think)` in synch mode, at the `sense_body` in real time, as the original's own timer
decides; a pace of 1 answers every see as it comes.

Nothing a server or the service sends stops the player: a malformed datagram is counted, an
`(error ...)` is counted, the service down or slow means fallbacks. It leaves on `time_over`,
on `stop()` (a `(bye)`), or when the server has been silent for `silence_timeout` seconds.

With a `puppet` (`services.agent_proxy.puppet`), the original agent program is started and has
sent its init before the player joins; every datagram from the server is passed to it as it
arrives, each answer the player sends is paired with the puppet's for the same see (live
fidelity, in the stats), and in synch mode the `(done)` waits for the puppet's (within the
budget). The puppet is stopped when the player leaves.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, cast

from services.agent_proxy.puppet import Puppet
from services.agent_proxy.retrieval import Answer, Retrieval, RetrievalFailed
from understudy.cases.context import ContextTracker
from understudy.cases.lsf import LsfWriter
from understudy.play.live import (
    CycleClock,
    LatePolicy,
    Moves,
    Occasion,
    Pacer,
    PlayerStats,
    PlayState,
    safe_command,
)
from understudy.protocol import (
    Command,
    Hear,
    Init,
    ProtocolError,
    ServerParam,
    clean,
    format_command,
    message_kind,
    parse_message,
    parse_see,
)

__all__ = ["Imitator", "Planner", "PlayerPlan"]

Addr = tuple[str, int]
T = TypeVar("T")
_MIN_QUERY_S = 0.001  # less time than this left in the cycle: the safe command at once
# A request past its deadline is not cancelled: cancelling drops the keep-alive connection while
# the service does the work anyway, and under load the reconnects snowball. It may run on this
# long, the player falling back meanwhile and sending no second query while it is out.
_REQUEST_LIMIT_S = 2.0
_INIT_RETRY_S = 1.0


@dataclass(frozen=True, slots=True)
class PlayerPlan:
    """What a player needs once its uniform number is known: its case base, its moves
    (`understudy.play.live.Moves`: where it goes in each pause the referee gives) and its
    pace (`understudy.play.live.Pacer`: 1, every see)."""

    case_base: str
    moves: Moves
    pace: int = 1
    steady: bool = False  # the original acts at its pace whether a new see came or not


Planner = Callable[[int], PlayerPlan]


class Imitator(asyncio.DatagramProtocol):
    """Plays one player of `team` by imitation; `run()` returns its stats when it is over."""

    def __init__(
        self,
        *,
        team: str,
        server: Addr,
        retrieval: Retrieval,
        plan: Planner,
        version: int = 9,
        goalie: bool = False,
        extras: bool = True,
        margin_s: float = 0.01,
        query_timeout_s: float = 0.05,
        late: LatePolicy = LatePolicy.SEND,
        synch_budget_s: float = 0.04,
        join_timeout: float = 30.0,
        silence_timeout: float = 5.0,
        log: Path | None = None,
        puppet: Puppet | None = None,
    ) -> None:
        self.team = team
        self.server = server
        self.retrieval = retrieval
        self.planner = plan
        self.version = version
        self.goalie = goalie
        self.extras = extras  # send the answer's extras beside the body command
        self.margin_s = margin_s
        self.query_timeout_s = query_timeout_s
        self.late = late
        self.join_timeout = join_timeout
        self.silence_timeout = silence_timeout
        self.log_path = log
        self.puppet = puppet
        self.stats = PlayerStats(team)
        if puppet is not None:
            self.stats.live_fidelity = puppet.fidelity
        self.clock = CycleClock(synch_budget_s=synch_budget_s)
        # a see held to keep the original's pace (its plan's): its text and its number
        self.pacer: Pacer[tuple[str, int]] = Pacer()
        self.state = PlayState()
        # what this player knew beside each see, kept as the import keeps it for a case
        self.context = ContextTracker()
        self.plan: PlayerPlan | None = None
        self.side: str | None = None
        self.refused: str | None = None
        self.internal_errors: list[str] = []
        self._transport: asyncio.DatagramTransport | None = None
        self._peer: Addr | None = None
        self._writer: LsfWriter | None = None
        self.joined = asyncio.Event()
        self._over = asyncio.Event()
        self._last_heard = time.monotonic()
        self._pending: asyncio.Task[None] | None = None
        self._request: asyncio.Task[Answer] | None = None  # the query out at the service
        self._tasks: set[asyncio.Task[Any]] = set()
        self._bye_sent = False

    # -- lifecycle ----------------------------------------------------------------------------

    async def run(self) -> PlayerStats:
        loop = asyncio.get_running_loop()
        local = "127.0.0.1" if self.server[0] == "127.0.0.1" else "0.0.0.0"
        transport, _ = await loop.create_datagram_endpoint(lambda: self, local_addr=(local, 0))
        self._transport = transport
        if self.log_path is not None:
            self._writer = LsfWriter(self.log_path)
        try:
            puppet = self.puppet
            if puppet is not None and not puppet.started:
                await puppet.start(self.join_timeout)
            if puppet is not None and puppet.error is not None:
                self.internal_errors.append(f"puppet: {puppet.error}")
            if await self._join():
                while not self._over.is_set():
                    with contextlib.suppress(TimeoutError):
                        await asyncio.wait_for(self._over.wait(), self.silence_timeout / 4)
                    if time.monotonic() - self._last_heard > self.silence_timeout:
                        break  # the server has gone
        finally:
            pending = self._pending
            if pending is not None and not pending.done():
                # the answer in flight is due within the cycle: let it go out before the bye
                await asyncio.wait([pending], timeout=self.clock.step_s)
            self._leave()
            for t in list(self._tasks):
                t.cancel()
            await asyncio.gather(*self._tasks, return_exceptions=True)
            transport.close()
            if self._writer is not None:
                self._writer.close()
            if self.puppet is not None:
                await self.puppet.stop()
        return self.stats

    async def _join(self) -> bool:
        """Send init until the server answers (it may not be up yet)."""
        init = self._init_command()
        deadline = time.monotonic() + self.join_timeout
        while not self._over.is_set() and time.monotonic() < deadline:
            self._send(init, to=self.server)
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self.joined.wait(), _INIT_RETRY_S)
            if self.joined.is_set() or self.refused is not None:
                break
        self._last_heard = time.monotonic()
        return self.joined.is_set()

    def _init_command(self) -> Command:
        return Command("init", (self.team, float(self.version), self.goalie))

    def stop(self) -> None:
        """Leave the match: the answer in flight goes out, then a `(bye)`."""
        self._over.set()

    def _leave(self) -> None:
        if self.joined.is_set() and not self._bye_sent and self._transport is not None:
            self._bye_sent = True
            with contextlib.suppress(OSError):
                self._send(Command("bye"))

    # -- io -----------------------------------------------------------------------------------

    def _send(self, cmd: Command, *more: Command, to: Addr | None = None) -> None:
        """`cmd` and `more` in one datagram (the server reads each command of it in turn), and
        one line of the log, as the record proxy logs a client's datagram."""
        if self._transport is None or self._transport.is_closing():
            return
        text = "".join(format_command(c) for c in (cmd, *more))
        self._transport.sendto(text.encode() + b"\x00", to or self._peer or self.server)
        for c in (cmd, *more):  # in order, as the import's tracker reads the logged line
            self.context.sent(c)
        if self._writer is not None and cmd.kind != "done":
            self._writer.write(text)

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        now = time.monotonic()
        self._last_heard = now
        try:
            text = clean(data)
            if self.puppet is not None:
                self.puppet.server_message(data, text, message_kind(text), self._init_command())
            self._received(text, addr, now)
        except ProtocolError:
            self.stats.malformed += 1
        except Exception as e:  # nothing the server sends may stop the player
            self.internal_errors.append(f"{type(e).__name__}: {e}")

    def error_received(self, exc: Exception) -> None:
        pass  # the server not listening (yet): init is retried; in play, silence ends it

    def _received(self, text: str, addr: Addr, now: float) -> None:
        kind = message_kind(text)
        if self._writer is not None and kind != "think":
            self._writer.write(text)
        self.context.server_text(text, self.team, self.side)
        if kind == "see":
            self._see(text, now)
        elif kind == "sense_body":
            self.clock.sense_body(now)
            if not self.clock.synch:
                self._release(now)
        elif kind == "think":
            self.clock.think(now)
            # a steady original's stale see is answered again in synch mode only: there the
            # cycle's sees are in by its think, where in real time a cycle's start cannot tell
            # whether its see is still to come (answering the last one again at the sense_body,
            # the demo's real-time imitators agreed with their Krislet puppets on .976 of kinds,
            # against 1.000)
            self.pacer.steady = self.plan is not None and self.plan.steady
            self._release(now)  # the cycle's sees are in: the latest is answered, as at a timer
            self._spawn(self._think())
        elif kind == "hear":
            msg = parse_message(text, self.team)
            if isinstance(msg, Hear) and msg.sender == "referee":
                occasion = self.state.referee(msg.message)
                if occasion is not None:
                    self._move(occasion)
                if self.state.over:
                    self._leave()
                    self._over.set()
        elif kind == "init" and not self.joined.is_set():
            msg = parse_message(text)
            if isinstance(msg, Init):
                self._peer = addr  # the server answers from the player's own port
                self.side = msg.side
                self.stats.unum = msg.unum
                self.plan = self.planner(msg.unum)
                self.pacer = Pacer(every=self.plan.pace)  # steady from the first think on
                self.stats.pace = self.plan.pace
                self.state.play_mode = msg.play_mode
                self.joined.set()
                if self.state.move_allowed:
                    self._move(Occasion.START)
        elif kind == "server_param":
            msg = parse_message(text)
            if isinstance(msg, ServerParam):
                self.clock.step_s = msg.number("simulator_step", 100.0) / 1000.0
                self.stats.step_ms = 1e3 * self.clock.step_s
        elif kind in ("error", "warning"):
            reason = text[len(kind) + 2 :].rstrip(")").strip() or kind
            self.stats.server_errors[reason] += 1
            if kind == "error" and not self.joined.is_set():
                self.refused = reason  # the init was refused: there is no player
        elif not kind:
            self.stats.malformed += 1

    def _move(self, occasion: Occasion) -> None:
        move = self.plan.moves.at(occasion) if self.plan is not None else None
        if move is not None:
            self._send(move)
            self.stats.actions["move"] += 1

    def _spawn(self, coro: Coroutine[Any, Any, T]) -> asyncio.Task[T]:
        task = asyncio.ensure_future(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        return task

    # -- imitation ----------------------------------------------------------------------------

    def _see(self, text: str, now: float) -> None:
        if self._over.is_set():
            return  # the match is over: nothing to answer
        self.stats.sees += 1
        self.stats.see_arrived(now, self.clock.into_cycle(now))
        see = self.puppet.fidelity.sees if self.puppet is not None else self.stats.sees
        self.stats.paced += self.pacer.held is not None  # a held see this one replaces
        if self.pacer.see((text, see), self.clock.landing) is None:
            return  # held: answered at a cycle's start once the pace allows, unless replaced
        self._ask(text, see, now)

    def _release(self, now: float) -> None:
        """Answer the see held for the pace, if its cycle has come: in synch mode at the
        `(think)`, once the cycle's sees are in; in real time at the cycle's start, where no
        later see of the cycle is known to come (a see-driven original's every see, a timer's
        any moment)."""
        again = self.pacer.held is None  # what comes is the latest see, answered again
        due = self.pacer.due(self.clock.landing)
        if due is not None and not self._over.is_set():
            self.stats.again += again
            self._ask(due[0], due[1], now)

    def _ask(self, text: str, see: int, now: float) -> None:
        """Query the service for this see's answer (or answer it with the safe command)."""
        self.pacer.answering(self.clock.landing)  # a later see of this cycle waits its turn
        cycle = self.clock.cycles
        left = self.clock.time_left(now) - self.margin_s
        if not self.clock.synch:
            # sending late beats the safe command, which the original would not send
            late_ok = self.late is LatePolicy.SEND
            left = self.query_timeout_s if late_ok else min(left, self.query_timeout_s)
        if "(" not in text[1:]:
            # nothing in sight: the service refuses an empty scene, and the safe command
            # (turn to look for the ball) is what the original does then too
            self._answer(text, see, None, cycle, now, "empty_see")
            return
        if self.plan is None or left < _MIN_QUERY_S:
            self._answer(text, see, None, cycle, now, "no_time")
            return
        if self._request is not None and not self._request.done():
            self._answer(text, see, None, cycle, now, "busy")  # the last query is still out
            return
        # the request is out from here on, before any other datagram of this loop turn is
        # handled: sees that arrive together then find it busy instead of queueing beside it
        self.stats.queries += 1
        self._request = self._spawn(
            self.retrieval.answer(
                self.plan.case_base,
                text,
                self.team,
                self.side,
                _REQUEST_LIMIT_S,
                self.context.now(),
            )
        )
        self._pending = self._spawn(self._query(self._request, text, see, cycle, now, left))

    async def _query(
        self,
        request: asyncio.Task[Answer],
        text: str,
        see: int,
        cycle: int,
        t0: float,
        budget: float,
    ) -> None:
        reason: str | None = None
        answer: Answer | None = None
        await asyncio.wait([request], timeout=budget)
        if not request.done():
            reason = "timeout"  # answered by the fallback; the request runs on, unanswered
        elif isinstance(request.exception(), RetrievalFailed):
            reason = cast(RetrievalFailed, request.exception()).reason
        else:
            answer = request.result()
            if answer.command.kind == "move":
                reason = "move_answer"  # refused by the server outside kick-off
        if reason is not None or answer is None:
            self._answer(text, see, None, cycle, t0, reason)
        else:
            extras = answer.extras if self.extras else ()
            self._answer(text, see, answer.command, cycle, t0, None, extras)

    def _answer(
        self,
        text: str,
        see: int,
        cmd: Command | None,
        cycle: int,
        t0: float,
        reason: str | None,
        extras: tuple[Command, ...] = (),
    ) -> None:
        if cmd is None:
            try:
                scene = parse_see(text, self.team, self.side)
            except ProtocolError:
                scene = None
            cmd = safe_command(scene)
        self._send(cmd, *extras)
        if self.puppet is not None:
            self.puppet.fidelity.imitator(see, cmd, fallback=reason is not None)
        self.stats.answer(
            time.monotonic() - t0,
            cmd,
            late=self.clock.cycles > cycle,
            fallback=reason,
            extras=extras,
        )

    async def _think(self) -> None:
        pending = self._pending
        if pending is not None and not pending.done():
            await asyncio.wait([pending])  # bounded: the query has the cycle's budget
        if self.puppet is not None:
            # its answer to this cycle's see comes before its done: so it is paired with it
            await self.puppet.answered(self.clock.time_left(time.monotonic()))
        self._send(Command("done"))
        self.clock.done()
