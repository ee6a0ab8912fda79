"""Several uvicorn worker processes on one port, each with a listening socket of its own.

uvicorn's own supervisor hands every worker the same socket, and whichever worker wakes first
takes the connection: a burst of keep-alive connections (a load generator's, a proxy's players')
often lands mostly on one worker. Measured with 22 clients on two workers, one worker held 21
connections and the other 1, and the second core sat idle. Here each worker gets its own socket
bound with SO_REUSEPORT, and the kernel spreads new connections over the sockets by their
addresses. A worker that dies is started again on the same socket (the connections waiting in
its queue are served by the new one); SIGINT or SIGTERM stops them all.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import socket
import sys
import threading
from multiprocessing.process import BaseProcess
from types import FrameType

import uvicorn
from uvicorn.config import STARTUP_FAILURE

__all__ = ["serve_workers"]


def _listening(host: str, port: int, backlog: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    try:
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    sock.listen(backlog)
    return sock  # a spawned worker gets it through multiprocessing's pickling (its descriptor)


def _worker(config: uvicorn.Config, sock: socket.socket) -> None:
    config.configure_logging()
    uvicorn.Server(config).run(sockets=[sock])


def serve_workers(config: uvicorn.Config, workers: int) -> int:
    """Serve `config`'s app (an import string) with `workers` processes until SIGINT or
    SIGTERM; the exit status (1 when the port cannot be bound or a worker cannot start)."""
    try:
        sockets = [_listening(config.host, config.port, config.backlog) for _ in range(workers)]
    except OSError as e:
        print(f"cannot listen on {config.host}:{config.port}: {e}", file=sys.stderr)
        return 1
    spawn = multiprocessing.get_context("spawn")
    stop = threading.Event()

    def on_signal(_sig: int, _frame: FrameType | None) -> None:
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)

    def start(i: int) -> BaseProcess:
        p = spawn.Process(target=_worker, args=(config, sockets[i]))
        p.start()
        return p

    status = 0
    procs = [start(i) for i in range(workers)]
    try:
        while not stop.wait(0.5):
            for i, p in enumerate(procs):
                if p.is_alive():
                    continue
                if p.exitcode == STARTUP_FAILURE:  # the app cannot start: restarting would not help
                    print(f"worker {p.pid} failed to start; stopping", file=sys.stderr)
                    status = 1
                    stop.set()
                    break
                procs[i] = start(i)
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join()
        for s in sockets:
            with contextlib.suppress(OSError):
                s.close()
    return status
