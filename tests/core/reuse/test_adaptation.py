"""Adapted reuse: rules learned of the cases, and parameters carried over relative to them."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from understudy.cases.pairing import read_cases
from understudy.protocol import Command, parse_see
from understudy.retrieve.knn import Neighbour
from understudy.reuse.adaptation import (
    CANDIDATES,
    Adaptation,
    Attribute,
    CaseAttributes,
    Rule,
    attribute_values,
    learn_adaptation,
)
from understudy.reuse.agreement import agree
from understudy.reuse.selection import select_action
from understudy.soccer.scene import ObjectType, Scene


def _scene(text: str) -> Scene:
    return parse_see(text)


def test_krislets_rules_are_found_in_its_logs(krislet_logs_anywhere: list[Path]) -> None:
    # what Krislet does, found of its cases alone: it dashes ten times the ball's distance,
    # turns by the ball's direction, kicks toward the goal it attacks (`g r` for either side,
    # as scenes are named relative to it), and never kicks without seeing the ball and it
    cases = [c for p in krislet_logs_anywhere[:10] for c in read_cases(p)[0]]
    adaptation = learn_adaptation([c.scene for c in cases], [c.action for c in cases])
    found = {(r.kind, r.arg, r.attribute.key()): r for r in adaptation.rules}
    dash = found[("dash", 0, "b:distance")]
    assert dash.slope == pytest.approx(10, rel=0.01) and dash.share > 0.95
    turn = found[("turn", 0, "b:direction")]
    assert turn.slope == pytest.approx(1, abs=0.01) and turn.share > 0.5
    kicks = {k[2] for k in found if k[:2] == ("kick", 1)}
    assert kicks == {"g r:direction"}
    assert not any(k[:2] == ("kick", 0) for k in found)  # always 100: reused verbatim
    assert set(adaptation.required("kick")) == {"b", "g r"}
    assert adaptation.required("turn") == ()  # its search turns see no ball


def test_a_parameter_that_follows_two_things_gets_a_rule_for_each() -> None:
    scenes, actions = [], []
    for i in range(30):
        d = float(i - 15)
        ball = (i * 37) % 90 - 45  # where the ball lies says nothing of where it goes
        scenes.append(_scene(f"(see 0 ((g r) 30 {d}) ((b) 0.5 {ball}))"))
        actions.append(Command("kick", (100.0, d)))
        scenes.append(_scene(f"(see 0 ((g l) 30 {-d}) ((b) 0.5 {-ball}))"))
        actions.append(Command("kick", (100.0, -d)))
    rules = learn_adaptation(scenes, actions).rules
    assert {r.attribute.key() for r in rules} == {"g r:direction", "g l:direction"}
    values = CaseAttributes.of(Adaptation(rules), scenes, actions)
    # each neighbour is carried over by the rule that explains it: case 1 aimed at g l
    query = _scene("(see 0 ((g l) 20 7) ((g r) 80 -50) ((b) 0.6 1))")
    adapter = values.adapter(query)
    assert adapter is not None
    assert adapter(0).args == (100.0, -50.0)
    assert adapter(1).args == (100.0, 7.0)


def test_no_rule_no_attribute_or_unexplained_neighbour_means_verbatim() -> None:
    scenes = [_scene(f"(see 0 ((b) 10 {d}))") for d in range(-20, 20)]
    actions = [Command("turn", (float(d),)) for d in range(-20, 20)]
    constant = [Command("turn", (40.0,)) for _ in scenes]
    assert learn_adaptation(scenes, constant).rules == ()  # a constant is no rule
    values = CaseAttributes.learn(scenes, actions)
    no_ball = values.adapter(_scene("(see 0 ((g r) 10 5))"))
    assert no_ball is not None and no_ball(3) == actions[3]
    odd = [*actions[:-1], Command("turn", (90.0,))]  # the last case turns against its rule
    values = CaseAttributes.of(values.adaptation, scenes, odd)
    adapter = values.adapter(_scene("(see 0 ((b) 3 5))"))
    assert adapter is not None and adapter(len(odd) - 1) == odd[-1]
    assert CaseAttributes.learn(scenes[:4], actions[:4]).adapter(scenes[0]) is None


def test_adaptation_round_trips_through_json() -> None:
    rule = Rule("dash", 0, Attribute("b", "distance"), 10.0, 0.5, 90, 100)
    a = Adaptation(
        (rule, Rule("kick", 1, Attribute("teammate", "direction"), 1.0, 0.0, 5, 9)),
        (("dash", ("b",)), ("kick", ("b", "g r"))),
    )
    assert Adaptation.from_json(a.to_json()) == a
    assert Adaptation.from_json(None) == Adaptation()
    # stored before kinds had requirements: none
    assert Adaptation.from_json({"rules": [rule.to_json()]}) == Adaptation((rule,))
    assert a.attributes == (Attribute("b", "distance"), Attribute("teammate", "direction"))
    with pytest.raises(ValueError, match="direction or a distance"):
        Attribute("b", "speed")


def test_nearest_player_attributes() -> None:
    s = _scene('(see 0 ((p "A" 2) 9 10) ((p "A" 3) 4 -20) ((p "B" 1) 7 30))')
    scene = parse_see('(see 0 ((p "A" 2) 9 10) ((p "A" 3) 4 -20) ((p "B" 1) 7 30))', "A")
    assert Attribute("teammate", "direction").value(scene) == -20
    assert Attribute("opponent", "distance").value(scene) == 7
    assert Attribute("teammate", "distance").value(s) is None  # no team given: unknown players


@given(
    slope=st.sampled_from([1.0, 10.0, -1.0, 0.5]),
    xs=st.lists(st.integers(-60, 60), min_size=25, max_size=40, unique=True),
    pick=st.integers(0, 24),
)
def test_adapting_a_case_to_its_own_scene_changes_nothing(
    slope: float, xs: list[int], pick: int
) -> None:
    scenes = [_scene(f"(see 0 ((b) 20 {x}))") for x in xs]
    actions = [Command("turn", (slope * x,)) for x in xs]
    values = CaseAttributes.learn(scenes, actions)
    adapter = values.adapter(scenes[pick])
    got = adapter(pick) if adapter is not None else actions[pick]
    assert agree(got, actions[pick])


def test_selection_reuses_the_adapted_command_of_the_voted_kind() -> None:
    scenes = [_scene(f"(see 0 ((b) 10 {d}))") for d in range(-30, 30)]
    actions = [Command("turn", (float(d),)) for d in range(-30, 30)]
    values = CaseAttributes.learn(scenes, actions)
    adapter = values.adapter(_scene("(see 0 ((b) 10 17.0))"))
    nb = [Neighbour(40, 0.1), Neighbour(41, 0.2)]
    assert select_action(nb, actions, adapt=adapter) == Command("turn", (17.0,))
    assert select_action(nb, actions) == actions[40]


def _reference_value(a: Attribute, scene: Scene) -> float | None:
    """What an attribute means, object by object: the first named object with a distance, or
    the nearest player of the type."""
    kinds = {"teammate": ObjectType.TEAMMATE, "opponent": ObjectType.OPPONENT}
    if a.target in kinds:
        seen = [o for o in scene.objects if o.type == kinds[a.target] and o.distance is not None]
        best = min(seen, key=lambda o: o.distance or 0.0, default=None)
    else:
        best = next(
            (o for o in scene.objects if o.name == a.target and o.distance is not None), None
        )
    if best is None:
        return None
    return best.direction if a.quantity == "direction" else best.distance


_OBJECT = st.sampled_from(
    ["(b) {d} {a}", "(g l) {d} {a}", "(g r) {d} {a}", '(p "A" 2) {d} {a}', '(p "B") {d} {a}',
     "(p) {d} {a}", "(f c) {d} {a}", "(b) {a}"]
)  # fmt: skip


@given(
    st.lists(
        st.lists(
            st.tuples(_OBJECT, st.integers(1, 900), st.integers(-90, 90)), min_size=1, max_size=8
        ),
        min_size=1,
        max_size=6,
    )
)
def test_attribute_values_in_one_pass_equal_the_reference(
    scenes: list[list[tuple[str, int, int]]],
) -> None:
    import math

    parsed = [
        parse_see(
            "(see 0 " + " ".join("(" + f.format(d=d / 10, a=a) + ")" for f, d, a in objs) + ")",
            "A",
        )
        for objs in scenes
    ]
    got = attribute_values(parsed, CANDIDATES)
    for i, s in enumerate(parsed):
        for j, a in enumerate(CANDIDATES):
            v = _reference_value(a, s)
            assert a.value(s) == v
            assert (math.isnan(got[i, j]) and v is None) or got[i, j] == v


def test_a_kind_every_case_of_which_saw_an_object_is_not_reused_without_it() -> None:
    near = "(see 0 ((b) 0.6 5) ((g r) 30 {g}))"
    scenes = [_scene(near.format(g=g)) for g in (-10, 0, 10, 20, 30)]
    scenes += [_scene("(see 0 ((b) 0.6 5) ((g l) 30 0))") for _ in range(2)]
    actions = [Command("kick", (100.0, float(g))) for g in (-10, 0, 10, 20, 30)]
    actions += [Command("turn", (40.0,))] * 2
    cases = CaseAttributes.learn(scenes, actions)
    assert cases.adaptation.required("kick") == ("b", "g r")
    assert cases.adaptation.required("turn") == ()  # two cases: too few to tell
    # the own goal in view and the one it attacks not: its nearest cases kick, but it turns
    query = _scene("(see 0 ((b) 0.6 5) ((g l) 31 2))")
    nearest = [Neighbour(i, 0.1 * i) for i in range(7)]
    adapt = cases.adapter(query)
    assert adapt is not None and not adapt.applicable("kick") and adapt.applicable("turn")
    assert select_action(nearest, actions, adapt=adapt).kind == "turn"
    assert select_action(nearest, actions).kind == "kick"  # verbatim: the paper's vote
    # where no neighbour's kind applies, the vote is left as it was
    kicks_only = nearest[:5]
    assert select_action(kicks_only, actions, adapt=adapt).kind == "kick"


def test_one_case_without_the_object_means_no_requirement() -> None:
    scenes = [_scene(f"(see 0 ((b) {d} 0))") for d in (1, 2, 3, 4, 5)] + [_scene("(see 0)")]
    actions = [Command("dash", (10.0 * d,)) for d in (1, 2, 3, 4, 5)] + [Command("dash", (50.0,))]
    assert learn_adaptation(scenes, actions).required("dash") == ()
    assert learn_adaptation(scenes[:5], actions[:5]).required("dash") == ("b",)
