"""The sweep of a categorical feature's weight: exact against plain 1-NN, and what it finds."""

from __future__ import annotations

import random

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tests.conftest import pitch_match, shared_path
from understudy.cases.case import Case
from understudy.cases.context import CaseContext
from understudy.evaluate.metrics import score
from understudy.evaluate.offline import EvaluationSettings, evaluate, load_cases, predict
from understudy.learn.expert import expert_weights
from understudy.learn.sweep import (
    CATEGORICAL,
    folds_by_match,
    sweep_feature,
    sweep_features,
    with_feature,
)
from understudy.protocol import Command, parse_see
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.knn import knn_reference
from understudy.retrieve.similarity import Similarity
from understudy.retrieve.weights import Weights

BALL = Weights.from_mapping({"ball": 1.0})
KINDS = ("dash", "turn", "kick")


def _case(ball: tuple[float, float] | None, goal: bool, kind: str, last: str | None,
          source: str, play_mode: str = "play_on") -> Case:  # fmt: skip
    objects = []
    if ball is not None:
        objects.append(f"((b) {ball[0]} {ball[1]})")
    if goal:
        objects.append("((g r) 30 5)")
    scene = parse_see(f"(see 1 {' '.join(objects)})")
    args = {"dash": (50.0,), "turn": (30.0,), "kick": (100.0, 5.0)}[kind]
    context = CaseContext(
        play_mode=play_mode,
        last_action=None
        if last is None
        else Command(last, {"kick": (100.0, 0.0)}.get(last, (10.0,))),
    )
    return Case(scene, Command(kind, args), source=source, context=context)


def _reference_f(cases: list[Case], weights: Weights) -> float:
    """The held-out global F the plain way: each fold's cases answered by the other's 1-NN."""
    a, b = folds_by_match(cases)
    actual, predicted = [], []
    for queries, base in ((b, a), (a, b)):
        scenes = [c.scene for c in base]
        contexts = [c.context for c in base]
        for q in queries:
            nb = knn_reference(q.scene, scenes, weights, 1, query_context=q.context,
                               contexts=contexts)  # fmt: skip
            actual.append(q.action.kind)
            predicted.append(base[nb[0].index].action.kind)
    return score(actual, predicted).global_f


def _indexed_f(cases: list[Case], weights: Weights) -> float:
    """`_reference_f` through the case index (fast enough for a whole match's logs)."""
    a, b = folds_by_match(cases)
    actual, predicted = [], []
    for queries, base in ((b, a), (a, b)):
        index = CaseIndex.build([c.scene for c in base], [c.action for c in base], Similarity(),
                                [c.context for c in base])  # fmt: skip
        actual += [q.action.kind for q in queries]
        predicted += [c.kind for c in predict(index, queries, weights)]
    return score(actual, predicted).global_f


case_st = st.builds(
    _case,
    st.one_of(
        st.none(),
        st.tuples(st.sampled_from([0.5, 0.8, 3.0, 12.0]), st.sampled_from([-20.0, 0.0, 7.0])),
    ),
    st.booleans(),
    st.sampled_from(KINDS),
    st.sampled_from([None, *KINDS]),
    st.sampled_from(["m1/a", "m1/b", "m2/a"]),
    st.sampled_from(["play_on", "kick_off_l"]),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(case_st, min_size=4, max_size=40), st.sampled_from(CATEGORICAL))
def test_the_sweep_equals_plain_1nn_at_every_step(cases: list[Case], feature: str) -> None:
    a, b = folds_by_match(cases)
    assume(a and b)
    s = sweep_feature(cases, BALL, feature)
    assert s.queries == len(cases)
    # each step at its middle (away from its bounds, where rounding could tie the two sides)
    edges = [*s.bounds, (1 + s.bounds[-1]) / 2]
    for lo, hi, f in zip(edges, edges[1:], s.steps, strict=False):
        assume(hi - lo > 1e-9 or lo == 0.0)
        w = with_feature(BALL, feature, (lo + hi) / 2 if hi > lo else lo)
        assert f == pytest.approx(_reference_f(cases, w), abs=1e-12)
    assert s.steps[0] == pytest.approx(_reference_f(cases, BALL), abs=1e-12)
    assert s.at(0.0) == s.baseline


