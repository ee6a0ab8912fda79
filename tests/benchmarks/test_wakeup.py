"""The wake-up probe: in this process and in a process of its own."""

from __future__ import annotations

from understudy.benchmarks.wakeup import WakeupProbe, measure_wakeup


def test_a_sleeping_process_wakes_late_by_a_measured_amount() -> None:
    w = measure_wakeup(0.1, period_s=0.001)
    # each sample slept a whole period, so there are at most seconds / period of them (a lower
    # bound would be a timing: a stalled machine takes fewer)
    assert 1 <= w.samples <= 100
    assert 0 <= w.p50_ms <= w.p99_ms <= w.p999_ms <= w.max_ms
    assert 0 <= w.over_15_ms <= w.samples


def test_the_probe_runs_beside_the_block() -> None:
    with WakeupProbe(0.3) as probe:
        assert probe.result is None  # measuring in its own process meanwhile
    # the block ended first: leaving it waited for the probe's measurement
    assert probe.result is not None and probe.result.samples >= 1
