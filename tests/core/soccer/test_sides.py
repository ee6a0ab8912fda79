"""Scenes relative to the viewer's side: the same situation seen from either side is one scene."""

from __future__ import annotations

import math
from collections import Counter

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tests.conftest import pitch_match
from tests.sides import from_both_sides, situation
from understudy.cases.pairing import read_cases
from understudy.protocol import parse_see
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.weights import Weights
from understudy.reuse.adaptation import CaseAttributes
from understudy.reuse.selection import select_action
from understudy.soccer.field import FLAGS, GOALS, LINES, NAMED_OBJECTS
from understudy.soccer.scene import Scene
from understudy.soccer.sides import MIRRORED, mirrored, own_goal, relative_to_side


def test_mirroring_is_an_involution_onto_the_named_objects() -> None:
    assert sorted(MIRRORED.values()) == sorted(NAMED_OBJECTS)
    assert all(mirrored(mirrored(n)) == n for n in NAMED_OBJECTS)
    assert mirrored("g l") == "g r" and mirrored("f c") == "f c" and mirrored("b") == "b"
    assert mirrored("p") == "p" and mirrored("F") == "F"


def test_a_mirrored_name_stands_where_the_point_reflection_puts_it() -> None:
    landmarks = {**FLAGS, **GOALS}
    for name, (x, y) in landmarks.items():
        assert landmarks[mirrored(name)] == (-x, -y), name
    for name, c in LINES.items():
        assert LINES[mirrored(name)] == -c


def test_the_left_side_and_an_unknown_side_keep_the_servers_names() -> None:
    scene = parse_see("(see 1 ((g l) 20 5) ((f r t 10) 30 1))")
    assert relative_to_side(scene, "l") is scene and relative_to_side(scene, None) is scene
    assert [o.name for o in relative_to_side(scene, "r").objects] == ["g r", "f l b 10"]
    with pytest.raises(ValueError, match="side"):
        relative_to_side(scene, "x")
    with pytest.raises(ValueError, match="side"):
        parse_see("(see 1 ((b) 1 1))", side="left")
    assert (own_goal("l"), own_goal("r")) == ("g l", "g r")


def _facing(angle: float | None) -> float | None:
    # -180 and 180 are one facing: the server's normalize_angle gives either, by the side's
    # arithmetic
    return 180.0 if angle == -180.0 else angle


def _objects(scene: Scene) -> Counter[object]:
    # the server's order of landmarks is absolute: compare as sets
    return Counter(
        o._replace(body_dir=_facing(o.body_dir), head_dir=_facing(o.head_dir))
        for o in scene.objects
    )


_xy = st.tuples(st.floats(-50, 50), st.floats(-32, 32)).map(
    lambda p: (round(p[0], 1), round(p[1], 1))
)


def _behind(me: tuple[float, float], body: float, p: tuple[float, float]) -> float:
    """How many degrees `p` is from straight behind a viewer at `me` facing `body`."""
    rel = math.degrees(math.atan2(p[1] - me[1], p[0] - me[0])) - body
    return abs(abs((rel + 180.0) % 360.0 - 180.0) - 180.0)


@settings(max_examples=200, deadline=None)
@given(
    _xy,
    st.integers(-179, 180),
    _xy,
    st.lists(_xy, max_size=4),
)
def test_one_situation_seen_from_either_side_is_one_scene(
    me: tuple[float, float], body: int, ball: tuple[float, float], others: list[tuple[float, float]]
) -> None:
    # an object where the viewer stands has no direction: the server's atan2(0, 0) is not
    # symmetric, nor is it a situation a player meets
    assume(all(math.dist(me, p) > 0.5 for p in [ball, *others, *FLAGS.values()]))
    # nor straight behind: the server's normalize_angle keeps both -180 and 180 there, and which
    # one it gives depends on the side's arithmetic
    assume(all(_behind(me, body, p) > 0.5 for p in [ball, *others, *FLAGS.values()]))
    left, right = from_both_sides(situation((*me, float(body)), ball, others))
    as_left, as_right = parse_see(left, "A", "l"), parse_see(right, "A", "r")
    assert _objects(as_left) == _objects(as_right)
    # the server's names differ whenever a goal, flag or line other than f c is in view
    absolute = parse_see(right, "A")
    if any(o.name != mirrored(o.name) for o in absolute.objects):
        assert _objects(absolute) != _objects(as_left)


def test_one_situation_from_either_side_gets_the_same_case_and_answer() -> None:
    # a case base of left and right players of the project's own match
    logs = pitch_match()
    cases = [c for p in (logs[0], logs[5]) for c in read_cases(p)[0]]
    sides = {read_cases(p)[1].player.side for p in (logs[0], logs[5])}  # type: ignore[union-attr]
    assert sides == {"l", "r"}
    scenes, actions = [c.scene for c in cases], [c.action for c in cases]
    index = CaseIndex.build(scenes, actions)
    rules = CaseAttributes.learn(scenes, actions)
    weights = Weights.of([1, 1, 1, 1, 1, 1, 1])
    for me, ball, others in [
        ((-20.0, 5.0, 10.0), (-14.0, 6.0), [(-10.0, 0.0), (5.0, 5.0)]),
        ((30.0, -10.0, -30.0), (31.0, -10.5), [(40.0, -12.0)]),
        ((0.0, 20.0, 170.0), (-25.0, 18.0), []),
    ]:
        left, right = from_both_sides(situation(me, ball, others))
        a, b = parse_see(left, "A", "l"), parse_see(right, "A", "r")
        found_a, found_b = index.knn(a, weights, 5), index.knn(b, weights, 5)
        assert [n.distance for n in found_a] == pytest.approx([n.distance for n in found_b])
        assert [n.index for n in found_a] == [n.index for n in found_b]
        answer_a = select_action(found_a, index.actions, adapt=rules.adapter(a))
        answer_b = select_action(found_b, index.actions, adapt=rules.adapter(b))
        assert answer_a == answer_b
