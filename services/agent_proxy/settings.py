"""The agent proxy's settings: one object for the CLI and for `python -m services.agent_proxy`
(which reads `UNDERSTUDY_PROXY_*` environment variables; the team token also from
`UNDERSTUDY_TOKEN`). The record and shadow modes' limits on peers that are not (yet) players
(`PeerLimits`) come from the environment only, e.g. `UNDERSTUDY_PROXY_MAX_SESSIONS`."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Literal

from pydantic import AliasChoices, Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.agent_proxy.relay import PeerLimits
from understudy.play.live import LatePolicy
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import NeckReuse, Vote

__all__ = ["PACE_PATTERN", "ProxySettings", "parse_addr"]


PACE_PATTERN = r"^(auto|[1-9][0-9]?)$"
"""What `--pace` takes: auto, or 1 to 99 cycles."""


def parse_addr(text: str) -> tuple[str, int]:
    """`HOST:PORT` (or `:PORT`, meaning 127.0.0.1).

    >>> parse_addr("127.0.0.1:6000")
    ('127.0.0.1', 6000)
    """
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 <= int(port) < 65536:
        raise ValueError(f"expected HOST:PORT, not {text!r}")
    return host or "127.0.0.1", int(port)


class ProxySettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="UNDERSTUDY_PROXY_", extra="ignore")

    mode: Literal["record", "shadow", "play"] = "record"
    server: str = Field(
        default="127.0.0.1:6000", description="the rcssserver (or pitch) player port"
    )
    # record and shadow
    listen: str = Field(default="127.0.0.1:6100", description="where the players connect instead")
    out: Path | None = Field(default=None, description="one .lsf per player goes here")
    client_timeout_s: float = Field(
        default=30.0, gt=0, description="a silent client's session closes"
    )
    actions: str = Field(default="kick,dash,turn", description="shadow: the command kinds scored")
    # record and shadow: what a peer that is not (yet) a player may cost (relay.PeerLimits)
    max_sessions: int = Field(
        default=PeerLimits.max_sessions,
        ge=1,
        description="peers that sent a valid init; when full, one that never spoke from its own"
        " port gives way",
    )
    max_unidentified: int = Field(
        default=PeerLimits.max_unidentified,
        ge=1,
        description="peers that have not sent a valid init; the oldest is evicted for a new one",
    )
    unidentified_bytes: int = Field(
        default=PeerLimits.unidentified_bytes,
        ge=0,
        description="the log kept in memory for one unidentified peer",
    )
    session_bytes: int = Field(
        default=PeerLimits.session_bytes,
        ge=0,
        description="what a session holds until it is named and has spoken from its own port",
    )
    held_bytes: int = Field(
        default=PeerLimits.held_bytes, ge=0, description="all that together, for every peer"
    )
    unidentified_disk_bytes: int = Field(
        default=PeerLimits.unidentified_disk_bytes,
        ge=0,
        description="unidentified/ on disk; beyond it (or unidentified_files) a log is dropped",
    )
    unidentified_files: int = Field(default=PeerLimits.unidentified_files, ge=0)
    reflect_ratio: float = Field(
        default=PeerLimits.reflect_ratio,
        ge=0,
        description="bytes sent to a peer that never spoke from its own port, per byte received",
    )
    unverified_burst_bytes: int = Field(
        default=PeerLimits.unverified_burst_bytes,
        ge=0,
        description="besides: sent to a player that never spoke from its own port (its"
        " parameters and first sensing); at most held_bytes / max_sessions",
    )
    # shadow and play
    retrieval: str = "http://127.0.0.1:8000"
    token: SecretStr | None = Field(
        default=None,
        validation_alias=AliasChoices("UNDERSTUDY_TOKEN", "UNDERSTUDY_PROXY_TOKEN", "token"),
    )
    case_base: str = Field(default="", description="a case base, or a pattern: Carleton_{unum}")
    weights: str | None = Field(default=None, description="a weight set's name, or seven numbers")
    k: int = Field(default=5, ge=1, le=64)
    reuse: Reuse = Field(default=Reuse.ADAPTED, description="adapted, or verbatim (the paper)")
    vote: Vote = Field(
        default=Vote.RANKED,
        description="how the k neighbours vote: ranked, or majority (the paper)",
    )
    neck: NeckReuse = Field(
        default=NeckReuse.VERBATIM,
        description="a reused turn_neck: verbatim, or aimed at the head angle the case's ended at",
    )
    stats: Path | None = Field(default=None, description="the JSON stats go here at the end")
    report_every_s: float = Field(default=10.0, gt=0)
    # play
    team: str = "Understudy"
    players: int = Field(default=11, ge=1, le=11)
    goalie: bool = False
    extras: bool = Field(
        default=True,
        description="send the answer's extras (neck, view, attention, say) beside the body"
        " command; false: the body command alone",
    )
    version: int = Field(default=9, ge=1, le=19)
    moves_from: str | None = Field(
        default=None,
        description="the originals' logs, a pattern with {unum}: each player's kick-off move",
    )
    log_dir: Path | None = Field(default=None, description="play: each imitator's own .lsf")
    query_timeout_ms: float = Field(
        default=50.0, gt=0, description="a query's longest wait in real time"
    )
    margin_ms: float = Field(default=10.0, ge=0, description="kept free before the cycle ends")
    late: LatePolicy = Field(
        default=LatePolicy.SEND,
        description="play, real time: send an answer landing in the next cycle, or the fallback",
    )
    synch_budget_ms: float = Field(default=40.0, gt=0, description="synch mode: a query's time")
    pace: str = Field(
        default="1",
        pattern=PACE_PATTERN,
        description="play: at most one body command every N cycles, on the latest see (1: every"
        " see), or auto: each player's original's pace, learned from its --moves-from log, else"
        " from its case base's logs (the service's `pace`)",
    )
    join_timeout_s: float = Field(default=30.0, gt=0)
    puppet: str | None = Field(
        default=None,
        description="play: the original agent's command line, with {host} {port} (and {team}"
        " {unum}): one per imitator, fed what the imitator receives (live fidelity)",
    )
    puppet_logs: Path | None = Field(
        default=None, description="play: each puppet's stdout and stderr (default: log_dir)"
    )
    aggregate: str | None = Field(
        default=None,
        description="play, with a puppet: the imitator's sees labelled with the puppet's"
        " answers as .lsf logs, a folder or a pattern with {unum} (and {team})",
    )

    def peer_limits(self) -> PeerLimits:
        """The record proxy's limits on peers, from these settings."""
        return PeerLimits(**{f.name: getattr(self, f.name) for f in fields(PeerLimits)})

    @field_validator("puppet")
    @classmethod
    def _puppet(cls, v: str | None) -> str | None:
        if v is not None:
            from services.agent_proxy.puppet import check_template

            check_template(v)
        return v

    @field_validator("server", "listen")
    @classmethod
    def _addr(cls, v: str) -> str:
        parse_addr(v)
        return v
