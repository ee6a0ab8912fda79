"""Metrics: the paper's per-action F and global F, and the batched global F."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from understudy.evaluate.metrics import global_f_batch, global_f_confusion, score


def test_always_dash_has_high_accuracy_but_low_global_f() -> None:
    actual = ["dash"] * 80 + ["turn"] * 19 + ["kick"]
    m = score(actual, ["dash"] * 100)
    assert m.accuracy == 0.8
    assert m.per_action["dash"].recall == 1.0
    assert m.per_action["kick"].f1 == 0.0
    assert m.global_f == pytest.approx((2 * 0.8 / 1.8) / 3)


def test_confusion_rows_are_actual_kinds() -> None:
    m = score(["dash", "turn"], ["turn", "turn"])
    assert m.confusion == {"dash": {"dash": 0, "turn": 1}, "turn": {"dash": 0, "turn": 1}}
    assert m.per_action["turn"].precision == 0.5


def test_lengths_must_agree() -> None:
    with pytest.raises(ValueError):
        score(["dash"], [])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=1, max_size=60))
def test_batched_global_f_equals_score(pairs: list[tuple[int, int]]) -> None:
    actual = np.array([a for a, _ in pairs])
    predicted = np.array([p for _, p in pairs])
    names = ["dash", "turn", "kick", "move"]
    expected = score([names[a] for a in actual], [names[p] for p in predicted]).global_f
    got = global_f_batch(actual, predicted[None, :], 4)[0]
    assert got == pytest.approx(expected)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=1, max_size=60))
def test_global_f_of_a_confusion_matrix_equals_score(pairs: list[tuple[int, int]]) -> None:
    confusion = np.zeros((1, 4, 4), dtype=np.int64)
    for a, p in pairs:
        confusion[0, a, p] += 1
    names = ["dash", "turn", "kick", "move"]
    expected = score([names[a] for a, _ in pairs], [names[p] for _, p in pairs]).global_f
    assert global_f_confusion(confusion)[0] == pytest.approx(expected)
