"""Match-level team figures from pitch summaries: each team's own side, its mix, play near the
ball, kicks; goals with a t-interval."""

from __future__ import annotations

import pytest

from understudy.play import compare
from understudy.play.fidelity import LiveFidelity
from understudy.protocol import Command


def summary(score: list[int], teams: list[str], near: int, kicks: int) -> dict[str, object]:
    player = {
        # 20 dashes while it waited for the kick-off: they are no part of the mix
        "commands": {"dash": 26, "turn": 3, "kick": 1},
        "play_commands": {"dash": 6, "turn": 3, "kick": 1, "done": 9},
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
    f = compare.team_figures(matches, "Us")
    assert f["goals_for"]["values"] == [2.0, 3.0, 1.0]
    assert f["goals_against"]["values"] == [1.0, 0.0, 1.0]
    g = f["goals_for"]
    assert g["mean"] == 2.0 and g["low"] < 2.0 < g["high"] and g["n"] == 3
    assert f["mix"] == {"dash": 0.6, "kick": 0.1, "turn": 0.3}  # `done` is no action
    assert f["mix_by_match"]["dash"]["values"] == [0.6, 0.6, 0.6]
    assert set(f["mix_by_match"]) == {"dash", "kick", "turn"}
    assert f["near_ball_share"] == pytest.approx(4 / 30, abs=1e-4)
    by_match = f["near_ball_by_match"]
    assert by_match["values"] == [0.1, 0.3, 0.0]
    assert by_match["low"] < by_match["mean"] < by_match["high"]
    assert f["ball_distance_mean"] == 2.0
    assert f["kicks_per_player"] == 1.0 and f["kick_commands_per_player"] == 1.0
    assert f["live_fidelity"] is None


def test_one_match_has_no_interval() -> None:
    assert compare.mean_interval([3.0]) == {
        "mean": 3.0,
        "low": None,
        "high": None,
        "n": 1,
        "values": [3.0],
    }


def test_matches_live_fidelity_adds_up_by_situation_and_by_source() -> None:
    parts = []
    for fallback in (False, True):
        f = LiveFidelity()
        n = f.see("far_off_centre")
        f.original(Command("turn", (3.0,)))
        f.imitator(n, Command("dash" if fallback else "turn", (3.0,)), fallback=fallback)
        parts.append(f.to_json())
    j = compare.fidelity_sum(parts)
    assert j is not None and (j["paired"], j["kind"]) == (2, 0.5)
    assert j["by_situation"]["far_off_centre"] == {"count": 2, "kind": 0.5, "kind_params": 0.5}
    assert j["by_source"]["retrieved"] == {"count": 1, "kind": 1.0, "kind_params": 1.0}
    assert j["by_source"]["fallback"] == {"count": 1, "kind": 0.0, "kind_params": 0.0}


def test_the_mix_by_match_shows_how_far_it_moves() -> None:
    a = summary([1, 0], ["Us", "Them"], near=0, kicks=0)
    b = summary([1, 0], ["Us", "Them"], near=0, kicks=0)
    b["players"][0]["play_commands"] = {"dash": 9, "turn": 1}  # type: ignore[index]
    f = compare.team_figures([a, b], "Us")
    dash = f["mix_by_match"]["dash"]
    assert dash["values"] == [0.6, 0.9]
    assert dash["low"] < f["mix"]["dash"] < dash["high"]
    assert f["mix_by_match"]["kick"]["values"] == [0.1, 0.0]
