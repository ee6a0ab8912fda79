"""A two-role team (the paper's NewKrislet "AntiSimpleton" idea): one attacker, the rest defend."""

from __future__ import annotations

import math
from dataclasses import dataclass

from understudy.play.agents.base import Perception, locate, turn_to, visible
from understudy.protocol import Command

__all__ = ["TwoRoleTeam"]

_HOMES = [
    (-35.0, -12.0),
    (-35.0, 12.0),
    (-25.0, 0.0),
    (-40.0, 0.0),
    (-30.0, -24.0),
    (-30.0, 24.0),
    (-20.0, -12.0),
    (-20.0, 12.0),
    (-45.0, -8.0),
    (-45.0, 8.0),
]


@dataclass
class TwoRoleTeam:
    """Player 1 attacks, every other number defends; a small state machine each.

    - Attacker: states `wait` and `attack`. It waits a few metres behind the half-way line,
      turning to keep the ball in view, until a defender passes (it hears `pass` from a
      teammate) or the ball comes within 15 m; then it chases the ball and kicks it at the
      opponent goal (kick 100), or turns to find the goal. It goes back to waiting when the ball
      is more than 35 m away.
    - Defender: states `home` and `clear`. It stands at its home spot in its own half; when the
      ball comes within 12 m of home it runs to it and clears it forward (kick 100 toward the
      opponent goal, or straight ahead when the goal is not seen) and says `pass`; it returns
      home when the ball is more than 20 m from home.
    """

    name: str = "team"
    state: str = ""
    moved: bool = False

    def home(self, p: Perception) -> tuple[float, float]:
        if p.unum == 1:
            x, y = -5.0, 0.0
        else:
            x, y = _HOMES[(p.unum - 2) % len(_HOMES)]
        return (x, y) if p.side == "l" else (-x, -y)

    def think(self, p: Perception, now_ms: float) -> list[Command]:
        if not self.moved and p.play_mode == "before_kick_off":
            self.moved = True
            hx, hy = self.home(p)
            own = (hx, hy) if p.side == "l" else (-hx, -hy)
            return [Command("move", own)]
        if not p.new_see:
            return []  # one decision per see
        if p.unum == 1:
            return self._attacker(p)
        return self._defender(p)

    def _kick_or_chase(self, p: Perception) -> Command:
        ball = visible(p.scene, "b")
        assert ball is not None and ball.distance is not None
        if ball.distance > 0.9:
            if abs(ball.direction) > 8:
                return Command("turn", (ball.direction,))
            return Command("dash", (min(100.0, 20.0 * ball.distance + 30.0),))
        goal = visible(p.scene, "g r" if p.side == "l" else "g l")
        return Command("kick", (100.0, goal.direction if goal is not None else 0.0))

    def _attacker(self, p: Perception) -> list[Command]:
        self.state = self.state or "wait"
        ball = visible(p.scene, "b")
        passed = any(s == "our" and "pass" in m for s, m in p.heard)
        if ball is None:
            return [Command("turn", (40.0,))]
        assert ball.distance is not None
        if self.state == "wait" and (passed or ball.distance < 15.0):
            self.state = "attack"
        elif self.state == "attack" and ball.distance > 35.0:
            self.state = "wait"
        if self.state == "attack":
            return [self._kick_or_chase(p)]
        return self._hold(p, ball.direction)

    def _hold(self, p: Perception, ball_dir: float) -> list[Command]:
        me = locate(p.scene)
        home = self.home(p)
        if me is not None and math.hypot(home[0] - me[0], home[1] - me[1]) > 2.0:
            return [turn_to(home, me, tolerance=15.0, power=70.0)]
        if abs(ball_dir) > 20:
            return [Command("turn", (ball_dir,))]
        return []

    def _defender(self, p: Perception) -> list[Command]:
        self.state = self.state or "home"
        ball = visible(p.scene, "b")
        me = locate(p.scene)
        if ball is None or ball.distance is None:
            return [Command("turn", (40.0,))]
        home = self.home(p)
        if me is not None:
            r = math.radians(me[2] + ball.direction)
            bx, by = me[0] + ball.distance * math.cos(r), me[1] + ball.distance * math.sin(r)
            from_home = math.hypot(bx - home[0], by - home[1])
        else:
            from_home = ball.distance
        if self.state == "home" and from_home < 12.0:
            self.state = "clear"
        elif self.state == "clear" and from_home > 20.0:
            self.state = "home"
        if self.state == "clear":
            cmd = self._kick_or_chase(p)
            if cmd.kind == "kick":
                return [cmd, Command("say", ("pass",))]
            return [cmd]
        return self._hold(p, ball.direction)
