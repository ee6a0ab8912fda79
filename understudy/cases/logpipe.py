"""`.lsf` logs written by a process of their own, fed through a pipe.

A relay that must not wait for a disk (the record proxy) hands each message to a `LogPipe`:
framed, and once per turn of its event loop one write() into a pipe that never blocks. From
then on the bytes are the kernel's: if the relay dies, even by SIGKILL, the writer process still
drains the pipe into the files, so a crash of the relay loses nothing it handed over. The relay
pays a list append per message and a pipe write per turn; decoding, cleaning and the file system
(a write() per log) are the writer's, on another CPU.

The writer (`serve`, started by `LogPipe`) writes what it has read at once, one `LsfWriter` call
per log, so it holds at most one read's worth; between reads it pauses a few milliseconds (the
lines wait in the pipe meanwhile) so that it wakes some hundred times a second, not once per
datagram. It runs as SCHED_BATCH at nice 10: waking it never preempts the relay. It ignores
SIGINT and SIGTERM (a Ctrl-C reaches the whole process group) and ends when the pipe closes.

Records: kind (1 byte), log id (4), payload length (4), payload. OPEN's payload is the path,
LINE's a raw message, CLOSE's nothing.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

from understudy.cases.lsf import LsfWriter

__all__ = ["LogPipe", "serve"]

OPEN, LINE, CLOSE = 0, 1, 2
_HEAD = struct.Struct("<BII")
_F_SETPIPE_SZ = 1031  # Linux's fcntl; the fcntl module names it only from Python 3.10 on Linux
_PIPE_BYTES = 1 << 20  # the most an unprivileged process may ask: half a second of 22 players
_PAUSE_S = 0.005
_ROOT = Path(__file__).resolve().parents[1]


class LogPipe:
    """The relay's end: `open`, `line` and `close_log` queue records, `send` hands them over.

    `send` never blocks: what the pipe cannot take (a writer that fell behind by more than the
    pipe holds) waits in memory, in order, and goes when the pipe is writable again. If the
    writer is gone, `error` says so and later lines are dropped (`dropped` counts them): the
    relay goes on.
    """

    def __init__(self) -> None:
        r, w = os.pipe()
        with contextlib.suppress(OSError):
            import fcntl

            fcntl.fcntl(w, _F_SETPIPE_SZ, _PIPE_BYTES)
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(_ROOT), env.get("PYTHONPATH")) if p)
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", "from understudy.cases.logpipe import serve; serve()"],
                stdin=r,
                env=env,
                close_fds=True,
            )
        finally:
            os.close(r)
        os.set_blocking(w, False)
        self._fd: int | None = w
        self._queued: list[bytes] = []
        self._backlog = bytearray()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._next_id = 0
        self.error: str | None = None
        self.dropped = 0

    @property
    def pid(self) -> int:
        return self._proc.pid

    @property
    def exit_code(self) -> int | None:
        """The writer's, once it ended."""
        return self._proc.poll()

    @property
    def backlog(self) -> int:
        """Bytes waiting in memory for room in the pipe."""
        return len(self._backlog)

    def open(self, path: str | Path) -> int:
        """A new log at `path` (its folders made); its id for `line` and `close_log`."""
        log = self._next_id
        self._next_id += 1
        raw = os.fsencode(path)
        self._queued += (_HEAD.pack(OPEN, log, len(raw)), raw)
        return log

    def line(self, log: int, message: bytes) -> None:
        """One message, raw (the writer removes NUL padding and line breaks)."""
        if self._fd is None:
            self.dropped += 1
            return
        self._queued += (_HEAD.pack(LINE, log, len(message)), message)

    def close_log(self, log: int) -> None:
        self._queued.append(_HEAD.pack(CLOSE, log, 0))

    def send(self) -> None:
        """Hand what was queued to the kernel, without blocking."""
        if not self._queued or self._fd is None:
            self._queued.clear()
            return
        data = b"".join(self._queued)
        self._queued.clear()
        if self._backlog:
            self._backlog += data  # behind what is already waiting: the order is the log's
            return
        try:
            n = os.write(self._fd, data)
        except BlockingIOError:
            n = 0
        except OSError as e:
            self._gone(e)
            return
        if n < len(data):
            self._backlog += data[n:]
            self._loop = asyncio.get_running_loop()
            self._loop.add_writer(self._fd, self._drain)

    def _drain(self) -> None:
        assert self._fd is not None
        try:
            n = os.write(self._fd, self._backlog)
        except BlockingIOError:
            return
        except OSError as e:
            self._gone(e)
            return
        del self._backlog[:n]
        if not self._backlog and self._loop is not None:
            self._loop.remove_writer(self._fd)

    def _gone(self, e: OSError) -> None:
        code = self.exit_code
        lost = f", {len(self._backlog)} bytes of records lost" if self._backlog else ""
        self.error = f"the log writer is gone (exit code {code}){lost}: {type(e).__name__}: {e}"
        self._backlog.clear()
        self._release()

    def _release(self) -> None:
        if self._fd is None:
            return
        if self._loop is not None:
            with contextlib.suppress(Exception):
                self._loop.remove_writer(self._fd)
        os.close(self._fd)
        self._fd = None

    def close(self, timeout: float = 30.0) -> None:
        """Hand everything over, close the pipe and wait until the writer wrote it all."""
        if self._fd is not None:
            if self._loop is not None:
                with contextlib.suppress(Exception):
                    self._loop.remove_writer(self._fd)
                self._loop = None
            self._backlog += b"".join(self._queued)
            self._queued.clear()
            os.set_blocking(self._fd, True)
            try:
                while self._backlog:  # short only if a signal came: go on
                    del self._backlog[: os.write(self._fd, self._backlog)]
            except OSError as e:
                self._gone(e)
            self._release()
        try:
            self._proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
            self.error = self.error or f"the log writer did not finish within {timeout} s"


