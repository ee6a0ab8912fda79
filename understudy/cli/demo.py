"""`understudy demo`: the whole system end to end, every part a real process on 127.0.0.1.

The steps are `understudy.report.demo.plan`'s; this module runs them: the practice pitch (or a real
rcssserver with `--server`), the record and shadow proxies, the Krislet agents, the trainer and
retrieval services and the imitators, each started as its own `understudy ...` process with its
output in `OUT/processes/`, and stopped at the end (left up with `--keep-running`).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import random
import re
import secrets
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
)
from rich.table import Table

import understudy
from services.processes import free_port
from understudy.cases.case import Case
from understudy.evaluate.offline import PAPER_ACTIONS, Evaluation, load_cases, sample
from understudy.learn.expert import expert_weights
from understudy.report import drawing
from understudy.report.demo import (
    CASE_BASE,
    IMITATORS,
    ORIGINALS,
    SPARRING,
    TEAM,
    TEST_CASE_BASE,
    DemoSettings,
    Step,
    evaluation_table,
    fit_split,
    imitation_summary,
    plan,
)
from understudy.report.html import CaseFigure, Neighbourhood, render_report
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.weights import Weights
from understudy.reuse.selection import select_action
from understudy.soccer.scene import ObjectType

__all__ = ["demo"]

ROOT = Path(understudy.__file__).resolve().parents[1]
_CYCLE = re.compile(rb"\(sense_body (\d+)")


class DemoFailed(Exception):
    """A step could not go on; the message says why and what to do."""


class _Proc:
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


class _Runner:
    """Runs the plan; owns every process it starts and stops them all on the way out."""

    def __init__(self, s: DemoSettings, console: Console, quiet: bool) -> None:
        self.s = s
        self.console = console
        self.quiet = quiet
        self.out = s.out.resolve()
        self.procs: list[_Proc] = []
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

    # -- processes --------------------------------------------------------------------------

    def start(self, name: str, args: list[str], env: dict[str, str] | None = None) -> _Proc:
        logs = self.out / "processes"
        logs.mkdir(parents=True, exist_ok=True)
        log, out = logs / f"{name}.log", logs / f"{name}.out"
        path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
        with open(log, "wb") as err, open(out, "wb") as std:
            popen = subprocess.Popen(
                [sys.executable, "-m", "understudy.cli.main", *args],
                stdout=std,
                stderr=err,
                env={**os.environ, **(env or {}), "PYTHONPATH": path},
                start_new_session=True,
            )  # Ctrl-C reaches the demo, which stops them in order
        p = _Proc(name, popen, log, out)
        self.procs.append(p)
        return p

    def _dead(self, p: _Proc, doing: str) -> DemoFailed:
        return DemoFailed(
            f"{p.name} exited with {p.popen.returncode} while {doing}; its last "
            f"lines ({p.log}):\n{p.tail()}"
        )

    def wait_line(self, p: _Proc, text: str, timeout: float = 60.0) -> None:
        """Until the process writes `text` to its stderr log."""
        deadline = time.monotonic() + timeout
        while text not in p.log.read_text(errors="replace"):
            if not p.alive():
                raise self._dead(p, f"starting (waiting for {text!r})")
            if time.monotonic() > deadline:
                raise DemoFailed(f"{p.name} did not start in {timeout:.0f} s ({p.log})")
            time.sleep(0.05)

    def wait_http(self, p: _Proc, url: str, timeout: float = 90.0) -> None:
        deadline = time.monotonic() + timeout
        while True:
            if not p.alive():
                raise self._dead(p, f"starting (waiting for {url})")
            with contextlib.suppress(httpx.TransportError):
                if httpx.get(url, timeout=2).status_code == 200:
                    return
            if time.monotonic() > deadline:
                raise DemoFailed(f"{p.name} did not answer on {url} in {timeout:.0f} s ({p.log})")
            time.sleep(0.1)

    def wait_files(self, folder: Path, n: int, p: _Proc, timeout: float = 30.0) -> None:
        """Until `n` logs are open in `folder` (the players have joined)."""
        deadline = time.monotonic() + timeout
        while len(list(folder.glob("*.lsf"))) < n:
            if not p.alive():
                raise self._dead(p, "joining the match")
            if time.monotonic() > deadline:
                raise DemoFailed(
                    f"only {len(list(folder.glob('*.lsf')))} of {n} players of "
                    f"{p.name} joined in {timeout:.0f} s ({p.log})"
                )
            time.sleep(0.05)

    def stop(self, p: _Proc, timeout: float = 30.0) -> None:
        """SIGINT (a proxy writes its stats and closes its logs), then harder."""
        if p.alive():
            p.popen.send_signal(signal.SIGINT)
            try:
                p.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait()

    def stop_all(self) -> None:
        for p in reversed(self.procs):
            self.stop(p, 15.0)

    def follow_match(self, log: Path, until: list[_Proc], what: str, total: int) -> None:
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

    # -- printing ---------------------------------------------------------------------------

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

    # -- the steps --------------------------------------------------------------------------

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
            for folder in ("logs", "plots", "processes"):
                for f in sorted((self.out / folder).rglob("*"), reverse=True):
                    f.unlink() if f.is_file() else f.rmdir()
        self.out.mkdir(parents=True, exist_ok=True)

    def _target(
        self, name: str, summary: Path, cycles: int, fast: bool
    ) -> tuple[str, _Proc | None]:
        if self.s.server is not None:
            return self.s.server, None
        port = free_port(socket.SOCK_DGRAM)
        pitch = self.start(
            name,
            [
                "pitch",
                "--port",
                str(port),
                *(["--fast"] if fast else []),
                "--cycles",
                str(cycles),
                "--players",
                str(2 * self.s.players),
                "--summary",
                str(summary),
            ],
        )
        self.wait_line(pitch, "pitch listening on")
        return f"127.0.0.1:{port}", pitch

    def record(self) -> list[dict[str, Any]]:
        self.step("record")
        logs = self.out / "logs" / "record"
        target, pitch = self._target(
            "pitch-record", self.out / "record-match.json", self.s.cycles, fast=True
        )
        listen = f"127.0.0.1:{free_port(socket.SOCK_DGRAM)}"
        proxy = self.start(
            "record-proxy",
            ["proxy", "record", "--server", target, "--listen", listen, "--out", str(logs)],
        )
        self.wait_line(proxy, "listening on")
        self.say(f"server {target}; record proxy on {listen}, logs to {logs}")
        teams: list[_Proc] = []
        for team in (ORIGINALS, SPARRING):  # the originals join first: the left side
            a = self.start(
                f"agents-{team}",
                [
                    "agent",
                    "krislet",
                    "--server",
                    listen,
                    "--team",
                    team,
                    "--num",
                    str(self.s.players),
                ],
            )
            self.wait_files(logs, len(teams) * self.s.players + self.s.players, a)
            teams.append(a)
        self.follow_match(
            logs / f"{ORIGINALS}_1.lsf",
            [pitch] if pitch else teams,
            "recording the match",
            self.s.cycles,
        )
        for a in teams:
            _wait(a, 60)
        self.stop(proxy)
        players = [r for a in teams for r in _json_out(a)]
        files = sorted(logs.glob("*.lsf"))
        if len(files) < 2 * self.s.players:
            raise DemoFailed(
                f"the record proxy wrote {len(files)} logs, not {2 * self.s.players} ({proxy.log})"
            )
        match = _read_json(self.out / "record-match.json") if pitch else {}
        self.figures["record"] = {
            "score": match.get("score"), "teams": match.get("teams") or [ORIGINALS, SPARRING],
            "cycles": match.get("cycles", self.s.cycles), "logs": len(files),
            "players": players}  # fmt: skip
        score = match.get("score")
        self.say(f"{ORIGINALS} {score[0]} - {score[1]} {SPARRING}" if score else "match over")
        self.say(f"{len(files)} logs, {sum(f.stat().st_size for f in files) / 1e6:.1f} MB")
        return players

    def import_logs(self) -> tuple[list[Case], list[Case]]:
        self.step("import")
        from understudy.store.engine import migrate
        from understudy.store.records import FileReport
        from understudy.store.repository import LogFile, Store

        logs = self.out / "logs" / "record"
        groups = {
            CASE_BASE: sorted(logs.glob(f"{ORIGINALS}_*.lsf")),
            TEST_CASE_BASE: sorted(logs.glob(f"{SPARRING}_*.lsf")),
        }
        migrate(self.db)
        bases: dict[str, Any] = {}

        async def job() -> str:
            store = Store.from_url(self.db)
            try:
                team = await store.ensure_team(TEAM)
                with self.progress() as bar:
                    task = bar.add_task("importing", total=sum(len(v) for v in groups.values()))

                    def tick(_: FileReport) -> None:
                        bar.advance(task)

                    for name, files in groups.items():
                        cb = await store.ensure_case_base(team.id, name)
                        await store.import_logs(
                            cb.id,
                            [LogFile(p, p.name) for p in files],
                            progress=tick,
                            kinds=PAPER_ACTIONS,
                        )
                for name, files in groups.items():
                    d = await store.case_base_detail(team.id, name)
                    bases[name] = {"cases": d.case_base.cases, "kinds": d.kinds, "logs": len(files)}
                await store.put_weight_set(team.id, "equal", Weights.equal().values, origin="equal")
                await store.put_weight_set(
                    team.id, "expert", expert_weights().values, origin="expert"
                )
                return await store.issue_token(TEAM, "understudy demo")
            finally:
                await store.close()

        self.token = asyncio.run(job())
        self.figures["case_bases"] = bases
        for name, b in bases.items():
            mix = ", ".join(
                f"{k} {v}" for k, v in sorted(b["kinds"].items(), key=lambda kv: -kv[1])
            )
            self.say(f"{name}: {b['cases']:,} cases from {b['logs']} logs ({mix})")
        self.say(f"database {self.out / 'understudy.db'}; team {TEAM!r} and its token")
        train, _ = load_cases(groups[CASE_BASE])
        test, _ = load_cases(groups[TEST_CASE_BASE])
        return train, test

    def train(self) -> Weights:
        self.step("train")
        bases = self.figures["case_bases"]
        base, validation, test = fit_split(
            self.s, train_cases=bases[CASE_BASE]["cases"], test_cases=bases[TEST_CASE_BASE]["cases"]
        )
        port = free_port()
        trainer = self.start(
            "trainer",
            ["serve", "trainer", "--port", str(port), "--workers", "1", "--database-url", self.db],
        )
        url = f"http://127.0.0.1:{port}"
        self.wait_http(trainer, url + "/health")
        self.urls["trainer"] = url
        ga = {"population": self.s.population, "generations": self.s.generations, "k": self.s.k}
        body = {
            "case_base": CASE_BASE,
            "test_case_base": TEST_CASE_BASE,
            "weight_set": "learned",
            "split": {"base": base, "validation": validation, "test": test},
            "ga": ga,
            "seed": self.s.seed,
        }
        self.say(
            f"trainer service {url}; job: population {self.s.population}, "
            f"{self.s.generations} generations, k={self.s.k}, seed {self.s.seed}; base "
            f"{base}, validation {validation} (from {CASE_BASE}), test {test} (from "
            f"{TEST_CASE_BASE})"
        )
        headers = {"Authorization": f"Bearer {self.token}"}
        with httpx.Client(base_url=url, headers=headers, timeout=30) as c:
            r = c.post("/jobs", json=body)
            if r.status_code != 202:
                raise DemoFailed(f"the trainer refused the job ({r.status_code}): {r.text}")
            job_id = r.json()["id"]
            with self.progress() as bar:
                task = bar.add_task("GA generations", total=self.s.generations)
                while True:
                    j = c.get(f"/jobs/{job_id}").json()
                    best = "" if j["best_fitness"] is None else f" best F {j['best_fitness']:.4f}"
                    bar.update(task, completed=j["generation"], description=f"GA generations{best}")
                    if j["status"] in ("succeeded", "failed", "cancelled"):
                        break
                    if not trainer.alive():
                        raise self._dead(trainer, "training")
                    time.sleep(0.25)
        if j["status"] != "succeeded":
            raise DemoFailed(f"the training job {j['status']}: {j['error']}")
        result = j["result"]
        learned = Weights.from_mapping(result["weights"])
        self.figures["training"] = {
            "job": job_id, "split": {"base": base, "validation": validation, "test": test},
            **{k: result[k] for k in ("generations", "validation_fitness", "stop_reason",
                                      "best_per_generation", "mean_per_generation",
                                      "elapsed_s")}}  # fmt: skip
        self.figures["weights"] = {
            "equal": Weights.equal().to_mapping(),
            "expert": expert_weights().to_mapping(),
            "learned": learned.to_mapping(),
        }
        self.say(
            f"learned in {result['elapsed_s']:.1f} s ({result['generations']} generations"
            f", validation global F {result['validation_fitness']:.4f}): "
            + ", ".join(f"{k} {v:.3f}" for k, v in learned.to_mapping().items())
        )
        return learned

    def evaluate(
        self, train: list[Case], test: list[Case], learned: Weights
    ) -> dict[str, Evaluation]:
        self.step("evaluate")
        split = self.figures["training"]["split"]
        with self.progress() as bar:
            bar.add_task("retrieving for three weight sets", total=None)
            table = evaluation_table(
                train,
                test,
                learned,
                base=split["base"],
                test_size=min(split["test"], len(test)),
                k=self.s.k,
                seed=self.s.seed,
            )
        self.figures["evaluation"] = {n: e.to_json() for n, e in table.items()}
        first = next(iter(table.values()))
        kinds = sorted({k for e in table.values() for k in e.metrics.per_action})
        t = Table(
            "weights",
            "accuracy",
            "global F",
            *(f"F {k}" for k in kinds),
            title=f"base {first.base_size} cases ({ORIGINALS}), test {first.test_size} "
            f"cases ({SPARRING}), k={self.s.k}",
        )
        for name, e in table.items():
            m = e.metrics
            t.add_row(
                name,
                f"{m.accuracy:.4f}",
                f"{m.global_f:.4f}",
                *(f"{m.per_action[k].f1:.3f}" if k in m.per_action else "-" for k in kinds),
            )
        self.console.print(t)
        return table

    def serve(self) -> tuple[str, str]:
        self.step("serve")
        urls = []
        # two processes on the one database: the imitators' queries must come back inside
        # their cycle, and the shadow's must not queue in front of them
        for name in ("retrieval", "retrieval-shadow"):
            port = free_port()
            p = self.start(
                name,
                ["serve", "retrieval", "--port", str(port), "--database-url", self.db],
                env={"UNDERSTUDY_ADMIN_TOKEN": secrets.token_urlsafe(24)},
            )
            url = f"http://127.0.0.1:{port}"
            self.wait_http(p, url + "/healthz")
            # build the index before the match, so the first sees are answered in time
            r = httpx.post(
                url + "/retrieve",
                headers={"Authorization": f"Bearer {self.token}"},
                json={
                    "case_base": CASE_BASE,
                    "team": ORIGINALS,
                    "see": "(see 0 ((b) 10 0) ((f c) 20 -3))",
                },
                timeout=300,
            )
            if r.status_code != 200:
                raise DemoFailed(f"the retrieval service answered {r.status_code}: {r.text}")
            urls.append(url)
        self.urls["retrieval"] = urls[0]
        self.say(
            f"retrieval service {urls[0]} (the imitators', and the pages at {urls[0]}/ui/)"
            f"; {urls[1]} (the shadow's); index of {CASE_BASE!r} built"
        )
        return urls[0], urls[1]

    def play(self, url: str, shadow_url: str, learned: Weights) -> None:
        self.step("play")
        s = self.s
        target, pitch = self._target(
            "pitch-play", self.out / "play-match.json", s.play_cycles, fast=False
        )
        logs = self.out / "logs"
        env = {"UNDERSTUDY_TOKEN": self.token}
        listen = f"127.0.0.1:{free_port(socket.SOCK_DGRAM)}"
        # the weights inline: the service looks a named set up in the database per query
        common = [
            "--case-base",
            CASE_BASE,
            "--weights",
            ",".join(repr(v) for v in learned.values),
            "--k",
            str(s.k),
            "--report-every",
            "3600",
        ]
        shadow = self.start(
            "shadow-proxy",
            [
                "proxy",
                "shadow",
                "--server",
                target,
                "--listen",
                listen,
                "--out",
                str(logs / "shadow"),
                "--stats",
                str(self.out / "shadow.json"),
                "--retrieval",
                shadow_url,
                *common,
            ],
            env=env,
        )
        self.wait_line(shadow, "listening on")
        imitators = self.start(
            "imitators",
            [
                "proxy",
                "play",
                "--server",
                target,
                "--team",
                IMITATORS,
                "--players",
                str(s.players),
                "--moves-from",
                str(logs / "record" / f"{ORIGINALS}_{{unum}}.lsf"),
                "--log-dir",
                str(logs / "play"),
                "--stats",
                str(self.out / "play.json"),
                # a query may take what is left of its cycle (less a margin), not just 50 ms
                "--query-timeout-ms",
                "90",
                "--retrieval",
                url,
                *common,
            ],
            env=env,
        )
        self.wait_files(logs / "play", s.players, imitators)
        originals = self.start(
            f"agents-{ORIGINALS}-shadowed",
            ["agent", "krislet", "--server", listen, "--team", ORIGINALS, "--num", str(s.players)],
        )
        self.say(
            f"server {target}; {s.players} imitators ({IMITATORS}) join it directly, "
            f"{s.players} Krislets through the shadow proxy on {listen}"
        )
        self.follow_match(
            logs / "shadow" / f"{ORIGINALS}_1.lsf",
            [pitch] if pitch else [imitators, originals],
            "playing the match",
            s.play_cycles,
        )
        _wait(originals, 60)
        _wait(imitators, 60)
        self.stop(shadow)
        if imitators.popen.returncode not in (0, None):
            raise self._dead(imitators, "playing")
        play = _read_json(self.out / "play.json")
        shadow_stats = _read_json(self.out / "shadow.json")
        if pitch is not None:
            match = _read_json(self.out / "play-match.json")
        else:
            imitated = [
                {"team": IMITATORS, "commands": p.get("actions")} for p in play.get("players", [])
            ]
            match = {
                "score": play.get("score"),
                "teams": [IMITATORS, ORIGINALS],
                "cycles": None,
                "players": imitated + _json_out(originals),
            }
        summary = imitation_summary(match, play, shadow_stats)
        self.figures["imitation"] = summary
        score, teams = summary["score"], summary["teams"]
        if score:
            self.say(
                f"[bold]{teams[0]} {score[0]} - {score[1]} {teams[1]}[/bold] after "
                f"{summary['cycles'] or '?'} cycles"
            )
        q, sh = summary["imitators"], summary["shadow"]
        self.say(
            f"imitators: {q['sees']:,} sees, {q['queries']:,} queries, p99 "
            f"{_fmt(q['p99_ms_max'], '{:.1f}')} ms (slowest player), "
            f"{q['deadline_misses']} deadline misses, {q['fallbacks']} fallbacks"
        )
        for team, mix in summary["mix"].items():
            total = sum(mix.values()) or 1
            self.say(
                f"{team} action mix: " + ", ".join(f"{k} {v / total:.1%}" for k, v in mix.items())
            )
        self.say(
            f"shadow agreement with the real {ORIGINALS} players: accuracy "
            f"{_fmt(sh['accuracy'], '{:.1%}')} over {sh['scored']:,} sees, mean global F "
            f"{_fmt(sh['global_f_mean'], '{:.4f}')}"
        )

    def report(self, train: list[Case], test: list[Case], learned: Weights) -> None:
        self.step("report")
        plots = self.out / "plots"
        plots.mkdir(exist_ok=True)
        f = self.figures
        f["wall_s"] = time.perf_counter() - self.started
        case = _neighbourhood(train, test, learned, self.s, f["training"]["split"])
        pictures = {
            "fitness.svg": drawing.fitness_svg(
                f["training"]["best_per_generation"],
                f["training"]["mean_per_generation"],
                generations=f["training"]["generations"],
                width=520,
                height=240,
            )
        }
        for name, w in f["weights"].items():
            pictures[f"weights-{name}.svg"] = drawing.weights_svg(w)
        for name, m in f["evaluation"].items():
            pictures[f"confusion-{name}.svg"] = drawing.confusion_svg(m["confusion"])
            pictures[f"prf-{name}.svg"] = drawing.prf_svg(m["per_action"])
        for name, b in f["case_bases"].items():
            pictures[f"mix-{name}.svg"] = drawing.action_mix_svg(b["kinds"])
        if case is not None:
            pictures["case.svg"] = drawing.case_svg(case.query.scene, case.query.action)
        for name, svg in pictures.items():
            (plots / name).write_text(svg, encoding="utf-8")
        files = [
            "report.html",
            "figures.json",
            "understudy.db",
            "logs/record/",
            "logs/shadow/",
            "logs/play/",
            "processes/",
            *(f"plots/{n}" for n in pictures),
        ]
        f["files"] = files
        (self.out / "report.html").write_text(render_report(f, case), encoding="utf-8")
        (self.out / "figures.json").write_text(
            json.dumps(f, indent=2, default=str) + "\n", encoding="utf-8"
        )
        self.say(
            f"{self.out / 'report.html'} (open it in a browser), figures.json, "
            f"{len(pictures)} plots"
        )


def _neighbourhood(
    train: list[Case], test: list[Case], learned: Weights, s: DemoSettings, split: dict[str, int]
) -> Neighbourhood | None:
    """A telling test case (a kick if there is one, else a turn with the ball in view) and its
    nearest cases of the evaluation's base, under the learned weights."""
    rng = random.Random(s.seed)  # the draws `evaluate` makes, in its order
    base = sample(train, split["base"], rng)
    queries = sample(test, min(split["test"], len(test)), rng)
    if not base or not queries:
        return None

    def telling(c: Case) -> int:
        ball = any(o.type is ObjectType.BALL for o in c.scene.objects)
        return {"kick": 3, "turn": 2}.get(c.action.kind, 1) * (2 if ball else 1)

    query = max(queries, key=telling)
    index = CaseIndex.build([c.scene for c in base], [c.action for c in base])
    found = index.knn(query.scene, learned, 3)
    terms = index.type_distances(query.scene)
    chosen = select_action(found[: s.k], index.actions)
    return Neighbourhood(
        CaseFigure(query.scene, query.action, f"{Path(query.source).name} line {query.line}"),
        chosen.text(),
        learned.values,
        "learned",
        [
            (
                CaseFigure(
                    base[n.index].scene,
                    base[n.index].action,
                    f"{Path(base[n.index].source).name} line {base[n.index].line}",
                ),
                n.distance,
                [float(x) for x in terms[:, n.index]],
            )
            for n in found
        ],
    )


