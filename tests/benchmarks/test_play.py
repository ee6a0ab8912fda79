"""`bench play` at match level: two short fast matches of each team end to end (figures are the
benchmark's business, never a test's)."""

from __future__ import annotations

import pytest

from understudy.benchmarks import play as bench
from understudy.evaluate.situations import SITUATIONS


@pytest.mark.slow
def test_two_fast_matches_of_each_team() -> None:
    if not bench.SHARED.exists():
        pytest.skip(f"needs the shared Krislet logs in {bench.SHARED}")
    r = bench.run_bench(players=2, cycles=300, matches=2, fast=True, log=lambda _: None)
    teams = r["teams"]
    for name in ("imitators", "original"):
        t = teams[name]
        assert t["matches"] == 2
        for k in ("goals_for", "goals_against"):
            assert t[k]["n"] == 2 and t[k]["low"] <= t[k]["mean"] <= t[k]["high"]
        assert sum(t["mix"].values()) == pytest.approx(1.0, abs=1e-3)
        assert 0 <= t["near_ball_share"] <= 1 and t["ball_distance_mean"] > 0
        assert t["kicks_per_player"] >= 0
    f = teams["imitators"]["live_fidelity"]
    assert f["paired"] > 0 and 0 <= f["kind_params"] <= f["kind"] <= 1
    assert set(f["by_situation"]) == set(SITUATIONS)
    assert teams["original"]["live_fidelity"] is None
