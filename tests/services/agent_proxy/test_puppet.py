"""Puppets: the built-in Krislet, as its own program, fed what each imitator receives on the pitch;
its commands captured and never sent; live fidelity in the stats; no process left behind."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import shlex
import signal
import subprocess
import sys
from collections import Counter
from collections.abc import AsyncIterator, Iterator
from pathlib import Path

import pytest

from services.agent_proxy.puppet import MAX_HELD, Puppet
from services.agent_proxy.settings import ProxySettings
from services.processes import child_pids, free_port, proc_stat, stop
from tests.services.agent_proxy.support import (
    PATTERN,
    ROOT,
    THINK_TIMEOUT,
    WARM_SEE,
    RetrievalProcess,
    match_against_krislets,
    play_settings,
    retrieval_service,
    running_pitch,
)
from tests.waiting import until, until_sync
from understudy.cases.lsf import LogReader
from understudy.evaluate.situations import SITUATIONS
from understudy.play.fidelity import MAX_OPEN
from understudy.protocol import Command, Hear, See

PLAYERS = 2


def krislet_puppet(log_dir: Path) -> str:
    """The built-in Krislet as a separate program, logging what it receives and sends."""
    python = shlex.quote(sys.executable)
    return (
        f"{python} -m understudy.cli.main agent krislet --server {{host}}:{{port}} "
        f"--team {{team}} --log-dir {shlex.quote(str(log_dir))}/p{{unum}}"
    )


def alive(pid: int) -> bool:
    try:
        return proc_stat(pid)[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.fixture
def service(tmp_path: Path, small_logs: list[Path]) -> Iterator[RetrievalProcess]:
    with retrieval_service(tmp_path) as s:
        s.setup_team("imitators")
        for unum, log in enumerate(small_logs[:PLAYERS], 1):
            s.case_base(PATTERN.format(unum=unum), [log], WARM_SEE, "Imitators")
        yield s


def settings_for(
    service: RetrievalProcess, port: int, tmp: Path, aggregate: str | None = None
) -> ProxySettings:
    return play_settings(
        service, port, tmp, PLAYERS, puppet=krislet_puppet(tmp / "puppets"), aggregate=aggregate
    )


@pytest.mark.flaky(reruns=1)
async def test_puppets_live_the_imitators_life(service: RetrievalProcess, tmp_path: Path) -> None:
    async with running_pitch(cycles=200, players=2 * PLAYERS, think_timeout=THINK_TIMEOUT) as pitch:
        settings = settings_for(service, pitch.port, tmp_path, aggregate=str(tmp_path / "agg"))
        summary, result = await match_against_krislets(pitch, settings, PLAYERS, join_timeout=120)
    assert summary["finished"] and not result["internal_errors"], result["internal_errors"]
    # the puppets never joined the match: two players a side, and the imitators' commands are
    # exactly those the imitators sent
    assert len(summary["players"]) == 2 * PLAYERS
    on_pitch = {p["unum"]: p["commands"] for p in summary["players"] if p["team"] == "Imitators"}
    for p in result["players"]:
        # while the match ran: the answer to a see the pitch sent after the last think (due
        # after synch_offset, as in rcssserver's synch mode) may go out after time_over
        sent: Counter[str] = Counter()
        for e in LogReader(tmp_path / "play" / f"Imitators_{p['unum']}.lsf"):
            if isinstance(e.item, Hear) and e.item.message == "time_over":
                break
            if isinstance(e.item, Command):
                sent[e.item.kind] += 1
        for kind in ("dash", "turn", "kick"):
            assert on_pitch[p["unum"]].get(kind, 0) == sent[kind], (kind, p["actions"])
            assert p["actions"].get(kind, 0) - sent[kind] in (0, 1)
    # each puppet got the init reply of its imitator: its side and uniform number, and the
    # imitator's sees
    for i, p in enumerate(result["players"], 1):
        own = LogReader(tmp_path / "puppets" / f"p{i}" / "Imitators_1.lsf")
        entries = list(own)
        assert own.player is not None
        assert (own.player.unum, own.player.side) == (p["unum"], result["side"])
        sees = [e for e in entries if isinstance(e.item, See)]
        imitator_sees = [
            e
            for e in LogReader(tmp_path / "play" / f"Imitators_{i}.lsf")
            if isinstance(e.item, See)
        ]
        # the same sees in the same order (the puppet stops reading at time_over)
        assert [e.text for e in sees] == [e.text for e in imitator_sees][: len(sees)]
        assert len(sees) >= len(imitator_sees) - 2
        commands = [e.item for e in entries if isinstance(e.item, Command)]
        assert any(c.kind in ("dash", "turn") for c in commands)
    for pup in result["puppets"]:
        assert pup["error"] is None and not alive(pup["pid"])
    # the fidelity fields, per player and for the team
    assert json.loads((tmp_path / "stats.json").read_text()) == result
    for f in [result["live_fidelity"], *(p["live_fidelity"] for p in result["players"])]:
        assert (
            f["paired"] > 20
            and f["sees"] == f["paired"] + f["original_silent"] + (f["imitator_silent"])
        )
        assert 0 <= f["kind_params"] <= f["kind"] <= 1
        assert set(f["by_situation"]) == set(SITUATIONS)
        assert sum(s["count"] for s in f["by_situation"].values()) == f["paired"]
        for s in f["by_situation"].values():
            assert s["count"] == 0 or 0 <= s["kind_params"] <= s["kind"] <= 1
        # every scored see was answered by retrieval or by the safe command
        assert sum(s["count"] for s in f["by_source"].values()) == f["paired"]
    # the aggregate logs: the imitator's sees with the puppet's answers, as cases
    from understudy.store.logfiles import parse_log

    for i in range(1, PLAYERS + 1):
        parsed = parse_log(tmp_path / "agg" / f"Imitators_{i}.lsf")
        assert not parsed.failure, parsed.failure
        assert (
            len(parsed.rows)
            == result["players"][i - 1]["live_fidelity"]["paired"]
            + (result["players"][i - 1]["live_fidelity"]["imitator_silent"])
        )
        assert {r[2] for r in parsed.rows} == {"Imitators"}


def test_no_puppet_outlives_a_killed_proxy(tmp_path: Path) -> None:
    """SIGKILL the proxy while its puppets run: the kernel takes them down with it."""
    nowhere = free_port(__import__("socket").SOCK_DGRAM)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "understudy.cli.main",
            "proxy",
            "play",
            "--server",
            f"127.0.0.1:{nowhere}",
            "--team",
            "Imitators",
            "--players",
            str(PLAYERS),
            "--retrieval",
            f"http://127.0.0.1:{free_port()}",
            "--case-base",
            "x",
            "--puppet",
            krislet_puppet(tmp_path / "puppets"),
        ],
        cwd=ROOT,
        env={**os.environ},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        until_sync(lambda: len(child_pids(proc.pid)) >= PLAYERS, timeout=60)
        puppets = child_pids(proc.pid)
        assert all(alive(p) for p in puppets)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        until_sync(lambda: not any(alive(p) for p in puppets), timeout=20)
    finally:
        stop(proc)


FLOOD = (
    "import socket, sys\n"
    "s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
    "addr = (sys.argv[1], int(sys.argv[2]))\n"
    "s.sendto(b'(init Flood (version 9))', addr)\n"
    "while True:\n"
    "    s.sendto(b'(dash 100)(turn 10)(say hello)' * 20, addr)\n"
)


INIT = Command("init", ("A", 9.0, False))


@contextlib.asynccontextmanager
async def joined_puppet(program: str, tmp_path: Path) -> AsyncIterator[Puppet]:
    """A puppet running `program` (Python source, given the puppet's host and port), started
    and sent its imitator's init reply; stopped on exit."""
    script = tmp_path / "puppet.py"
    script.write_text(program)
    puppet = Puppet(f"{shlex.quote(sys.executable)} {script} {{host}} {{port}}", team="A", unum=1)
    try:
        assert await puppet.start(timeout=60), puppet.error
        reply = "(init l 1 before_kick_off)"
        puppet.server_message(reply.encode(), reply, "init", INIT)
        yield puppet
    finally:
        await puppet.stop()


async def test_a_flooding_puppet_costs_counting_only(tmp_path: Path) -> None:
    """A program that sends nothing but commands, as fast as it can: counted, nothing kept."""
    async with joined_puppet(FLOOD, tmp_path) as puppet:
        for n in range(MAX_HELD + MAX_OPEN * 4):
            see = f"(see {n} ((b) 10 0))"
            puppet.server_message(see.encode(), see, "see", INIT)
            if n % 500 == 0:
                await asyncio.sleep(0)
        await until(lambda: puppet.fidelity.original_commands["dash"] > 10_000, timeout=60)
        assert len(puppet.fidelity._open) <= MAX_OPEN
        assert len(puppet._held) == 0
    assert puppet.proc is not None and not alive(puppet.proc.pid)


DIES_AT_THINK = """
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.sendto(b"(init A (version 9))", (sys.argv[1], int(sys.argv[2])))
while b"think" not in s.recv(65536):
    pass
sys.exit(3)  # dies without its (done)
"""


async def test_a_puppet_that_died_is_not_waited_for(tmp_path: Path) -> None:
    """In synch mode the imitator waits for its puppet's (done); once the program has exited,
    it no longer does, and the stats say so."""
    async with joined_puppet(DIES_AT_THINK, tmp_path) as puppet:
        puppet.server_message(b"(think)", "(think)", "think", INIT)
        # without the exit noticed this waits the whole hour
        await asyncio.wait_for(puppet.answered(3600.0), 120)
        assert puppet.error == "the puppet exited with 3 during the match"
        # and every later cycle goes on at once
        puppet.server_message(b"(think)", "(think)", "think", INIT)
        await asyncio.wait_for(puppet.answered(3600.0), 120)
