"""Pyrus2D, a third-party agent2d-style team (../shared/agents), on the practice pitch in synch
mode: unpatched, its players lived through a goal pause and half time on rcssserver 19 and died
on the pitch's; and through the record proxy, which starved them before they had sensed.
Opt-in: `UNDERSTUDY_PYRUS2D` names a Python with Pyrus2D's requirements installed
(../shared/agents/README.md), as a match costs a minute or more of CPU."""

from __future__ import annotations

import asyncio
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.waiting import until
from understudy.pitch.params import ServerParams
from understudy.pitch.server import PitchServer
from understudy.pitch.world import World
from understudy.play.agents import make_agent
from understudy.play.agents.runner import AgentRunner

PYRUS_ENV = "UNDERSTUDY_PYRUS2D"
ROOT = Path(__file__).resolve().parents[2]
AGENTS = ROOT.parent / "shared" / "agents"


def pyrus_python() -> Path:
    """The Python that runs Pyrus2D, or a skip saying what is missing."""
    if not (AGENTS / "pyrus2d" / "main.py").is_file():
        pytest.skip(f"Pyrus2D not available: {AGENTS / 'pyrus2d'} is absent")
    python = os.environ.get(PYRUS_ENV)
    if not python:
        pytest.skip(
            f"opt-in: set {PYRUS_ENV} to a Python with Pyrus2D's requirements (e.g. "
            "/tmp/pyrus-venv/bin/python, installed as ../shared/agents/README.md says)"
        )
    if not Path(python).is_file():
        pytest.skip(f"{PYRUS_ENV}={python} is not a file")
    return Path(python)


def writable_copy(tmp_path: Path) -> Path:
    # a Pyrus2D player makes logs/<date>/ in its root: a copy keeps ../shared untouched
    root = tmp_path / "pyrus2d"
    shutil.copytree(AGENTS / "pyrus2d", root)
    for d in [root, *(p for p in root.rglob("*") if p.is_dir())]:
        d.chmod(0o755)
    return root


def start_players(
    python: Path, root: Path, team: str, port: int, outs: list[Path]
) -> list[subprocess.Popen[bytes]]:
    """Unpatched Pyrus2D players of `team` to `port`, one per output file, the goalie first."""
    env = {**os.environ, "PYRUS2D": str(root)}
    env |= {"PYRUS2D_NO_NECK_FIX": "1", "PYRUS2D_NO_SENSOR_FIX": "1"}  # as Pyrus2D is
    launch = [str(python), str(AGENTS / "pyrus2d_launch.py"), "-t", team, "-p", str(port)]
    procs = []
    for i, out in enumerate(outs):
        role = ["--goalie"] if i == 0 else []
        with out.open("w") as f:
            procs.append(
                subprocess.Popen(
                    [*launch, *role, "--disable-file-log"],
                    stdout=f,
                    stderr=subprocess.STDOUT,
                    env=env,
                )
            )
    return procs


def all_acted(server: PitchServer, n: int) -> bool:
    """Whether `n` players joined and each has sent a command."""
    players = list(server.records.values())
    return len(players) == n and all(c.commands for c in players)


async def stop_match(
    procs: list[subprocess.Popen[bytes]],
    opponent: asyncio.Future[object] | None,
    match: asyncio.Future[object] | None,
    server: PitchServer,
    team: str,
) -> None:
    """Stop what a test started (players, opponent, the match) and delete the players' logs."""
    for p in procs:
        p.kill()
        p.wait()
    if opponent is not None:
        opponent.cancel()
        await asyncio.gather(opponent, return_exceptions=True)
    if match is not None:
        if not match.done():
            server.stop()
            await match
        server.close()
    for log in Path("/tmp").glob(f"{team}-*.log"):
        log.unlink()


