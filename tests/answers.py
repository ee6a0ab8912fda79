"""A log of a player that answers each see in one datagram, as Pyrus2D does."""

from __future__ import annotations

PYRUS_LIKE = (
    "(init Pyrus (version 18))\n(init l 2 before_kick_off)\n"
    "(see 0 ((b) 1 0))\n"
    "(turn 60.00)(change_view wide)(turn_neck 0.0)(attentionto our 5)(done)\n"
    '(see 1 ((b) 2 0))\n(dash 80)(say "x y")\n'
    "(see 2 ((b) 3 0))\n(kick 50 0)\n"
)
"""A player that answers each see with one datagram, a body command and what goes beside it."""
