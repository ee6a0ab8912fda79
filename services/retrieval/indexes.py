"""Indexes in memory: built lazily per (case base, version), swapped in when a newer version is
built (requests go on being answered from the old one meanwhile), evicted least recently used
under a memory budget. Each build also learns (or reads back, when the store holds it for that
version) what adapted reuse needs of the cases, and keeps it with the case base."""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from services.retrieval.metrics import Metrics
from understudy.cases.context import head_angle
from understudy.evaluate.conflicts import ConflictReport, Observed, context_values, find_conflicts
from understudy.protocol import Command
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.similarity import Similarity
from understudy.reuse.adaptation import Adaptation, CaseAttributes
from understudy.store.loader import decode_rows
from understudy.store.repository import Store

__all__ = ["IndexCache", "LoadedIndex"]

log = logging.getLogger(__name__)


@dataclass
class LoadedIndex:
    case_base_id: int
    version: int
    ids: npt.NDArray[np.int64]  # database id of each indexed case
    index: CaseIndex
    adapted: CaseAttributes  # adapted reuse: the rules learned of the cases and their values
    # cases sharing their inputs (every object type) with one that did something else (/ui)
    conflicts: ConflictReport
    # what each case's answer held beside its action (Case.extras; empty but under the answer
    # pairing): `POST /retrieve` returns the chosen neighbour's
    extras: list[tuple[Command, ...]]
    # each case's head angle (its context's body sense; None: not known), which adapted reuse
    # carries a turn_neck extra over by
    head_angles: list[float | None]
    variants: dict[Similarity, CaseIndex] = field(default_factory=dict)

    def with_similarity(self, sim: Similarity) -> CaseIndex:
        """The index under other similarity settings; the arrays do not depend on them."""
        if sim == self.index.similarity:
            return self.index
        v = self.variants.get(sim)
        if v is None:
            i = self.index
            v = self.variants[sim] = CaseIndex.from_arrays(
                i.to_arrays(), i.actions, sim, i.features
            )
        return v


class IndexCache:
    def __init__(
        self, store: Store, budget_bytes: int, similarity: Similarity, metrics: Metrics
    ) -> None:
        self.store = store
        self.budget_bytes = budget_bytes
        self.similarity = similarity
        self.metrics = metrics
        self._ready: OrderedDict[int, LoadedIndex] = OrderedDict()
        self._building: dict[int, tuple[int, asyncio.Task[LoadedIndex]]] = {}

    @property
    def nbytes(self) -> int:
        return sum(e.index.nbytes for e in self._ready.values())

    async def get(self, case_base_id: int, version: int) -> LoadedIndex:
        """The index of a case base at `version`, or the older one while the new one builds."""
        entry = self._ready.get(case_base_id)
        if entry is not None:
            self._ready.move_to_end(case_base_id)
            if entry.version >= version:
                return entry
        task = self._start(case_base_id, version)
        if entry is not None:
            return entry
        return await asyncio.shield(task)

    async def preload(self) -> None:
        """Build the index of every case base that holds cases, one after another (a worker
        that does this before serving never makes its first queries wait for a build)."""
        for team in await self.store.teams():
            for cb in await self.store.case_bases(team.id):
                if cb.cases:
                    await self.get(cb.id, cb.version)

    def refresh(self, case_base_id: int, version: int) -> None:
        """A case base changed: rebuild its index now if one is loaded (else on first use)."""
        entry = self._ready.get(case_base_id)
        if entry is not None and entry.version < version:
            self._start(case_base_id, version)

    def drop(self, case_base_id: int) -> None:
        """Forget a deleted case base."""
        self._ready.pop(case_base_id, None)
        self._forget_metrics(case_base_id)

    async def wait_built(self) -> None:
        """Wait for every build under way (tests, shutdown)."""
        for _, t in list(self._building.values()):
            with contextlib.suppress(Exception):
                await t

    def _start(self, case_base_id: int, version: int) -> asyncio.Task[LoadedIndex]:
        running = self._building.get(case_base_id)
        if running is not None and running[0] >= version:
            return running[1]
        task = asyncio.create_task(self._build(case_base_id))
        self._building[case_base_id] = (version, task)
        task.add_done_callback(lambda t: self._done(case_base_id, t))
        return task

    def _done(self, case_base_id: int, task: asyncio.Task[LoadedIndex]) -> None:
        if self._building.get(case_base_id, (0, None))[1] is task:
            del self._building[case_base_id]
        if not task.cancelled() and task.exception() is not None:
            log.warning("index build for case base %s failed: %s", case_base_id, task.exception())

    async def _build(self, case_base_id: int) -> LoadedIndex:
        start = time.perf_counter()
        version, rows = await self.store.case_rows(case_base_id)
        learned_at, learned = await self.store.adaptation(case_base_id)
        known = Adaptation.from_json(learned) if learned_at == version else None

        def build() -> LoadedIndex:
            loaded = decode_rows(version, rows)
            index = CaseIndex.build(loaded.scenes, loaded.actions, self.similarity, loaded.contexts)
            adapted = (
                CaseAttributes.learn(loaded.scenes, loaded.actions)
                if known is None
                else CaseAttributes.of(known, loaded.scenes, loaded.actions)
            )
            observed = [
                Observed(s, a, context_values(s, c))
                for s, a, c in zip(loaded.scenes, loaded.actions, loaded.contexts, strict=True)
            ]
            conflicts = find_conflicts(observed)
            heads = [head_angle(c) for c in loaded.contexts]
            return LoadedIndex(
                case_base_id, version, loaded.ids, index, adapted, conflicts, loaded.extras, heads
            )

        entry = await asyncio.to_thread(build)
        if known is None:  # kept with the case base for this version (the next build, /ui)
            await self.store.set_adaptation(
                case_base_id, version, entry.adapted.adaptation.to_json()
            )
        self.metrics.index_build.observe(time.perf_counter() - start)
        current = self._ready.get(case_base_id)
        if current is None or current.version < entry.version:
            self._ready[case_base_id] = entry
            self._ready.move_to_end(case_base_id)
            self.metrics.index_cases.labels(str(case_base_id)).set(len(entry.index))
            self.metrics.index_bytes.labels(str(case_base_id)).set(entry.index.nbytes)
            self._evict(keep=case_base_id)
            # An index holds a few objects per case (its actions, their arguments), which every
            # full collection would walk: tens of milliseconds in a request at 100k cases. They
            # live as long as the index and hold no cycles, so they leave the collector's view
            # (refcounting still frees them once the index is evicted).
            gc.freeze()
        return entry

    def _evict(self, keep: int) -> None:
        while self.nbytes > self.budget_bytes and len(self._ready) > 1:
            victim = next(k for k in self._ready if k != keep)
            del self._ready[victim]
            self._forget_metrics(victim)
            self.metrics.index_evictions.inc()

    def _forget_metrics(self, case_base_id: int) -> None:
        for g in (self.metrics.index_cases, self.metrics.index_bytes):
            with contextlib.suppress(KeyError):
                g.remove(str(case_base_id))
