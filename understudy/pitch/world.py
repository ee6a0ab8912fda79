"""The simulated match: state, the player commands, the 100 ms physics step and the referee.

Pure: no sockets, no clocks. The server feeds it commands and calls `step()` once a cycle; the
vision reads `snapshot()`. Numbers are the server's (`ServerParams`, the players' `PlayerType`).

Physics per cycle, as rcssserver does it (noise off unless an `rng` is given):

- dash: power clipped to [min_dash_power, max_dash_power], direction to the dash angle range and
  step; stamina pays the power (twice a backward power); acceleration
  `effort * power * dir_rate * dash_power_rate` along body + direction.
- turn: moment clipped to [minmoment, maxmoment] and divided by `1 + inertia_moment * speed`.
- turn_neck: clipped moment, neck kept in [minneckang, maxneckang].
- kick: only with the ball within the kickable area; power clipped; rate
  `kick_power_rate * (1 - 0.25 * dir_diff / 180 - 0.25 * dist / kickable_margin)`; ball
  acceleration capped at ball_accel_max.
- each object: velocity += acceleration, capped at its speed max; position += velocity;
  velocity *= decay.
- stamina, effort and recovery: the server's thresholds; stamina recovers by
  `recovery * stamina_inc_max`, bounded by the stamina capacity.

Simplifications (documented, not hidden): collisions push overlapping bodies apart and multiply
their velocities by -0.1 (the server's factor) but ignore the goal posts; `catch` and `tackle`
are accepted and counted (a tackle shows its `t` flag) but do not move the ball; no offside;
players inside the 9.15 m circle of a set play are pushed out of it once a cycle; there is no
wind and no `player_rand`/`ball_rand`/`kick_rand` noise unless an rng is given (then movement
noise adds ± rand × speed to each velocity axis every cycle, as the server does).

Referee: before_kick_off (time stands still, `move` allowed, nothing moves: a dash costs its
stamina only, as in rcssserver), kick_off_l/r, play_on at the
first kick, goal_l_N/goal_r_N followed by a 50-cycle pause with time stopped and the conceding
side's kick-off, kick_in / goal_kick / corner_kick when the ball leaves the field, drop_ball
when a set play is not taken within drop_ball_time cycles, half_time, time_over.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from dataclasses import dataclass, field
from typing import Final

from understudy.pitch.params import PlayerParams, PlayerType, ServerParams, hetero_player_types
from understudy.pitch.vision import BallState, PlayerState, Snapshot, ViewMode
from understudy.protocol import BODY_KINDS, Command
from understudy.soccer.angles import norm_deg
from understudy.soccer.field import GOAL_WIDTH, PITCH_HALF_LENGTH, PITCH_HALF_WIDTH, PITCH_MARGIN

__all__ = ["AFTER_GOAL_CYCLES", "NEAR_BALL", "Body", "CommandRefused", "World"]

AFTER_GOAL_CYCLES: Final = 50
NEAR_BALL: Final = 1.0
"""Metres: a player this close to the ball (centre to centre) after a cycle of play_on counts in
its `near_ball_cycles`, the pitch summary's share of play near the ball."""
_MAX_PLAYERS: Final = 11
_SET_PLAYS: Final = ("kick_off", "kick_in", "corner_kick", "goal_kick", "free_kick")


