"""The pitch's physics and referee, and the body sense, against the server's rules and samples."""

from __future__ import annotations

import math

import pytest

from tests.conftest import shared_path
from understudy.pitch.params import ServerParams
from understudy.pitch.sensors import sense_body_message
from understudy.pitch.world import AFTER_GOAL_CYCLES, World
from understudy.protocol import Command


def started(n_left: int = 1, n_right: int = 1) -> World:
    w = World(ServerParams(half_time=30))
    for _ in range(n_left):
        w.add_player("A", 9)
    for _ in range(n_right):
        w.add_player("B", 9)
    w.kick_off()
    return w


def test_dash_accelerates_by_power_rate_and_effort_then_decays() -> None:
    w = started()
    p = w.players[("l", 1)]
    p.x, p.y = -20.0, 10.0
    w.command(p, Command("dash", (603.0,)))  # clipped to 100
    w.step()
    assert p.vx == pytest.approx(100 * 0.006 * 0.4)
    assert p.x == pytest.approx(-20.0 + 0.6)
    assert p.stamina == pytest.approx(8000 - 100 + 45)


def test_speed_is_capped_and_turns_shrink_with_speed() -> None:
    w = started()
    p = w.players[("l", 1)]
    p.x, p.y = -20.0, 10.0
    for _ in range(30):
        w.command(p, Command("dash", (100.0,)))
        w.step()
    assert p.speed / p.type.player_decay <= p.type.player_speed_max + 1e-9
    speed = p.speed
    w.command(p, Command("turn", (90.0,)))
    w.step()
    assert p.body == pytest.approx(90.0 / (1 + 5.0 * speed))


def test_one_body_command_per_cycle_and_neck_limits() -> None:
    w = started()
    p = w.players[("l", 1)]
    w.command(p, Command("turn", (30.0,)))
    w.command(p, Command("turn", (30.0,)))
    w.command(p, Command("turn_neck", (120.0,)))
    w.step()
    assert p.body == pytest.approx(30.0)
    assert p.neck == 90.0
    assert p.counts["turn"] == 1


def test_kick_only_in_the_kickable_area_with_the_distance_reduction() -> None:
    w = started()
    p = w.players[("l", 1)]
    p.x, p.y, p.body = -0.8, 0.0, 0.0
    w.command(p, Command("kick", (100.0, 0.0)))
    w.step()
    rate = 0.027 * (1 - 0.25 * (0.8 - 0.3 - 0.085) / 0.7)
    assert w.ball[2] == pytest.approx(min(rate * 100, 2.7) * 0.94)
    assert w.play_mode == "play_on"
    q = w.players[("r", 1)]
    q.x, q.y = 30.0, 0.0
    before = list(w.ball)
    w.command(q, Command("kick", (100.0, 0.0)))
    w.step()
    assert w.ball[2] == pytest.approx(before[2] * 0.94)  # too far: no effect


def test_ball_decays_and_a_goal_restarts_with_the_other_kick_off() -> None:
    w = started()
    w.players[("l", 1)].x = -40.0
    w.players[("r", 1)].x = 40.0
    w.ball = [50.0, 0.0, 3.0, 0.0]
    w.step()
    assert w.score == {"l": 1, "r": 0}
    assert w.play_mode == "goal_l_1"
    # rcssserver stops the ball where it crossed the line and leaves it in the goal for the
    # pause (checkGoal's placeBall at the ball's own position); players see it there
    in_goal = w.ball[:2]
    assert in_goal[0] > 52.5 and w.ball[2:] == [0.0, 0.0]
    time = w.time
    for _ in range(AFTER_GOAL_CYCLES):
        w.step()
        assert w.time == time and w.play_mode == "goal_l_1"  # the clock stops in the pause
        assert w.ball[:2] == in_goal
    # as rcssserver 19 (its logs: the goal's sense_body and 50 more at that time, then the
    # kick-off stamped with it, then the next cycle's): the step ending the pause moves on
    w.step()
    assert w.play_mode == "kick_off_r" and w.referee == [(time, "kick_off_r")]
    assert w.time == time + 1
    assert w.ball[:2] == [0.0, 0.0]


