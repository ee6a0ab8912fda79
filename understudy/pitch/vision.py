"""Vision as rcssserver computes it: a world state in, one player's exact `see` message out.

Pure and reusable on its own: the pitch calls it every see cycle, and the same function rebuilds
what a player saw from a recorded game state (an `.rcg` frame). With `rng=None` it is
deterministic; the server's random choices (whether a far object's velocity or a far player's
team and number are told) are then made at the middle of their probability ramp.

The rules, per object in the server's order (landmarks, ball, players, lines):

- Angles are the server's: 0 along +x, growing towards +y (the bottom touch line). An object's
  direction is its bearing minus the viewer's body and neck angles, rounded to whole degrees.
- Inside the view cone (`|dir| < view_angle / 2`) an object is seen with a quantised distance,
  `Quantize(exp(Quantize(log(d), q)), 0.1)` with `q = quantize_step` for movable objects and
  `quantize_step_l` for landmarks. Nearer than the "far" length an object also gets its distance
  and direction change (relative velocity); a player also its body and head direction, its team
  and uniform number; each is lost on a ramp between the far and too-far lengths.
- Outside the cone, an object within `visible_distance` is felt: capital name, distance, direction.
- A line is seen where the viewer's line of sight crosses it (at most one from inside the field).

>>> snap = Snapshot(0, BallState(0.0, 0.0), (PlayerState('l', 1, 'A', -10.0, 0.0),))
>>> see_message(snap, ('l', 1), 9).split(' ((b)')[1]
' 10 0 0 0) ((l r) 62.8 90))'
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from understudy.soccer.field import FLAGS, GOALS, PITCH_HALF_LENGTH, PITCH_HALF_WIDTH

__all__ = [
    "LANDMARKS",
    "BallState",
    "PlayerState",
    "Snapshot",
    "ViewMode",
    "VisionParams",
    "quantize",
    "quantize_distance",
    "see_message",
    "view_angle",
]

_EPS: Final = 1e-10


def _landmark_order() -> tuple[tuple[str, tuple[float, float]], ...]:
    # The server lists its 55 landmarks in this fixed order (checked against 100,000 real sees).
    names = [
        "f c",
        "f c t",
        "f c b",
        "f r t",
        "f r b",
        "f l t",
        "f l b",
        "f g r b",
        "g r",
        "f g r t",
        "f g l b",
        "g l",
        "f g l t",
        "f p r b",
        "f p r c",
        "f p r t",
        "f p l b",
        "f p l c",
        "f p l t",
    ]
    for edge in ("t", "b"):
        names.append(f"f {edge} 0")
        names += [f"f {edge} {side} {d}" for side in ("r", "l") for d in (10, 20, 30, 40, 50)]
    for side in ("r", "l"):
        names.append(f"f {side} 0")
        names += [f"f {side} {edge} {d}" for edge in ("t", "b") for d in (10, 20, 30)]
    table = {**FLAGS, **GOALS}
    return tuple((n, table[n]) for n in names)


LANDMARKS: Final = _landmark_order()
"""The 53 flags and 2 goals, in the order the server sends them."""


@dataclass(frozen=True, slots=True)
class BallState:
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0


@dataclass(frozen=True, slots=True)
class PlayerState:
    """A player as the vision needs it; angles in degrees, `neck` relative to `body`.

    `pointing` is the absolute direction the arm points to (None when not pointing); `action` is
    `"k"` when the player kicked in the last cycle and `"t"` while it tackles.
    """

    side: str
    unum: int
    team: str
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    body: float = 0.0
    neck: float = 0.0
    goalie: bool = False
    pointing: float | None = None
    action: str | None = None


@dataclass(frozen=True, slots=True)
class Snapshot:
    """The state the vision reads: simulator time, the ball and every player on the field."""

    time: int
    ball: BallState
    players: tuple[PlayerState, ...]

    def player(self, side: str, unum: int) -> PlayerState:
        for p in self.players:
            if p.side == side and p.unum == unum:
                return p
        raise KeyError(f"no player {side} {unum}")


@dataclass(frozen=True, slots=True)
class ViewMode:
    width: str = "normal"  # narrow | normal | wide
    quality: str = "high"  # high | low


@dataclass(frozen=True, slots=True)
class VisionParams:
    """The constants the vision uses (server_param and the viewer's player_type)."""

    quantize_step: float = 0.1
    quantize_step_l: float = 0.01
    visible_angle: float = 90.0
    visible_distance: float = 3.0
    unum_far_length: float = 20.0
    unum_too_far_length: float = 40.0
    team_far_length: float = 40.0
    team_too_far_length: float = 60.0
    flag_chg_far_length: float = 20.0
    flag_chg_too_far_length: float = 40.0
    ball_vel_far_length: float = 20.0
    ball_vel_too_far_length: float = 40.0
    dir_quantize_step: float = 0.1

    @classmethod
    def for_version(
        cls,
        version: int,
        *,
        quantize_step: float = 0.1,
        quantize_step_l: float = 0.01,
        visible_angle: float = 90.0,
        visible_distance: float = 3.0,
    ) -> VisionParams:
        """The server's values for a client of `version`.

        From protocol 18 the server tells team names at every distance on the field (its
        player_type announces team_far_length = the field's diagonal); older clients keep the
        classic 40 m / 60 m ramp.
        """
        diag = math.hypot(2 * PITCH_HALF_LENGTH, 2 * PITCH_HALF_WIDTH)
        far, too_far = (diag, diag) if version >= 18 else (40.0, 60.0)
        return cls(
            quantize_step=quantize_step,
            quantize_step_l=quantize_step_l,
            visible_angle=visible_angle,
            visible_distance=visible_distance,
            team_far_length=far,
            team_too_far_length=too_far,
        )


def view_angle(width: str, version: int, visible_angle: float = 90.0) -> float:
    """The full view cone in degrees: narrow/normal/wide, 120° normal in synch see (v18+)."""
    if version >= 18:
        return {"narrow": 60.0, "normal": 120.0, "wide": 180.0}[width]
    return {"narrow": 0.5, "normal": 1.0, "wide": 2.0}[width] * visible_angle


def quantize(v: float, q: float) -> float:
    """rcssserver's Quantize: round to the nearest multiple of `q` (ties to even, like rint)."""
    r = v / q
    n = round(r)
    # rint keeps the sign of a zero result, and the server prints it: "-0"
    return math.copysign(0.0, r) if n == 0 else n * q


def quantize_distance(d: float, q: float) -> float:
    """The log-quantised distance a player is told: `Quantize(exp(Quantize(log(d), q)), 0.1)`.

    >>> [f"{quantize_distance(d, 0.1):g}" for d in (6.73, 55.7)]
    ['6.7', '54.6']
    """
    return quantize(math.exp(quantize(math.log(d + _EPS), q)), 0.1)


def _norm(a: float) -> float:
    """An angle in radians folded into [-pi, pi]."""
    while a > math.pi:
        a -= 2 * math.pi
    while a < -math.pi:
        a += 2 * math.pi
    return a


def _deg(rad: float) -> int:
    return round(math.degrees(rad))


def _num(v: float) -> str:
    return f"{v:g}"


class _Decider:
    def __init__(self, rng: random.Random | None) -> None:
        self._rng = rng

    def __call__(self, prob: float) -> bool:
        if prob >= 1.0:
            return True
        if prob <= 0.0:
            return False
        if self._rng is None:
            return prob >= 0.5
        return self._rng.random() < prob


def _chg(
    rel_vx: float, rel_vy: float, dx: float, dy: float, dist: float, qdist: float, dir_q: float
) -> tuple[float, float]:
    if dist < _EPS:  # the same spot: no direction to move along
        return 0.0, 0.0
    ex, ey = dx / dist, dy / dist
    dist_chg = rel_vx * ex + rel_vy * ey
    dir_chg = math.degrees((rel_vy * ex - rel_vx * ey) / dist)
    dir_chg = 0.0 if dir_chg == 0.0 else quantize(dir_chg, dir_q)
    return qdist * quantize(dist_chg / dist, 0.02), dir_chg


def see_message(
    snapshot: Snapshot,
    viewer: tuple[str, int],
    version: int,
    view: ViewMode = ViewMode(),
    params: VisionParams | None = None,
    rng: random.Random | None = None,
) -> str:
    """The exact `see` text the server sends to `viewer` (side, unum) for this state."""
    return (
        "(see "
        + str(snapshot.time)
        + "".join(" " + o for o in see_objects(snapshot, viewer, version, view, params, rng))
        + ")"
    )


def see_objects(
    snapshot: Snapshot,
    viewer: tuple[str, int],
    version: int,
    view: ViewMode = ViewMode(),
    params: VisionParams | None = None,
    rng: random.Random | None = None,
) -> list[str]:
    """The objects of a see, each as its text `((name) values)`, in the server's order."""
    p = params if params is not None else VisionParams.for_version(version)
    me = snapshot.player(*viewer)
    face = math.radians(me.body + me.neck)
    half = math.radians(view_angle(view.width, version, p.visible_angle)) / 2
    high = view.quality == "high"
    decide = _Decider(rng)
    out: list[str] = []

    def bearing(x: float, y: float) -> tuple[float, float, float, float]:
        dx, dy = x - me.x, y - me.y
        return dx, dy, math.hypot(dx, dy), _norm(math.atan2(dy, dx) - face)

    for name, (x, y) in LANDMARKS:
        dx, dy, dist, ang = bearing(x, y)
        if abs(ang) < half:
            if not high:
                out.append(f"(({name}) {_deg(ang)})")
                continue
            qd = quantize_distance(dist, p.quantize_step_l)
            prob = (qd - p.flag_chg_far_length) / (
                p.flag_chg_too_far_length - p.flag_chg_far_length
            )
            if decide(prob):
                out.append(f"(({name}) {_num(qd)} {_deg(ang)})")
            else:
                dc, rc = _chg(-me.vx, -me.vy, dx, dy, dist, qd, p.dir_quantize_step)
                out.append(f"(({name}) {_num(qd)} {_deg(ang)} {_num(dc)} {_num(rc)})")
        elif dist <= p.visible_distance:
            close = "G" if name.startswith("g") else "F"
            if high:
                qd = quantize_distance(dist, p.quantize_step_l)
                out.append(f"(({close}) {_num(qd)} {_deg(ang)})")
            else:
                out.append(f"(({close}) {_deg(ang)})")

    b = snapshot.ball
    dx, dy, dist, ang = bearing(b.x, b.y)
    if abs(ang) < half:
        if not high:
            out.append(f"((b) {_deg(ang)})")
        else:
            qd = quantize_distance(dist, p.quantize_step)
            prob = (qd - p.unum_far_length) / (p.unum_too_far_length - p.unum_far_length)
            if decide(prob):
                out.append(f"((b) {_num(qd)} {_deg(ang)})")
            else:
                dc, rc = _chg(b.vx - me.vx, b.vy - me.vy, dx, dy, dist, qd, p.dir_quantize_step)
                out.append(f"((b) {_num(qd)} {_deg(ang)} {_num(dc)} {_num(rc)})")
    elif dist <= p.visible_distance:
        if high:
            out.append(f"((B) {_num(quantize_distance(dist, p.quantize_step))} {_deg(ang)})")
        else:
            out.append(f"((B) {_deg(ang)})")

    for o in snapshot.players:
        if o.side == me.side and o.unum == me.unum:
            continue
        dx, dy, dist, ang = bearing(o.x, o.y)
        seen = _player(o, me, (dx, dy, dist, ang), face, half, high, version, p, decide)
        if seen is not None:
            out.append(seen)

    out.extend(_lines(me, face, p.quantize_step_l, high))
    return out


def _player_name(o: PlayerState, level: int) -> str:
    """level 0: team and number, 1: team only, 2: neither."""
    if level == 2:
        return "(p)"
    if level == 1:
        return f'(p "{o.team}")'
    return f'(p "{o.team}" {o.unum}{" goalie" if o.goalie else ""})'


def _player(
    o: PlayerState,
    me: PlayerState,
    rel: tuple[float, float, float, float],
    face: float,
    half: float,
    high: bool,
    version: int,
    p: VisionParams,
    decide: _Decider,
) -> str | None:
    dx, dy, dist, ang = rel
    if abs(ang) >= half:
        if dist > p.visible_distance:
            return None
        if high:
            return f"((P) {_num(quantize_distance(dist, p.quantize_step))} {_deg(ang)})"
        return f"((P) {_deg(ang)})"
    point = ""
    if o.pointing is not None and version >= 8:
        point = f" {_deg(_norm(math.radians(o.pointing) - face))}"
    flag = f" {o.action}" if o.action is not None and version >= 13 else ""
    if not high:
        qd = quantize_distance(dist, p.quantize_step)
        level = _level(qd, p, decide)
        return f"({_player_name(o, level)} {_deg(ang)})"
    qd = quantize_distance(dist, p.quantize_step)
    level = _level(qd, p, decide)
    if level > 0:
        return f"({_player_name(o, level)} {_num(qd)} {_deg(ang)}{point}{flag})"
    dc, rc = _chg(o.vx - me.vx, o.vy - me.vy, dx, dy, dist, qd, p.dir_quantize_step)
    body = _deg(_norm(math.radians(o.body) - math.radians(me.body + me.neck)))
    head = _deg(_norm(math.radians(o.body + o.neck) - math.radians(me.body + me.neck)))
    return (
        f"({_player_name(o, 0)} {_num(qd)} {_deg(ang)} {_num(dc)} {_num(rc)} {body} {head}"
        f"{point}{flag})"
    )


def _level(qd: float, p: VisionParams, decide: _Decider) -> int:
    if p.team_too_far_length > p.team_far_length and decide(
        (qd - p.team_far_length) / (p.team_too_far_length - p.team_far_length)
    ):
        return 2
    if decide((qd - p.unum_far_length) / (p.unum_too_far_length - p.unum_far_length)):
        return 1
    return 0


# name, constant coordinate, vertical
_LINES: Final[Sequence[tuple[str, float, bool]]] = (
    ("l l", -PITCH_HALF_LENGTH, True),
    ("l r", PITCH_HALF_LENGTH, True),
    ("l t", -PITCH_HALF_WIDTH, False),
    ("l b", PITCH_HALF_WIDTH, False),
)


def _lines(me: PlayerState, face: float, qstep: float, high: bool) -> list[str]:
    inside = abs(me.x) < PITCH_HALF_LENGTH and abs(me.y) < PITCH_HALF_WIDTH
    most = 1 if inside else 2
    out: list[str] = []
    for name, c, vertical in _LINES:
        if len(out) >= most:
            break
        seen = _line(name, c, vertical, me, face, qstep, high)
        if seen is not None:
            out.append(seen)
    return out


def _line(
    name: str, c: float, vertical: bool, me: PlayerState, face: float, qstep: float, high: bool
) -> str | None:
    own = me.x if vertical else me.y
    # the normal points from the line away from the field, or towards the viewer beyond it
    if vertical:
        away = math.pi if c < 0 else 0.0
        beyond = own < c if c < 0 else own > c
        normal = away - math.pi if beyond else away
        start, stop = -PITCH_HALF_WIDTH, PITCH_HALF_WIDTH
    else:
        away = -math.pi / 2 if c < 0 else math.pi / 2
        beyond = own < c if c < 0 else own > c
        normal = -away if beyond else away
        start, stop = -PITCH_HALF_LENGTH, PITCH_HALF_LENGTH
    to_line = c - own
    sight = _norm(normal - face)
    if abs(sight) >= math.pi / 2:
        return None
    offset = to_line * math.tan(sight)
    cross = me.y - offset if vertical else me.x + offset
    if cross < start or cross > stop:
        return None
    direction = _deg(sight - math.pi / 2) if sight > 0 else _deg(sight + math.pi / 2)
    if not high:
        return f"(({name}) {direction})"
    dist = quantize(math.exp(quantize(math.log(abs(to_line / math.cos(sight)) + _EPS), qstep)), 0.1)
    return f"(({name}) {_num(dist)} {direction})"
