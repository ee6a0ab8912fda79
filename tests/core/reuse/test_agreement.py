"""Agreement of two commands as the server executes them."""

from __future__ import annotations

import pytest

from understudy.protocol import Command
from understudy.reuse.agreement import agree


@pytest.mark.parametrize(
    ("imitator", "original", "expected"),
    [
        (Command("turn", (40.0,)), Command("turn", (40.0,)), True),
        (Command("turn", (41.5,)), Command("turn", (40.0,)), False),
        (Command("turn", (250.0,)), Command("turn", (180.0,)), True),  # clipped to the moment bound
        (Command("dash", (55.0,)), Command("dash", (50.0,)), True),
        (Command("dash", (56.0,)), Command("dash", (50.0,)), False),
        (Command("dash", (0.5,)), Command("dash", (0.0,)), True),  # the absolute floor
        (Command("dash", (50.0,)), Command("turn", (50.0,)), False),
        (Command("kick", (100.0, 178.0)), Command("kick", (100.0, -179.0)), True),  # wraps
        (Command("kick", (100.0, 10.0)), Command("kick", (100.0, 16.0)), False),
        (Command("kick", (80.0, 10.0)), Command("kick", (100.0, 10.0)), False),
        (Command("move", (-10.0, 0.0)), Command("move", (-10.0, 0.05)), True),
        (
            Command("change_view", ("wide", "high")),
            Command("change_view", ("narrow", "high")),
            False,
        ),
        (Command("dash", (50.0, 10.0)), Command("dash", (50.0,)), False),
    ],
)
def test_agree(imitator: Command, original: Command, expected: bool) -> None:
    assert agree(imitator, original) is expected