def test_ball_out_gives_kick_in_goal_kick_or_corner() -> None:
    w = started()
    w.players[("l", 1)].x = -40.0
    w.players[("r", 1)].x = 40.0
    w.play_mode = "play_on"
    w.ball = [10.0, 33.5, 0.0, 1.0]
    w.step()
    assert w.play_mode == "kick_in_r"  # nobody touched it: counted as the left side's
    w.play_mode = "play_on"
    w.ball = [52.0, 20.0, 1.0, 0.0]
    w.step()
    assert w.play_mode == "goal_kick_r"


def test_move_only_before_kick_off_and_halves_end() -> None:
    w = World(ServerParams(half_time=1))  # 10 cycles a half
    p = w.add_player("A", 9)
    q = w.add_player("B", 9)
    w.command(p, Command("move", (-10.0, 5.0)))
    w.command(q, Command("move", (-10.0, 5.0)))
    w.step()
    assert (p.x, p.y) == (-10.0, 5.0)
    assert (q.x, q.y) == (10.0, -5.0)  # the right side's own frame
    w.kick_off()
    w.command(p, Command("move", (-30.0, 0.0)))
    w.step()
    assert p.x != -30.0
    modes = []
    for _ in range(200):
        w.step()
        modes += w.events
        if w.finished:
            break
    assert "half_time" in modes and "time_over" in modes
    assert w.time == 20


def test_stamina_effort_and_recovery_fall_when_exhausted() -> None:
    w = started()
    p = w.players[("l", 1)]
    p.stamina = 1000.0
    for _ in range(10):
        w.command(p, Command("dash", (100.0,)))
        w.step()
    assert p.effort < 1.0 and p.recovery < 1.0


@pytest.mark.parametrize(
    ("version", "sample"),
    [
        (7, "v7_TeamA_1.txt"),
        (9, "v9_TeamA_2.txt"),
        (15, "v15_TeamA_3.txt"),
        (19, "v19_TeamA_4.txt"),
    ],
)
def test_sense_body_equals_the_real_one(version: int, sample: str) -> None:
    lines = shared_path("protocol-samples", sample).read_text().splitlines()
    real = next(m.split(None, 2)[2] for m in lines if "(sense_body 0 " in m)
    w = World()
    p = w.add_player("A", version)
    p.neck = 29.0  # the sampling client had turned its neck once and moved once
    p.counts["turn_neck"] = 1
    p.counts["move"] = 1
    assert sense_body_message(p, 0, version) == real


def test_no_more_room() -> None:
    w = World()
    for _ in range(11):
        w.add_player("A", 9)
    with pytest.raises(Exception, match="no_more_team_or_player"):
        w.add_player("A", 9)
    w.add_player("B", 9)
    with pytest.raises(Exception, match="no_more_team_or_player"):
        w.add_player("C", 9)
    assert math.isclose(w.players[("l", 2)].x, -6.0)


def test_play_near_the_ball_distance_and_kicks_are_counted_from_true_positions() -> None:
    w = started()
    p, q = w.players[("l", 1)], w.players[("r", 1)]
    p.x, p.y, p.body = -0.5, 0.0, 0.0
    q.x, q.y = 30.0, 0.0
    w.step()  # kick_off: not yet play, not counted
    assert p.play_cycles == 0
    w.command(p, Command("kick", (5.0, 0.0)))  # takes the kick-off: play_on from here
    w.command(q, Command("kick", (100.0, 0.0)))  # out of reach: a command, not a kick
    w.step()
    assert w.play_mode == "play_on"
    assert (p.play_cycles, p.near_ball_cycles, p.ball_kicks) == (1, 1, 1)
    assert (q.play_cycles, q.near_ball_cycles, q.ball_kicks) == (1, 0, 0)
    assert q.ball_distance_sum == pytest.approx(math.hypot(30.0 - w.ball[0], w.ball[1]))


