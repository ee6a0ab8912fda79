"""The soccer servers a match benchmark plays on: the practice pitch, or a real rcssserver.

Both are one match's server process behind one interface (`MatchServer`), so a benchmark plays
the same match on either:

- `PitchServer`: `understudy pitch` on a free port, kicking off once every player joined,
  writing its JSON summary at the end;
- `RcssServer`: an rcssserver binary on three free ports (player, coach, online coach) with its
  own configuration folder (`RCSS_CONF_DIR`) and log folder inside the match's folder, in
  auto mode (two halves of `cycles / 2`, no extra time, no penalties, ending by itself). A
  monitor client on the player port (as rcssmonitor is) counts the players on the field and
  kicks off (`(dispstart)`) once all have joined; the summary is read from the server's game
  and command logs (`understudy.cases.game_summary`). The process runs in its own group and
  dies with us (`services.processes.start_bound`); leaving the context stops it, on failure
  and on Ctrl-C too.

`find_rcssserver` says which binary an optional test may use: `UNDERSTUDY_RCSSSERVER`, else the
build folder that `../shared/servers/README.md` builds in.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Final, Protocol

ROOT = Path(__file__).resolve().parents[2]

RCSSSERVER_ENV: Final = "UNDERSTUDY_RCSSSERVER"
DEFAULT_RCSSSERVER: Final = Path("/tmp/rcss-build/rcssserver")
# the libraries of a build tree (an installed server finds its own in the system's path)
_BUILD_LIBRARIES: Final = ("rcss/net", "rcss/gzip", "rcss/conf", "rcss/clang")
_CYCLES_PER_SECOND: Final = 10  # the server's half_time is in seconds, its cycle 100 ms
_START_S: Final = 30.0
_JOIN_S: Final = 120.0
_SHOW_PLAYER: Final = re.compile(r"\(\((?:l|r) \d+\) \d+ (0x[0-9a-fA-F]+|\d+) ")

__all__ = [
    "DEFAULT_RCSSSERVER",
    "RCSSSERVER_ENV",
    "MatchServer",
    "PitchServer",
    "RcssServer",
    "ServerFactory",
    "find_rcssserver",
    "understudy_args",
    "wait_udp",
]


def find_rcssserver() -> Path | None:
    """The rcssserver binary to use: `$UNDERSTUDY_RCSSSERVER`, else `DEFAULT_RCSSSERVER`, if it
    is an executable file; None otherwise."""
    chosen = os.environ.get(RCSSSERVER_ENV)
    path = Path(chosen) if chosen else DEFAULT_RCSSSERVER
    return path if path.is_file() and os.access(path, os.X_OK) else None


def wait_udp(port: int, what: str = "the server", timeout: float = _START_S) -> None:
    """Until a server answers on its UDP port (a malformed init gets an error back)."""
    deadline = time.monotonic() + timeout
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(0.2)
        while time.monotonic() < deadline:
            s.sendto(b"(hello)", ("127.0.0.1", port))
            try:
                s.recvfrom(4096)
                return
            except (TimeoutError, ConnectionRefusedError):
                continue
    raise RuntimeError(f"{what} did not come up on UDP port {port}")


class MatchServer(Protocol):
    """One match's server: players connect to `port`; a context manager that stops it."""

    port: int
    name: str

    def __enter__(self) -> MatchServer: ...

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...

    def joined(self, players: int) -> None:
        """Until `players` players are on the field (or about that, where it cannot tell)."""

    def kick_off(self, players: int) -> None:
        """Once `players` have joined, the match starts."""

    def wait(self) -> None:
        """Until the match is over."""

    def summary(self) -> dict[str, Any]:
        """The match in the pitch summary's shape (`understudy pitch --summary`)."""


ServerFactory = Callable[[Path, str, int, int, bool, bool, Path | None], MatchServer]
"""(folder, name, cycles, players, fast, noise, game_log) -> a match's server, not yet started;
with `game_log` (a folder) it writes the match's `.rcg` and `.rcl` there."""