async def test_pyrus2d_lives_through_a_goal_and_half_time_in_synch_mode(tmp_path: Path) -> None:
    python = pyrus_python()
    root = writable_copy(tmp_path)
    team = f"Pt{os.getpid() % 100000}"  # its players write /tmp/<team>-<unum>.log
    world = World(ServerParams(half_time=10, drop_ball_time=20))  # halves of 100 cycles
    server = PitchServer(world, port=0, fast=True, think_timeout=1.25)
    port = await server.start()
    match = asyncio.ensure_future(server.run())
    outs = [tmp_path / f"pyrus{n}.out" for n in (1, 2)]
    procs = start_players(python, root, team, port, outs)
    opponent: asyncio.Future[object] | None = None
    try:

        def acted() -> bool:
            return all_acted(server, 2)

        # its first decision builds a kick table (seconds to a minute on a busy machine)
        await until(acted, 240.0, "the Pyrus2D players never sent a command")
        runner = AgentRunner(make_agent("krislet"), team="Krislet", port=port, version=9)
        opponent = asyncio.ensure_future(runner.run())
        await until(lambda: world.play_mode == "play_on", 120.0, "no play_on")
        world.ball = [53.0, 0.0, 2.0, 0.0]  # into the right goal: the pause, then a kick-off
        await until(lambda: world.score["l"] == 1, 30.0, "no goal")

        def near_the_end_or_dead() -> bool:
            end = world.time >= 2 * world.half_cycles - 3
            return end or any(p.poll() is not None for p in procs)

        await until(near_the_end_or_dead, 300.0, "the match stalled")
        alive = [p.poll() is None for p in procs]
        texts = [o.read_text(errors="replace") for o in outs]
        assert alive == [True, True], (world.time, world.play_mode, [t[-1500:] for t in texts])
        await asyncio.wait_for(match, 60.0)
        # its one known death: at time over, on rcssserver too (time_up is no mode it knows)
        assert all(t.count("Traceback") == t.count("'time_up' is not a valid") for t in texts)
        assert not any("old message" in t for t in texts)
        assert all(c.errors == 0 for c in server.records.values())
    finally:
        await stop_match(procs, opponent, match, server, team)


async def test_pyrus2d_plays_through_the_record_proxy(tmp_path: Path) -> None:
    """`understudy proxy record` as its own process between the pitch and two unpatched
    Pyrus2D players, nothing else: they sense before they speak from their ports, so the
    proxy's unverified burst must carry their parameters and first sensing (without it both
    quit before kick-off). Each plays to time over, and its log reads as cases whose answers
    hold the body command and what went beside it."""
    from understudy.cases.pairing import Pairing, read_cases

    python = pyrus_python()
    root = writable_copy(tmp_path)
    team = f"Pr{os.getpid() % 100000}"
    world = World(ServerParams(half_time=10))  # halves of 100 cycles
    server = PitchServer(world, port=0, fast=True, think_timeout=1.25)
    port = await server.start()
    match = asyncio.ensure_future(server.run())
    logs = tmp_path / "logs"
    proxy = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "understudy.cli.main", "proxy", "record",
        "--server", f"127.0.0.1:{port}", "--listen", "127.0.0.1:0", "--out", str(logs),
        "--client-timeout", "600",  # its players are silent while they build a kick table
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    assert proxy.stderr is not None
    said = (await asyncio.wait_for(proxy.stderr.readline(), 60)).decode()
    listen = int(said.split("listening on ")[1].split(",")[0].rpartition(":")[2])
    outs = [tmp_path / f"pyrus{n}.out" for n in (1, 2)]
    procs = start_players(python, root, team, listen, outs)
    opponent: asyncio.Future[object] | None = None
    try:

        def acted() -> bool:
            return all_acted(server, 2)

        def acted_or_quit() -> bool:
            return acted() or any(p.poll() is not None for p in procs)

        # a starved player quits after 3 s without a word: no need to wait for the deadline
        await until(acted_or_quit, 240.0, "the Pyrus2D players never sent a command")
        quit_early = [o.read_text(errors="replace")[-1500:] for o in outs]
        assert acted(), ("they quit before they acted through the proxy", quit_early)
        runner = AgentRunner(make_agent("krislet"), team="Krislet", port=port, version=9)
        opponent = asyncio.ensure_future(runner.run())
        await asyncio.wait_for(match, 600.0)
        texts = [o.read_text(errors="replace") for o in outs]
        assert all(t.count("Traceback") == t.count("'time_up' is not a valid") for t in texts)
        assert world.play_mode == "time_over"
        for unum in (1, 2):
            cases, summary = read_cases(logs / f"{team}_{unum}.lsf", pairing=Pairing.ANSWER)
            assert summary.malformed == 0
            # it answered its sees all match long, its neck beside its body command
            assert len(cases) > world.half_cycles / 2  # a see every cycle or two
            assert sum(any(e.kind == "turn_neck" for e in c.extras) for c in cases) > len(cases) / 2
    finally:
        if proxy.returncode is None:
            proxy.kill()
            await proxy.wait()
        await stop_match(procs, opponent, match, server, team)
