"""A puppet: the original agent program, living the imitator's life without touching the match.

`proxy play --puppet 'COMMAND ... {host} {port} ...'` starts one program per imitator (the
template's `{host}` and `{port}` are a local UDP socket the puppet owns; `{team}` and `{unum}`
are the imitator's team and the uniform number it will most likely get, its place in the
team). The program talks to that socket as it would to a server:

- its `(init ...)` is answered with the imitator's own init reply (the imitator's side and
  uniform number); it never reaches the server, and it is answered again if the program sends
  it again;
- from then on it receives every datagram the imitator receives from the server, unchanged
  and in order, from the start of the match (server_param, player_param, player_type, see,
  sense_body, hear, think, ...); what comes before its init is held (at most `MAX_HELD`
  datagrams) and sent after the reply;
- every command it sends is captured, counted and paired with the see it answers
  (`understudy.play.fidelity`); none is sent to the server. Its `(done)` in synch mode lets
  the imitator finish its cycle once the puppet has answered.

With `aggregate` (the path for the uniform number the imitator got), the imitator's sees
labelled with the puppet's answers are written as a LogServer-style `.lsf` (the imitator's
init, its init reply, each see and the puppet's first body command after it), which
`understudy import` turns into cases.

The program is started in its own process group and dies with the proxy (`start_bound`); its
stdout and stderr go to `log` (else its stdout is dropped and its stderr is the proxy's). A
program that floods commands costs counting only: nothing is kept per command.
"""

from __future__ import annotations

import asyncio
import contextlib
import shlex
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from string import Formatter
from typing import IO, Final

from services.processes import start_bound, stop_group
from understudy.cases.lsf import LsfWriter
from understudy.evaluate.situations import situation
from understudy.play.fidelity import BODY_KINDS, LiveFidelity
from understudy.protocol import (
    Command,
    Init,
    ProtocolError,
    clean,
    format_command,
    parse_command,
    parse_message,
    parse_see,
    split_commands,
)

__all__ = ["MAX_HELD", "Puppet", "builtin", "check_template"]

Addr = tuple[str, int]
MAX_HELD: Final = 2000
EXIT_POLL_S: Final = 0.05  # how often a wait for the puppet's (done) looks whether it still runs
_FIELDS: Final = frozenset({"host", "port", "team", "unum"})


def builtin(agent: str = "krislet") -> str:
    """The puppet command of a built-in agent (`understudy agent NAME`), in this Python."""
    args = [sys.executable, "-m", "understudy.cli.main", "agent", agent]
    return " ".join(shlex.quote(a) for a in args) + " --server {host}:{port} --team {team}"


def check_template(template: str) -> None:
    """ValueError unless `template` is a command line with `{port}` and known placeholders."""
    try:
        fields = {f for _, f, _, _ in Formatter().parse(template) if f is not None}
    except ValueError as e:
        raise ValueError(f"a puppet command: {e}: {template!r}") from None
    if "port" not in fields or not fields <= _FIELDS:
        raise ValueError(
            "a puppet command names {port} (and may name {host}, {team}, {unum}): " + repr(template)
        )
    if not shlex.split(template):
        raise ValueError("an empty puppet command")


