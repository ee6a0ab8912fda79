"""The retrieval benchmark's case-base builder and its figures' shape (never its timings)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from understudy.benchmarks.retrieval import WEIGHT_SETTINGS, jittered, run_retrieval
from understudy.cases.pairing import read_cases
from understudy.retrieve.index import PLAYER_CODE_NAMES, CaseIndex
from understudy.retrieve.weights import Weights


def test_jittered_case_bases_are_valid_and_near_the_recorded_ones(pitch_logs: list[Path]) -> None:
    cases, _ = read_cases(pitch_logs[0])
    cases = cases[:300]
    real = CaseIndex.build([c.scene for c in cases], [c.action for c in cases])
    arrays = jittered(real.to_arrays(), 1000, np.random.default_rng(0))
    big = CaseIndex.from_arrays(arrays, (real.actions * 4)[:1000])
    assert len(big) == 1000
    # the first copy is the real cases themselves; the others differ by one grid step
    q = cases[5].scene
    d_real = real.distances(q, Weights.equal())
    d_big = big.distances(q, Weights.equal())
    assert np.array_equal(d_big[:300], d_real)
    assert not np.array_equal(d_big[300:600], d_real)
    flags = len(real.flag_code)
    copy = arrays["flag_code"][flags : 2 * flags].astype(np.int64)
    orig = real.flag_code.astype(np.int64)
    assert np.abs((copy & 0xFFFF) - (orig & 0xFFFF)).max() == 1  # one decimetre at most
    assert np.abs((copy >> 16) - (orig >> 16)).max() == 1  # one degree at most
    # players stay sorted by distance within each case
    for p, name in enumerate(PLAYER_CODE_NAMES):
        r = arrays[name] & 0xFFFF
        owner = np.repeat(np.arange(1000), arrays["counts"][:, p + 1])
        same = owner[1:] == owner[:-1]
        assert (r[1:][same] >= r[:-1][same]).all()


def test_run_retrieval_reports_every_size_and_weight_setting(pitch_logs: list[Path]) -> None:
    base, _ = read_cases(pitch_logs[0])
    held_out, _ = read_cases(pitch_logs[1])
    results = run_retrieval(
        base, [c.scene for c in held_out], [200, 2000], queries=5, reference_sample=5,
        query_contexts=[c.context for c in held_out],
    )  # fmt: skip
    assert [(r.size, r.weights) for r in results] == [
        (s, w) for s in (200, 2000) for w in WEIGHT_SETTINGS
    ]
    assert "all+features" in WEIGHT_SETTINGS and WEIGHT_SETTINGS["all+features"].has_features
    for r in results:
        row = r.to_json()
        for key in ("size", "weights", "p50_ms", "p99_ms", "us_per_case", "reference_us_per_case"):
            assert key in row
        assert 0 < r.p50_ms <= r.p99_ms
        assert r.reference_us_per_case > 0
        assert 0 < r.live_after_cheap_terms <= 1
        assert r.select_verbatim_us > 0 and r.select_adapted_us > 0


def test_bench_retrieval_refuses_bad_sizes() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "understudy.cli.main", "bench", "retrieval", "--sizes", "10,x"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode != 0
    assert "sizes" in out.stderr