def serve(fd: int = 0) -> None:
    """The writer process: records from `fd` into their logs, until the pipe closes."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    with contextlib.suppress(OSError):
        os.nice(10)
    writers: dict[int, LsfWriter] = {}
    failed: set[int] = set()
    buf = bytearray()
    while True:
        chunk = os.read(fd, _PIPE_BYTES)
        if not chunk:
            break
        buf += chunk
        _apply(buf, writers, failed)
        time.sleep(_PAUSE_S)
    for w in writers.values():
        w.close()
    if buf:
        print(f"log writer: {len(buf)} bytes of a cut record at the end", file=sys.stderr)


def _apply(buf: bytearray, writers: dict[int, LsfWriter], failed: set[int]) -> None:
    """The complete records at the head of `buf`, consumed; each log's lines in one write."""
    lines: dict[int, list[bytes]] = {}
    pos = 0
    size = _HEAD.size
    while len(buf) - pos >= size:
        kind, log, n = _HEAD.unpack_from(buf, pos)
        if len(buf) - pos - size < n:
            break
        payload = bytes(buf[pos + size : pos + size + n])
        pos += size + n
        if kind == LINE:
            lines.setdefault(log, []).append(payload)
            continue
        _write(log, lines.pop(log, None), writers, failed)
        if kind == OPEN:
            try:
                writers[log] = LsfWriter(os.fsdecode(payload))
            except OSError as e:
                failed.add(log)
                print(f"log writer: cannot open {os.fsdecode(payload)}: {e}", file=sys.stderr)
        elif kind == CLOSE and log in writers:
            writers.pop(log).close()
    del buf[:pos]
    for log, ls in lines.items():
        _write(log, ls, writers, failed)


def _write(
    log: int, lines: list[bytes] | None, writers: dict[int, LsfWriter], failed: set[int]
) -> None:
    if not lines or log in failed:
        return
    w = writers.get(log)
    if w is None:
        print(f"log writer: lines for log {log}, which is not open", file=sys.stderr)
        return
    try:
        w.write_all(lines)
    except OSError as e:  # a full disk: said once, the others go on
        failed.add(log)
        print(f"log writer: {w.path}: {e}", file=sys.stderr)
