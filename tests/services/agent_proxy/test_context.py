"""The proxies' queries carry the player's context, kept as the import keeps it for a case."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, cast

import httpx

from services.agent_proxy.relay import Session
from services.agent_proxy.retrieval import Answer, Retrieval
from services.agent_proxy.shadow import Shadow
from tests.conftest import pitch_match
from understudy.cases.context import CaseContext
from understudy.cases.lsf import LogReader
from understudy.cases.pairing import read_cases
from understudy.protocol import Command


def recording_service() -> tuple[httpx.AsyncClient, list[dict[str, Any]]]:
    """A client whose service answers every query with a dash and keeps each query's body."""
    bodies: list[dict[str, Any]] = []

    def answer(request: httpx.Request) -> httpx.Response:
        bodies.append(json.loads(request.content))
        return httpx.Response(200, json={"action": {"command": "(dash 50)"}})

    return httpx.AsyncClient(base_url="http://x", transport=httpx.MockTransport(answer)), bodies


async def test_the_query_body_holds_the_context() -> None:
    http, bodies = recording_service()
    r = Retrieval(http)
    context = CaseContext(play_mode="play_on", last_action=Command("turn", (30.0,)))
    assert (await r.answer("k", "(see 0 ((b) 1 0))", "A", "l", 1.0, context)).command == Command(
        "dash", (50.0,)
    )
    await r.answer("k", "(see 0 ((b) 1 0))", "A", "l", 1.0)
    await http.aclose()
    assert CaseContext.from_json(bodies[0]["context"]) == context
    assert "context" not in bodies[1]


class _Recorder:
    """A Retrieval that records each query's context and answers a dash."""

    def __init__(self) -> None:
        self.contexts: list[CaseContext | None] = []

    async def answer(
        self, case_base: str, see: str, team: str, side: str | None, timeout: float,
        context: CaseContext | None = None,
    ) -> Answer:  # fmt: skip
        self.contexts.append(context)
        return Answer(Command("dash", (50.0,)))


async def test_the_shadow_sends_each_see_the_context_a_case_gets() -> None:
    """A recorded log replayed through the shadow: the context of each see's query is the one
    the import gives the case of the command that answered that see."""
    log: Path = pitch_match()[0]
    cases, summary = read_cases(log)
    assert summary.player is not None and summary.player.side is not None
    recorder = _Recorder()
    shadow = Shadow(cast(Retrieval, recorder), lambda team, unum: "k")
    session = Session(
        proxy=cast(Any, None), client=("127.0.0.1", 1), server=("127.0.0.1", 2),
        team=summary.player.team, unum=summary.player.unum, side=summary.player.side,
    )  # fmt: skip
    # what the import's context is at each see: the context of its first case, if it has one
    by_line = {c.line: c.context for c in cases}
    expected: list[CaseContext | None] = []
    for e in LogReader(log):
        if isinstance(e.item, Command):
            shadow.client_message(session, e.text, 0.0)
        else:
            shadow.server_message(session, e.text, 0.0)
            if e.text.startswith("(see "):
                expected.append(by_line.get(e.line))
    await shadow.drain()
    assert len(recorder.contexts) == len(expected)
    pairs = [(got, want) for got, want in zip(recorder.contexts, expected, strict=True) if want]
    assert len(pairs) > 100
    assert all(got == want for got, want in pairs)


async def test_the_query_names_how_the_neck_is_reused() -> None:
    http, bodies = recording_service()
    for r in (Retrieval(http), Retrieval(http, neck="aimed")):
        await r.answer("k", "(see 0 ((b) 1 0))", "A", "l", 1.0)
    await http.aclose()
    assert [b["neck"] for b in bodies] == ["verbatim", "aimed"]
