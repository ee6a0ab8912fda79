"""The body sense and the hear messages, in the form of each protocol version."""

from __future__ import annotations

import math

from understudy.pitch.vision import quantize
from understudy.pitch.world import Body
from understudy.soccer.angles import norm_deg

__all__ = ["change_player_type_message", "referee_message", "sense_body_message"]


def _trunc_deg(deg: float) -> int:
    # the server's Rad2IDeg truncates towards zero
    return int(deg)


def sense_body_message(b: Body, time: int, version: float) -> str:
    """`(sense_body T ...)` for one player, with the fields its version carries.

    >>> from understudy.pitch.world import World
    >>> w = World(); p = w.add_player("A", 9)
    >>> sense_body_message(p, 0, 7)[:68]
    '(sense_body 0 (view_mode high normal) (stamina 8000 1) (speed 0 0) ('
    """
    c = b.counts
    speed = quantize(b.speed, 0.01)
    heading = math.degrees(math.atan2(b.vy, b.vx)) if b.speed > 0 else 0.0
    vdir = _trunc_deg(norm_deg(heading - b.body - b.neck))
    stamina = f"(stamina {b.stamina:g} {b.effort:g}"
    stamina += f" {b.capacity:g})" if version >= 13 else ")"
    parts = [
        f"(sense_body {time}",
        f"(view_mode {b.view.quality} {b.view.width})",
        stamina,
        f"(speed {speed:g} {vdir})",
        f"(head_angle {_trunc_deg(b.neck)})",
        f"(kick {c['kick']})",
        f"(dash {c['dash']})",
        f"(turn {c['turn']})",
        f"(say {c['say']})",
        f"(turn_neck {c['turn_neck']})",
    ]
    if version >= 7:
        parts += [
            f"(catch {c['catch']})",
            f"(move {c['move']})",
            f"(change_view {c['change_view']})",
        ]
    if version >= 18:
        parts.append(f"(change_focus {c['change_focus']})")
    if version >= 8:
        if b.pointing is not None:
            target = f"(target 0 {_trunc_deg(norm_deg(b.pointing - b.body - b.neck))})"
        else:
            target = "(target 0 0)"
        focus = "none" if b.focus is None else f"{b.focus[0]} {b.focus[1]}"
        parts += [
            f"(arm (movable 0) (expires 0) {target} (count {c['pointto']}))",
            f"(focus (target {focus}) (count {c['attentionto']}))",
            f"(tackle (expires {b.tackle_cycles}) (count {c['tackle']}))",
        ]
    if version >= 12:
        hit = " ".join(f"({k})" for k in sorted(b.collided)) or "none"
        parts.append(f"(collision {hit})")
    if version >= 14:
        parts.append("(foul (charged 0) (card none))")
    if version >= 18:
        parts.append("(focus_point 0 0)")
    return " ".join(parts) + ")"


def referee_message(time: int, mode: str) -> str:
    return f"(hear {time} referee {mode})"


def change_player_type_message(viewer_side: str, side: str, unum: int, type_id: int) -> str:
    """A teammate's new type is told; an opponent's change only by its number."""
    if side == viewer_side:
        return f"(change_player_type {unum} {type_id})"
    return f"(change_player_type {unum})"
