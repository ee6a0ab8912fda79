"""Worker processes with a socket each (`services.workers`), as real processes on a real port."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
import uvicorn

from services.processes import child_pids, free_port, stop
from services.workers import serve_workers
from tests.processes import until_gone
from tests.waiting import until_sync

ROOT = Path(__file__).resolve().parents[2]
APP = "tests.services.pid_app:app"


@contextmanager
def workers(n: int) -> Iterator[tuple[subprocess.Popen[bytes], str]]:
    port = free_port()
    code = (
        "import sys, uvicorn; from services.workers import serve_workers; "
        f"sys.exit(serve_workers(uvicorn.Config({APP!r}, host='127.0.0.1', port={port}, "
        f"log_level='warning'), {n}))"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    url = f"http://127.0.0.1:{port}"
    try:
        until_sync(lambda: _answers(url) is not None, 30, "the workers did not come up")
        yield proc, url
    finally:
        stop(proc, 30)


def _answers(url: str) -> int | None:
    try:
        return int(httpx.get(url, timeout=2).text)
    except httpx.HTTPError:
        return None


def _pids_over_connections(url: str, n: int) -> set[int]:
    """The worker that answered each of n fresh connections."""
    pids = set()
    for _ in range(n):
        with httpx.Client(base_url=url, timeout=5) as c:  # a new connection each
            pids.add(int(c.get("/").text))
    return pids


@pytest.mark.slow  # starts worker processes
def test_connections_are_spread_over_the_workers() -> None:
    with workers(2) as (proc, url):
        # 40 connections hashed over two sockets all on one: odds of 2 in 2**40
        answering = _pids_over_connections(url, 40)
        assert len(answering) == 2 and answering <= set(child_pids(proc.pid))


@pytest.mark.slow
def test_a_worker_that_dies_is_replaced_on_its_socket() -> None:
    with workers(2) as (_proc, url):
        first = _pids_over_connections(url, 40)
        assert len(first) == 2
        victim = min(first)
        os.kill(victim, signal.SIGKILL)
        # every connection is answered again, by the survivor and a new worker on the socket
        # the killed one had (connections hashed to it would otherwise find no one)
        until_sync(
            lambda: len(_pids_over_connections(url, 40) - first) == 1, 30, "no new worker answers"
        )
        assert victim not in _pids_over_connections(url, 40)


@pytest.mark.slow
def test_sigterm_stops_every_worker() -> None:
    with workers(2) as (proc, _url):
        children = child_pids(proc.pid)
        proc.terminate()
        assert proc.wait(30) == 0
    until_gone(children, "a worker was left running", timeout=10)


def test_a_port_in_use_is_refused_with_a_message(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        config = uvicorn.Config(APP, host="127.0.0.1", port=port, log_level="warning")
        assert serve_workers(config, 2) == 1
    assert f"cannot listen on 127.0.0.1:{port}" in capsys.readouterr().err