class Puppet(asyncio.DatagramProtocol):
    """One original agent program fed the imitator's messages; `fidelity` scores the pairs."""

    def __init__(
        self,
        template: str,
        *,
        team: str,
        unum: int,
        log: Path | None = None,
        aggregate: Callable[[int], Path] | None = None,
    ) -> None:
        check_template(template)
        self.template = template
        self.team = team
        self.unum = unum
        self.log_path = log
        self.aggregate = aggregate
        self.aggregate_path: Path | None = None
        self.fidelity = LiveFidelity()
        self.proc: subprocess.Popen[bytes] | None = None
        self.error: str | None = None
        self.version: float | None = None
        self.inits = 0
        self.malformed = 0
        self.datagrams = 0
        self._transport: asyncio.DatagramTransport | None = None
        self._peer: Addr | None = None
        self._init_reply: bytes | None = None
        self._held: deque[bytes] = deque(maxlen=MAX_HELD)
        self._joined = asyncio.Event()
        self._done = asyncio.Event()
        self._done.set()
        self._log_file: IO[bytes] | None = None
        self._writer: LsfWriter | None = None
        self._labelled = True  # the current see has its label (or there is none yet)

    # -- lifecycle ----------------------------------------------------------------------------

    @property
    def started(self) -> bool:
        """`start` has run (whether or not the program came up)."""
        return self._transport is not None

    async def start(self, timeout: float = 30.0) -> bool:
        """Bind, start the program and wait (at most `timeout` s) for its init; False if it
        did not come (the reason in `error`; the imitator plays on without a puppet)."""
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(
            lambda: self, local_addr=("127.0.0.1", 0)
        )
        self._transport = transport
        host, port = transport.get_extra_info("sockname")[:2]
        args = shlex.split(
            self.template.format(host=host, port=port, team=self.team, unum=self.unum)
        )
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._log_file = self.log_path.open("wb")
        out = self._log_file if self._log_file is not None else subprocess.DEVNULL
        try:
            self.proc = start_bound(
                args, stdout=out, stderr=self._log_file if self._log_file is not None else None
            )
        except OSError as e:
            self.error = f"could not start {args[0]!r}: {e}"
            return False
        deadline = time.monotonic() + timeout
        while not self._joined.is_set():
            if self.proc.poll() is not None:
                self.error = f"the puppet exited with {self.proc.returncode} before its init"
                return False
            if time.monotonic() > deadline:
                self.error = f"no init from the puppet in {timeout:.0f} s"
                return False
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._joined.wait(), 0.1)
        return True

    async def stop(self) -> None:
        """The match is over: stop the program (and its process group), close everything."""
        self.fidelity.finish()
        if self.proc is not None:
            await asyncio.to_thread(stop_group, self.proc)
        if self._transport is not None:
            self._transport.close()
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._log_file is not None:
            self._log_file.close()

    # -- from the server, through the imitator --------------------------------------------------

    def server_message(self, data: bytes, text: str, kind: str, own_init: Command) -> None:
        """The imitator received `data` (its cleaned `text`, of `kind`) from the server."""
        if kind == "init" and self._init_reply is None:
            self._init_reply = data
            self._open_aggregate(own_init, text)
            self._send(data)
            return
        if kind == "see":
            self._see(text)
        elif kind == "think":
            self._done.clear()
        if self._peer is None or self._init_reply is None:
            self._held.append(data)
        else:
            self._send(data)

    def _see(self, text: str) -> None:
        try:
            where = situation(parse_see(text, self.team).objects)
        except ProtocolError:
            where = "ball_unseen"
        self.fidelity.see(where)
        self._labelled = False
        if self._writer is not None:
            self._writer.write(text)

    async def answered(self, timeout: float) -> None:
        """Until the puppet's `(done)` for the latest `(think)` (at most `timeout` s), or until
        its program has exited: a dead puppet (a Pyrus2D player dies of its own bugs now and
        then) would otherwise cost every later cycle of a synch match the whole wait."""
        deadline = time.monotonic() + timeout
        while self._peer is not None and not self._done.is_set() and not self._exited():
            left = deadline - time.monotonic()
            if left <= 0:
                return
            with contextlib.suppress(TimeoutError):
                # in slices, to notice the program's exit while it is awaited
                await asyncio.wait_for(self._done.wait(), min(left, EXIT_POLL_S))

    def _exited(self) -> bool:
        """The program has exited (said once in `error`)."""
        if self.proc is None or self.proc.poll() is None:
            return False
        if self.error is None:
            self.error = f"the puppet exited with {self.proc.returncode} during the match"
        return True

    def _send(self, data: bytes) -> None:
        t = self._transport
        if self._peer is not None and t is not None and not t.is_closing():
            t.sendto(data, self._peer)

    def _open_aggregate(self, own_init: Command, reply: str) -> None:
        if self.aggregate is None or self._writer is not None:
            return
        try:
            msg = parse_message(reply)
        except ProtocolError:
            return
        if isinstance(msg, Init):
            self.aggregate_path = self.aggregate(msg.unum)
            self._writer = LsfWriter(self.aggregate_path)
            self._writer.write(format_command(own_init))
            self._writer.write(reply)

    # -- from the program --------------------------------------------------------------------

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        self.datagrams += 1
        for part in split_commands(clean(data)):
            try:
                cmd = parse_command(part)
            except ProtocolError:
                self.malformed += 1
                continue
            self._command(cmd, addr)

    def error_received(self, exc: Exception) -> None:
        pass  # the program is gone or not listening yet: the match goes on

    def _command(self, cmd: Command, addr: Addr) -> None:
        if cmd.kind in ("init", "reconnect"):
            self.inits += 1
            self._peer = addr
            if cmd.kind == "init" and len(cmd.args) > 1 and isinstance(cmd.args[1], float):
                self.version = cmd.args[1]
            self._joined.set()
            if self._init_reply is not None:
                self._send(self._init_reply)
                while self._held:
                    self._send(self._held.popleft())
            return
        if addr != self._peer:
            return
        if cmd.kind == "done":
            self._done.set()
            return
        self.fidelity.original(cmd)
        if cmd.kind in BODY_KINDS and not self._labelled:
            self._labelled = True
            if self._writer is not None:
                self._writer.write(format_command(cmd))

    def to_json(self) -> dict[str, object]:
        return {
            "command": self.template,
            "pid": self.proc.pid if self.proc is not None else None,
            "error": self.error,
            "version": self.version,
            "datagrams": self.datagrams,
            "malformed": self.malformed,
            "aggregate": str(self.aggregate_path) if self.aggregate_path else None,
        }
