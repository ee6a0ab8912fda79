"""One UDP client that plays any policy against the pitch or a real rcssserver, unchanged.

It connects with `(init Team (version V))`, follows the server's switch to the per-client port,
keeps the agent's `Perception` up to date and asks the policy for commands once per cycle: on
`(think)` when the server runs in synch (fast) mode, answered with `(done)`, otherwise on each
`sense_body`; and once on the init reply, as Krislet's brain does when it starts (its move
before kick-off goes out at once: a record proxy serves a client in full once it has spoken from
its own port). Every message both ways goes to an `.lsf` log, as a LogServer proxy would write
it (the fast-mode `(think)`/`(done)` handshake excepted: it is transport, not play).
"""

from __future__ import annotations

import asyncio
import contextlib
from dataclasses import dataclass, field
from pathlib import Path

from understudy.cases.lsf import LsfWriter
from understudy.play.agents.base import Perception, Policy
from understudy.protocol import (
    Command,
    ErrorMessage,
    Hear,
    Init,
    ProtocolError,
    Reconnect,
    See,
    SenseBody,
    clean,
    format_command,
    parse_message,
)
from understudy.protocol.messages import message_kind

__all__ = ["JOINED", "AgentRunner", "RunResult"]

JOINED = "players joined"
"""Said on stderr by a program whose players have all joined the match (`understudy agent`,
`understudy proxy play`): a harness that starts the other team waits for it."""


@dataclass
class RunResult:
    team: str
    side: str | None
    unum: int | None
    commands: dict[str, int] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    malformed: int = 0
    log: str | None = None


class _Proto(asyncio.DatagramProtocol):
    def __init__(self, runner: AgentRunner) -> None:
        self.runner = runner

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.runner._received(data, addr)

    def error_received(self, exc: Exception) -> None:
        pass


class AgentRunner:
    """Plays `policy` as one player of `team`; `run()` returns when the match is over."""

    def __init__(
        self,
        policy: Policy,
        *,
        team: str,
        host: str = "127.0.0.1",
        port: int = 6000,
        version: int = 9,
        goalie: bool = False,
        log: str | Path | None = None,
        silence_timeout: float = 5.0,
    ) -> None:
        self.policy = policy
        self.team = team
        self.server = (host, port)
        self.version = version
        self.goalie = goalie
        self.log_path = Path(log) if log is not None else None
        self.silence_timeout = silence_timeout
        self.perception = Perception(team)
        self.result = RunResult(team, None, None, log=str(log) if log is not None else None)
        self._writer: LsfWriter | None = None
        self._transport: asyncio.DatagramTransport | None = None
        self._peer: tuple[str, int] | None = None
        self._inbox: asyncio.Queue[tuple[str, bool]] = asyncio.Queue()
        self._cycles = 0
        self._thought_at = -1
        self._over = False
        self._seen_think = False  # the server runs in synch mode: think on (think)
        self.joined = asyncio.Event()  # set by the server's init reply

    async def run(self) -> RunResult:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(
            lambda: _Proto(self),
            local_addr=("127.0.0.1" if self.server[0] == "127.0.0.1" else "0.0.0.0", 0),
        )
        self._transport = transport
        if self.log_path is not None:
            self._writer = LsfWriter(self.log_path)
        try:
            self._send(Command("init", (self.team, float(self.version), self.goalie)), first=True)
            while not self._over:
                try:
                    text, think = await asyncio.wait_for(self._inbox.get(), self.silence_timeout)
                except TimeoutError:
                    break  # the server has gone
                self._handle(text, think)
        finally:
            if self._peer is not None and not self._over:
                with contextlib.suppress(OSError):
                    self._send(Command("bye"))
            transport.close()
            if self._writer is not None:
                self._writer.close()
        return self.result

    def stop(self) -> None:
        self._over = True
        self._inbox.put_nowait(("", False))

    # -- io ---------------------------------------------------------------------------------

    def _received(self, data: bytes, addr: tuple[str, int]) -> None:
        text = clean(data)
        if not text:
            return
        if self._peer is None or self._peer[0] == addr[0]:
            self._peer = addr  # the server answers from the player's own port
        self._inbox.put_nowait((text, text == "(think)"))

    def _send(self, cmd: Command, *, first: bool = False) -> None:
        text = format_command(cmd)
        dest = self.server if first or self._peer is None else self._peer
        assert self._transport is not None
        self._transport.sendto(text.encode() + b"\x00", dest)
        if cmd.kind != "done" and self._writer is not None:
            self._writer.write(text)
        if cmd.kind not in ("done", "init"):
            self.result.commands[cmd.kind] = self.result.commands.get(cmd.kind, 0) + 1

    # -- the agent's loop -------------------------------------------------------------------

    def _handle(self, text: str, think: bool) -> None:
        if think:
            self._seen_think = True
            self._think()
            self._send(Command("done"))
            return
        if self._writer is not None:
            self._writer.write(text)
        p = self.perception
        try:
            msg = parse_message(text, self.team)
        except ProtocolError:
            self.result.malformed += 1
            return
        if isinstance(msg, Init):
            p.side, p.unum, p.play_mode = msg.side, msg.unum, msg.play_mode
            self.result.side, self.result.unum = msg.side, msg.unum
            self.joined.set()
            self._think()
        elif isinstance(msg, Reconnect):
            p.side, p.play_mode = msg.side, msg.play_mode
        elif isinstance(msg, See):
            p.scene = msg.scene
            p.new_see = True
        elif isinstance(msg, SenseBody):
            p.sense = msg
            self._cycles += 1
            if not self._seen_think:
                self._think()
        elif isinstance(msg, Hear):
            if msg.sender == "referee":
                p.play_mode = msg.message
                if msg.message == "time_over":
                    self._send(Command("bye"))
                    self._over = True
            else:
                words = text.split()
                who = words[3] if msg.sender == "player" and len(words) > 4 else msg.sender
                p.heard.append((who, msg.message))
        elif isinstance(msg, ErrorMessage):
            self.result.errors.append(msg.reason)
            if message_kind(text) == "error" and self.result.unum is None:
                self._over = True  # refused at init: nothing more will come

    def _think(self) -> None:
        if self._over:
            return
        cycle = self._cycles
        if self._thought_at == cycle:
            return
        self._thought_at = cycle
        p = self.perception
        for cmd in self.policy.think(p, cycle * 100.0):
            self._send(cmd)
        p.heard.clear()
        p.new_see = False
