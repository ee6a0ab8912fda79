"""The reference k-NN: ties and k."""

from __future__ import annotations

import pytest

from understudy.protocol import parse_see
from understudy.retrieve.knn import knn_reference
from understudy.retrieve.weights import Weights


def test_ties_go_to_the_case_stored_first() -> None:
    s = parse_see("(see 0 ((b) 5 0))")
    other = parse_see("(see 0 ((b) 9 0))")
    nb = knn_reference(s, [other, s, s, s], Weights.equal(), 2)
    assert [n.index for n in nb] == [1, 2]
    assert nb[0].distance == 0.0


def test_k_larger_than_the_base_gives_the_whole_base() -> None:
    s = parse_see("(see 0 ((b) 5 0))")
    assert len(knn_reference(s, [s, s], Weights.equal(), 5)) == 2
    with pytest.raises(ValueError):
        knn_reference(s, [s], Weights.equal(), 0)
