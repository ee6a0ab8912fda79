"""`bench play` at match level: two short fast matches of each team end to end, on the pitch
and on a real rcssserver where one is built (figures are the benchmark's business, never a
test's); the grouping of fallbacks by see phase and the count of kicks toward the own goal."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.benchmarks.test_servers import rcssserver, running_binary
from understudy.benchmarks import play as bench
from understudy.cases.lsf import LsfWriter
from understudy.evaluate.situations import SITUATIONS
from understudy.play.live import original_moves

PITCH_MATCH = Path(__file__).parents[1] / "fixtures" / "pitch-match"
SEE = "(see 0 ((g l) 30 -40) ((g r) 70 10) ((b) 0.6 0))"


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
    for name in ("imitators", "original"):
        kicks = teams[name]["own_goal_kicks"]
        assert kicks is not None and 0 <= kicks["toward_own_goal"] <= kicks["kicks"]
    assert r["imitation"]["players"][0]["see_phase_ms"] is not None


@pytest.mark.slow
def test_a_short_match_on_a_real_rcssserver() -> None:
    binary = rcssserver()
    if not bench.SHARED.exists():
        pytest.skip(f"needs the shared Krislet logs in {bench.SHARED}")
    r = bench.run_bench(players=2, cycles=200, fast=True, rcssserver=binary, log=lambda _: None)
    assert r["server"] == f"rcssserver {binary}"
    imitation = r["imitation"]
    assert imitation["teams"] == ["Understudy", "Krislets"]  # the imitators joined first
    players = imitation["players"]
    assert sorted(p["unum"] for p in players) == [1, 2]
    assert all(p["sees"] > 0 and p["see_phase_ms"] is not None for p in players)
    by_phase = imitation["fallbacks_by_see_phase"]
    assert sum(g["sees"] for g in by_phase.values()) == imitation["sees"]
    assert sum(g["fallbacks"] for g in by_phase.values()) == imitation["fallbacks"]
    assert sum(imitation["imitator_mix"].values()) > 0  # the server's command log has them
    f = r["teams"]["imitators"]["live_fidelity"]
    assert f["paired"] > 0
    for name in ("imitators", "original"):
        kicks = r["teams"][name]["own_goal_kicks"]
        assert 0 <= kicks["toward_own_goal"] <= kicks["kicks"]
    assert r["original"]["teams"] == ["Carleton", "Krislets"]
    assert running_binary(binary) == []  # every server it started is gone


def test_fallbacks_group_by_see_phase_and_kicks_by_team(tmp_path: Path) -> None:
    players: list[dict[str, Any]] = [
        {"see_phase_ms": 41.0, "sees": 100, "fallbacks": 40},
        {"see_phase_ms": 0.4, "see_period_ms": 50.0, "sees": 100, "fallbacks": 1},
        {"see_phase_ms": 48.1, "see_period_ms": 50.0, "sees": 10, "fallbacks": 0},  # is 0
        {"see_phase_ms": 39.2, "sees": 50, "fallbacks": 10},
        {"see_phase_ms": None, "sees": 0, "fallbacks": 0},
    ]
    groups = bench.fallbacks_by_see_phase(players)
    assert list(groups) == ["unknown", "0", "40"]
    assert groups["40"] == {"players": 2, "sees": 150, "fallbacks": 50, "share": 0.3333}
    assert groups["0"] == {"players": 2, "sees": 110, "fallbacks": 1, "share": 0.0091}
    assert groups["unknown"]["share"] is None
    for name, reply, kick in (
        ("Understudy_1.lsf", "(init l 1 play_on)", "(kick 100 -40)"),
        ("Understudy_2.lsf", "(init l 2 play_on)", "(kick 100 10)"),
        ("Krislets_1.lsf", "(init r 1 play_on)", "(kick 100 -40)"),
    ):
        with LsfWriter(tmp_path / name) as w:
            for line in ("(init X (version 9))", reply, SEE, kick):
                w.write(line)
    assert bench.team_own_goal_kicks(tmp_path.glob("*.lsf")) == {
        "Krislets": {"kicks": 1, "toward_own_goal": 0, "toward_own_goal_in_play": 0},
        "Understudy": {"kicks": 2, "toward_own_goal": 1, "toward_own_goal_in_play": 1},
    }


@pytest.mark.slow
def test_one_team_base_of_every_players_logs_given_in_a_folder(tmp_path: Path) -> None:
    # the project's own pitch recording (both teams' built-in Krislets), not the shared games
    r = bench.run_bench(
        players=2, cycles=150, fast=True, baseline=False, bases="team", logs=PITCH_MATCH,
        log=lambda _: None,
    )  # fmt: skip
    assert r["bases"] == "team" and list(r["case_bases"]) == ["Carleton"]
    assert r["logs"] == str(PITCH_MATCH)
    f = r["teams"]["imitators"]["live_fidelity"]
    assert f["by_source"]["retrieved"]["count"] > 0  # the imitators were answered from it
    per_player = bench.run_bench(
        players=2, cycles=100, fast=True, baseline=False, puppet=False, logs=PITCH_MATCH,
        log=lambda _: None,
    )["case_bases"]  # fmt: skip
    assert sorted(per_player) == ["Carleton_1", "Carleton_2"]
    assert r["case_bases"]["Carleton"] == sum(per_player.values())
    with pytest.raises(ValueError, match="bases"):
        bench.run_bench(players=1, cycles=100, bases="league", log=lambda _: None)
    (tmp_path / "TeamA_1.lsf.gz").write_bytes((PITCH_MATCH / "TeamA_1.lsf.gz").read_bytes())
    with pytest.raises(ValueError, match="player 2"):
        bench.run_bench(players=2, cycles=100, logs=tmp_path, log=lambda _: None)


@pytest.mark.slow
def test_the_imitators_start_from_the_original_teams_spots_and_are_compared_match_by_match(
    tmp_path: Path,
) -> None:
    # the original team plays each match first; the imitators then move to its spots, so the
    # two matches differ in the team alone and `paired` has their differences match by match
    r = bench.run_bench(
        players=2, cycles=150, matches=2, fast=True, bases="team", logs=PITCH_MATCH,
        keep=tmp_path, log=lambda _: None,
    )  # fmt: skip
    assert r["kick_off_spots"] == "the original team's of the same match"
    for m in ("m0", "m1"):
        for unum in (1, 2):
            ours = original_moves(tmp_path / m / "imitation-logs" / f"Understudy_{unum}.lsf")
            theirs = original_moves(tmp_path / m / "original-logs" / f"Carleton_{unum}.lsf")
            assert ours is not None and theirs is not None and ours.start == theirs.start
    paired = r["paired"]
    assert {"goals_for", "goals_against", "near_ball_share", "ball_distance_mean"} <= set(paired)
    assert "mix.dash" in paired and paired["mix.dash"]["n"] == 2
    ours_for = r["teams"]["imitators"]["goals_for"]["values"]
    theirs_for = r["teams"]["original"]["goals_for"]["values"]
    assert paired["goals_for"]["values"] == [
        a - b for a, b in zip(ours_for, theirs_for, strict=True)
    ]


def test_each_match_takes_its_kick_off_moves_from_another_recorded_log(tmp_path: Path) -> None:
    # Krislet moves to a random spot every match: the imitators take the originals' recorded
    # spots of each log of player 1's in turn, not one set for every match
    for match in ("m1", "m2"):
        for unum in (1, 2):
            (tmp_path / match).mkdir(exist_ok=True)
            (tmp_path / match / f"TeamA_{unum}.lsf").write_text("(init TeamA)\n")
    sources, moves = bench.originals(tmp_path)
    assert [p.relative_to(tmp_path) for p in sources(2)] == [
        Path("m1/TeamA_2.lsf"),
        Path("m2/TeamA_2.lsf"),
    ]
    assert moves == [tmp_path / "m1" / "TeamA_{unum}.lsf", tmp_path / "m2" / "TeamA_{unum}.lsf"]
    assert len(bench.kick_off_moves(bench.shared_logs)) == 3  # the shared games, one each