def _stateful(rng: random.Random, match: str, after_kick: str) -> list[Case]:
    """A player that kicks a ball at its feet with the goal in view, turns toward a far ball,
    dashes at a centred one, and after a kick does `after_kick` on the very same see."""
    cases = []
    last: str | None = None
    for i in range(400):
        d = rng.choice([0.5, 0.7, 0.9, 4.0, 9.0, 15.0])
        direction = rng.choice([0.0, 0.0, 10.0, -25.0])
        if d < 1:
            kind = after_kick if last == "kick" else "kick"
        else:
            kind = "dash" if direction == 0 else "turn"
        cases.append(_case((d, direction), True, kind, last, f"{match}/p{i % 2}"))
        last = kind
    return cases


def test_a_state_the_last_action_explains_is_weighed() -> None:
    rng = random.Random(3)
    cases = _stateful(rng, "m1", "turn") + _stateful(rng, "m2", "turn")
    s = sweep_feature(cases, BALL, "last_action")
    assert s.weight > 0
    assert s.best > s.baseline
    assert s.best == pytest.approx(_reference_f(cases, with_feature(BALL, "last_action", s.weight)))


def test_a_player_without_that_state_leaves_the_feature_at_zero() -> None:
    rng = random.Random(3)
    # after a kick it kicks again: the see alone decides
    cases = _stateful(rng, "m1", "kick") + _stateful(rng, "m2", "kick")
    weights, sweeps = sweep_features(cases, BALL)
    assert [s.weight for s in sweeps] == [0.0, 0.0]
    assert weights == BALL


def test_with_feature_keeps_the_other_features_in_proportion() -> None:
    w = Weights.from_mapping({"ball": 2, "body": 1, "last_action": 1})
    out = with_feature(w, "last_action", 0.5)
    assert out.feature_mapping()["last_action"] == pytest.approx(0.5)
    assert out.to_mapping()["ball"] == pytest.approx(2 / 3 * 0.5)
    assert out.feature_mapping()["body"] == pytest.approx(1 / 3 * 0.5)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        with_feature(w, "last_action", 1.0)


def test_only_categorical_features_are_swept() -> None:
    cases = _stateful(random.Random(0), "m1", "turn")
    with pytest.raises(ValueError, match="categorical"):
        sweep_feature(cases, BALL, "body")
    with pytest.raises(ValueError, match="two logs"):
        sweep_feature(cases[:1], BALL)


def test_the_projects_match_sweeps_to_a_weight_that_predicts_what_it_says() -> None:
    cases, _ = load_cases(pitch_match())
    s = sweep_feature(cases, expert_weights("krislet"), "last_action")
    assert s.queries == len(cases)
    assert 0 <= s.weight < 1
    assert list(s.bounds) == sorted(s.bounds)
    assert len(s.folds) == len(s.steps)
    # what the sweep says of weight 0 and of its weight is what retrieval does with them
    for weight, said in ((0.0, s.baseline), (s.weight, s.best)):
        assert said == pytest.approx(
            _indexed_f(cases, with_feature(expert_weights("krislet"), "last_action", weight))
        )


def test_the_shared_krislet_turns_after_a_kick_and_the_sweep_learns_it() -> None:
    """Trained on games 1-2 and held out on game 3, the swept weights meet the issue's targets
    (global F >= .90, kick recall >= .8) where the expert weights alone miss them."""
    root = shared_path("krislet-classic")
    train, _ = load_cases(sorted(root.glob("game[12]/*.lsf.gz")))
    test, _ = load_cases(sorted(root.glob("game3/*.lsf.gz")))
    s = sweep_feature(train, expert_weights("krislet"), "last_action")
    assert s.weight > 0
    full = EvaluationSettings(base_size=None, test_size=None)
    swept = evaluate(train, test, with_feature(expert_weights("krislet"), "last_action", s.weight),
                     full).metrics  # fmt: skip
    assert swept.global_f >= 0.90
    assert swept.per_action["kick"].recall >= 0.8
