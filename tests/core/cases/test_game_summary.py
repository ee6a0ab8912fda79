"""A real match's summary from its game and command logs, in the pitch summary's shape."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import shared_path
from understudy.cases.game_summary import game_summary
from understudy.play.compare import team_figures


def _player(side: str, x: float, y: float, kicks: int) -> str:
    return (
        f"(({side} 1) 0 0x1 {x} {y} 0 0 0 0 (v h 90) (s 8000 1 1 130600) "
        f"(c {kicks} 0 0 0 0 0 0 0 0 0 0))"
    )


def _show(t: int, ball: tuple[float, float], left: tuple[float, float], kicks: int) -> str:
    return (
        f"(show {t} ((b) {ball[0]} {ball[1]} 0 0) {_player('l', *left, kicks)} "
        f"{_player('r', left[0] + 3, left[1] + 4, 0)})"
    )


def test_summary_of_a_small_match(tmp_path: Path) -> None:
    rcg = tmp_path / "m.rcg"
    rcg.write_text(
        "\n".join(
            [
                "ULG5",
                "(playmode 0 before_kick_off)",
                "(team 0 A B 0 0)",
                _show(0, (0, 0), (-10, 0), 0),  # before kick-off: not play
                "(playmode 1 play_on)",
                _show(1, (0, 0), (0.5, 0), 0),
                _show(2, (1, 0), (0.5, 0), 1),  # A 1 kicked the ball
                "(team 3 A B 1 0)",
                "(playmode 3 goal_l_1)",
                _show(3, (52, 0), (0.5, 0), 1),
                _show(3, (52, 0), (0.5, 0), 1),  # a stalled frame of the goal pause
            ]
        )
        + "\n"
    )
    rcl = tmp_path / "m.rcl"
    rcl.write_text(
        "0,0\tRecv A_1: (init A (version 9))\n"
        "0,0\tRecv A_1: (dash 80)\n"  # waiting for the kick-off: not played
        "0,5\t(referee kick_off_l)\n"
        "1,0\tRecv A_1: (dash 50)\n"
        "1,0\tRecv A_1: (kick 100 0)\n"
        "1,0\tRecv B_1: (turn 30)\n"
        "2,0\t(referee goal_l_1)\n"
        "2,0\tRecv A_Coach: (say hi)\n"
        "2,0\tRecv C_1: (dash 10)\n"  # a team that is not on the field
    )
    s = game_summary(rcg, rcl)
    assert s["score"] == [1, 0] and s["teams"] == ["A", "B"] and s["play_mode"] == "goal_l_1"
    a, b = s["players"]
    assert (a["team"], a["side"], a["unum"]) == ("A", "l", 1)
    assert a["commands"] == {"dash": 2, "kick": 1}
    assert a["play_commands"] == {"dash": 1, "kick": 1}
    assert (a["play_cycles"], a["near_ball_cycles"], a["ball_kicks"]) == (2, 2, 1)
    assert a["ball_distance_mean"] == pytest.approx(0.5)
    assert b["commands"] == b["play_commands"] == {"turn": 1}
    assert (b["play_cycles"], b["near_ball_cycles"], b["ball_kicks"]) == (2, 0, 0)
    assert b["ball_distance_mean"] == pytest.approx(
        (3.5**2 + 16) ** 0.5 / 2 + (2.5**2 + 16) ** 0.5 / 2, abs=1e-3
    )
    t = team_figures([s], "A")
    assert t["goals_for"]["mean"] == 1.0 and t["mix"] == {"dash": 0.5, "kick": 0.5}


def test_summary_of_the_real_match_agrees_with_its_logs() -> None:
    base = shared_path("rcss19-krislet-match2")
    s = game_summary(base / "match.rcg.gz", base / "match.rcl.gz")
    assert s["teams"] == ["TeamA", "TeamB"] and s["play_mode"] == "time_over"
    assert len(s["players"]) == 10
    for p in s["players"]:
        assert 0 < p["play_cycles"] <= s["cycles"]
        # a kick reaches the ball or is refused: the server counts only the first kind
        assert 0 <= p["ball_kicks"] <= p["commands"].get("kick", 0)
        assert p["commands"]["dash"] + p["commands"]["turn"] > p["play_cycles"] / 2
