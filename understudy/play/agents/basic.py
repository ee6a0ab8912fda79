"""Three simple movers whose logs show an obvious pattern: a line, a square, the ball's track."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from understudy.play.agents.base import Perception, locate, turn_to, visible
from understudy.protocol import Command

__all__ = ["ChaseBall", "LineRun", "SquareRun"]


def _waypoints_for(side: str, points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    # `move` takes coordinates in the player's own frame; the route is absolute, so flip it for
    # the right side to keep each team in front of its own goal.
    return points if side == "l" else [(-x, -y) for x, y in points]


@dataclass
class _Route:
    """Run from waypoint to waypoint, turning toward the next when off course."""

    points: list[tuple[float, float]]
    reach: float = 3.0
    index: int = 0
    started: bool = False

    def step(self, p: Perception) -> list[Command]:
        pts = _waypoints_for(p.side, self.points)
        if p.play_mode == "before_kick_off" and not self.started:
            self.started = True
            first = self.points[0]
            return [Command("move", (first[0], first[1]))]
        if not p.new_see:
            return []  # act once per see: a second turn on a stale view would overshoot
        me = locate(p.scene)
        if me is None:
            return [Command("turn", (60.0,))]
        target = pts[self.index % len(pts)]
        if math.hypot(target[0] - me[0], target[1] - me[1]) < self.reach:
            self.index += 1
            target = pts[self.index % len(pts)]
        return [turn_to(target, me, tolerance=15.0, power=80.0)]


@dataclass
class LineRun:
    """Run to one end of a line, turn, run back: (-30, 0) to (30, 0) and back, for ever.

    It acts once per see. Position comes from the flags it sees; it turns when its heading is
    more than 15° off the next end, otherwise dashes at 80. Before kick-off it moves to the
    line's first end.
    """

    name: str = "linerun"
    route: _Route = field(default_factory=lambda: _Route([(-30.0, 0.0), (30.0, 0.0)]))

    def think(self, p: Perception, now_ms: float) -> list[Command]:
        return self.route.step(p)


@dataclass
class SquareRun:
    """Run the corners of a 30 m square centred on (-15, 0), clockwise, for ever."""

    name: str = "squarerun"
    route: _Route = field(
        default_factory=lambda: _Route([(-30.0, -15.0), (0.0, -15.0), (0.0, 15.0), (-30.0, 15.0)])
    )

    def think(self, p: Perception, now_ms: float) -> list[Command]:
        return self.route.step(p)


@dataclass
class ChaseBall:
    """Follow the ball: turn 60° while it is not seen, turn toward it when more than 10° off,
    else dash 100 toward it, once per see. It never kicks; it just stays on the ball.

    Before kick-off it first moves to a spot in its own half, as every player does: a player
    that says nothing until it sees gets nothing through the record proxy, which sends a client
    no more than it heard from it until the client speaks from its own port."""

    name: str = "chaseball"
    placed: bool = False

    def think(self, p: Perception, now_ms: float) -> list[Command]:
        if p.play_mode == "before_kick_off" and not self.placed:
            self.placed = True
            return [Command("move", (-5.0 - 5.0 * p.unum, 0.0))]
        if not p.new_see:
            return []
        ball = visible(p.scene, "b")
        if ball is None:
            return [Command("turn", (60.0,))]
        if abs(ball.direction) > 10.0:
            return [Command("turn", (ball.direction,))]
        return [Command("dash", (100.0,))]
