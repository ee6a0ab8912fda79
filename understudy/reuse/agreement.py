"""Whether two commands agree, as the server would execute them.

Kind agreement is the paper's yardstick. Parameter agreement asks more: the same kind, and
arguments that the server turns into the same effect within a tolerance (a turn within 1°,
a dash or kick power within 10 %, a direction within 5°), each argument clipped to the
server's bounds first (a dash of 603 is a dash of 100).

>>> agree(Command("turn", (30.0,)), Command("turn", (30.6,)))
True
>>> agree(Command("dash", (603.0,)), Command("dash", (100.0,)))
True
>>> agree(Command("kick", (100.0, -30.0)), Command("kick", (100.0, -40.0)))
False
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from understudy.protocol.commands import Command
from understudy.soccer.angles import norm_deg
from understudy.soccer.field import KICKABLE_DISTANCE

__all__ = ["DEFAULT_BOUNDS", "Bounds", "agree", "close", "close_array", "measure"]


@dataclass(frozen=True, slots=True)
class Bounds:
    """The server's argument bounds and the tolerances of agreement (rcssserver's defaults)."""

    min_power: float = -100.0
    max_power: float = 100.0
    min_moment: float = -180.0
    max_moment: float = 180.0
    turn_tolerance: float = 1.0  # degrees
    power_tolerance: float = 0.10  # a share of the original's power
    power_floor: float = 1.0  # powers this close agree however small they are
    direction_tolerance: float = 5.0  # degrees
    reach: float = KICKABLE_DISTANCE


DEFAULT_BOUNDS: Final = Bounds()


def _clip(v: float, lo: float, hi: float) -> float:
    return min(hi, max(lo, v))


def measure(kind: str, arg: int) -> str:
    """How a command's numeric argument is compared: as a `moment` (a turn, in degrees), a
    `power`, an `angle` (a direction, wrapped) or `exact` (within a tenth).

    >>> measure("turn", 0), measure("kick", 0), measure("kick", 1), measure("move", 1)
    ('moment', 'power', 'angle', 'exact')
    """
    if kind in ("turn", "turn_neck"):
        return "moment"
    if kind in ("dash", "kick", "tackle"):
        return "power" if arg == 0 else "angle"
    if kind == "catch" or (kind == "pointto" and arg == 1):
        return "angle"
    return "exact"


def close(how: str, a: float, b: float, bounds: Bounds = DEFAULT_BOUNDS) -> bool:
    """Whether two values of an argument compared as `how` (see `measure`) have one effect;
    `b` is the reference."""
    if how == "moment":
        lo, hi = bounds.min_moment, bounds.max_moment
        return abs(_clip(a, lo, hi) - _clip(b, lo, hi)) <= bounds.turn_tolerance
    if how == "power":
        a = _clip(a, bounds.min_power, bounds.max_power)
        b = _clip(b, bounds.min_power, bounds.max_power)
        return abs(a - b) <= max(bounds.power_floor, bounds.power_tolerance * abs(b))
    if how == "angle":
        return abs(norm_deg(a - b)) <= bounds.direction_tolerance
    return math.isclose(a, b, abs_tol=0.1)


def close_array(
    how: str,
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    bounds: Bounds = DEFAULT_BOUNDS,
) -> npt.NDArray[np.bool_]:
    """`close`, element-wise over arrays (what learning the adaptation tests every case with)."""
    if how == "moment":
        lo, hi = bounds.min_moment, bounds.max_moment
        return np.abs(np.clip(a, lo, hi) - np.clip(b, lo, hi)) <= bounds.turn_tolerance
    if how == "power":
        a = np.clip(a, bounds.min_power, bounds.max_power)
        b = np.clip(b, bounds.min_power, bounds.max_power)
        return np.abs(a - b) <= np.maximum(bounds.power_floor, bounds.power_tolerance * np.abs(b))
    if how == "angle":
        return np.abs((a - b + 180.0) % 360.0 - 180.0) <= bounds.direction_tolerance
    return np.abs(a - b) <= 0.1 + 1e-9 * np.abs(b)


def agree(imitator: Command, original: Command, bounds: Bounds = DEFAULT_BOUNDS) -> bool:
    """True when the two commands are of one kind and have the same effect within tolerance.

    `original` is the reference: a power's tolerance is a share of the original's power.
    """
    if imitator.kind != original.kind:
        return False
    a, b = imitator.numbers, original.numbers
    if len(a) != len(b):
        return False
    words_a = [x for x in imitator.args if not isinstance(x, float)]
    words_b = [x for x in original.args if not isinstance(x, float)]
    if words_a != words_b:
        return False
    kind = original.kind
    return all(
        close(measure(kind, i), x, y, bounds) for i, (x, y) in enumerate(zip(a, b, strict=True))
    )
