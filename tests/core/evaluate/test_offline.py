"""The paper's evaluation on Krislet logs: the project's own, and the real ones."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from understudy.cases.case import Case
from understudy.evaluate.offline import (
    EvaluationSettings,
    cross_validate,
    evaluate,
    load_cases,
    sample,
)
from understudy.learn.expert import expert_agents, expert_entry, expert_weights
from understudy.retrieve.weights import TYPE_LABELS, Weights
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import NeckReuse


@pytest.fixture
def krislet_cases(krislet_logs_anywhere: list[Path]) -> tuple[list, list]:
    """Two players' cases to train on, a third's to test on (the first game's, for the real)."""
    train, _ = load_cases(krislet_logs_anywhere[:2])
    test, _ = load_cases(krislet_logs_anywhere[2:3])
    return train, test


def test_evaluation_figures_are_consistent(krislet_cases: tuple[list, list]) -> None:
    train, test = krislet_cases
    ev = evaluate(train, test, Weights.equal(), EvaluationSettings(base_size=300, test_size=200))
    m = ev.metrics
    assert (ev.base_size, ev.test_size) == (300, 200)
    assert sum(sum(r.values()) for r in m.confusion.values()) == 200
    correct = sum(m.confusion[k].get(k, 0) for k in m.confusion)
    assert m.accuracy == correct / 200
    assert set(m.per_action) <= {"dash", "turn", "kick"}
    j = ev.to_json()
    assert {"accuracy", "global_f", "per_action", "confusion", "base_size", "test_size"} <= set(j)


def test_adapted_reuse_agrees_on_parameters_at_least_as_often(
    krislet_cases: tuple[list, list],
) -> None:
    # kinds come from the vote alone, so both reuses score the same kinds; parameters that
    # follow the ball are carried over, so adapted reuse gets more of them right (on 2,000 sees:
    # on 400 the neighbours' own parameters were as often right)
    train, test = krislet_cases
    w = expert_weights("krislet")
    runs = {
        r: evaluate(
            train, test, w, EvaluationSettings(base_size=None, test_size=2000, k=5, reuse=r)
        )
        for r in Reuse
    }
    adapted, verbatim = runs[Reuse.ADAPTED], runs[Reuse.VERBATIM]
    assert adapted.metrics.confusion == verbatim.metrics.confusion
    assert adapted.parameter_agreement > verbatim.parameter_agreement
    assert 0 < adapted.parameter_agreement <= adapted.metrics.accuracy
    assert verbatim.adaptation.rules == () and adapted.adaptation.rules
    j = adapted.to_json()
    assert j["parameter_agreement"] == adapted.parameter_agreement
    assert j["reuse"] == "adapted" and j["adaptation"]["rules"]
    assert set(j["parameter_agreement_by_kind"]) == set(adapted.metrics.per_action)


def test_evaluation_is_reproducible_by_seed(krislet_cases: tuple[list, list]) -> None:
    train, test = krislet_cases
    s = EvaluationSettings(base_size=200, test_size=100, seed=4)
    a = evaluate(train, test, Weights.equal(), s).metrics
    b = evaluate(train, test, Weights.equal(), s).metrics
    assert a == b


def test_retrieval_beats_chance_on_a_krislet(krislet_cases: tuple[list, list]) -> None:
    train, test = krislet_cases
    ev = evaluate(
        train, test, expert_weights("krislet"), EvaluationSettings(base_size=None, test_size=300)
    )
    # a random answer drawn from the training mix would score sum(p_k^2) on average
    kinds = [c.action.kind for c in train]
    chance = sum((kinds.count(k) / len(kinds)) ** 2 for k in set(kinds))
    assert ev.metrics.accuracy > chance + 0.05


def test_action_filter_keeps_only_scored_kinds(tmp_path: Path) -> None:
    log = tmp_path / "t.lsf"
    log.write_text(
        "(init T (version 9))\n(see 0 ((b) 1 0))\n(move -5 0)\n(see 0 ((b) 1 0))\n"
        "(turn_neck 10.0)\n(dash 50.0)\n(see 1 ((b) 2 0))\n(say hi)\n(kick 100.0 0.0)\n"
    )
    cases, _ = load_cases([log], actions=None)
    assert [c.action.kind for c in cases] == ["move", "turn_neck", "dash", "say", "kick"]
    paper, _ = load_cases([log])
    assert [c.action.kind for c in paper] == ["dash", "kick"]


def test_sample_keeps_stored_order() -> None:
    items = list(range(100))
    got = sample(items, 10, random.Random(1))  # type: ignore[arg-type]
    assert got == sorted(got) and len(set(got)) == 10
    assert sample(items, None, random.Random(1)) == items  # type: ignore[arg-type]


def test_cross_validation_leaves_each_log_out(krislet_logs_anywhere: list[Path]) -> None:
    cv = cross_validate(
        krislet_logs_anywhere[:3], Weights.equal(), EvaluationSettings(base_size=100, test_size=50)
    )
    assert [name for name, _ in cv.folds] == [str(p) for p in krislet_logs_anywhere[:3]]
    j = cv.to_json()
    assert 0 <= j["accuracy_mean"] <= 1 and j["accuracy_std"] >= 0
    with pytest.raises(ValueError):
        cross_validate(krislet_logs_anywhere[:1], Weights.equal())


def test_expert_weights_have_reasons_for_every_number() -> None:
    assert {"krislet", "chaseball", "linerun", "squarerun", "two-role"} <= set(expert_agents())
    for agent in expert_agents():
        e = expert_entry(agent)
        assert set(e.reasoning) == set(TYPE_LABELS)
        assert sum(e.weights.values) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        expert_weights("nobody")


def test_the_context_features_reach_the_evaluation(krislet_cases: tuple[list, list]) -> None:
    train, test = krislet_cases
    settings = EvaluationSettings(base_size=300, test_size=200)
    plain = evaluate(train, test, Weights.of([1, 1, 0, 0, 1, 0, 0]), settings)
    zero = evaluate(train, test, Weights.of([1, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0]), settings)
    assert zero.metrics == plain.metrics
    # the last action alone: each case answered as the base's cases with the same last action
    only = evaluate(train, test, Weights.from_mapping({"last_action": 1.0}), settings)
    assert only.metrics != plain.metrics
    shown = only.to_json()["weights"]
    assert isinstance(shown, dict) and shown["last_action"] == 1.0
    assert sum(shown.values()) == 1.0 and "last_action" not in plain.to_json()["weights"]


def test_answers_are_scored_by_body_command_and_by_each_extra(tmp_path: Path) -> None:
    from understudy.cases.pairing import Pairing

    def log(name: str, balls: list[float]) -> Path:
        # near the ball: a kick with a say beside it; far: a dash with turn_neck and view
        lines = ["(init P (version 18))", "(init l 2 before_kick_off)"]
        for t, d in enumerate(balls):
            lines.append(f"(see {t} ((b) {d} 0) ((g r) 40 0))")
            near = d < 1.0
            lines.append(
                '(kick 50 0)(say "b")' if near else "(dash 80)(turn_neck 10)(change_view wide)"
            )
        p = tmp_path / name
        p.write_text("\n".join(lines) + "\n")
        return p

    settings = EvaluationSettings(
        base_size=None, test_size=None, actions=None, pairing=Pairing.ANSWER
    )
    train, _ = load_cases(
        [log("a.lsf", [0.5, 10.0, 20.0, 0.6])], actions=None, pairing=Pairing.ANSWER
    )
    test, _ = load_cases([log("b.lsf", [0.55, 12.0, 0.7])], actions=None, pairing=Pairing.ANSWER)
    ev = evaluate(train, test, Weights.equal(), settings)
    assert ev.metrics.accuracy == 1.0
    assert ev.answers is not None and ev.answers.exact == 1.0
    assert set(ev.answers.extras) == {"say", "turn_neck", "change_view"}
    assert ev.answers.extras["say"].support == 2 and ev.answers.extras["say"].f1 == 1.0
    assert ev.to_json()["answers"]["extras"]["turn_neck"]["support"] == 1  # type: ignore[index]
    # the default pairing has no answers to score
    plain = evaluate(
        train,
        test,
        Weights.equal(),
        EvaluationSettings(base_size=None, test_size=None, actions=None),
    )
    assert plain.answers is None and "answers" not in plain.to_json()


def test_each_extra_is_scored_by_its_effect_and_a_neck_by_the_head_angle_it_reaches(
    tmp_path: Path,
) -> None:
    from understudy.cases.pairing import Pairing

    def log(name: str, head: float, view: str) -> Path:
        lines = ["(init P (version 18))", "(init l 2 before_kick_off)"]
        for t in range(3):
            lines.append(f"(sense_body {t} (view_mode high normal) (head_angle {head}))")
            lines.append(f"(see {t} ((b) {10 + t} 0) ((g r) 40 0))")
            lines.append(f"(dash 80)(turn_neck 0)(change_view {view})")
        p = tmp_path / name
        p.write_text("\n".join(lines) + "\n")
        return p

    def load(p: Path) -> list[Case]:
        return load_cases([p], actions=None, pairing=Pairing.ANSWER)[0]

    train, test = load(log("a.lsf", 30.0, "wide")), load(log("b.lsf", -20.0, "normal"))
    by_neck = {}
    for neck in NeckReuse:
        settings = EvaluationSettings(
            base_size=None, test_size=None, actions=None, pairing=Pairing.ANSWER, neck=neck
        )
        answers = evaluate(train, test, Weights.equal(), settings).answers
        assert answers is not None
        # every answer holds a change_view, but of another width
        assert answers.extras["change_view"].f1 == 1.0 and answers.agreement["change_view"] == 0
        by_neck[neck] = answers.agreement["turn_neck"]
    # the original held its head at -20; the case's hold, reused as it was, holds it there too,
    # where aimed at the case's head angle (30) it turns the head away
    assert by_neck == {NeckReuse.VERBATIM: 1.0, NeckReuse.AIMED: 0.0}
