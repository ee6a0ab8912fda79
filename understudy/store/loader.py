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
from understudy.store.repository import Store

__all__ = ["LoadedCases", "decode_rows", "load_cases"]

Row = tuple[int, str, str | None, str | None, str, str, str | None]


@dataclass(frozen=True, slots=True)
class LoadedCases:
    """A case base's cases in storage order: database ids, scenes, actions and contexts (None
    for rows stored before contexts were)."""

    version: int
    ids: npt.NDArray[np.int64]
    scenes: list[Scene]
    actions: list[Command]
    contexts: list[CaseContext | None]

    def __len__(self) -> int:
        return len(self.scenes)


def decode_rows(version: int, rows: Sequence[Row]) -> LoadedCases:
    """Parse stored rows (id, see, team, side, kind, action, context) back into scenes (named
    relative to the viewer's side), commands and contexts."""
    commands: dict[str, Command] = {}  # a case base repeats few distinct commands
    scenes: list[Scene] = []
    actions: list[Command] = []
    contexts: list[CaseContext | None] = []
    for _id, see, team, side, _kind, action, context in rows:
        scenes.append(parse_see(see, team, side))
        contexts.append(None if context is None else CaseContext.from_json(json.loads(context)))
        cmd = commands.get(action)
        if cmd is None:
            cmd = commands[action] = parse_command(action)
        actions.append(cmd)
    ids = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
    return LoadedCases(version, ids, scenes, actions, contexts)


async def load_cases(store: Store, case_base_id: int) -> LoadedCases:
    """A consistent snapshot of a case base, parsed (the parsing is left to the caller's
    thread; run this with `asyncio.to_thread` around `decode_rows` where latency matters)."""
    version, rows = await store.case_rows(case_base_id)
    return decode_rows(version, rows)
