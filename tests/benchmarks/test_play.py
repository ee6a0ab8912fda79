"""`bench play` at match level: the team figures from pitch summaries, and two short fast
matches of each team end to end (figures are the benchmark's business, never a test's)."""

from __future__ import annotations

import pytest

from understudy.benchmarks import play as bench
from understudy.evaluate.agreement import SITUATIONS


def summary(score: list[int], teams: list[str], near: int, kicks: int) -> dict[str, object]:
    player = {
        "commands": {"dash": 6, "turn": 3, "kick": 1, "done": 9},
        "play_cycles": 10,
        "near_ball_cycles": near,
        "ball_distance_mean": 2.0,
        "ball_kicks": kicks,
    }
    return {
        "score": score,
        "teams": teams,
        "players": [{**player, "team": teams[0]}, {**player, "team": teams[1]}],
    }


def test_team_figures_are_taken_from_the_teams_own_side() -> None:
    matches = [
        summary([2, 1], ["Us", "Them"], near=1, kicks=1),
        summary([0, 3], ["Them", "Us"], near=3, kicks=0),
        summary([1, 1], ["Us", "Them"], near=0, kicks=2),
    ]
    f = bench.team_figures(matches, "Us")
    assert f["goals_for"]["values"] == [2.0, 3.0, 1.0]
    assert f["goals_against"]["values"] == [1.0, 0.0, 1.0]
    g = f["goals_for"]
    assert g["mean"] == 2.0 and g["low"] < 2.0 < g["high"] and g["n"] == 3
    assert f["mix"] == {"dash": 0.6, "kick": 0.1, "turn": 0.3}  # `done` is no action
    assert f["near_ball_share"] == pytest.approx(4 / 30, abs=1e-4)
    assert f["ball_distance_mean"] == 2.0
    assert f["kicks_per_player"] == 1.0 and f["kick_commands_per_player"] == 1.0
    assert f["live_fidelity"] is None


def test_one_match_has_no_interval() -> None:
    assert bench.mean_interval([3.0]) == {
        "mean": 3.0,
        "low": None,
        "high": None,
        "n": 1,
        "values": [3.0],
    }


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