def test_a_say_is_heard_in_the_next_cycle_stamped_with_its_time() -> None:
    # rcssserver stamps a teammate's hear with the cycle it is heard in (the one of the
    # sense_body before it), not the cycle of the say
    w = started(2, 1)
    speaker, mate, opp = w.players[("l", 1)], w.players[("l", 2)], w.players[("r", 1)]
    speaker.x, speaker.y, mate.x, mate.y, opp.x, opp.y = -10.0, 0.0, -10.0, 5.0, 5.0, 0.0
    w.step()
    said_at = w.time
    w.command(speaker, Command("say", ("hello",)))
    w.step()
    assert w.time == said_at + 1
    assert [h.split()[1] for h in mate.heard + opp.heard] == [str(w.time)] * 2
    assert mate.heard[0].endswith(" our 1 hello)") and opp.heard[0].endswith(" opp hello)")
    assert speaker.heard == [f"(hear {w.time} self hello)"]  # its own too, from protocol 8
    w.step()
    assert mate.heard == []


def test_below_protocol_8_a_say_is_heard_stamped_with_its_own_cycle() -> None:
    w = World(ServerParams(half_time=30))
    speaker, mate = w.add_player("A", 7), w.add_player("A", 7)
    w.add_player("B", 7)
    w.kick_off()
    speaker.x, mate.x = -10.0, -5.0
    w.step()
    said_at = w.time
    w.command(speaker, Command("say", ("hello",)))
    w.step()
    assert [h.split()[1] for h in speaker.heard + mate.heard] == [str(said_at)] * 2


def test_half_time_is_before_kick_off_at_once_then_kick_off_wait_cycles() -> None:
    # rcssserver's callHalfTime: half_time and before_kick_off in one step; the second half
    # kicks off after kick_off_wait cycles with the clock stopped
    w = World(ServerParams(half_time=1, kick_off_wait=5))  # 10 cycles a half
    w.add_player("A", 9)
    w.add_player("B", 9)
    w.kick_off()
    while "half_time" not in w.events:
        w.step()
    assert w.events == ["half_time", "before_kick_off"] and w.time == 10
    stopped = 0
    while "kick_off_r" not in w.events:
        w.step()
        stopped += 1
        assert w.time == 10
    assert stopped == 5


def _in_own_half(w: World) -> bool:
    return all((b.x <= 0) if b.side == "l" else (b.x >= 0) for b in w.players.values())


def _through_half_time(places: dict[tuple[str, int], tuple[float, float]]) -> World:
    """A 10-cycle half with the players standing at `places` (left A, right B), stepped into
    half time."""
    w = World(ServerParams(half_time=1, kick_off_wait=5))
    for side, _ in places:
        w.add_player("A" if side == "l" else "B", 9)
    w.kick_off()
    w.play_mode = "play_on"
    while "half_time" not in w.events:
        for key, (x, y) in places.items():
            b = w.players[key]
            b.x, b.y, b.vx, b.vy = x, y, 0.0, 0.0
        w.step()
    return w


def test_half_time_puts_the_players_of_the_other_half_back_in_their_own() -> None:
    # rcssserver (placePlayersInTheirField): a random spot of the own half; one already there
    # stays; the side not kicking off (the left, in the second half) leaves the centre circle
    places = {
        ("l", 1): (30.0, 10.0),  # in the other half
        ("l", 2): (-20.0, 5.0),  # in its own
        ("l", 3): (-2.0, 1.0),  # in the centre circle
        ("r", 1): (2.0, 0.0),  # the kicking side may stay there
    }
    w = _through_half_time(places)
    assert _in_own_half(w)
    assert (w.players[("l", 2)].x, w.players[("l", 2)].y) == (-20.0, 5.0)
    l3 = w.players[("l", 3)]
    assert math.hypot(l3.x, l3.y) == pytest.approx(9.15 + l3.type.player_size)
    assert (w.players[("r", 1)].x, w.players[("r", 1)].y) == (2.0, 0.0)
    # without noise the random spot is the same in every match
    again = _through_half_time(places)
    assert (again.players[("l", 1)].x, again.players[("l", 1)].y) == (
        w.players[("l", 1)].x,
        w.players[("l", 1)].y,
    )


