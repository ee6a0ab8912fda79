"""One situation seen from either side: a pitch state and its mirror image about the centre."""

from __future__ import annotations

from dataclasses import replace

from understudy.pitch.vision import BallState, PlayerState, Snapshot, see_message

__all__ = ["from_both_sides", "mirror_image", "situation"]


def _turned(a: float) -> float:
    return (a + 360.0) % 360.0 - 180.0  # a + 180, folded into [-180, 180)


def mirror_image(snap: Snapshot) -> Snapshot:
    """The state turned half a circle about the centre spot, every team on the other side."""
    ball = BallState(-snap.ball.x, -snap.ball.y, -snap.ball.vx, -snap.ball.vy)
    players = tuple(
        replace(
            p,
            side="r" if p.side == "l" else "l",
            x=-p.x,
            y=-p.y,
            vx=-p.vx,
            vy=-p.vy,
            body=_turned(p.body),
            pointing=None if p.pointing is None else _turned(p.pointing),
        )
        for p in snap.players
    )
    return Snapshot(snap.time, ball, players)


def situation(
    me: tuple[float, float, float], ball: tuple[float, float], others: list[tuple[float, float]]
) -> Snapshot:
    """Left player 1 of team A at `me` (x, y, body), the ball, and players alternately of A
    (left) and B (right)."""
    players = [PlayerState("l", 1, "A", me[0], me[1], body=me[2])]
    for i, (x, y) in enumerate(others):
        side, team = ("l", "A") if i % 2 == 0 else ("r", "B")
        players.append(PlayerState(side, 2 + i, team, x, y, body=float(17 * i % 360 - 180)))
    return Snapshot(5, BallState(*ball), tuple(players))


def from_both_sides(snap: Snapshot) -> tuple[str, str]:
    """The see texts of left player 1 in `snap` and of the same player (now on the right) in
    its mirror image."""
    return see_message(snap, ("l", 1), 9), see_message(mirror_image(snap), ("r", 1), 9)
