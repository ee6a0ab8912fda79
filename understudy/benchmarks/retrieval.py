"""The retrieval benchmark: k-NN over case bases of real scenes, next to the reference.

Case bases come from real logs; to reach a size beyond the logs the real cases are repeated with
a small jitter (±0.1 m in distance, ±1° in direction, each object on its own), applied to the
index's compact arrays, so that a million cases take seconds to make and nothing is an exact
copy. Queries are scenes from held-out logs. Each query is one `knn` call, k=1, timed on its own.
The reference (`understudy.retrieve.similarity`, one pair of scenes at a time) is timed on a sample
in the same run, so the two figures share a machine and a moment.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np
import numpy.typing as npt

from understudy.cases.case import Case
from understudy.cases.context import CaseContext
from understudy.cases.pairing import read_cases
from understudy.retrieve.features import context_distance
from understudy.retrieve.index import PLAYER_CODE_NAMES, CaseIndex
from understudy.retrieve.index_numpy import NumpyIndex
from understudy.retrieve.similarity import Matching, Similarity, scene_distance
from understudy.retrieve.weights import WEIGHT_LABELS, Weights
from understudy.reuse.adaptation import CaseAttributes
from understudy.reuse.selection import select_action
from understudy.soccer.scene import ObjectType, Scene

__all__ = [
    "WEIGHT_SETTINGS",
    "RetrievalResult",
    "jittered",
    "pin_to_one_core",
    "run_retrieval",
]

WEIGHT_SETTINGS: dict[str, Weights] = {
    "all": Weights.equal(),
    "no-flags": Weights.from_mapping(
        {t.label: 0.0 if t is ObjectType.FLAG else 1.0 for t in ObjectType}
    ),
    # every type and every context feature weighed alike: the features on, against "all"
    "all+features": Weights.of([1.0] * len(WEIGHT_LABELS)),
}

Arrays = dict[str, npt.NDArray[np.generic]]


@dataclass(frozen=True, slots=True)
class RetrievalResult:
    """One (size, weight setting) row; the first six fields are the stable JSON interface."""

    size: int
    weights: str
    p50_ms: float
    p99_ms: float
    us_per_case: float  # p50 per case
    reference_us_per_case: float
    cpu_p50_ms: float  # the same p50 in this thread's CPU time (what a busy machine hides)
    full_scan_us_per_case: float  # every case's weighted distance, weight-0 types skipped
    all_types_us_per_case: float  # every case's seven terms (no skipping, no pruning)
    live_after_cheap_terms: float  # share of cases still in the running after ball/goal/line
    bytes_per_case: float
    # reuse after the k-NN, per query (p50, 5 neighbours): the paper's verbatim selection and
    # adapted reuse (the adaptation learned of the base), and what adapting adds to a query
    select_verbatim_us: float = 0.0
    select_adapted_us: float = 0.0
    adaptation_adds: float = 0.0  # (adapted - verbatim) / (k-NN p50 + verbatim)

    def to_json(self) -> dict[str, object]:
        return asdict(self)


def pin_to_one_core() -> int | None:
    """Run this process (and any compiled or BLAS code) on one core; returns which, if any."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = "1"
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover - threadpoolctl comes with scipy's usual installs
        pass
    if not hasattr(os, "sched_setaffinity"):
        return None
    cores = sorted(os.sched_getaffinity(0))
    core = cores[-1]
    os.sched_setaffinity(0, {core})
    return core


def _jitter(codes: npt.NDArray[np.uint32], rng: np.random.Generator) -> npt.NDArray[np.uint32]:
    r = (codes & 0xFFFF).astype(np.int64) + rng.integers(-1, 2, len(codes))
    a = (codes >> 16).astype(np.int64) + rng.integers(-1, 2, len(codes))
    out: npt.NDArray[np.uint32] = (np.clip(r, 0, 0xFFFE) | (np.clip(a, 0, 360) << 16)).astype(
        np.uint32
    )
    return out


