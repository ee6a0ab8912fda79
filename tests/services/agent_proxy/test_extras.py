"""The imitator sends the body command and the answer's extras in one datagram, as Pyrus2D
does; a case base without extras (Krislet's) gets one command a datagram, as before."""

from __future__ import annotations

import contextlib
import json
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx

from services.agent_proxy.imitator import Imitator
from services.agent_proxy.retrieval import Retrieval
from tests.services.agent_proxy.support import RawClient, joined_imitator
from tests.waiting import until
from understudy.cases.pairing import Pairing, read_cases
from understudy.protocol import Command, split_commands

SEE = b"(see 0 ((b) 10 0) ((g r) 40 5))\x00"


def _service(answer: dict[str, Any]) -> Retrieval:
    """A Retrieval whose service answers every query with `answer`."""

    def reply(request: httpx.Request) -> httpx.Response:
        assert json.loads(request.content)["case_base"] == "Pyrus_1"
        return httpx.Response(200, json=answer)

    return Retrieval(httpx.AsyncClient(base_url="http://x", transport=httpx.MockTransport(reply)))


@contextlib.asynccontextmanager
async def _player(
    retrieval: Retrieval, log: Path, extras: bool = True
) -> AsyncIterator[tuple[Imitator, RawClient]]:
    """An imitator of case base Pyrus_1 joined in play to a raw client as its server."""
    try:
        async with joined_imitator(retrieval, "Pyrus_1", log=log, extras=extras) as joined:
            yield joined
    finally:
        await retrieval.http.aclose()


async def _answer_to_a_see(im: Imitator, server: RawClient) -> list[str]:
    """The commands of the datagram the imitator sent for one see."""
    server.received.clear()
    im.datagram_received(SEE, ("127.0.0.1", server.port))
    await until(lambda: im.stats.answered == 1)
    data, _ = await server.get()
    while not data.startswith(b"(turn"):  # the kick-off move went first
        data, _ = await server.get()
    return split_commands(data.rstrip(b"\x00").decode())


async def test_the_answer_goes_in_one_datagram(tmp_path: Path) -> None:
    extras = [
        "(turn_neck 10.0)",
        "(change_view wide)",
        "(attentionto our 5)",
        '(say "hi")',
        "(dash 50)",  # a second body command: never beside the first
        "(turn_neck 20)",  # one of each kind: the server carries out one a cycle
        "(init Evil (version 18))",  # not an extra
        "(turn_neck",  # not a command
        7,
    ]
    answer = {"action": {"command": "(turn 30)"}, "extras": extras}
    log = tmp_path / "Imitators_1.lsf"
    async with _player(_service(answer), log) as (im, server):
        got = await _answer_to_a_see(im, server)
    assert got == [
        "(turn 30.0)",
        "(turn_neck 10.0)",
        "(change_view wide)",
        "(attentionto our 5.0)",
        '(say "hi")',
    ]
    assert dict(im.stats.extras) == {"turn_neck": 1, "change_view": 1, "attentionto": 1, "say": 1}
    assert im.stats.actions["turn"] == 1 and not im.internal_errors
    # the last command of the datagram is the next query's last action, as the import has it
    assert im.context.last_action == Command("say", ('"hi"',))
    # its own log reads back as the answer it sent
    [case], _ = read_cases(log, pairing=Pairing.ANSWER)
    assert case.action == Command("turn", (30.0,))
    assert [c.kind for c in case.extras] == ["turn_neck", "change_view", "attentionto", "say"]


async def test_an_answer_without_extras_goes_alone(tmp_path: Path) -> None:
    for answer in (
        {"action": {"command": "(turn 30)"}},  # a service from before the extras
        {"action": {"command": "(turn 30)"}, "extras": []},  # a Krislet-style case base
    ):
        async with _player(_service(answer), tmp_path / "Imitators_1.lsf") as (im, server):
            assert await _answer_to_a_see(im, server) == ["(turn 30.0)"]
        assert not im.stats.extras and im.stats.to_json()["extras"] == {}


async def test_a_fallback_goes_alone(tmp_path: Path) -> None:
    # the answer is a move, which the server refuses in play: the safe command, without extras
    answer = {"action": {"command": "(move 1 2)"}, "extras": ["(turn_neck 10)"]}
    async with _player(_service(answer), tmp_path / "Imitators_1.lsf") as (im, server):
        server.received.clear()
        im.datagram_received(SEE, ("127.0.0.1", server.port))
        await until(lambda: im.stats.answered == 1)
        await until(lambda: any(not d.startswith(b"(move") for d, _ in server.received))
    [data] = [d for d, _ in server.received if not d.startswith(b"(move")]
    assert len(split_commands(data.rstrip(b"\x00").decode())) == 1
    assert dict(im.stats.fallbacks) == {"move_answer": 1} and not im.stats.extras


async def test_no_extras_sends_the_body_command_alone(tmp_path: Path) -> None:
    answer = {"action": {"command": "(turn 30)"}, "extras": ["(turn_neck 10)"]}
    async with _player(_service(answer), tmp_path / "Imitators_1.lsf", extras=False) as (
        im,
        server,
    ):
        assert await _answer_to_a_see(im, server) == ["(turn 30.0)"]
    assert not im.stats.extras
