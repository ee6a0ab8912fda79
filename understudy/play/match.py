"""A whole match in one process: the pitch, both teams' agents, their logs and the summary."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from understudy.pitch.params import ServerParams
from understudy.pitch.server import PitchServer
from understudy.pitch.world import World
from understudy.play.agents import make_agent
from understudy.play.agents.runner import AgentRunner

__all__ = ["Relay", "TeamSpec", "parse_team_spec", "play_match"]


class Relay(Protocol):
    """Something between the players and the server that records them (the record proxy)."""

    async def start(self) -> int:
        """Listen; the port the players connect to."""
        ...

    def close(self) -> None: ...

    def logs(self) -> dict[tuple[str, int], str]:
        """Each player's log, by (side, unum)."""
        ...


@dataclass(frozen=True, slots=True)
class TeamSpec:
    """`agent:count`, e.g. `krislet:5`, under a team name."""

    agent: str
    count: int
    name: str


def parse_team_spec(text: str, name: str) -> TeamSpec:
    """`krislet:5` -> TeamSpec('krislet', 5, name); ValueError for anything else.

    >>> parse_team_spec('krislet:5', 'TeamA')
    TeamSpec(agent='krislet', count=5, name='TeamA')
    """
    agent, _, count = text.partition(":")
    n = int(count) if count else 1
    if not agent or not 1 <= n <= 11:
        raise ValueError(f"a team is AGENT:COUNT with 1 to 11 players, not {text!r}")
    return TeamSpec(agent.lower(), n, name)


async def play_match(
    left: TeamSpec,
    right: TeamSpec,
    *,
    cycles: int = 6000,
    fast: bool = True,
    out: Path | None = None,
    version: int = 9,
    seed: int = 0,
    noise: bool = False,
    relay: Callable[[int], Relay] | None = None,
    game_log: Path | None = None,
) -> dict[str, Any]:
    """Play `cycles` cycles of simulated time (two halves) and return the summary.

    With `out`, one `.lsf` per player (`Team_unum.lsf`) and `summary.json` are written there:
    recorded by `relay(server_port)` when given (the record proxy, writing into `out`), else
    on the client side by each runner. With `game_log` the pitch writes the server's `.rcg`
    and `.rcl` into that folder (their paths under `game_logs`).
    """
    params = ServerParams(half_time=cycles / 20.0)
    world = World(params, expected_players=left.count + right.count)
    server = PitchServer(world, port=0, fast=fast, noise=noise, seed=seed, game_log=game_log)
    port = await server.start()
    recorder = relay(port) if relay is not None else None
    player_port = await recorder.start() if recorder is not None else port
    runners: list[AgentRunner] = []
    for spec in (left, right):
        for i in range(spec.count):
            agent = make_agent(spec.agent, seed=seed * 100 + len(runners))
            log = out / f"{spec.name}_{i + 1}.lsf" if out is not None and recorder is None else None
            runners.append(
                AgentRunner(agent, team=spec.name, port=player_port, version=version, log=log)
            )
    tasks = []
    for r in runners:
        # the left team connects first, so it gets the left side
        tasks.append(asyncio.ensure_future(r.run()))
        await asyncio.sleep(0.01)
    try:
        summary = await server.run(max_cycles=cycles * 2 + 400)
        # a last cycle so every player hears time_over
        await asyncio.sleep(0.05)
        for r in runners:
            r.stop()
        results = await asyncio.gather(*tasks)
    finally:
        server.close()
        if recorder is not None:
            recorder.close()
    logs: dict[tuple[str | None, int | None], str | None] = {
        (r.side, r.unum): r.log for r in results
    }
    if recorder is not None:
        logs = {k: v for k, v in recorder.logs().items()}
    for p in summary["players"]:
        p["log"] = logs.get((p["side"], p["unum"]))
    if server.game_logs is not None:
        summary["game_logs"] = server.game_logs
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
