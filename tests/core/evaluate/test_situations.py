"""The situation a see is in, by the ball."""

from __future__ import annotations

import pytest

from understudy.evaluate.situations import SITUATIONS, situation
from understudy.protocol import parse_see


@pytest.mark.parametrize(
    ("see", "expected"),
    [
        ("(see 0 ((g r) 30 5))", "ball_unseen"),
        ("(see 0 ((b) 1.0 40))", "within_reach"),
        ("(see 0 ((b) 1.2 0))", "far_centred"),
        ("(see 0 ((b) 12.2 -1))", "far_off_centre"),
        ("(see 0 ((b) 30))", "far_off_centre"),  # direction only
    ],
)
def test_situation(see: str, expected: str) -> None:
    got = situation(parse_see(see).objects)
    assert got == expected and got in SITUATIONS