@dataclass
class PitchServer:
    """`understudy pitch` for one match of `cycles` with `players` in all (see the module)."""

    folder: Path
    name: str
    cycles: int
    players: int
    fast: bool = False
    noise: bool = False
    game_log: Path | None = None
    think_timeout: float | None = None  # fast mode: the wait for every (done); None: the pitch's
    port: int = 0
    _proc: subprocess.Popen[bytes] | None = field(default=None, init=False, repr=False)

    def __enter__(self) -> PitchServer:
        from services.processes import free_port, start_bound

        self.folder.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self._proc = start_bound(
            [
                *understudy_args("pitch", "--port", str(self.port), "--players", str(self.players)),
                *("--cycles", str(self.cycles), "--summary", str(self._summary_path)),
                *(["--fast"] if self.fast else []),
                *(["--think-timeout", str(self.think_timeout)] if self.think_timeout else []),
                *(["--noise"] if self.noise else []),
                *(["--game-log", str(self.game_log)] if self.game_log is not None else []),
            ],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        wait_udp(self.port, "the pitch")
        return self

    def __exit__(self, *_: object) -> None:
        from services.processes import stop

        if self._proc is not None:
            stop(self._proc)

    @property
    def _summary_path(self) -> Path:
        return self.folder / f"{self.name}.json"

    def joined(self, players: int) -> None:
        time.sleep(0.5)  # the pitch says nothing of who joined: they have had the time

    def kick_off(self, players: int) -> None:
        pass  # the pitch kicks off by itself once `players` joined

    def wait(self) -> None:
        assert self._proc is not None
        self._proc.wait()

    def summary(self) -> dict[str, Any]:
        summary: dict[str, Any] = json.loads(self._summary_path.read_text())
        return summary


@dataclass
class RcssServer:
    """A real rcssserver for one match (see the module); `fast` is its synch mode. The server's
    own noise is always on (`noise` is the pitch's switch)."""

    binary: Path
    folder: Path
    name: str
    cycles: int
    players: int
    fast: bool = False
    noise: bool = True
    game_log: Path | None = None
    port: int = 0
    coach_port: int = 0
    olcoach_port: int = 0
    _proc: subprocess.Popen[bytes] | None = field(default=None, init=False, repr=False)
    _out: IO[bytes] | None = field(default=None, init=False, repr=False)
    _monitor: socket.socket | None = field(default=None, init=False, repr=False)
    _monitor_peer: tuple[str, int] | None = field(default=None, init=False, repr=False)

    @staticmethod
    def half_seconds(cycles: int) -> int:
        """A half of a `cycles` match in whole seconds of 10 cycles, as the server takes it.

        >>> RcssServer.half_seconds(1500), RcssServer.half_seconds(1505)
        (75, 75)
        """
        return max(1, round(cycles / 2 / _CYCLES_PER_SECOND))

    @property
    def half_time_s(self) -> int:
        return self.half_seconds(self.cycles)

    @property
    def logs(self) -> Path:
        return self.folder / f"{self.name}-server-logs"

    def arguments(self) -> list[str]:
        """The command line: the binary and its `server::` options."""
        options = {
            "port": self.port,
            "coach_port": self.coach_port,
            "olcoach_port": self.olcoach_port,
            "auto_mode": "true",
            "synch_mode": "true" if self.fast else "false",
            "half_time": self.half_time_s,
            "nr_normal_halfs": 2,
            "nr_extra_halfs": 0,
            "penalty_shoot_outs": "false",
            # never by itself: the monitor kicks off once every player joined
            "connect_wait": 1_000_000,
            "game_log_dir": self.logs,
            "text_log_dir": self.logs,
            "game_log_fixed": "true",
            "game_log_fixed_name": "match",
            "text_log_fixed": "true",
            "text_log_fixed_name": "match",
            "game_log_compression": 0,
            "text_log_compression": 0,
        }
        return [str(self.binary), *(f"server::{k}={v}" for k, v in options.items())]

    def environment(self) -> dict[str, str]:
        """Ours, with the build tree's libraries and a configuration folder of its own."""
        libraries = [
            str(self.binary.parent / d)
            for d in _BUILD_LIBRARIES
            if (self.binary.parent / d).is_dir()
        ]
        if os.environ.get("LD_LIBRARY_PATH"):
            libraries.append(os.environ["LD_LIBRARY_PATH"])
        return {
            **os.environ,
            "LD_LIBRARY_PATH": ":".join(libraries),
            "RCSS_CONF_DIR": str(self.folder / f"{self.name}-conf"),
        }

    def __enter__(self) -> RcssServer:
        from services.processes import free_port, start_bound

        (self.folder / f"{self.name}-conf").mkdir(parents=True, exist_ok=True)
        self.logs.mkdir(parents=True, exist_ok=True)
        ports: set[int] = set()
        while len(ports) < 3:
            ports.add(free_port(socket.SOCK_DGRAM))
        self.port, self.coach_port, self.olcoach_port = sorted(ports)
        self._out = (self.folder / f"{self.name}-rcssserver.out").open("wb")
        try:
            self._proc = start_bound(
                self.arguments(),
                stdout=self._out,
                stderr=subprocess.STDOUT,
                env=self.environment(),
                cwd=self.folder,
            )
            self._started()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _started(self) -> None:
        deadline = time.monotonic() + _START_S
        while True:
            try:
                wait_udp(self.port, "rcssserver", timeout=1.0)
                break
            except RuntimeError:
                self._check_alive()
                if time.monotonic() > deadline:
                    raise
        m = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        m.bind(("127.0.0.1", 0))
        m.settimeout(1.0)
        self._monitor = m
        m.sendto(b"(dispinit version 4)\x00", ("127.0.0.1", self.port))

    def __exit__(self, *_: object) -> None:
        from services.processes import stop_group

        if self._monitor is not None:
            if self._monitor_peer is not None:
                with contextlib.suppress(OSError):  # the server may be gone already
                    self._monitor.sendto(b"(dispbye)\x00", self._monitor_peer)
            self._monitor.close()
            self._monitor = None
        if self._proc is not None:
            stop_group(self._proc)
        if self._out is not None:
            self._out.close()
            self._out = None
        if self.game_log is not None:  # the server's own records of the match, as it wrote them
            self.game_log.mkdir(parents=True, exist_ok=True)
            for f in self.logs.glob("*.rc[gl]*"):
                shutil.copy2(f, self.game_log / f.name)

    @property
    def pid(self) -> int | None:
        """The server process's id once started."""
        return None if self._proc is None else self._proc.pid

    def output(self) -> str:
        """What the server printed so far (its last 2,000 characters)."""
        path = self.folder / f"{self.name}-rcssserver.out"
        return path.read_text(errors="replace")[-2000:] if path.exists() else ""

    def _check_alive(self) -> None:
        if self._proc is not None and self._proc.poll() is not None:
            raise RuntimeError(f"rcssserver exited with {self._proc.returncode}: {self.output()}")

    def on_field(self, timeout: float = 1.0) -> int:
        """Players on the field in the next frame the monitor receives (-1: none came)."""
        assert self._monitor is not None
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                data, peer = self._monitor.recvfrom(1 << 16)
            except TimeoutError:
                break
            self._monitor_peer = peer  # the server answers a monitor from a port of its own
            if data.startswith(b"(show "):
                states = _SHOW_PLAYER.findall(data.decode(errors="replace"))
                return sum(int(s, 0) != 0 for s in states)
        return -1

    def joined(self, players: int) -> None:
        deadline = time.monotonic() + _JOIN_S
        while self.on_field() < players:
            self._check_alive()
            if time.monotonic() > deadline:
                raise RuntimeError(f"{players} players did not join rcssserver in {_JOIN_S} s")

    def kick_off(self, players: int) -> None:
        self.joined(players)
        assert self._monitor is not None and self._monitor_peer is not None
        self._monitor.sendto(b"(dispstart)\x00", self._monitor_peer)

    def wait(self) -> None:
        """Until the server has ended the match and exited (auto mode), draining the monitor's
        frames meanwhile; bounded by the match's length in real time and a margin."""
        assert self._proc is not None and self._monitor is not None
        self._monitor.settimeout(0.2)
        deadline = time.monotonic() + 2 * self.half_time_s + 120
        while self._proc.poll() is None:
            with contextlib.suppress(TimeoutError, ConnectionRefusedError):
                self._monitor.recvfrom(1 << 16)
            if time.monotonic() > deadline:
                raise RuntimeError(f"rcssserver did not end the match: {self.output()}")
        if self._proc.returncode != 0:
            raise RuntimeError(f"rcssserver exited with {self._proc.returncode}: {self.output()}")

    def summary(self) -> dict[str, Any]:
        from understudy.cases.game_summary import game_summary

        return game_summary(self.logs / "match.rcg", self.logs / "match.rcl")


def understudy_args(*args: str) -> list[str]:
    """The command line of `understudy ARGS...` in this Python."""
    return [sys.executable, "-m", "understudy.cli.main", *args]
