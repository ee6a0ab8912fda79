"""The practice pitch on UDP: rcssserver's player protocol over a `World`.

A thin asyncio shell. A client sends `(init Team (version V) [(goalie)])` to the server's port
and gets its answers from a fresh per-client port, as with rcssserver; every later command goes
to that port. Each cycle the server steps the world, sends every player the referee's messages
(before the `sense_body`, as rcssserver), its `sense_body`, what it heard and its `see`s when
they are due.

Two clocks:

- real time: a cycle every `simulator_step` ms.
- fast (rcssserver's synch mode): after a cycle's messages every client gets `(think)`; the next
  cycle starts as soon as every client has answered `(done)` (a client that never sends done
  counts as done once it sent any command that cycle), or after `think_timeout` seconds. Like
  rcssserver, which exits once more than 20 cycles in a row went without every `(done)` (of
  1.25 s each), the pitch ends a match that has waited so for more than `MAX_CYCLES_MISSED`
  cycles and `give_up_s` seconds in a row: a client that died without a `(bye)` would
  otherwise cost every later cycle its whole wait.

Sees come when rcssserver would send them (`understudy.pitch.see_timer`): up to protocol 17 a
see every `send_step` ms (150 ms in normal view, half in narrow, twice in wide, half again in
low quality) at a phase in the cycle fixed by the 10 ms turn in which the player's `init` was
taken; from 18 (or after `(synch_see)`) a see with the sense_body every 1, 2 or 3 cycles
(narrow, normal, wide), which ones counted from the connection. In real time each see goes out
at its offset inside the cycle; in fast mode the sees due up to `synch_offset` ms into the cycle
go before the `(think)` and the later ones once the cycle's `(done)`s are in, before the next
step, as in rcssserver's synch mode.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import random
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, cast

from understudy.pitch.game_log import GameLogWriter
from understudy.pitch.params import (
    MAX_VERSION,
    MIN_VERSION,
    player_param_message,
    player_type_message,
    server_param_message,
)
from understudy.pitch.see_timer import SeeCount, SeeTimer, see_interval
from understudy.pitch.sensors import (
    change_player_type_message,
    referee_message,
    sense_body_message,
)
from understudy.pitch.vision import VisionParams, see_message
from understudy.pitch.world import Body, CommandRefused, World
from understudy.protocol import (
    COMMAND_KINDS,
    Command,
    ProtocolError,
    clean,
    parse_command,
    split_commands,
)
from understudy.protocol.messages import message_kind
from understudy.soccer.play_modes import under_way

__all__ = ["MAX_CYCLES_MISSED", "PitchServer"]

MAX_CYCLES_MISSED: Final = 20
"""rcssserver's: cycles in a row in synch mode without every client's `(done)` it tolerates."""


@dataclass
class _Client:
    body: Body
    addr: tuple[str, int]
    transport: asyncio.DatagramTransport
    version: int
    see_count: SeeCount
    synch_see: bool = False
    thinks: int = 0  # (think) sent
    dones: int = 0  # (done) received; a late done only pays off an old think
    acted: bool = False
    uses_done: bool = False
    errors: int = 0
    connected: bool = True
    commands: Counter[str] = field(default_factory=Counter)
    play_commands: Counter[str] = field(default_factory=Counter)  # with the match under way

    def send(self, text: str) -> None:
        if self.connected and not self.transport.is_closing():
            self.transport.sendto(text.encode() + b"\x00", self.addr)


class _Endpoint(asyncio.DatagramProtocol):
    def __init__(self, server: PitchServer, client: _Client | None = None) -> None:
        self.server = server
        self.client = client
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        try:
            if self.client is None:
                self.server._on_main(data, addr, self)
            else:
                self.server._on_client(self.client, data)
        except Exception as e:  # a bad datagram must never stop the match
            self.server.internal_errors.append(f"{type(e).__name__}: {e}")

    def error_received(self, exc: Exception) -> None:
        pass  # an unreachable client: its messages are dropped, the match goes on


class PitchServer:
    """The pitch: bind with `start()`, play with `run()`, read `summary()`.

    With `game_log` (a folder) it writes the server's game logs there, as rcssserver does
    (`understudy.pitch.game_log`): `incomplete.rcg`/`.rcl` while it plays, renamed by `close()`;
    `game_logs` holds their paths.
    """

    def __init__(
        self,
        world: World | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = 6000,
        fast: bool = False,
        think_timeout: float = 0.1,
        noise: bool = False,
        seed: int | None = None,
        game_log: str | Path | None = None,
        give_up_s: float = 25.0,
    ) -> None:
        self.world = world if world is not None else World()
        if fast and not self.world.params.num("synch_mode"):
            # a client reads synch mode from server_param: told 0 while it gets (think)s, an
            # agent2d-style player decides on its own clock and its commands miss the cycles
            self.world.params = self.world.params.replace(synch_mode=1)
        self.host = host
        self.port = port
        self.fast = fast
        self.think_timeout = think_timeout
        self.give_up_s = give_up_s  # rcssserver: 20 missed waits of 1.25 s
        self.gave_up: str | None = None  # why the match ended before its time
        self._missed: tuple[int, float] = (0, 0.0)  # incomplete waits in a row, their seconds
        self.rng = random.Random(seed) if noise else None
        if noise and self.world.rng is None:
            self.world.rng = random.Random(seed)
        self.clients: dict[tuple[str, int], _Client] = {}
        self.by_addr: dict[tuple[str, int], _Client] = {}
        self.records: dict[tuple[str, int], _Client] = {}
        self.internal_errors: list[str] = []
        self.garbage = 0
        self._main: asyncio.DatagramTransport | None = None
        self._stop = asyncio.Event()
        self._wake = asyncio.Event()
        p = self.world.params
        self.see_timer = SeeTimer(
            int(p.num("simulator_step")),
            int(p.num("send_step")),
            int(p.num("synch_see_offset")),
            int(p.num("synch_offset")),
        )
        self._cycle_no = 0  # cycles run; cycle k starts at see_timer.cycle_start(k)
        self._cycle_t: float | None = None  # the loop time at which the current cycle started
        self._late_offers: list[tuple[int, bool]] = []  # fast mode: due after the think
        self._connecting: set[tuple[str, int]] = set()
        self._tasks: set[asyncio.Future[None]] = set()
        self._timers: list[asyncio.TimerHandle] = []
        w = self.world
        self.game_log = (
            GameLogWriter(game_log, w.params, w.player_params, w.types)
            if game_log is not None
            else None
        )

    async def start(self) -> int:
        """Bind the server's port (0 picks a free one) and return it."""
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(
            lambda: _Endpoint(self), local_addr=(self.host, self.port)
        )
        self._main = transport
        self.port = int(transport.get_extra_info("sockname")[1])
        return self.port

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()

    async def run(self, max_cycles: int | None = None) -> dict[str, Any]:
        """Play until the match ends, `max_cycles` cycles pass, or `stop()`."""
        if self._main is None:
            await self.start()
        loop = asyncio.get_running_loop()
        step_s = self.world.params.num("simulator_step") / 1000.0
        self._cycle_t = loop.time()  # the see timer starts with the match clock
        next_t = self._cycle_t + step_s
        while not self._stop.is_set():
            if self.fast and self.clients:
                t0 = loop.time()
                complete = await self._wait_for_done()
                if self._missing(complete, loop.time() - t0):
                    break
            else:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._stop.wait(), max(0.0, next_t - loop.time()))
                next_t += step_s
            if self._stop.is_set():
                break
            self._cycle(loop)
            if self.world.finished or (max_cycles is not None and self.world.cycles >= max_cycles):
                break
        if self.world.finished:
            await asyncio.sleep(0)  # let the last messages go out
        return self.summary()

    def close(self) -> None:
        for t in self._timers:
            t.cancel()
        for c in self.records.values():
            c.connected = False
            c.transport.close()
        if self._main is not None:
            self._main.close()
        if self.game_log is not None:
            self.game_log.close(self.world)

    @property
    def game_logs(self) -> dict[str, str] | None:
        """The game log's and the command log's paths (final once closed)."""
        if self.game_log is None:
            return None
        return {"rcg": str(self.game_log.rcg_path), "rcl": str(self.game_log.rcl_path)}

    # -- the cycle --------------------------------------------------------------------------

    async def _wait_for_done(self) -> bool:
        """Until every client sent a think has answered, or the think timeout: whether all did
        (a stop counts as all)."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.think_timeout
        while not self._stop.is_set():
            # as rcssserver, it waits only for those it sent a think: not one joining meanwhile
            if all(
                c.dones >= c.thinks if c.uses_done else c.acted
                for c in self.clients.values()
                if c.thinks
            ):
                return True
            left = deadline - loop.time()
            if left <= 0:
                return False
            self._wake.clear()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._wake.wait(), left)
        return True

    def _missing(self, complete: bool, waited_s: float) -> bool:
        """Count an incomplete wait (once the clock runs, as rcssserver); True once the match
        has waited too long in a row to go on."""
        if complete or self.world.time <= 0:
            self._missed = (0, 0.0) if complete else self._missed
            return False
        n, s = self._missed[0] + 1, self._missed[1] + waited_s
        self._missed = (n, s)
        if n > MAX_CYCLES_MISSED and s >= self.give_up_s:
            self.gave_up = f"clients missed {n} cycles in a row ({s:.1f} s without every (done))"
            return True
        return False

    def _cycle(self, loop: asyncio.AbstractEventLoop) -> None:
        w = self.world
        self._timers = [t for t in self._timers if not t.cancelled() and t.when() > loop.time()]
        for at, synch in self._late_offers:  # the last cycle's, after its (done)s
            self._offer_see(at, synch)
        self._late_offers = []
        w.step()
        self._cycle_no += 1
        if self.game_log is not None:
            self.game_log.cycle(w)
        self._cycle_t = loop.time()
        timer = self.see_timer
        start_ms = timer.cycle_start(self._cycle_no)
        for c in list(self.clients.values()):
            c.acted = False
            for e in w.events:
                if e.startswith("change_player_type "):
                    _, side, unum, tid = e.split()
                    c.send(change_player_type_message(c.body.side, side, int(unum), int(tid)))
            # as rcssserver: the referee before the sense_body (one a command caused came when
            # the command did, in the cycle before, so before this sense_body too)
            for t, mode in w.referee:
                c.send(referee_message(t, mode))
            c.send(sense_body_message(c.body, w.time, c.version))
            for h in c.body.heard:
                c.send(h)
        # at one instant the server offers the timed sees before the synch ones
        offers = [(at, False) for at in timer.offers(start_ms, start_ms + timer.sim_step)]
        offers = sorted([*offers, (timer.synch_offer(self._cycle_no), True)])
        if self.fast:
            think = start_ms + timer.synch_offset
            for at, synch in offers:
                if at <= think:
                    self._offer_see(at, synch)
            self._late_offers = [(at, synch) for at, synch in offers if at > think]
            for c in self.clients.values():
                c.thinks += 1
                c.send("(think)")
            return
        for at, synch in offers:
            if at == start_ms:
                self._offer_see(at, synch)
            else:
                delay = (at - start_ms) / 1000.0
                self._timers.append(loop.call_later(delay, self._offer_see, at, synch))

    def _offer_see(self, at: int, synch: bool) -> None:
        """The server's see offer at `at` to every player on that timer (timed or synch)."""
        for c in list(self.clients.values()):
            if c.synch_see != synch:
                continue
            view = c.body.view
            if c.see_count.offer(at, see_interval(view.width, view.quality, synch)):
                self._send_see(c)

    def _joined_ms(self) -> int:
        """From which simulated instant a player connecting now counts its see offers."""
        timer = self.see_timer
        if self.fast:
            return timer.joined_synch(self._cycle_no)
        start = timer.cycle_start(self._cycle_no)
        if self._cycle_t is None:
            return start
        loop = asyncio.get_running_loop()
        # a cycle run late: the init is taken at the latest with the next cycle's first turn
        into = min((loop.time() - self._cycle_t) * 1000.0, float(timer.sim_step))
        return timer.joined_real_time(start + max(0.0, into))

    def _send_see(self, c: _Client) -> None:
        if not c.connected or (c.body.side, c.body.unum) not in self.world.players:
            return
        sp = self.world.params
        vp = VisionParams.for_version(
            c.version,
            quantize_step=sp.num("quantize_step"),
            quantize_step_l=sp.num("quantize_step_l"),
            visible_angle=sp.num("visible_angle"),
            visible_distance=sp.num("visible_distance"),
        )
        c.send(
            see_message(
                self.world.snapshot(),
                (c.body.side, c.body.unum),
                c.version,
                c.body.view,
                vp,
                self.rng,
            )
        )

    # -- connecting ------------------------------------------------------------------------

    def _on_main(self, data: bytes, addr: tuple[str, int], ep: _Endpoint) -> None:
        known = self.by_addr.get(addr)
        if known is not None:
            self._on_client(known, data)
            return
        text = clean(data)
        assert ep.transport is not None
        kind = message_kind(text)
        if kind not in ("init", "reconnect"):
            self.garbage += 1
            ep.transport.sendto(b"(error unknown_command)\x00", addr)
            return
        try:
            cmd = parse_command(text)
        except ProtocolError:
            self.garbage += 1
            ep.transport.sendto(b"(error illegal_command_form)\x00", addr)
            return
        if addr in self._connecting:
            return
        self._connecting.add(addr)
        joined = self._joined_ms()
        task = asyncio.ensure_future(self._connect(cmd, text, addr, ep.transport, joined))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        task.add_done_callback(lambda _t: self._connecting.discard(addr))

    async def _connect(
        self,
        cmd: Command,
        text: str,
        addr: tuple[str, int],
        main: asyncio.DatagramTransport,
        joined: int,
    ) -> None:
        w = self.world
        team = str(cmd.args[0])
        try:
            if cmd.kind == "init":
                version = int(float(cmd.args[1]))
                if not MIN_VERSION <= version <= MAX_VERSION:
                    main.sendto(b"(error illegal_client_version)\x00", addr)
                    return
                body = w.add_player(team, version, bool(cmd.args[2]))
                old = None
            else:
                body = w.reconnect(team, int(float(cmd.args[1])))
                old = self.clients.get((body.side, body.unum))
                version = old.version if old is not None else int(body.version)
        except CommandRefused as e:
            main.sendto(f"(error {e.reason})".encode() + b"\x00", addr)
            return
        loop = asyncio.get_running_loop()
        transport, proto = await loop.create_datagram_endpoint(
            lambda: _Endpoint(self), local_addr=(self.host, 0)
        )
        # it counts no offer made while its port was being opened
        joined = max(joined, self._joined_ms())
        client = _Client(body, addr, transport, version, SeeCount(joined))
        client.synch_see = version >= 18
        proto.client = client
        if old is not None:
            old.connected = False
            self.by_addr.pop(old.addr, None)
            client.commands = old.commands
            client.errors = old.errors
        self.clients[(body.side, body.unum)] = client
        self.records[(body.side, body.unum)] = client
        self.by_addr[addr] = client
        if self.game_log is not None:
            # stamped with the step after which the player counts as connected: the one its see
            # offers count from (`joined`), as the logs' readers take it
            self.game_log.received(body.team, body.unum, text)
        if cmd.kind == "init":
            client.send(f"(init {body.side} {body.unum} {w.play_mode})")
        else:
            client.send(f"(reconnect {body.side} {w.play_mode})")
        client.send(server_param_message(w.params, version))
        client.send(player_param_message(w.player_params, version))
        for t in w.types:
            client.send(player_type_message(t, version))
        if client.synch_see:
            client.send("(ok synch_see)")
        self._wake.set()

    # -- commands ---------------------------------------------------------------------------

    def _on_client(self, c: _Client, data: bytes) -> None:
        text = clean(data)
        if self.game_log is not None and c.connected:
            self.game_log.received(c.body.team, c.body.unum, text)
        for part in split_commands(text):
            self._command(c, part)
        self._wake.set()

    def _command(self, c: _Client, text: str) -> None:
        kind = message_kind(text)
        if kind not in COMMAND_KINDS:
            c.errors += 1
            c.send("(error unknown_command)")
            return
        try:
            cmd = parse_command(text)
        except ProtocolError:
            c.errors += 1
            c.send("(error illegal_command_form)")
            return
        c.commands[cmd.kind] += 1
        w = self.world
        if under_way(w.play_mode) and cmd.kind != "done":
            c.play_commands[cmd.kind] += 1
        if cmd.kind == "done":
            c.uses_done = True
            c.dones += 1
            return
        c.acted = True
        if cmd.kind == "sense_body":
            c.send(sense_body_message(c.body, w.time, c.version))
        elif cmd.kind == "score":
            c.send(f"(score {w.time} {w.score['l']} {w.score['r']})")
        elif cmd.kind == "bye":
            c.connected = False
            self.clients.pop((c.body.side, c.body.unum), None)
            w.remove_player(c.body.side, c.body.unum)
            if self.game_log is not None:
                self.game_log.left(c.body)
        elif cmd.kind == "synch_see":
            c.synch_see = True
            c.send("(ok synch_see)")
        elif cmd.kind == "compression":
            c.send(f"(ok compression {int(cmd.numbers[0])})")
        elif cmd.kind in ("ear", "clang", "gaussian_see", "change_focus"):
            return
        else:
            try:
                w.command(c.body, cmd)
            except CommandRefused as e:
                c.errors += 1
                c.send(f"(error {e.reason})")

    # -- the result -------------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """Score, cycles, and per player its command counts (all, and `play_commands`: those
        sent with the match under way, `understudy.soccer.play_modes`), refused commands, and
        from its true position each cycle of play_on: those cycles, the ones it ended within
        1 m of the ball (`NEAR_BALL`), its mean distance to the ball and its kicks that
        reached it; `gave_up` says why a synch-mode match ended early (None: it did not)."""
        w = self.world
        players = []
        for (side, unum), c in sorted(self.records.items()):
            players.append(
                {
                    "team": c.body.team,
                    "unum": unum,
                    "side": side,
                    "commands": {k: v for k, v in sorted(c.commands.items()) if k != "done"},
                    "play_commands": dict(sorted(c.play_commands.items())),
                    "errors": c.errors,
                    "play_cycles": c.body.play_cycles,
                    "near_ball_cycles": c.body.near_ball_cycles,
                    "ball_distance_mean": (
                        round(c.body.ball_distance_sum / c.body.play_cycles, 3)
                        if c.body.play_cycles
                        else None
                    ),
                    "ball_kicks": c.body.ball_kicks,
                    "log": None,
                }
            )
        return {
            "score": [w.score["l"], w.score["r"]],
            "teams": [w.teams["l"], w.teams["r"]],
            "cycles": w.cycles,
            "time": w.time,
            "play_mode": w.play_mode,
            "finished": w.finished,
            "gave_up": self.gave_up,
            "players": players,
            "garbage_datagrams": self.garbage,
            "internal_errors": self.internal_errors[:10],
        }

    def summary_json(self) -> str:
        return json.dumps(self.summary(), indent=2)
