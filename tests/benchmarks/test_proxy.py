"""`bench proxy` end to end, briefly: every way gets its echoes and the proxy writes its logs
(figures are the benchmark's business, never a test's)."""

from __future__ import annotations

from understudy.benchmarks import proxy as bench


async def test_the_benchmark_measures_all_three_ways() -> None:
    r = await bench._run(3, 1.0, 20.0, {"bare": bench.bare_relay, "proxied": bench.record_proxy})
    for way in ("direct", "bare", "proxied"):
        assert r[way]["rounds"] > 0, way
        assert r[way]["p50_ms"] <= r[way]["p99_ms"]
    for relay in ("bare", "proxied"):  # the same instants went both ways
        assert 0 < r[relay]["pairs"] <= min(r[relay]["rounds"], r["direct"]["rounds"])
    assert r["proxied"]["logs_written"] == 3
    assert r["bare"]["logs_written"] == 0
    assert r["clock"] in ("kernel", "user")
