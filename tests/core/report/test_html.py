"""The demo's report shows live fidelity by situation and the match-level comparison."""

from __future__ import annotations

from dataclasses import replace

from tests.replays import synthetic_replay
from understudy.play.compare import team_figures
from understudy.report.demo import imitation_summary
from understudy.report.html import render_report
from understudy.report.replay import SCRIPT


def pitch_summary(score: list[int], teams: list[str]) -> dict[str, object]:
    player = {
        "commands": {"dash": 8, "turn": 3, "kick": 1},
        "play_commands": {"dash": 6, "turn": 3, "kick": 1},
        "play_cycles": 10,
        "near_ball_cycles": 1,
        "ball_distance_mean": 2.0,
        "ball_kicks": 1,
    }
    return {
        "score": score,
        "teams": teams,
        "cycles": 100,
        "players": [{**player, "team": teams[0]}, {**player, "team": teams[1]}],
    }


FIDELITY = {
    "sees": 12,
    "paired": 10,
    "original_silent": 2,
    "imitator_silent": 0,
    "kind": 0.9,
    "kind_params": 0.8,
    "by_situation": {
        "ball_unseen": {"count": 4, "kind": 1.0, "kind_params": 1.0},
        "far_off_centre": {"count": 4, "kind": 1.0, "kind_params": 0.75},
        "far_centred": {"count": 2, "kind": 0.5, "kind_params": 0.5},
        "within_reach": {"count": 0, "kind": None, "kind_params": None},
    },
    "by_source": {
        "retrieved": {"count": 9, "kind": 1.0, "kind_params": 0.8889},
        "fallback": {"count": 1, "kind": 0.0, "kind_params": 0.0},
    },
}


def test_live_fidelity_and_the_match_level_comparison_are_in_the_report() -> None:
    match = pitch_summary([1, 0], ["Understudy", "Krislet"])
    play = {"players": [], "live_fidelity": FIDELITY}
    summary = imitation_summary(match, play, {"players": []})
    assert summary["live_fidelity"] == FIDELITY
    against = [pitch_summary([1, 2], ["Understudy", "Sparring"])] * 2
    original = [
        pitch_summary([3, 1], ["Krislet", "Sparring"]),
        pitch_summary([2, 1], ["Krislet", "Sparring"]),
    ]
    figures = {
        "imitation": summary,
        "match_level": {
            "matches": 2,
            "cycles": 100,
            "opponent": "Sparring",
            "imitators": {"team": "Understudy", **team_figures(against, "Understudy", [FIDELITY])},
            "original": {"team": "Krislet", **team_figures(original, "Krislet")},
        },
    }
    html = render_report(figures)
    assert "Live fidelity" in html and "far off centre" in html and "<b>80.0%</b>" in html
    assert "the safe command (no answer)" in html  # what load cost, apart from the imitation
    assert "Match level: both teams against Sparring" in html
    assert "2.50 [-3.85, 8.85]" in html  # the original's goals for, with its interval
    assert "1.00 [1.00, 1.00]" in html  # the imitators' goals for: no spread
    assert "10.0% [10.0%, 10.0%]" in html  # within 1 m of the ball, pooled and per match


def test_the_report_carries_its_replays_inline() -> None:
    sneaky = replace(synthetic_replay(20, 2), left="</script><script>alert(1)</script>")
    html = render_report({}, replays=[("originals", sneaky), ("imitators", synthetic_replay(20))])
    assert SCRIPT.read_text().splitlines()[-3] in html  # the player's script, inline
    assert html.count('type="application/json"') == 2 and 'class="replay-group"' in html
    assert "alert(1)" in html and "</script><script>alert" not in html
    assert "<script" not in render_report({})  # no replays, no script
