"""Live imitation logic: the shadow pairing is the offline pairing, the clock, the play state,
the safe command, the kick-off move and the stats."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from understudy.cases.lsf import LogReader
from understudy.cases.pairing import Pairing, read_cases
from understudy.play.live import (
    MAX_ANSWER_BYTES,
    SAFE_TURN,
    CycleClock,
    Occasion,
    PlayerStats,
    PlayState,
    ShadowScore,
    answer_commands,
    formation_move,
    original_moves,
    percentiles_ms,
    safe_command,
    see_phase,
)
from understudy.protocol import Command, See, parse_see


@pytest.mark.parametrize("pairing", list(Pairing))
def test_shadow_pairs_as_the_offline_pairing(
    krislet_logs_anywhere: list[Path], pairing: Pairing
) -> None:
    """Feeding a real log's sees and commands in order gives exactly the cases `read_cases`
    makes: same count, same kinds, each paired with the same see."""
    log = krislet_logs_anywhere[0]
    cases, _ = read_cases(log, pairing=pairing, kinds=("kick", "dash", "turn"))
    shadow = ShadowScore(("kick", "dash", "turn"), pairing)
    see_lines: dict[int, int] = {}
    datagram: list[Command] = []  # a line of the log is a datagram
    line = 0
    for e in LogReader(log):
        if e.line != line and datagram:
            shadow.datagram(datagram)
            datagram = []
        line = e.line
        if isinstance(e.item, See):
            see_lines[shadow.see()] = e.line
        elif isinstance(e.item, Command):
            datagram.append(e.item)
    shadow.datagram(datagram)
    assert [(see_lines[s], k) for s, k in shadow.pairs] == [(c.line, c.action.kind) for c in cases]


@given(
    st.lists(st.sampled_from(["see", "dash", "turn", "kick", "move", "say", "bye"]), max_size=60)
)
def test_shadow_scores_only_predicted_pairs(events: list[str]) -> None:
    s = ShadowScore()
    sees = []
    for e in events:
        if e == "see":
            sees.append(s.see())
        else:
            s.command(Command(e, (1.0,) if e != "bye" else ()))
    for n in sees[::2]:
        s.predicted(n, "dash")
    actual, predicted = s.scored()
    assert len(actual) == len(predicted) == len(s.pairs) - s.unpredicted
    assert set(actual) <= {"dash", "turn", "kick"}
    assert s.metrics().count == len(actual)


def test_clock_counts_cycles_and_time_left() -> None:
    c = CycleClock(step_s=0.1, synch_budget_s=0.04)
    assert c.time_left(5.0) == pytest.approx(0.1)  # before the first sense_body
    c.sense_body(10.0)
    assert c.time_left(10.06) == pytest.approx(0.04)
    assert c.cycles == 1
    c.think(10.001)  # synch mode from now on
    assert c.time_left(10.001) == pytest.approx(0.04)
    c.sense_body(11.0)
    assert c.time_left(11.0) == pytest.approx(0.04) and c.cycles == 2
    c.think(11.002)
    assert c.time_left(11.03) == pytest.approx(0.01)
    # the sees the server sends once the dones are in, before it steps, answer the next cycle
    c.done()
    assert c.time_left(11.039) == pytest.approx(0.04)
    c.sense_body(11.04)
    assert c.time_left(11.05) == pytest.approx(0.03)


def test_play_state_from_the_referee() -> None:
    s = PlayState()
    assert s.move_allowed
    assert s.referee("kick_off_l") is None
    assert s.referee("play_on") is None
    assert s.referee("goal_r_1") is Occasion.AFTER_GOAL and s.score == {"l": 0, "r": 1}
    assert s.referee("kick_off_l") is None
    assert s.referee("half_time") is None and s.half_times == 1
    assert s.referee("before_kick_off") is Occasion.HALF_TIME
    s.referee("time_over")
    assert s.over


@pytest.mark.parametrize(
    ("see", "expected"),
    [
        ("(see 0 ((f c) 10 0))", Command("turn", (SAFE_TURN,))),
        ("(see 0 ((b) 5 40) ((f c) 10 0))", Command("turn", (40.0,))),
        ("(see 0 ((b) 5 -3))", Command("dash", (50.0,))),
        ("(see 0 ((b) 0.5 0))", Command("dash", (20.0,))),
        ("(see 0 ((b) 30 0))", Command("dash", (100.0,))),
    ],
)
def test_safe_command(see: str, expected: Command) -> None:
    assert safe_command(parse_see(see)) == expected


def test_krislet_moves_before_the_kick_off_alone(krislet_logs_anywhere: list[Path]) -> None:
    # it chases the ball from wherever a goal left it: an imitator moving back to its spot
    # after each goal stood far from the play the original was in
    moves = original_moves(krislet_logs_anywhere[0])
    assert moves is not None and moves.start.kind == "move"
    x, y = moves.start.numbers
    assert -52.5 <= x <= 0 and -34 <= y <= 34
    assert moves.at(Occasion.START) == moves.start
    assert moves.at(Occasion.AFTER_GOAL) is None and moves.at(Occasion.HALF_TIME) is None
    assert formation_move(1) == Command("move", (-50.0, 0.0))


def _log(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(["(init T (version 9))", "(init l 3 before_kick_off)", *lines]))
    return path


def test_a_player_with_a_formation_moves_in_every_pause(tmp_path: Path) -> None:
    log = _log(
        tmp_path / "T_3.lsf",
        [
            "(move -10 0)",
            "(hear 0 referee kick_off_l)",
            "(dash 50)",
            "(hear 40 referee goal_r_1)",
            "(move -12 3)",
            "(hear 40 referee kick_off_l)",
            "(move -30 0)",  # refused in play: no move of a pause
            "(hear 50 referee half_time)",
            "(hear 50 referee before_kick_off)",
            "(move -14 4)",
            "(hear 51 referee goal_l_1)",
            "(move -16 5)",  # not the first after a goal
        ],
    )
    moves = original_moves(log)
    assert moves is not None
    assert moves.at(Occasion.START) == Command("move", (-10.0, 0.0))
    assert moves.at(Occasion.AFTER_GOAL) == Command("move", (-12.0, 3.0))
    assert moves.at(Occasion.HALF_TIME) == Command("move", (-14.0, 4.0))


def test_a_pause_the_log_never_met_takes_the_kick_off_spot(tmp_path: Path) -> None:
    log = _log(tmp_path / "T_3.lsf", ["(move -10 0)", "(hear 0 referee kick_off_l)"])
    moves = original_moves(log)
    assert moves is not None and moves.at(Occasion.AFTER_GOAL) == moves.start
    assert original_moves(_log(tmp_path / "still.lsf", ["(dash 10)"])) is None


def test_stats_shape() -> None:
    s = PlayerStats("T", 3)
    s.sees = 3
    s.answer(0.002, Command("dash", (50.0,)), late=False)
    s.answer(0.004, Command("turn", (30.0,)), late=True, fallback="timeout")
    s.answer(0.003, Command("kick", (80.0, 0.0)), late=True)  # the service's answer, sent late
    j = s.to_json()
    assert j["deadline_misses"] == 2 and j["fallbacks"] == 1 and j["late_sent"] == 1
    assert j["fallback_reasons"] == {"timeout": 1}
    assert j["actions"] == {"dash": 1, "turn": 1, "kick": 1}
    assert j["p50_ms"] == pytest.approx(3.0)
    assert percentiles_ms([]) == (None, None)


def test_see_phase_is_the_offset_of_the_sees_in_the_cycle_modulo_their_pattern() -> None:
    # rcssserver's sees every 150 ms in 100 ms cycles arrive at x and x + 50 ms in turn
    offsets = [30.4, 80.2, 29.8, 80.9, 30.1, 79.6]
    assert see_phase(offsets, [150.0] * 5, 100.0) == pytest.approx(30.2, abs=0.5)
    # on its 10 ms timer the real server's sees come a few ms more than 150 apart
    assert see_phase(offsets, [153.0, 156.0, 152.0], 100.0) == pytest.approx(30.2, abs=0.5)
    # sees every 75 ms (narrow view) repeat their pattern every 25 ms of the cycle
    assert see_phase([10.0, 85.0, 60.0, 35.0], [75.0] * 3, 100.0) == pytest.approx(10.0)
    # a phase of 0 scatters either side of the period's end: it stays near 0, not 25
    near_zero = [0.4, 49.8, 50.3, 99.7, 0.2, 50.1, 49.9]
    phase = see_phase(near_zero, [150.0] * 6, 100.0)
    assert phase is not None and min(phase, 50 - phase) < 0.5
    # sees every cycle: the offset itself
    assert see_phase([40.0, 41.0, 39.0], [100.0, 100.0], 100.0) == 40.0
    assert see_phase([], [], 100.0) is None


def test_stats_measure_each_sees_offset_into_its_cycle() -> None:
    clock = CycleClock()
    s = PlayerStats("T", 1)
    s.see_arrived(0.0, clock.into_cycle(0.0))  # before the first sense_body: no offset
    t = 10.0
    for _ in range(20):  # a see 20 ms into one cycle, the next 70 ms into the next one
        clock.sense_body(t)
        s.see_arrived(t + 0.020, clock.into_cycle(t + 0.020))
        clock.sense_body(t + 0.1)
        s.see_arrived(t + 0.170, clock.into_cycle(t + 0.170))
        clock.sense_body(t + 0.2)
        t += 0.3
    assert len(s.see_offsets_ms) == 40
    assert s.to_json()["see_phase_ms"] == pytest.approx(20.0, abs=0.1)


def test_an_answer_datagram_is_bounded() -> None:
    turn = Command("turn", (30.0,))
    long_say = Command("say", ("x" * MAX_ANSWER_BYTES,))
    neck = Command("turn_neck", (10.0,))
    extras = [Command("dash", (50.0,)), long_say, neck, Command("turn_neck", (5.0,))]
    assert answer_commands(turn, extras) == (turn, neck)
    assert answer_commands(turn, []) == (turn,)
