"""How fast see messages parse: the fast parser against the reference parser, on real logs."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from understudy.cases.limits import read_lines
from understudy.protocol import parse_see
from understudy.protocol.see_reference import parse_see_reference
from understudy.soccer.scene import Scene

__all__ = ["ParseBench", "load_sees", "run_parse_bench"]


@dataclass(frozen=True, slots=True)
class ParseBench:
    sees: int
    objects_per_see: float
    sees_per_s: float
    reference_sees_per_s: float

    def to_json(self) -> dict[str, float]:
        return {
            "sees": self.sees,
            "objects_per_see": self.objects_per_see,
            "sees_per_s": self.sees_per_s,
            "reference_sees_per_s": self.reference_sees_per_s,
        }


def load_sees(paths: Sequence[str | Path], limit: int | None = None) -> list[str]:
    """The see lines of some logs, in order."""
    out: list[str] = []
    for p in paths:
        out.extend(line for _, line in read_lines(p) if line.startswith("(see"))
        if limit is not None and len(out) >= limit:
            return out[:limit]
    return out


def _rate(parse: Callable[[str, str | None], Scene], sees: list[str], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for s in sees:
            parse(s, "Carleton")
        best = min(best, time.perf_counter() - t)
    return len(sees) / best


def run_parse_bench(paths: Sequence[str | Path], limit: int = 20000, repeat: int = 3) -> ParseBench:
    """Sees parsed per second (best of `repeat`), fast and reference, over the same lines."""
    sees = load_sees(paths, limit)
    if not sees:
        raise ValueError("no see messages in the given logs")
    objects = sum(len(parse_see(s).objects) for s in sees[:2000]) / min(len(sees), 2000)
    fast = _rate(parse_see, sees, repeat)
    ref = _rate(parse_see_reference, sees, max(1, repeat - 1))
    return ParseBench(len(sees), objects, fast, ref)
