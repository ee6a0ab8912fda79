"""Krislet, the classic Java RoboCup player, rewritten from its behaviour."""

from __future__ import annotations

import random
from dataclasses import dataclass, field

from understudy.play.agents.base import Perception, visible
from understudy.protocol import Command

__all__ = ["Krislet"]


@dataclass
class Krislet:
    """Krislet's brain, one decision every 200 ms on the latest see:

    - before kick-off it moves once to a random spot of its own half;
    - ball not seen: turn 40;
    - ball farther than 1.0: turn by the ball's direction when that is not 0, else
      `dash 10 × distance` (the server clips the power to 100);
    - ball within 1.0: kick 100 toward the opponent goal when it is seen, else turn 40.

    Like the original it acts on its own 200 ms timer, not once per see, so some sees get no
    command; the timer runs on the simulated clock.
    """

    name: str = "krislet"
    period_ms: float = 200.0
    seed: int | None = None
    next_ms: float = 0.0
    moved: bool = False
    rng: random.Random = field(default_factory=random.Random)

    def __post_init__(self) -> None:
        if self.seed is not None:
            self.rng = random.Random(self.seed)

    def think(self, p: Perception, now_ms: float) -> list[Command]:
        out: list[Command] = []
        if not self.moved and p.play_mode == "before_kick_off":
            self.moved = True
            out.append(
                Command("move", (-self.rng.random() * 52.5, 34.0 - self.rng.random() * 68.0))
            )
        if now_ms < self.next_ms or p.scene is None:
            return out
        self.next_ms = now_ms + self.period_ms
        out.append(self.decide(p))
        return out

    def decide(self, p: Perception) -> Command:
        ball = visible(p.scene, "b")
        if ball is None or ball.distance is None:
            return Command("turn", (40.0,))
        if ball.distance > 1.0:
            if ball.direction != 0:
                return Command("turn", (ball.direction,))
            return Command("dash", (10.0 * ball.distance,))
        goal = visible(p.scene, "g r" if p.side == "l" else "g l")
        if goal is None:
            return Command("turn", (40.0,))
        return Command("kick", (100.0, goal.direction))
