"""Play modes: which of them are the match under way.

Before the kick-off the match waits: for the players to join, and at half time for
`kick_off_wait` cycles. A synch-mode server steps through those cycles as fast as its clients
answer, so a team that answers faster spends more of them waiting. A player's commands there
say how long it waited, not how it plays: match figures count the commands of the other modes
(the stalled steps after a goal included, whose number the rules fix).

>>> under_way("before_kick_off"), under_way("kick_off_l"), under_way("goal_r_1")
(False, True, True)
"""

from __future__ import annotations

from typing import Final

__all__ = ["NOT_UNDER_WAY", "under_way"]

NOT_UNDER_WAY: Final = frozenset({"before_kick_off", "half_time", "time_over"})


def under_way(mode: str) -> bool:
    """Whether the match is under way in play mode `mode` (see the module)."""
    return mode not in NOT_UNDER_WAY
