"""One run of the demo: its settings, output folder, processes, figures, and the printing of
its steps."""

from __future__ import annotations

import json
import os
import re
import socket
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from services.processes import free_port
from understudy.cli.demo.processes import DemoFailed, Proc, Processes
from understudy.report.demo import DemoSettings, Step, plan

__all__ = ["DemoRun", "fmt", "read_json"]

_CYCLE = re.compile(rb"\(sense_body (\d+)")


class DemoRun:
    """What the steps share: the settings, the output, the processes, the figures so far, the
    team token and the services' URLs."""

    def __init__(self, s: DemoSettings, console: Console, quiet: bool) -> None:
        self.s = s
        self.console = console
        self.quiet = quiet
        self.out = s.out.resolve()
        self.procs = Processes(self.out / "processes")
        self.db = f"sqlite+aiosqlite:///{self.out / 'understudy.db'}"
        self.token = ""
        self.figures: dict[str, Any] = {"settings": {**s.to_json(), "where": s.where}}
        self.urls: dict[str, str] = {}
        self.started = time.perf_counter()
        self.steps = plan(s)
        self.at = 0
        self.timings: dict[str, float] = {}
        self._step_started = self.started
        self.figures["step_s"] = self.timings

    def follow_match(self, log: Path, until: list[Proc], what: str, total: int) -> None:
        """A progress bar over the match's cycles (read from a player's log) until every
        process in `until` has exited."""
        deadline = time.monotonic() + self.s.match_timeout_s
        with self.progress() as bar:
            task = bar.add_task(what, total=total)
            while any(p.alive() for p in until):
                bar.update(task, completed=min(total, _last_cycle(log)))
                if time.monotonic() > deadline:
                    raise DemoFailed(
                        f"the match did not end in {self.s.match_timeout_s:.0f} s "
                        "(--match-timeout); is the server running a match?"
                    )
                time.sleep(0.2)
            bar.update(task, completed=total)

    def progress(self) -> Progress:
        return Progress(
            TextColumn("  {task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=self.console,
            transient=True,
            disable=self.quiet,
        )

    def step(self, key: str) -> Step:
        now = time.perf_counter()
        if self.at:
            self.timings[self.steps[self.at - 1].key] = now - self._step_started
        self._step_started = now
        self.at += 1
        st = next(x for x in self.steps if x.key == key)
        self.console.print(f"\n[bold]\\[{self.at}/{len(self.steps)}] {st.title}[/bold]")
        self.console.print(f"  [dim]{st.detail}[/dim]")
        return st

    def say(self, text: str) -> None:
        self.console.print(f"  {text}")

    def prepare(self) -> None:
        if self.out.exists() and any(self.out.iterdir()):
            if not (self.out / "figures.json").exists() and not (self.out / "processes").exists():
                raise DemoFailed(
                    f"{self.out} is not empty and holds no earlier demo: give "
                    "another --out, or empty it"
                )
            for name in (
                "understudy.db",
                "figures.json",
                "report.html",
                "record-match.json",
                "play-match.json",
                "shadow.json",
                "play.json",
            ):
                (self.out / name).unlink(missing_ok=True)
            for folder in ("logs", "plots", "processes", "games"):
                for f in sorted((self.out / folder).rglob("*"), reverse=True):
                    f.unlink() if f.is_file() else f.rmdir()
        self.out.mkdir(parents=True, exist_ok=True)

    def target(
        self, name: str, summary: Path, cycles: int, fast: bool, noise: bool = False
    ) -> tuple[str, Proc | None]:
        if self.s.server is not None:
            return self.s.server, None
        port = free_port(socket.SOCK_DGRAM)
        pitch = self.procs.start(
            name,
            [
                "pitch",
                "--port",
                str(port),
                *(["--fast"] if fast else []),
                *(["--noise"] if noise else []),
                "--cycles",
                str(cycles),
                "--players",
                str(2 * self.s.players),
                "--summary",
                str(summary),
                # the server's game logs of every match, to watch it (rcssmonitor) or rebuild
                "--game-log",
                str(self.out / "games" / name),
            ],
        )
        self.procs.wait_line(pitch, "pitch listening on")
        return f"127.0.0.1:{port}", pitch


def read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise DemoFailed(
            f"{path} was not written ({e}); see the logs in {path.parent / 'processes'}"
        ) from None
    return data if isinstance(data, dict) else {}


def fmt(v: float | None, fmt: str) -> str:
    return "-" if v is None else fmt.format(v)


def _last_cycle(log: Path) -> int:
    try:
        with open(log, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 8192))
            found = _CYCLE.findall(f.read())
    except OSError:
        return 0
    return int(found[-1]) if found else 0
