"""The wake-up probe: in this process and in a process of its own."""

from __future__ import annotations

import time

from understudy.benchmarks.wakeup import WakeupProbe, measure_wakeup


def test_a_sleeping_process_wakes_late_by_a_measured_amount() -> None:
    w = measure_wakeup(0.1, period_s=0.001)
    assert 10 <= w.samples <= 100  # one per period at most, and the periods were slept
    assert 0 <= w.p50_ms <= w.p99_ms <= w.p999_ms <= w.max_ms
    assert 0 <= w.over_15_ms <= w.samples


def test_the_probe_runs_beside_the_block() -> None:
    start = time.monotonic()
    with WakeupProbe(0.3) as probe:
        pass  # the block ends first: leaving it waits for the probe's own measurement
    assert time.monotonic() - start >= 0.3
    assert probe.result is not None and probe.result.samples > 10
