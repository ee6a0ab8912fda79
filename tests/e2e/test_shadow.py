"""Shadow over a Krislet against Krislet match on the pitch: the agreement measured live equals
an offline evaluation of the recorded logs against the same case base."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from pathlib import Path

import pytest

from services.agent_proxy.app import run
from services.agent_proxy.settings import ProxySettings
from tests.services.agent_proxy.support import (
    WARM_SEE,
    RetrievalProcess,
    retrieval_service,
    running_pitch,
)
from tests.waiting import until
from understudy.cases.pairing import read_cases
from understudy.evaluate.metrics import score
from understudy.evaluate.offline import PAPER_ACTIONS, load_cases, predict
from understudy.play.agents import make_agent
from understudy.play.agents.runner import AgentRunner
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.similarity import Form, Matching, Similarity
from understudy.retrieve.weights import Weights
from understudy.reuse.adaptation import CaseAttributes

K = 5


@pytest.fixture
def service(tmp_path: Path, small_logs: list[Path]) -> Iterator[RetrievalProcess]:
    """A retrieval process with one team case base from three Krislet logs."""
    with retrieval_service(tmp_path) as s:
        s.setup_team("shadow")
        s.case_base("krislet", small_logs, WARM_SEE, "TeamA")
        yield s


async def test_shadow_matches_offline(
    tmp_path: Path, small_logs: list[Path], service: RetrievalProcess
) -> None:
    async with running_pitch(cycles=200, players=4) as pitch:
        stop = asyncio.Event()
        ports: list[int] = []
        settings = ProxySettings(
            mode="shadow",
            server=f"127.0.0.1:{pitch.port}",
            listen="127.0.0.1:0",
            out=tmp_path / "logs",
            retrieval=service.url,
            token=service.token,
            case_base="krislet",
            k=K,
            stats=tmp_path / "shadow.json",
            report_every_s=3600,
        )
        shadow = asyncio.ensure_future(
            run(settings, stop=stop, ready=ports.append, signals=False, say=lambda _: None)
        )
        await until(lambda: bool(ports))
        runners = [
            AgentRunner(make_agent("krislet", seed=i), team=team, port=ports[0])
            for i, team in enumerate(["TeamA", "TeamA", "TeamB", "TeamB"])
        ]
        tasks = []
        for r in runners:
            tasks.append(asyncio.ensure_future(r.run()))
            await until(lambda: len(pitch.clients) == len(tasks))
        summary = await pitch.run(max_cycles=600)
        await asyncio.gather(*tasks)
        stop.set()
        result = await shadow
    assert summary["finished"]
    players = result["players"]
    assert len(players) == 4
    # offline: the same case base (the same logs, in the same order, every action kind) and the
    # service's settings (adapted reuse, whose kinds' requirements can change a vote), over the
    # cases of the logs the proxy recorded
    base, _ = load_cases(small_logs, actions=None)
    scenes, actions = [c.scene for c in base], [c.action for c in base]
    index = CaseIndex.build(
        scenes, actions, Similarity(form=Form.BOUNDED, matching=Matching.GREEDY)
    )
    adapted = CaseAttributes.learn(scenes, actions)
    for p in players:
        assert p["unpredicted"] == 0 and p["fallbacks"] == 0
        assert p["queries"] == p["sees"] > 50
        cases, _ = read_cases(
            tmp_path / "logs" / f"{p['team']}_{p['unum']}.lsf", kinds=PAPER_ACTIONS
        )
        offline = score(
            [c.action.kind for c in cases],
            [c.kind for c in predict(index, cases, Weights.equal(), K, adaptation=adapted)],
        )
        assert p["scored"] == offline.count > 20
        assert p["accuracy"] == offline.accuracy
        assert p["per_action"] == offline.to_json()["per_action"]