def jittered(arrays: Arrays, size: int, rng: np.random.Generator) -> Arrays:
    """`size` cases from an index's arrays (on the grid): the cases themselves, then copies with
    every position jittered by one step (players re-sorted by distance, as the layout wants)."""
    if not bool(arrays["grid"]):
        raise ValueError("jitter works on the grid layout only")
    counts = np.asarray(arrays["counts"], dtype=np.int64)
    n0 = len(counts)
    if n0 == 0:
        raise ValueError("no cases to repeat")
    copies = -(-size // n0)
    parts: dict[str, list[npt.NDArray[np.generic]]] = {
        k: [v] for k, v in arrays.items() if k not in ("grid", "positions")
    }
    for _ in range(1, copies):
        parts["counts"].append(arrays["counts"])
        dense = np.array(arrays["dense"], dtype=np.uint32)
        seen = dense != 0xFFFFFFFF
        dense[seen] = _jitter(dense[seen], rng)
        parts["dense"].append(dense)
        parts["flag_slot"].append(arrays["flag_slot"])
        parts["flag_code"].append(_jitter(np.asarray(arrays["flag_code"], np.uint32), rng))
        for p, name in enumerate(PLAYER_CODE_NAMES):
            codes = _jitter(np.asarray(arrays[name], np.uint32), rng)
            owner = np.repeat(np.arange(n0), counts[:, p + 1])
            order = np.lexsort((np.arange(len(codes)), codes & 0xFFFF, owner))
            parts[name].append(codes[order])
    out = {k: np.concatenate(v) for k, v in parts.items()}
    kept = out["counts"][:size]
    totals = kept.sum(axis=0, dtype=np.int64)
    out["counts"] = kept
    out["dense"] = out["dense"][:size]
    out["flag_slot"] = out["flag_slot"][: totals[0]]
    out["flag_code"] = out["flag_code"][: totals[0]]
    for p, name in enumerate(PLAYER_CODE_NAMES):
        out[name] = out[name][: totals[p + 1]]
    out["positions"] = arrays["positions"]
    out["grid"] = arrays["grid"]
    return out


def _timed(f: Callable[[], object]) -> float:
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


def _reference_us_per_case(
    queries: Sequence[tuple[Scene, CaseContext | None]],
    cases: Sequence[Case],
    weights: Weights,
    sim: Similarity,
) -> float:
    wf = weights.feature_array()
    start = time.perf_counter()
    for q, qc in queries:
        for c in cases:
            scene_distance(q, c.scene, weights.values, sim)
            if weights.has_features:
                context_distance(q, qc, c.scene, c.context, wf)
    return (time.perf_counter() - start) / (len(queries) * len(cases)) * 1e6


def _reuse_us(
    index: CaseIndex,
    adapted: CaseAttributes,
    qs: Sequence[Scene],
    w: Weights,
    qcs: Sequence[CaseContext | None],
) -> tuple[float, float]:
    """p50 µs per query of verbatim selection and of adapted reuse over the same neighbours."""
    found = [index.knn(q, w, 5, c) for q, c in zip(qs, qcs, strict=True)]
    verbatim, adapting = [], []
    for _ in range(3):
        for q, nb in zip(qs, found, strict=True):
            t0 = time.perf_counter()
            select_action(nb, index.actions)
            t1 = time.perf_counter()
            select_action(nb, index.actions, adapt=adapted.adapter(q))
            t2 = time.perf_counter()
            verbatim.append(t1 - t0)
            adapting.append(t2 - t1)
    return float(np.percentile(verbatim, 50)) * 1e6, float(np.percentile(adapting, 50)) * 1e6


def load_cases(paths: Sequence[Path]) -> list[Case]:
    """Every case of the logs, in order."""
    out: list[Case] = []
    for p in paths:
        out.extend(read_cases(p)[0])
    return out


def run_retrieval(
    base_cases: Sequence[Case],
    query_scenes: Sequence[Scene],
    sizes: Sequence[int],
    *,
    queries: int = 200,
    reference_sample: int = 200,
    seed: int = 0,
    similarity: Similarity | None = None,
    progress: Callable[[str], None] = lambda _m: None,
    query_contexts: Sequence[CaseContext | None] | None = None,
) -> list[RetrievalResult]:
    """Time k=1 greedy retrieval for each size and weight setting (the queries' contexts, for
    the context features, None where not given)."""
    sim = similarity or Similarity(matching=Matching.GREEDY)
    if sim.matching is not Matching.GREEDY:
        raise ValueError("the retrieval benchmark times greedy matching")
    rng = np.random.default_rng(seed)
    real = CaseIndex.build(
        [c.scene for c in base_cases],
        [c.action for c in base_cases],
        sim,
        [c.context for c in base_cases],
    )
    assert real.features is not None
    learned = CaseAttributes.learn([c.scene for c in base_cases], [c.action for c in base_cases])
    pick = rng.choice(len(query_scenes), min(queries, len(query_scenes)), replace=False)
    qs = [query_scenes[i] for i in pick]
    qcs = [None if query_contexts is None else query_contexts[i] for i in pick]
    sample = [base_cases[i] for i in rng.choice(len(base_cases), reference_sample)]
    ref_queries = list(zip(qs, qcs, strict=True))[:3]
    results = []
    for size in sizes:
        progress(f"building {size:,} cases")
        index = CaseIndex.from_arrays(
            jittered(real.to_arrays(), size, rng),
            (real.actions * math.ceil(size / len(real)))[:size],
            sim,
            real.features.tiled(size),
        )
        reps = math.ceil(size / len(real))
        adapted = replace(
            learned,
            actions=index.actions,
            values=np.tile(learned.values, (reps, 1))[:size],
            explained=np.tile(learned.explained, (reps, 1))[:size],
        )
        for name, w in WEIGHT_SETTINGS.items():
            index.knn(qs[0], w, 1, qcs[0])  # compile / warm
            wall, cpu, live = [], [], []
            for q, qc in zip(qs, qcs, strict=True):
                t0, c0 = time.perf_counter(), time.thread_time()
                live.append(index.knn_profile(q, w, 1, qc)[1])
                wall.append(time.perf_counter() - t0)
                cpu.append(time.thread_time() - c0)
            cheap = {ObjectType.BALL, ObjectType.GOAL, ObjectType.LINE}
            after = [next((n for t, n in s if t not in cheap), 0) for s in live]
            full = min(_timed(partial(index.distances, qs[0], w, qcs[0])) for _ in range(3))
            every = min(_timed(partial(index.type_distances, qs[0])) for _ in range(3))
            ref = _reference_us_per_case(ref_queries, sample, w, sim)
            p50 = float(np.percentile(wall, 50))
            verbatim_us, adapted_us = _reuse_us(index, adapted, qs, w, qcs)
            results.append(
                RetrievalResult(
                    size=size,
                    weights=name,
                    p50_ms=p50 * 1e3,
                    p99_ms=float(np.percentile(wall, 99)) * 1e3,
                    us_per_case=p50 / size * 1e6,
                    reference_us_per_case=ref,
                    cpu_p50_ms=float(np.percentile(cpu, 50)) * 1e3,
                    full_scan_us_per_case=full / size * 1e6,
                    all_types_us_per_case=every / size * 1e6,
                    live_after_cheap_terms=float(np.mean(after)) / size,
                    bytes_per_case=index.nbytes / size,
                    select_verbatim_us=verbatim_us,
                    select_adapted_us=adapted_us,
                    adaptation_adds=(adapted_us - verbatim_us) / (p50 * 1e6 + verbatim_us),
                )
            )
            progress(f"{size:,} {name}: p50 {p50 * 1e3:.2f} ms")
    return results


def numpy_index_us_per_case(
    base_cases: Sequence[Case], query_scenes: Sequence[Scene], weights: Weights, n: int = 10_000
) -> float:
    """The plain NumPy index's µs per case (many passes over temporaries), for comparison."""
    cases = base_cases[:n]
    plain = NumpyIndex.build([c.scene for c in cases], [c.action for c in cases])
    plain.distances(query_scenes[0], weights)
    best = min(_timed(partial(plain.distances, q, weights)) for q in query_scenes[:3])
    return float(best) / len(cases) * 1e6