class CommandRefused(Exception):
    """A command the server answers with `(error REASON)`."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


KICK_OFF_CLEAR_DISTANCE: Final = 9.15  # rcssserver's: the centre circle's radius


@dataclass
class Body:
    """One player on the pitch: its identity, body state, stamina and command counters."""

    side: str
    unum: int
    team: str
    version: float
    goalie: bool
    type: PlayerType
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    body: float = 0.0  # degrees, server convention
    neck: float = 0.0  # degrees relative to the body
    stamina: float = 8000.0
    effort: float = 1.0
    recovery: float = 1.0
    capacity: float = 130600.0
    view: ViewMode = field(default_factory=ViewMode)
    counts: Counter[str] = field(default_factory=Counter)
    pending: list[Command] = field(default_factory=list)
    pointing: float | None = None
    focus: tuple[str, int] | None = None  # the player its attentionto listens to: side, unum
    kicked: bool = False
    tackle_cycles: int = 0
    collided: set[str] = field(default_factory=set)
    heard: list[str] = field(default_factory=list)  # the (hear ...) messages of this cycle
    hear_next: list[str] = field(default_factory=list)  # said in this step, for the next
    play_cycles: int = 0  # cycles of play_on this player was on the pitch
    near_ball_cycles: int = 0  # of those, the ones it ended within NEAR_BALL of the ball
    ball_distance_sum: float = 0.0  # its distance to the ball summed over those cycles
    ball_kicks: int = 0  # kicks that reached the ball (a kick out of reach does nothing)

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)

    def state(self) -> PlayerState:
        action = "t" if self.tackle_cycles > 0 else ("k" if self.kicked else None)
        return PlayerState(
            self.side,
            self.unum,
            self.team,
            self.x,
            self.y,
            self.vx,
            self.vy,
            self.body,
            self.neck,
            self.goalie,
            self.pointing,
            action,
        )


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


@dataclass
class World:
    """The whole match state. `half_cycles` is the length of a half (half_time * 10)."""

    params: ServerParams = field(default_factory=ServerParams)
    player_params: PlayerParams = field(default_factory=PlayerParams)
    rng: random.Random | None = None
    time: int = 0
    play_mode: str = "before_kick_off"
    score: dict[str, int] = field(default_factory=lambda: {"l": 0, "r": 0})
    teams: dict[str, str | None] = field(default_factory=lambda: {"l": None, "r": None})
    players: dict[tuple[str, int], Body] = field(default_factory=dict)
    ball: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])
    events: list[str] = field(default_factory=list)
    # the referee's messages of the last step with their time: a change the step made (goal,
    # ball out, drop ball, half time) has the new cycle's, one a command made (a set play
    # taken) the cycle it was sent in, as rcssserver stamps them
    referee: list[tuple[int, str]] = field(default_factory=list)
    errors: Counter[tuple[str, int]] = field(default_factory=Counter)
    finished: bool = False
    cycles: int = 0
    expected_players: int | None = None  # no kick-off before this many have connected

    def __post_init__(self) -> None:
        self.types = hetero_player_types(self.params, self.player_params)
        self.half_cycles = self.params.half_time_cycles
        self._ball_accel = [0.0, 0.0]
        self._last_touch: str | None = None
        self._mode_since = 0  # cycle count when the current play mode began
        self._pause = 0  # cycles left in a stopped-clock pause (after a goal)
        self._after_pause: str | None = None
        self._kick_off_side = "l"
        self._second_half = False
        self._types_assigned = False
        self._waiting = 0  # cycles spent before a kick-off with both teams present
        # where the referee puts a player back in its own half: the noise's rng where there is
        # one, else a fixed one, so that a match without noise stays reproducible
        self._place_rng = self.rng if self.rng is not None else random.Random(0)

    # -- connection -------------------------------------------------------------------------

    def add_player(self, team: str, version: float, goalie: bool = False) -> Body:
        """A new player for `team`; CommandRefused('no_more_team_or_player') when full."""
        side = next((s for s in ("l", "r") if self.teams[s] == team), None)
        if side is None:
            side = next((s for s in ("l", "r") if self.teams[s] is None), None)
            if side is None:
                raise CommandRefused("no_more_team_or_player")
            self.teams[side] = team
        used = {u for (s, u) in self.players if s == side}
        unum = next((u for u in range(1, _MAX_PLAYERS + 1) if u not in used), None)
        if unum is None:
            raise CommandRefused("no_more_team_or_player")
        sp = self.params
        sign = -1.0 if side == "l" else 1.0
        b = Body(
            side,
            unum,
            team,
            version,
            goalie,
            self.types[0],
            sign * 3.0 * unum,
            -37.0,
            stamina=sp.num("stamina_max"),
            capacity=sp.num("stamina_capacity"),
        )
        self.players[(side, unum)] = b
        self._waiting = 0
        return b

    def reconnect(self, team: str, unum: int) -> Body:
        side = next((s for s in ("l", "r") if self.teams[s] == team), None)
        if side is None or (side, unum) not in self.players:
            raise CommandRefused("reconnect")
        return self.players[(side, unum)]

    def remove_player(self, side: str, unum: int) -> None:
        self.players.pop((side, unum), None)

    # -- commands ---------------------------------------------------------------------------

    def command(self, body: Body, cmd: Command) -> None:
        """Queue or apply one command; CommandRefused for what the server refuses."""
        kind = cmd.kind
        if kind in BODY_KINDS:
            if any(c.kind in BODY_KINDS for c in body.pending):
                return  # the server executes one body command per cycle, the first
            if kind == "move" and not self._move_allowed(body):
                return
            body.pending.append(cmd)
        elif kind in ("turn_neck", "change_view", "say", "pointto", "attentionto"):
            if any(c.kind == kind for c in body.pending):
                return
            if kind == "change_view":
                self._change_view(body, cmd)
                return
            if kind == "attentionto":
                self._attention_to(body, cmd)
                return
            body.pending.append(cmd)
        elif kind in ("init", "reconnect"):
            raise CommandRefused("already_connected" if kind == "init" else "reconnect")

    def _move_allowed(self, body: Body) -> bool:
        return self.play_mode == "before_kick_off" or self.play_mode.startswith("goal_")

    def _change_view(self, body: Body, cmd: Command) -> None:
        words = [str(a) for a in cmd.args]
        width = words[0]
        quality = words[1] if len(words) > 1 else body.view.quality
        if width not in ("narrow", "normal", "wide") or quality not in ("high", "low"):
            raise CommandRefused("illegal_command_form")
        body.view = ViewMode(width, quality)
        body.counts["change_view"] += 1

    def _attention_to(self, body: Body, cmd: Command) -> None:
        # rcssserver (Player::attentionto): at once; `off` always counts, a target only when
        # it names a player in the match other than the speaker (a side with no team, a number
        # beyond its team's size or nobody there is ignored, uncounted)
        words = [str(a) for a in cmd.args]
        if words == ["off"]:
            body.focus = None
            body.counts["attentionto"] += 1
            return
        if len(words) != 2 or not isinstance(cmd.args[1], float):
            return
        team, unum = words[0], int(cmd.args[1])
        other = "r" if body.side == "l" else "l"
        sides = {"our": body.side, "opp": other, "l": "l", "left": "l", "r": "r", "right": "r"}
        side = sides.get(team) or next((s for s, t in self.teams.items() if t == team), None)
        if side is None or self.teams[side] is None:
            return
        size = sum(1 for s, _ in self.players if s == side)
        if not 1 <= unum <= size or (side, unum) == (body.side, body.unum):
            return
        if (side, unum) in self.players:
            body.focus = (side, unum)
            body.counts["attentionto"] += 1

    # -- the cycle --------------------------------------------------------------------------

    def step(self) -> None:
        """Advance one cycle: execute the queued commands, move everything, referee."""
        self.events = []
        self.referee = []
        for b in self.players.values():
            b.kicked = False
            b.collided = set()
            b.heard = []
        for b in list(self.players.values()):
            for cmd in b.pending:
                self._execute(b, cmd)
            b.pending = []
        if self.play_mode == "before_kick_off":
            self._hold_still()
        else:
            self._move_objects()
            self._collide()
        in_play = self.play_mode == "play_on"
        for b in self.players.values():
            if in_play:
                d = math.hypot(self.ball[0] - b.x, self.ball[1] - b.y)
                b.play_cycles += 1
                b.near_ball_cycles += d <= NEAR_BALL
                b.ball_distance_sum += d
            self._update_stamina(b)
            if b.tackle_cycles > 0:
                b.tackle_cycles -= 1
        self.cycles += 1
        self._referee()
        # from protocol 8 rcssserver keeps what was said for the next cycle, stamped with it
        for b in self.players.values():
            b.heard += [f"(hear {self.time} {h}" for h in b.hear_next]
            b.hear_next = []

    def _execute(self, b: Body, cmd: Command) -> None:
        sp = self.params
        n = cmd.numbers
        kind = cmd.kind
        b.counts[kind] += 1
        if kind == "dash":
            self._dash(b, n[0], n[1] if len(n) > 1 else 0.0)
        elif kind == "turn":
            moment = _clip(n[0], sp.num("minmoment"), sp.num("maxmoment"))
            if self.rng is not None:
                moment *= 1.0 + self.rng.uniform(-sp.num("player_rand"), sp.num("player_rand"))
            b.body = norm_deg(b.body + moment / (1.0 + b.type.inertia_moment * b.speed))
        elif kind == "turn_neck":
            moment = _clip(n[0], sp.num("minneckmoment"), sp.num("maxneckmoment"))
            b.neck = _clip(b.neck + moment, sp.num("minneckang"), sp.num("maxneckang"))
        elif kind == "kick":
            self._kick(b, n[0], n[1])
        elif kind == "move":
            sign = 1.0 if b.side == "l" else -1.0
            b.x = _clip(sign * n[0], -PITCH_HALF_LENGTH - 10, PITCH_HALF_LENGTH + 10)
            b.y = _clip(sign * n[1], -PITCH_HALF_WIDTH - 10, PITCH_HALF_WIDTH + 10)
            b.vx = b.vy = b.ax = b.ay = 0.0
        elif kind == "tackle":
            b.tackle_cycles = int(sp.num("tackle_cycles"))
        elif kind == "say":
            self._say(b, str(cmd.args[0]))
        elif kind == "pointto":
            if cmd.args and cmd.args[0] == "off":
                b.pointing = None
            elif len(n) == 2:
                b.pointing = norm_deg(b.body + b.neck + n[1])

    def _dash(self, b: Body, power: float, direction: float) -> None:
        sp = self.params
        power = _clip(power, sp.num("min_dash_power"), sp.num("max_dash_power"))
        direction = _clip(direction, sp.num("min_dash_angle"), sp.num("max_dash_angle"))
        step = sp.num("dash_angle_step")
        if step > 0:
            direction = step * round(direction / step)
        need = power if power >= 0 else -2.0 * power
        available = b.stamina + b.type.extra_stamina
        if need > available:
            power = available if power >= 0 else -available / 2.0
            need = available
        b.stamina = max(0.0, b.stamina - need)
        a = abs(direction)
        back, side_rate = sp.num("back_dash_rate"), sp.num("side_dash_rate")
        if a > 90.0:
            rate = back - (back - side_rate) * (1.0 - (a - 90.0) / 90.0)
        else:
            rate = side_rate + (1.0 - side_rate) * (1.0 - a / 90.0)
        eff = b.effort * power * rate * b.type.dash_power_rate
        th = math.radians(b.body + direction)
        b.ax += eff * math.cos(th)
        b.ay += eff * math.sin(th)

    def _kick(self, b: Body, power: float, direction: float) -> None:
        sp = self.params
        bx, by = self.ball[0] - b.x, self.ball[1] - b.y
        dist = math.hypot(bx, by)
        if dist > b.type.kickable_area(sp.num("ball_size")):
            return  # the server counts the kick and does nothing
        power = _clip(power, sp.num("minpower"), sp.num("maxpower"))
        direction = _clip(direction, sp.num("minmoment"), sp.num("maxmoment"))
        dir_diff = abs(norm_deg(math.degrees(math.atan2(by, bx)) - b.body))
        dist_ball = dist - b.type.player_size - sp.num("ball_size")
        rate = b.type.kick_power_rate * (
            1.0 - 0.25 * dir_diff / 180.0 - 0.25 * dist_ball / b.type.kickable_margin
        )
        accel = min(rate * power, sp.num("ball_accel_max"))
        th = math.radians(b.body + direction)
        self._ball_accel[0] += accel * math.cos(th)
        self._ball_accel[1] += accel * math.sin(th)
        b.kicked = True
        b.ball_kicks += 1
        self._last_touch = b.side
        if any(self.play_mode.startswith(s) for s in _SET_PLAYS):
            self._set_mode("play_on")  # the set play is taken

    def _say(self, b: Body, message: str) -> None:
        # rcssserver: below protocol 8 a say is heard at once, stamped with the cycle it was
        # sent in; from 8 in the next cycle, stamped with it, the speaker's own included
        cut = self.params.num("audio_cut_dist")
        for o in self.players.values():
            if o is b:
                self._hear(o, f"self {message})")
                continue
            if math.hypot(o.x - b.x, o.y - b.y) > cut:
                continue
            d = round(norm_deg(math.degrees(math.atan2(b.y - o.y, b.x - o.x)) - o.body - o.neck))
            if o.version >= 8:
                who = "our" if o.side == b.side else "opp"
                self._hear(
                    o, f"{d} {who} {b.unum} {message})" if who == "our" else f"{d} {who} {message})"
                )
            else:
                self._hear(o, f"{d} {message})")

    def _hear(self, o: Body, rest: str) -> None:
        if o.version >= 8:
            o.hear_next.append(rest)
        else:
            o.heard.append(f"(hear {self.time} {rest}")

    def _move_objects(self) -> None:
        sp = self.params
        rng = self.rng
        prand = sp.num("player_rand")
        for b in self.players.values():
            b.vx += b.ax
            b.vy += b.ay
            if rng is not None:
                # the server's movement noise: each axis ± rand × speed, after acceleration
                r = prand * math.hypot(b.vx, b.vy)
                b.vx += rng.uniform(-r, r)
                b.vy += rng.uniform(-r, r)
            v = b.speed
            if v > b.type.player_speed_max:
                b.vx *= b.type.player_speed_max / v
                b.vy *= b.type.player_speed_max / v
            b.x += b.vx
            b.y += b.vy
            b.vx *= b.type.player_decay
            b.vy *= b.type.player_decay
            b.ax = b.ay = 0.0
        bx, by, vx, vy = self.ball
        vx += self._ball_accel[0]
        vy += self._ball_accel[1]
        self._ball_accel = [0.0, 0.0]
        if rng is not None:
            r = sp.num("ball_rand") * math.hypot(vx, vy)
            vx += rng.uniform(-r, r)
            vy += rng.uniform(-r, r)
        v = math.hypot(vx, vy)
        vmax = sp.num("ball_speed_max")
        if v > vmax:
            vx, vy = vx * vmax / v, vy * vmax / v
        bx += vx
        by += vy
        decay = sp.num("ball_decay")
        self.ball = [bx, by, vx * decay, vy * decay]

    def _hold_still(self) -> None:
        # rcssserver before a kick-off (turnMovableObjects): turns and moves take effect and a
        # dash costs its stamina, but nothing moves: velocities and accelerations are zeroed
        for b in self.players.values():
            b.vx = b.vy = b.ax = b.ay = 0.0
        self.ball[2] = self.ball[3] = 0.0
        self._ball_accel = [0.0, 0.0]

    def _collide(self) -> None:
        bs = self.params.num("ball_size")
        bodies = list(self.players.values())
        for b in bodies:
            dx, dy = self.ball[0] - b.x, self.ball[1] - b.y
            d = math.hypot(dx, dy)
            r = b.type.player_size + bs
            if d < r:
                if d == 0.0:
                    dx, dy, d = 1.0, 0.0, 1.0
                self.ball[0] = b.x + dx / d * r
                self.ball[1] = b.y + dy / d * r
                self.ball[2] *= -0.1
                self.ball[3] *= -0.1
                b.vx *= -0.1
                b.vy *= -0.1
                b.collided.add("ball")
        for i, a in enumerate(bodies):
            for b in bodies[i + 1 :]:
                dx, dy = b.x - a.x, b.y - a.y
                d = math.hypot(dx, dy)
                r = a.type.player_size + b.type.player_size
                if d < r:
                    if d == 0.0:
                        dx, dy, d = 0.0, 1.0, 1.0
                    push = (r - d) / 2.0
                    a.x -= dx / d * push
                    a.y -= dy / d * push
                    b.x += dx / d * push
                    b.y += dy / d * push
                    for o in (a, b):
                        o.vx *= -0.1
                        o.vy *= -0.1
                        o.collided.add("player")

    def _update_stamina(self, b: Body) -> None:
        sp = self.params
        smax = sp.num("stamina_max")
        if b.stamina <= sp.num("recover_dec_thr") * smax:
            b.recovery = max(sp.num("recover_min"), b.recovery - sp.num("recover_dec"))
        if b.stamina <= sp.num("effort_dec_thr") * smax:
            b.effort = max(b.type.effort_min, b.effort - sp.num("effort_dec"))
        if b.stamina >= sp.num("effort_inc_thr") * smax:
            b.effort = min(b.type.effort_max, b.effort + sp.num("effort_inc"))
        inc = min(b.recovery * b.type.stamina_inc_max, smax - b.stamina)
        if b.capacity >= 0.0:
            inc = min(inc, b.capacity)
            b.capacity = max(0.0, b.capacity - inc)
        b.stamina += max(0.0, inc)

    # -- referee ----------------------------------------------------------------------------

    def kick_off(self) -> None:
        """Start the match (or the second half): the referee's kick-off."""
        if self.play_mode != "before_kick_off" or self.finished:
            return
        if not self._types_assigned:
            self._assign_types()
        self._reset_ball()
        self._set_mode(f"kick_off_{self._kick_off_side}")

    def _assign_types(self) -> None:
        # rcssserver hands out its heterogeneous types at the first kick-off: one per type,
        # player k getting type k - 1 (the goalie, number 1, keeps the default type).
        self._types_assigned = True
        for b in self.players.values():
            if 1 < b.unum <= len(self.types):
                b.type = self.types[b.unum - 1]
                self.events.append(f"change_player_type {b.side} {b.unum} {b.type.id}")

    def _set_mode(self, mode: str) -> None:
        self.play_mode = mode
        self._mode_since = self.cycles
        self.events.append(mode)
        self.referee.append((self.time, mode))

    def _reset_ball(self, x: float = 0.0, y: float = 0.0) -> None:
        self.ball = [x, y, 0.0, 0.0]
        self._ball_accel = [0.0, 0.0]

    def _referee(self) -> None:
        if self.finished:
            return
        if self._pause > 0:
            self._pause -= 1
            return
        if self._after_pause is not None:
            # rcssserver: AFTER_GOAL_CYCLES stalled steps after the goal's, then the kick-off,
            # stamped with the stalled time, and the clock moves on in the same step: the
            # players' next sense_body is a cycle later, not one more at the stalled time
            mode, self._after_pause = self._after_pause, None
            self._reset_ball()
            self._set_mode(mode)
            self._place_in_own_halves()
        before = self.play_mode == "before_kick_off" or self.play_mode.startswith("kick_off_")
        if before and self.params.num("use_offside") and self.params.num("forbid_kick_off_offside"):
            self._place_in_own_halves()  # rcssserver's OffsideRef, every such step
        if self.play_mode == "before_kick_off":
            self._maybe_kick_off()
            return
        self.time += 1
        if self.play_mode != "play_on":
            self._keep_distance()
            self._place_in_field()
            if self.cycles - self._mode_since >= int(self.params.num("drop_ball_time")):
                self.events.append("drop_ball")
                self.referee.append((self.time, "drop_ball"))
                self._set_mode("play_on")
        self._check_ball()
        if self.time >= self.half_cycles and not self._second_half:
            # rcssserver (callHalfTime): half_time and before_kick_off in the same step, then
            # kick_off_wait cycles, the clock stopped, before the second half's kick-off
            self._second_half = True
            self._set_mode("half_time")
            self._kick_off_side = "r"
            self._reset_ball()
            self._set_mode("before_kick_off")
            self._place_in_own_halves()
            self._waiting = 0
        elif self.time >= 2 * self.half_cycles:
            # rcssserver announces the end as time_up, then the mode time_over (both in its
            # .rcl and to the players; its .rcg has only the mode)
            self.referee.append((self.time, "time_up"))
            self._set_mode("time_over")
            self.finished = True

    def _maybe_kick_off(self) -> None:
        if self.teams["l"] is None or self.teams["r"] is None:
            self._waiting = 0
            return
        self._waiting += 1
        # kick_off_wait cycles after the last player joined (and, when a number of players is
        # expected, once all of them are in) leave time for the `move`s before kick-off
        expected = self.expected_players
        if expected is not None and len(self.players) < expected and not self._second_half:
            return
        if self._waiting >= int(self.params.num("kick_off_wait")):
            self.kick_off()

    def _place_in_own_halves(self) -> None:
        # rcssserver (Referee::placePlayersInTheirField), at half time, at the kick-off after a
        # goal and on every step before a kick-off: a player in the other half goes back to
        # its own, to the centre line at a kick-off when kick-off offside is forbidden, else to
        # a random spot of its half; one of the side not kicking off inside the centre circle
        # goes to its edge
        line = self.play_mode.startswith("kick_off_") and bool(
            self.params.num("forbid_kick_off_offside")
        )
        kicker = self.play_mode.rsplit("_", 1)[-1] if line else self._kick_off_side
        hl, hw = PITCH_HALF_LENGTH, PITCH_HALF_WIDTH
        for b in self.players.values():
            sign = -1.0 if b.side == "l" else 1.0
            if b.x * sign < 0:
                size = b.type.player_size
                if line:
                    b.x = sign * size
                else:
                    b.x = sign * self._place_rng.uniform(0.0, hl)
                    b.y = self._place_rng.uniform(-hw, hw)
            if b.side != kicker:
                r = KICK_OFF_CLEAR_DISTANCE + b.type.player_size
                d = math.hypot(b.x, b.y)
                if d < r:
                    if d == 0.0:
                        b.x, b.y, d = sign, 0.0, 1.0
                    b.x, b.y = b.x / d * r, b.y / d * r

    def _place_in_field(self) -> None:
        # rcssserver (Stadium::placePlayersInField, from FreeKickRef every step of a set piece
        # and at a drop ball): a player more than the margin past a line goes to that edge. In
        # play a player may run as far off as it likes (imitators of Pyrus2D saw landmarks
        # 150-200 m off, which Pyrus2D's own distance table, up to 151 m, dies of)
        hl, hw = PITCH_HALF_LENGTH + PITCH_MARGIN, PITCH_HALF_WIDTH + PITCH_MARGIN
        for b in self.players.values():
            b.x, b.y = _clip(b.x, -hl, hl), _clip(b.y, -hw, hw)

    def _keep_distance(self) -> None:
        side = self.play_mode.rsplit("_", 1)[-1]
        if side not in ("l", "r"):
            return
        r = self.params.num("offside_kick_margin")
        bx, by = self.ball[0], self.ball[1]
        for b in self.players.values():
            if b.side == side:
                continue
            dx, dy = b.x - bx, b.y - by
            d = math.hypot(dx, dy)
            if d < r:
                if d == 0.0:
                    dx, dy, d = (-1.0 if side == "r" else 1.0), 0.0, 1.0
                b.x, b.y = bx + dx / d * r, by + dy / d * r

    def _check_ball(self) -> None:
        bx, by = self.ball[0], self.ball[1]
        bs = self.params.num("ball_size")
        hl, hw = PITCH_HALF_LENGTH, PITCH_HALF_WIDTH
        if abs(bx) > hl + bs and abs(by) < GOAL_WIDTH / 2:
            scorer = "l" if bx > 0 else "r"
            self.score[scorer] += 1
            self._set_mode(f"goal_{scorer}_{self.score[scorer]}")
            self._pause = AFTER_GOAL_CYCLES
            self._after_pause = f"kick_off_{'r' if scorer == 'l' else 'l'}"
            # rcssserver (checkGoal: placeBall at the ball's own position) stops the ball where
            # it crossed, in the goal, for the pause; the kick-off puts it on the centre spot
            self._reset_ball(bx, by)
            return
        if self.play_mode != "play_on":
            return
        last = self._last_touch or "l"
        other = "r" if last == "l" else "l"
        if abs(by) > hw + bs:
            x = _clip(bx, -hl, hl)
            self._reset_ball(x, math.copysign(hw, by))
            self._set_mode(f"kick_in_{other}")
        elif abs(bx) > hl + bs:
            defender = "l" if bx < 0 else "r"
            if last != defender:
                gx = math.copysign(hl - 5.5, bx)
                self._reset_ball(gx, math.copysign(GOAL_WIDTH / 2 + 2.0, by))
                self._set_mode(f"goal_kick_{defender}")
            else:
                m = self.params.num("ckick_margin")
                self._reset_ball(math.copysign(hl - m, bx), math.copysign(hw - m, by))
                self._set_mode(f"corner_kick_{other}")

    # -- views ------------------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        bx, by, vx, vy = self.ball
        return Snapshot(
            self.time, BallState(bx, by, vx, vy), tuple(b.state() for b in self.players.values())
        )