def _last_cycle(log: Path) -> int:
    try:
        with open(log, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 8192))
            found = _CYCLE.findall(f.read())
    except OSError:
        return 0
    return int(found[-1]) if found else 0


def _wait(p: _Proc, timeout: float) -> None:
    try:
        p.popen.wait(timeout)
    except subprocess.TimeoutExpired:
        p.popen.send_signal(signal.SIGINT)
        p.popen.wait(15)


def _json_out(p: _Proc) -> list[dict[str, Any]]:
    try:
        data = json.loads(p.out.read_text() or "[]")
    except (OSError, ValueError):
        return []
    return data if isinstance(data, list) else []


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise DemoFailed(
            f"{path} was not written ({e}); see the logs in {path.parent / 'processes'}"
        ) from None
    return data if isinstance(data, dict) else {}


def _fmt(v: float | None, fmt: str) -> str:
    return "-" if v is None else fmt.format(v)


@contextlib.contextmanager
def _interrupts() -> Iterator[None]:
    """SIGTERM as Ctrl-C, so the processes are stopped either way."""

    def raise_interrupt(*_: object) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def demo(
    out: Path = typer.Option(
        Path("demo-out"),
        "--out",
        file_okay=False,
        help="the output folder: logs, database, report.html, plots",
    ),
    players: int = typer.Option(5, "--players", help="Krislets a side"),
    cycles: int = typer.Option(
        2000, "--cycles", help="the recorded match's cycles (fast mode on the pitch)"
    ),
    play_cycles: int = typer.Option(
        1000, "--play-cycles", help="the imitation match's cycles (real time: 100 ms each)"
    ),
    population: int = typer.Option(20, "--population", help="the GA's population"),
    generations: int = typer.Option(50, "--generations", help="the GA's generations"),
    base: int = typer.Option(350, "--base", help="case-base size for training and evaluation"),
    validation: int = typer.Option(1500, "--validation", help="the GA's validation cases"),
    test: int = typer.Option(1500, "--test", help="test cases"),
    k: int = typer.Option(1, "--k", help="neighbours (GA, evaluation and imitators)"),
    seed: int = typer.Option(0, "--seed"),
    server: str | None = typer.Option(
        None, "--server", help="HOST:PORT of a real rcssserver (default: the practice pitch)"
    ),
    keep_running: bool = typer.Option(
        False, "--keep-running", help="leave the services up and print their URLs"
    ),
    match_timeout: float = typer.Option(
        1800.0, "--match-timeout", help="seconds a match may take (a real server's)"
    ),
    as_json: bool = typer.Option(False, "--json", help="print only the figures, as JSON"),
) -> None:
    """Record Krislets, learn to imitate them, play the imitators against them: end to end."""
    try:
        settings = DemoSettings(
            out=out,
            players=players,
            cycles=cycles,
            play_cycles=play_cycles,
            population=population,
            generations=generations,
            base=base,
            validation=validation,
            test=test,
            k=k,
            seed=seed,
            server=server,
            keep_running=keep_running,
            match_timeout_s=match_timeout,
        )
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    console = Console(quiet=as_json, highlight=False, soft_wrap=True)
    runner = _Runner(settings, console, as_json)
    console.print(
        f"[bold]Understudy demo[/bold]: watch Krislets play, learn to imitate them, "
        f"play in their place. Output: {runner.out}"
    )
    try:
        with _interrupts():
            runner.prepare()
            runner.record()
            train_cases, test_cases = runner.import_logs()
            learned = runner.train()
            runner.evaluate(train_cases, test_cases, learned)
            url, shadow_url = runner.serve()
            runner.play(url, shadow_url, learned)
            runner.report(train_cases, test_cases, learned)
            console.print(
                f"\n[bold]done[/bold] in {time.perf_counter() - runner.started:.0f} s:"
                f" open {runner.out / 'report.html'}"
            )
            if keep_running:
                _keep_running(runner, console)
    except DemoFailed as e:
        runner.stop_all()
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None
    except KeyboardInterrupt:
        runner.stop_all()
        typer.echo("interrupted: every process the demo started is stopped", err=True)
        raise typer.Exit(130) from None
    runner.stop_all()
    if as_json:
        typer.echo(json.dumps(runner.figures, indent=2, default=str))


def _keep_running(runner: _Runner, console: Console) -> None:
    keep = {p.name for p in runner.procs if p.name in ("retrieval", "trainer")}
    for p in runner.procs:
        if p.name not in keep:
            runner.stop(p)
    r, t = runner.urls["retrieval"], runner.urls["trainer"]
    console.print(
        f"\nthe services stay up (Ctrl-C stops them):\n"
        f"  pages      {r}/ui/?token={runner.token}\n"
        f"  retrieval  {r}  (API docs {r}/docs)\n"
        f"  trainer    {t}  (API docs {t}/docs)\n"
        f"  token      {runner.token}  (team {TEAM!r}; export UNDERSTUDY_TOKEN=...)\n"
        f"  database   {runner.db}"
    )
    while all(p.alive() for p in runner.procs if p.name in keep):
        time.sleep(0.5)
    raise DemoFailed(
        "a service stopped: "
        + ", ".join(f"{p.name} ({p.log})" for p in runner.procs if p.name in keep and not p.alive())
    )
