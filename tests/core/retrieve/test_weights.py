"""Weight sets as values, and naming them on the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from understudy.retrieve.weights import Weights
from understudy.weights_io import resolve_weights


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


def test_resolve_every_form(tmp_path: Path) -> None:
    assert resolve_weights("equal") == Weights.equal()
    assert resolve_weights("expert").to_mapping()["ball"] > 0
    assert resolve_weights("1,0,0,0,0,0,0").values[0] == 1.0
    f = tmp_path / "w.json"
    f.write_text(json.dumps({"weights": {"ball": 1, "goal": 1}}))
    assert resolve_weights(str(f)).values[:2] == (0.5, 0.5)
    f.write_text("[1, 1, 0, 0, 0, 0, 0]")
    assert resolve_weights(str(f)).values[1] == 0.5
    for bad in ("nonsense", "1,2", str(tmp_path / "missing.json")):
        with pytest.raises(ValueError):
            resolve_weights(bad)
    f.write_text("{")
    with pytest.raises(ValueError):
        resolve_weights(str(f))
