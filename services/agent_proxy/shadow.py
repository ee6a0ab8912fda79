"""The shadow mode: record, and ask the retrieval service what the imitator would do for every
see, scored against the command the real player sent next.

It is a relay `Observer`: it runs after each datagram was forwarded and logged, and the query
is a task of its own, so the real player's traffic never waits for it. A query that fails
leaves its see without a prediction (counted as a fallback, by reason); a prediction that
arrives after the next cycle began is a would-be deadline miss.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass, field

from services.agent_proxy.relay import Session
from services.agent_proxy.retrieval import Retrieval, RetrievalFailed
from understudy.cases.context import CaseContext, ContextTracker
from understudy.play.live import CycleClock, PlayerStats, ShadowScore
from understudy.protocol import ProtocolError, message_kind, parse_command, split_commands

__all__ = ["Shadow", "ShadowPlayer"]


@dataclass
class ShadowPlayer:
    stats: PlayerStats
    score: ShadowScore
    clock: CycleClock = field(default_factory=CycleClock)
    # what the player knew beside each see, kept as the import keeps it for a case
    context: ContextTracker = field(default_factory=ContextTracker)

    def to_json(self) -> dict[str, object]:
        out = self.stats.to_json()
        m = self.score.metrics()
        out["accuracy"] = m.accuracy
        out["global_f"] = m.global_f
        out["per_action"] = m.to_json()["per_action"]
        out["scored"] = m.count
        out["unpredicted"] = self.score.unpredicted
        return out


class Shadow:
    """Imitation measured live, one `ShadowPlayer` per recorded player."""

    def __init__(
        self,
        retrieval: Retrieval,
        case_base: Callable[[str, int], str],
        *,
        kinds: Collection[str] | None = ("kick", "dash", "turn"),
        timeout_s: float = 2.0,
    ) -> None:
        self.retrieval = retrieval
        self.case_base = case_base
        self.kinds = kinds
        self.timeout_s = timeout_s
        self.players: dict[int, ShadowPlayer] = {}  # by session id
        self.order: list[ShadowPlayer] = []
        self._tasks: set[asyncio.Task[None]] = set()

    def _player(self, s: Session) -> ShadowPlayer | None:
        if s.team is None or s.unum is None:
            return None
        p = self.players.get(id(s))
        if p is None:
            p = ShadowPlayer(PlayerStats(s.team, s.unum), ShadowScore(self.kinds))
            self.players[id(s)] = p
            self.order.append(p)
        return p

    def client_message(self, session: Session, text: str, now: float) -> None:
        p = self._player(session)
        if p is None:
            return
        cmds = []
        for part in split_commands(text):
            try:
                cmds.append(parse_command(part))
            except ProtocolError:
                continue  # the server will say so; offline it is a malformed line
        p.score.datagram(cmds)
        for cmd in cmds:
            p.context.sent(cmd)

    def server_message(self, session: Session, text: str, now: float) -> None:
        p = self._player(session)
        if p is None:
            return
        kind = message_kind(text)
        p.context.server_text(text, session.team, session.side)
        if kind == "sense_body":
            p.clock.sense_body(now)
        elif kind == "think":
            p.clock.think(now)
        elif kind == "see":
            see = p.score.see()
            p.stats.sees += 1
            assert session.team is not None and session.unum is not None
            cb = self.case_base(session.team, session.unum)
            task = asyncio.ensure_future(
                self._query(
                    p, cb, session.team, session.side, text, see, p.clock.cycles, now,
                    p.context.now(),
                )
            )  # fmt: skip
            self._tasks.add(task)
            task.add_done_callback(self._tasks.discard)

    def session_closed(self, session: Session) -> None:
        self.players.pop(id(session), None)

    async def _query(
        self,
        p: ShadowPlayer,
        case_base: str,
        team: str,
        side: str | None,
        text: str,
        see: int,
        cycle: int,
        t0: float,
        context: CaseContext,
    ) -> None:
        p.stats.queries += 1
        try:
            answer = await self.retrieval.answer(
                case_base, text, team, side, self.timeout_s, context
            )
        except RetrievalFailed as e:
            p.stats.fallbacks[e.reason] += 1
            return
        p.score.predicted(see, answer.command.kind)
        p.stats.answer(time.monotonic() - t0, answer.command, late=p.clock.cycles > cycle)

    async def drain(self) -> None:
        """Wait for the queries still in flight."""
        while self._tasks:
            await asyncio.gather(*self._tasks, return_exceptions=True)

    def to_json(self) -> dict[str, object]:
        return {"players": [p.to_json() for p in self.order]}
