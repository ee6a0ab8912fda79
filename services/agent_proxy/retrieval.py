"""The retrieval service as the proxy uses it: one keep-alive client, one query per see.

An answer is the body command and, from a case base imported with the answer pairing, the
extras to send beside it (`Answer`); extras of unknown or non-extra kinds, or that do not parse,
are dropped, and at most `MAX_EXTRA_TEXTS` are read."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from typing import Any

import httpx

from services.keepalive import KeepAliveTransport
from understudy.cases.context import CaseContext
from understudy.cases.pace import Pace, stored_gaps
from understudy.play.live import EXTRA_KINDS, MAX_ANSWER_BYTES, answer_commands
from understudy.protocol import Command, ProtocolError, parse_command

__all__ = ["MAX_EXTRA_TEXTS", "Answer", "Retrieval", "RetrievalFailed", "parse_weights_option"]

MAX_EXTRA_TEXTS = 8
"""The most extras read off one answer (there are five extra kinds, one of each is sent)."""


@dataclass(frozen=True, slots=True)
class Answer:
    """The service's answer to one see: the body command and what goes beside it."""

    command: Command
    extras: tuple[Command, ...] = ()


class RetrievalFailed(Exception):
    """A query that gave no usable answer; `reason` is a short word for the stats."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


def parse_weights_option(text: str | None) -> str | list[float] | None:
    """`--weights`: a stored weight set's name, or seven numbers separated by commas.

    >>> parse_weights_option("0.4,0.2,0,0,0.4,0,0")
    [0.4, 0.2, 0.0, 0.0, 0.4, 0.0, 0.0]
    >>> parse_weights_option("paper")
    'paper'
    """
    if text is None or not text.strip():
        return None
    if "," in text:
        return [float(x) for x in text.split(",")]
    return text.strip()


@dataclass
class Retrieval:
    """`POST /retrieve` with the raw see text and the viewer's team; the answer as a Command.

    Every failure (late, refused, down, a bad answer) raises RetrievalFailed, never anything
    else, so a player can always fall back.
    """

    http: httpx.AsyncClient
    k: int = 5
    weights: str | list[float] | None = None
    reuse: str = "adapted"  # or "verbatim": the service's `reuse` setting
    vote: str = "ranked"  # or "majority": the service's `vote` setting
    neck: str = "verbatim"  # or "aimed": the service's `neck` setting

    @classmethod
    def connect(
        cls,
        url: str,
        token: str | None,
        *,
        k: int = 5,
        weights: str | list[float] | None = None,
        reuse: str = "adapted",
        vote: str = "ranked",
        neck: str = "verbatim",
    ) -> Retrieval:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        # httpx's interface on a lean transport: its default one cost ~2 ms of CPU a request,
        # paid in a row by the players of one process whose sees arrive together
        http = httpx.AsyncClient(
            base_url=url.rstrip("/"), headers=headers, timeout=5.0, transport=KeepAliveTransport()
        )
        return cls(http, k, weights, reuse, vote, neck)

    async def warm(self) -> bool:
        """Open a keep-alive connection (and load what the first request loads) before the
        match, so the first see is not the one that pays for it; False when the service does
        not answer (the players start anyway and fall back)."""
        try:
            r = await self.http.get("/healthz", timeout=5.0)
        except httpx.HTTPError:
            return False
        return r.status_code == 200

    async def close(self) -> None:
        await self.http.aclose()

    async def pace(self, case_base: str) -> Pace | None:
        """The pace the case base's logs show (`GET /case-bases/{name}`: `pace`, its `every`
        and its gaps), or None when the service does not say (down, no such case base, an older
        service)."""
        try:
            r = await self.http.get(f"/case-bases/{case_base}", timeout=5.0)
            if r.status_code != 200:
                return None
            pace = r.json()["pace"]
            every, gaps = pace["every"], stored_gaps([pace.get("gaps") or {}])
        except (httpx.HTTPError, ValueError, KeyError, TypeError, AttributeError):
            return None
        if not isinstance(every, int) or not 1 <= every <= MAX_PACE:
            return None
        return Pace(tuple(sorted(gaps.items())), every)

    async def answer(
        self,
        case_base: str,
        see: str,
        team: str,
        side: str | None,
        timeout: float,
        context: CaseContext | None = None,
    ) -> Answer:
        """The imitator's answer to this see of a player of `team` on `side` (with what it
        knew beside the see, for the context features), within `timeout` seconds: the command
        and the extras to send beside it (bounded, module text)."""
        body: dict[str, Any] = {
            "case_base": case_base, "see": see, "team": team, "k": self.k, "reuse": self.reuse,
            "vote": self.vote, "neck": self.neck,
        }  # fmt: skip
        if side is not None:
            body["side"] = side
        if context is not None:
            body["context"] = context.to_json()
        if self.weights is not None:
            body["weights"] = self.weights
        try:
            async with asyncio.timeout(timeout):
                try:
                    r = await self.http.post("/retrieve", json=body, timeout=timeout)
                except (httpx.RemoteProtocolError, httpx.ReadError, httpx.WriteError):
                    # a keep-alive connection the service closed while idle: the query is
                    # read-only, so one retry on a fresh connection is safe
                    r = await self.http.post("/retrieve", json=body, timeout=timeout)
        except TimeoutError:
            raise RetrievalFailed("timeout") from None
        except httpx.TimeoutException:
            raise RetrievalFailed("timeout") from None
        except httpx.ConnectError as e:
            raise RetrievalFailed("unavailable", str(e)) from None
        except httpx.HTTPError as e:
            raise RetrievalFailed("transport", f"{type(e).__name__}: {e}") from None
        if r.status_code != 200:
            raise RetrievalFailed(f"http_{r.status_code}", r.text[:200])
        try:
            body = r.json()
            command = parse_command(str(body["action"]["command"]))
        except (ValueError, KeyError, TypeError, ProtocolError) as e:
            raise RetrievalFailed("bad_answer", str(e)) from None
        texts = body.get("extras") if isinstance(body, dict) else None
        if not isinstance(texts, list) or not texts:
            return Answer(command)
        extras = [c for t in texts[:MAX_EXTRA_TEXTS] if (c := _extra(t)) is not None]
        return Answer(command, answer_commands(command, extras)[1:])


MAX_PACE = 99  # the most cycles `--pace` takes, so a service's answer is held to it too


def _extra(text: object) -> Command | None:
    """An extra's command, or None for one that is no extra the server would take."""
    if not isinstance(text, str) or len(text) > MAX_ANSWER_BYTES:
        return None
    try:
        cmd = parse_command(text)
    except ProtocolError:
        return None
    return cmd if cmd.kind in EXTRA_KINDS else None
