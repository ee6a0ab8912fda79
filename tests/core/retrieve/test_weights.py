"""Weight sets as values."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from understudy.retrieve.weights import Weights


@given(
    st.lists(st.floats(0, 100, allow_nan=False), min_size=7, max_size=7).filter(
        lambda v: sum(v) > 1e-6
    )
)
def test_weights_normalise_to_one(values: list[float]) -> None:
    w = Weights.of(values)
    assert math.isclose(sum(w.values), 1.0, abs_tol=1e-9)
    assert Weights.of(w.values) == w


@pytest.mark.parametrize("bad", [[1] * 6, [-1, 1, 1, 1, 1, 1, 1], [0] * 7, [math.inf] + [1] * 6])
def test_bad_weights_refused(bad: list[float]) -> None:
    with pytest.raises(ValueError):
        Weights.of(bad)
