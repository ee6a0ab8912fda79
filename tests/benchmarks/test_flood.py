"""The batch-flood benchmark's figures: their shape and sense at a minimal size (never their
timings). It starts a real retrieval process and reads the shared logs."""

from __future__ import annotations

import pytest

from tests.conftest import shared_path
from understudy.benchmarks.flood import run_flood


@pytest.mark.slow  # starts a uvicorn process
def test_run_flood_reports_both_phases_and_the_floods_refusals() -> None:
    shared_path("krislet-classic")
    shared_path("rcss19-krislet-match2")
    # a budget one flood batch is over: every flood batch is refused (413), none answered
    r = run_flood(
        cases=200,
        batch=64,
        flooders=2,
        seconds=0.3,
        rate=20,
        env={"UNDERSTUDY_RETRIEVE_BUDGET": "1000000", "UNDERSTUDY_REFUSAL_DELAY_S": "0.1"},
        log=lambda _: None,
    )
    for phase in ("idle", "flooded"):
        p = r[phase]
        assert p["requests"] > 0 and p["errors"] == 0, p
        assert 0 < p["p50_ms"] <= p["p99_ms"] <= p["max_ms"]
    flood = r["flood"]
    assert flood["answered"] == 0 and flood["refused_413"] > 0, flood
    assert sum(flood["statuses"].values()) == flood["refused_413"] + flood["refused_429"]
    assert r["p99_ratio"] == r["flooded"]["p99_ms"] / r["idle"]["p99_ms"]
    assert {"cases", "batch", "k", "matching", "flooders", "seconds", "rate"} <= set(r)
