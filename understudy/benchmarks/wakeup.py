"""The machine's own latency floor: how late a process that does nothing but sleep wakes up.

Every latency a benchmark reports here includes the time its processes waited to be scheduled.
On a shared or virtual machine that wait has a tail of its own (seen here: a process sleeping
2 ms at a time, on an idle 2-core VM, woke p99 7 ms and at worst 145 ms late), so the latency
benchmarks run this probe beside their load, in its own process, and report it next to their
figures: a p99 above the probe's p99 is the system's; below it, the machine's.

`python -m understudy.benchmarks.wakeup SECONDS` prints one JSON object.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass

__all__ = ["Wakeup", "WakeupProbe", "measure_wakeup"]

PERIOD_S = 0.002  # short enough to sample the tail often, long enough to cost nothing


@dataclass(frozen=True, slots=True)
class Wakeup:
    """How late the sleeping probe woke: quantiles and the worst, in milliseconds."""

    samples: int
    p50_ms: float
    p99_ms: float
    p999_ms: float
    max_ms: float
    over_15_ms: int  # wake-ups later than the retrieval latency target

    def to_json(self) -> dict[str, float | int]:
        return asdict(self)


def measure_wakeup(seconds: float, period_s: float = PERIOD_S) -> Wakeup:
    """Sleep `period_s` at a time for `seconds`; how much later than asked each sleep ended.

    >>> measure_wakeup(0.05).samples > 0
    True
    """
    late: list[float] = []
    end = time.perf_counter() + seconds
    while (start := time.perf_counter()) < end:
        time.sleep(period_s)
        late.append(max(0.0, time.perf_counter() - start - period_s))
    late.sort()
    q = statistics.quantiles(late, n=1000, method="inclusive") if len(late) > 1 else late * 999
    return Wakeup(
        len(late),
        q[499] * 1e3,
        q[989] * 1e3,
        q[998] * 1e3,
        late[-1] * 1e3,
        sum(x > 0.015 for x in late),
    )


class WakeupProbe:
    """`measure_wakeup` in a process of its own for the length of a `with` block."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.result: Wakeup | None = None
        self._proc: subprocess.Popen[str] | None = None

    def __enter__(self) -> WakeupProbe:
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "understudy.benchmarks.wakeup", str(self.seconds)],
            stdout=subprocess.PIPE, text=True)  # fmt: skip
        return self

    def __exit__(self, *exc: object) -> None:
        assert self._proc is not None
        out, _ = self._proc.communicate(timeout=self.seconds + 60)
        if self._proc.returncode == 0 and out.strip():
            self.result = Wakeup(**json.loads(out))


if __name__ == "__main__":
    print(json.dumps(measure_wakeup(float(sys.argv[1])).to_json()))