def test_at_a_kick_off_a_player_across_the_centre_line_goes_back_onto_it() -> None:
    # rcssserver (OffsideRef, forbid_kick_off_offside): every step of a kick-off, a player in
    # the other half is put on the line, its y kept
    w = started(1, 1)
    assert w.play_mode == "kick_off_l"
    w.players[("l", 1)].x, w.players[("l", 1)].y = 0.5, -3.0
    w.players[("r", 1)].x, w.players[("r", 1)].y = -0.2, 12.0
    w.players[("l", 1)].vx = w.players[("r", 1)].vx = 0.0
    w.step()
    l1, r1 = w.players[("l", 1)], w.players[("r", 1)]
    assert (l1.x, l1.y) == (-l1.type.player_size, -3.0)
    assert (r1.x, r1.y) == (r1.type.player_size, 12.0)


def test_referee_stamps_a_step_change_with_the_new_cycle_and_a_command_one_with_the_old() -> None:
    # rcssserver: a kick-off taken (a command) is announced when the kick comes, in the cycle
    # it was sent in; a goal (the step) in the cycle the step starts
    w = started()
    p = w.players[("l", 1)]
    p.x, p.y, p.body = -0.8, 0.0, 0.0
    sent_in = w.time
    w.command(p, Command("kick", (100.0, 0.0)))
    w.step()
    assert w.referee == [(sent_in, "play_on")] and w.time == sent_in + 1
    w.players[("r", 1)].x = 40.0
    w.ball = [50.0, 0.0, 3.0, 0.0]
    w.step()
    assert w.referee == [(w.time, "goal_l_1")] and w.time == sent_in + 2


def test_attentionto_focuses_on_a_player_in_the_match_and_counts_only_then() -> None:
    # rcssserver's Player::attentionto: Pyrus2D attends to numbers 6-11 with five a side; the
    # server ignores those (uncounted), reports the target it took, and counts every `off`
    w = started(3, 2)
    p = w.players[("l", 2)]
    sends = [
        ("our", 3.0),  # taken
        ("our", 7.0),  # beyond the team's size: ignored
        ("our", 2.0),  # itself: ignored
        ("opp", 2.0),  # taken
        ("opp", 3.0),  # the other team has two: ignored
        ("l", 1.0),  # taken
        ("Nobody", 1.0),  # no such team: ignored
        ("B", 1.0),  # a team by name: taken
    ]
    taken = []
    for team, unum in sends:
        w.command(p, Command("attentionto", (team, unum)))
        taken.append(p.focus)
    assert taken == [("l", 3), ("l", 3), ("l", 3), ("r", 2), ("r", 2), ("l", 1), ("l", 1), ("r", 1)]
    assert p.counts["attentionto"] == 4
    assert "(focus (target r 1) (count 4))" in sense_body_message(p, w.time, 18)
    w.command(p, Command("attentionto", ("off",)))
    assert p.focus is None and p.counts["attentionto"] == 5
    assert "(focus (target none) (count 5))" in sense_body_message(p, w.time, 18)


def test_the_end_is_announced_as_time_up_then_time_over() -> None:
    # rcssserver 19's logs: (hear 3000 referee time_up) (hear 3000 referee time_over)
    w = World(ServerParams(half_time=1, kick_off_wait=1))
    w.add_player("A", 9)
    w.add_player("B", 9)
    w.kick_off()
    while not w.finished:
        w.step()
    assert w.referee == [(20, "time_up"), (20, "time_over")] and w.play_mode == "time_over"


def test_a_set_piece_puts_a_player_far_off_the_field_back_on_its_edge() -> None:
    # rcssserver's placePlayersInField: 5 m past the lines at most, in a set piece only
    w = started()
    far = w.players[("l", 1)]
    w.players[("r", 1)].x = 40.0
    w.play_mode = "play_on"
    far.x, far.y = -20.0, -90.0
    w.step()
    assert far.y < -80.0  # in play it may be anywhere
    w.ball = [10.0, 33.5, 0.0, 1.0]
    w.step()  # the ball goes out: a kick-in
    assert w.play_mode == "kick_in_r"
    w.step()
    assert far.y == -(34.0 + 5.0) and far.x == pytest.approx(-20.0, abs=1.0)
