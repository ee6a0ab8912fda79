"""`LogPipe`: logs written by a process of their own, in order, without ever blocking the relay."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.waiting import until, until_sync
from understudy.cases.logpipe import LogPipe
from understudy.cases.lsf import LsfWriter


def reference(tmp: Path, messages: list[bytes]) -> str:
    """What `LsfWriter` writes for the same messages, one by one."""
    path = tmp / "reference.lsf"
    with LsfWriter(path) as w:
        for m in messages:
            w.write(m)
    text = path.read_text(encoding="utf-8")
    path.unlink()
    return text


def test_two_logs_interleaved_as_lsfwriter_writes_them(tmp_path: Path) -> None:
    a = [
        b"(init A (version 9))\x00",
        b"(see 0 ((b) 1 0))\x00\x00\x00",
        b"\xff\xfe junk \x00",
        b'(say "two\nlines")',
        b"\x00\x00",
        b"(bye)",
    ]
    b = [b"(init B (version 9))", b"(dash 100)\x00"]
    logs = LogPipe()
    la = logs.open(tmp_path / "deep" / "A_1.lsf")
    lb = logs.open(tmp_path / "B_2.lsf")
    for i in range(max(len(a), len(b))):
        if i < len(a):
            logs.line(la, a[i])
        if i < len(b):
            logs.line(lb, b[i])
        logs.send()
    logs.close_log(la)
    logs.close()
    assert logs.error is None
    assert (tmp_path / "deep" / "A_1.lsf").read_text(encoding="utf-8") == reference(tmp_path, a)
    assert (tmp_path / "B_2.lsf").read_text(encoding="utf-8") == reference(tmp_path, b)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.binary(max_size=300), max_size=40), st.integers(1, 7))
def test_any_bytes_in_any_batches(
    tmp_path_factory: pytest.TempPathFactory, messages: list[bytes], every: int
) -> None:
    tmp = tmp_path_factory.mktemp("pipe")
    logs = LogPipe()
    log = logs.open(tmp / "x.lsf")
    for i, m in enumerate(messages):
        logs.line(log, m)
        if i % every == 0:
            logs.send()
    logs.close()
    assert (tmp / "x.lsf").read_text(encoding="utf-8") == reference(tmp, messages)


async def test_a_stalled_writer_never_blocks_the_relay(tmp_path: Path) -> None:
    """The writer stopped (SIGSTOP): more than the pipe holds is handed over without blocking,
    waits in memory, and reaches the file in order once the writer goes on."""
    logs = LogPipe()
    log = logs.open(tmp_path / "x.lsf")

    def blocked(*_: object) -> None:
        raise AssertionError("send() blocked on a full pipe")

    os.kill(logs.pid, signal.SIGSTOP)
    previous = signal.signal(signal.SIGALRM, blocked)
    signal.alarm(30)  # a send() that blocks fails the test instead of hanging it
    try:
        messages = [f"(see {i} {'x' * 1000})".encode() for i in range(3000)]  # 3 MB
        for m in messages:
            logs.line(log, m)
            logs.send()
        assert logs.backlog > 0  # the pipe was full and send() came back
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        os.kill(logs.pid, signal.SIGCONT)
    await until(lambda: not logs.backlog, 30, "the backlog was never drained")
    logs.close()
    got = (tmp_path / "x.lsf").read_text().splitlines()
    assert got == [m.decode() for m in messages]


def test_a_dead_writer_is_reported_and_the_relay_goes_on(tmp_path: Path) -> None:
    logs = LogPipe()
    log = logs.open(tmp_path / "x.lsf")
    logs.line(log, b"(dash 1)")
    logs.send()
    os.kill(logs.pid, signal.SIGKILL)
    until_sync(lambda: logs.exit_code is not None, 10)
    for i in range(3):
        logs.line(log, f"(dash {i})".encode())
        logs.send()  # never raises
    logs.close()
    assert logs.error is not None and "log writer is gone" in logs.error
    assert logs.dropped >= 2
