"""Loading a case base for the index: its stored rows parsed back into scenes and actions.

The rows keep the raw see text, and the scene is parsed again here. Measured on the Krislet
logs, the see parser reads ~29k sees/s, so a 100k-case base loads in about 3.5 s, once per
(case base, version); a binary encoding of the parsed objects would triple the rows' size and
slow every import for a one-off cost that the index cache already amortises.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from understudy.cases.context import CaseContext
from understudy.protocol import Command, parse_command, parse_see
from understudy.soccer.scene import Scene
from understudy.store.repository import CaseRowTuple, Store

__all__ = ["LoadedCases", "decode_rows", "load_cases"]

Row = CaseRowTuple


@dataclass(frozen=True, slots=True)
class LoadedCases:
    """A case base's cases in storage order: database ids, scenes, actions, contexts (None
    for rows stored before contexts were) and extras (the commands beside each action in its
    answer, `Case.extras`; empty where none were stored)."""

    version: int
    ids: npt.NDArray[np.int64]
    scenes: list[Scene]
    actions: list[Command]
    contexts: list[CaseContext | None]
    extras: list[tuple[Command, ...]]

    def __len__(self) -> int:
        return len(self.scenes)


def decode_rows(version: int, rows: Sequence[Row]) -> LoadedCases:
    """Parse stored rows (id, see, team, side, kind, action, context, extras) back into scenes
    (named relative to the viewer's side), commands, contexts and extras."""
    commands: dict[str, Command] = {}  # a case base repeats few distinct commands
    scenes: list[Scene] = []
    actions: list[Command] = []
    contexts: list[CaseContext | None] = []
    extras: list[tuple[Command, ...]] = []
    for _id, see, team, side, _kind, action, context, more in rows:
        scenes.append(parse_see(see, team, side))
        contexts.append(None if context is None else CaseContext.from_json(json.loads(context)))
        actions.append(_command(commands, action))
        extras.append(tuple(_command(commands, t) for t in more))
    ids = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
    return LoadedCases(version, ids, scenes, actions, contexts, extras)


def _command(known: dict[str, Command], text: str) -> Command:
    cmd = known.get(text)
    if cmd is None:
        cmd = known[text] = parse_command(text)
    return cmd


async def load_cases(store: Store, case_base_id: int) -> LoadedCases:
    """A consistent snapshot of a case base, parsed (the parsing is left to the caller's
    thread; run this with `asyncio.to_thread` around `decode_rows` where latency matters)."""
    version, rows = await store.case_rows(case_base_id)
    return decode_rows(version, rows)
