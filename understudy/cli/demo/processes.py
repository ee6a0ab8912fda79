"""The demo's processes: each an `understudy ...` command with its output in `OUT/processes/`,
waited for by what it writes, stopped in reverse order on the way out."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx

import understudy
from services.processes import start_bound

__all__ = ["DemoFailed", "Proc", "Processes", "json_out", "wait_exit"]

ROOT = Path(understudy.__file__).resolve().parents[1]


class DemoFailed(Exception):
    """A step could not go on; the message says why and what to do."""


class Proc:
    """A process the demo started: its handle, its stderr log and its stdout file."""

    def __init__(self, name: str, popen: subprocess.Popen[bytes], log: Path, out: Path) -> None:
        self.name = name
        self.popen = popen
        self.log = log
        self.out = out

    def tail(self, n: int = 15) -> str:
        try:
            lines = self.log.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(lines[-n:])

    def alive(self) -> bool:
        return self.popen.poll() is None


class Processes:
    """Every process the demo starts; `stop_all` stops them, last started first."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.started: list[Proc] = []

    def __iter__(self) -> Iterator[Proc]:
        return iter(self.started)

    def start(
        self, name: str, args: list[str], env: dict[str, str] | None = None, stdin: bool = False
    ) -> Proc:
        """`understudy ARGS` as process `name`; with `stdin`, its stdin a pipe (for
        `services.processes.release`)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        log, out = self.folder / f"{name}.log", self.folder / f"{name}.out"
        path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
        with open(log, "wb") as err, open(out, "wb") as std:
            popen = start_bound(
                [sys.executable, "-m", "understudy.cli.main", *args],
                stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
                stdout=std,
                stderr=err,
                env={**os.environ, **(env or {}), "PYTHONPATH": path},
            )  # Ctrl-C reaches the demo, which stops them in order; if it dies, the kernel does
        p = Proc(name, popen, log, out)
        self.started.append(p)
        return p

    def dead(self, p: Proc, doing: str) -> DemoFailed:
        return DemoFailed(
            f"{p.name} exited with {p.popen.returncode} while {doing}; its last "
            f"lines ({p.log}):\n{p.tail()}"
        )

    def wait_line(self, p: Proc, text: str, timeout: float = 60.0) -> None:
        """Until the process writes `text` to its stderr log."""
        deadline = time.monotonic() + timeout
        while text not in p.log.read_text(errors="replace"):
            if not p.alive():
                raise self.dead(p, f"starting (waiting for {text!r})")
            if time.monotonic() > deadline:
                raise DemoFailed(f"{p.name} did not start in {timeout:.0f} s ({p.log})")
            time.sleep(0.05)

    def wait_http(self, p: Proc, url: str, timeout: float = 90.0) -> None:
        deadline = time.monotonic() + timeout
        while True:
            if not p.alive():
                raise self.dead(p, f"starting (waiting for {url})")
            with contextlib.suppress(httpx.TransportError):
                if httpx.get(url, timeout=2).status_code == 200:
                    return
            if time.monotonic() > deadline:
                raise DemoFailed(f"{p.name} did not answer on {url} in {timeout:.0f} s ({p.log})")
            time.sleep(0.1)

    def wait_files(self, folder: Path, n: int, p: Proc, timeout: float = 30.0) -> None:
        """Until `n` logs are open in `folder` (the players have joined)."""
        deadline = time.monotonic() + timeout
        while len(list(folder.glob("*.lsf"))) < n:
            if not p.alive():
                raise self.dead(p, "joining the match")
            if time.monotonic() > deadline:
                raise DemoFailed(
                    f"only {len(list(folder.glob('*.lsf')))} of {n} players of "
                    f"{p.name} joined in {timeout:.0f} s ({p.log})"
                )
            time.sleep(0.05)

    def stop(self, p: Proc, timeout: float = 30.0) -> None:
        """SIGINT (a proxy writes its stats and closes its logs), then harder."""
        if p.alive():
            p.popen.send_signal(signal.SIGINT)
            try:
                p.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait()

    def stop_all(self) -> None:
        for p in reversed(self.started):
            self.stop(p, 15.0)


def wait_exit(p: Proc, timeout: float) -> None:
    try:
        p.popen.wait(timeout)
    except subprocess.TimeoutExpired:
        p.popen.send_signal(signal.SIGINT)
        p.popen.wait(15)


def json_out(p: Proc) -> list[dict[str, Any]]:
    try:
        data = json.loads(p.out.read_text() or "[]")
    except (OSError, ValueError):
        return []
    return data if isinstance(data, list) else []
