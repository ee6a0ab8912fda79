"""Live fidelity's pairing: the first body command after a see answers it, a see the original
leaves unanswered is counted and not scored, memory stays bounded."""

from __future__ import annotations

from understudy.play.fidelity import MAX_OPEN, LiveFidelity
from understudy.protocol import Command

DASH, TURN = Command("dash", (50.0,)), Command("turn", (30.0,))


def test_the_first_body_command_after_a_see_is_the_originals_answer() -> None:
    f = LiveFidelity()
    n = f.see("far_centred")
    f.original(Command("turn_neck", (10.0,)))  # not a body command: counted, not paired
    f.original(DASH)
    f.original(TURN)  # a second one for the same see: not scored
    f.imitator(n, Command("dash", (80.0,)))  # the kind agrees, the power does not
    j = f.to_json()
    assert (j["paired"], j["kind"], j["kind_params"]) == (1, 1.0, 0.0)
    assert j["original_commands"] == {"dash": 1, "turn": 1, "turn_neck": 1}


def test_an_answer_may_come_after_the_next_see_for_the_imitator_not_the_original() -> None:
    f = LiveFidelity()
    first = f.see("ball_unseen")
    f.original(TURN)
    second = f.see("within_reach")  # the imitator's answer to the first is still out
    f.imitator(first, TURN)
    f.imitator(second, DASH)
    third = f.see("far_off_centre")  # the original never answered the second
    f.original(TURN)
    f.imitator(third, Command("turn", (30.5,)))
    f.finish()
    j = f.to_json()
    assert (j["sees"], j["paired"], j["original_silent"], j["imitator_silent"]) == (3, 2, 1, 0)
    assert j["by_situation"]["ball_unseen"] == {"count": 1, "kind": 1.0, "kind_params": 1.0}
    assert j["by_situation"]["far_off_centre"]["kind_params"] == 1.0  # within 1 degree
    assert j["by_situation"]["within_reach"]["count"] == 0


def test_sees_nobody_answers_are_not_kept() -> None:
    f = LiveFidelity()
    for _ in range(10 * MAX_OPEN):
        f.see("ball_unseen")
        f.original(DASH)  # the imitator never answers
        assert len(f._open) <= MAX_OPEN
    f.finish()
    j = f.to_json()
    assert j["imitator_silent"] == 10 * MAX_OPEN and j["paired"] == 0 and j["kind"] is None


def test_teams_add_up() -> None:
    a, b = LiveFidelity(), LiveFidelity()
    for f, cmd in ((a, DASH), (b, TURN)):
        n = f.see("far_centred")
        f.original(DASH)
        f.imitator(n, cmd)
    j = LiveFidelity.combined([a, b]).to_json()
    assert (j["sees"], j["paired"], j["kind"]) == (2, 2, 0.5)


def test_fallbacks_are_scored_apart_from_retrieved_answers() -> None:
    # a safe command sent for a missing or late answer is what load costs, not the imitation
    a, b = LiveFidelity(), LiveFidelity()
    for f in (a, b):
        n = f.see("far_off_centre")
        f.original(TURN)
        f.imitator(n, TURN)
        m = f.see("far_off_centre")
        f.original(TURN)
        f.imitator(m, DASH, fallback=True)
    for j in (a.to_json(), LiveFidelity.combined([a, b]).to_json()):
        assert j["kind"] == 0.5
        assert j["by_source"]["retrieved"]["kind"] == 1.0
        assert j["by_source"]["fallback"]["kind"] == 0.0
    assert LiveFidelity.combined([a, b]).to_json()["by_source"]["fallback"]["count"] == 2
