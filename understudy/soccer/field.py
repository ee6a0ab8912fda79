"""The soccer field as rcssserver lays it out: size, goals, and the positions of every marker.

Coordinates are the server's: x from the left goal (-52.5) to the right goal (+52.5), y growing
towards the bottom touch line (+34).
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Final

__all__ = [
    "FIELD_LENGTH",
    "FIELD_WIDTH",
    "FLAGS",
    "GOALS",
    "GOAL_WIDTH",
    "KICKABLE_DISTANCE",
    "LINES",
    "NAMED_OBJECTS",
    "PITCH_HALF_LENGTH",
    "PITCH_HALF_WIDTH",
    "PITCH_MARGIN",
]

FIELD_LENGTH: Final = 105.0
FIELD_WIDTH: Final = 68.0
PITCH_HALF_LENGTH: Final = FIELD_LENGTH / 2
PITCH_HALF_WIDTH: Final = FIELD_WIDTH / 2
PITCH_MARGIN: Final = 5.0  # rcssserver's: how far past the lines a set piece lets a player be
GOAL_WIDTH: Final = 14.02
PENALTY_AREA_LENGTH: Final = 16.5
PENALTY_AREA_WIDTH: Final = 40.32
# player_size + ball_size + kickable_margin, rcssserver's defaults: the server lets a player kick
# the ball within this distance of its centre
KICKABLE_DISTANCE: Final = 0.3 + 0.085 + 0.7
_OUT: Final = 5.0  # the flags beyond the touch and goal lines stand 5 m outside the field


def _flags() -> dict[str, tuple[float, float]]:
    hl, hw = PITCH_HALF_LENGTH, PITCH_HALF_WIDTH
    px, py = hl - PENALTY_AREA_LENGTH, PENALTY_AREA_WIDTH / 2
    gy = GOAL_WIDTH / 2
    f: dict[str, tuple[float, float]] = {
        "f c": (0.0, 0.0),
        "f c t": (0.0, -hw),
        "f c b": (0.0, hw),
        "f l t": (-hl, -hw),
        "f l b": (-hl, hw),
        "f r t": (hl, -hw),
        "f r b": (hl, hw),
        "f p l t": (-px, -py),
        "f p l c": (-px, 0.0),
        "f p l b": (-px, py),
        "f p r t": (px, -py),
        "f p r c": (px, 0.0),
        "f p r b": (px, py),
        "f g l t": (-hl, -gy),
        "f g l b": (-hl, gy),
        "f g r t": (hl, -gy),
        "f g r b": (hl, gy),
        "f t 0": (0.0, -hw - _OUT),
        "f b 0": (0.0, hw + _OUT),
        "f l 0": (-hl - _OUT, 0.0),
        "f r 0": (hl + _OUT, 0.0),
    }
    for d in (10, 20, 30, 40, 50):
        f[f"f t l {d}"] = (-float(d), -hw - _OUT)
        f[f"f t r {d}"] = (float(d), -hw - _OUT)
        f[f"f b l {d}"] = (-float(d), hw + _OUT)
        f[f"f b r {d}"] = (float(d), hw + _OUT)
    for d in (10, 20, 30):
        f[f"f l t {d}"] = (-hl - _OUT, -float(d))
        f[f"f l b {d}"] = (-hl - _OUT, float(d))
        f[f"f r t {d}"] = (hl + _OUT, -float(d))
        f[f"f r b {d}"] = (hl + _OUT, float(d))
    return f


FLAGS: Final = MappingProxyType(_flags())
"""The 53 flags by canonical short name; with the two goals, the server's 55 landmarks."""

GOALS: Final = MappingProxyType({"g l": (-PITCH_HALF_LENGTH, 0.0), "g r": (PITCH_HALF_LENGTH, 0.0)})

LINES: Final = MappingProxyType(
    {
        # A line is seen at the point where the viewer's line of sight crosses it; these are the
        # constant coordinate of each line (x for l/r, y for t/b).
        "l l": -PITCH_HALF_LENGTH,
        "l r": PITCH_HALF_LENGTH,
        "l t": -PITCH_HALF_WIDTH,
        "l b": PITCH_HALF_WIDTH,
    }
)

NAMED_OBJECTS: Final[tuple[str, ...]] = ("b", *GOALS, *sorted(FLAGS), *LINES)
"""Every object that carries a unique name, in a fixed order: the slots of the case-base index."""
