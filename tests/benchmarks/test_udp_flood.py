"""The UDP flood benchmark at its smallest: every figure is there and consistent (the figures
themselves are the benchmark's business, never a test's)."""

from __future__ import annotations

from understudy.benchmarks.udp_flood import run_udp_flood


def test_the_flood_benchmark_reports_every_figure() -> None:
    r = run_udp_flood(ports=100, hoarder_datagrams=40, hoarder_bytes=500, cycles=3)
    assert r["init_reply"] is True and r["init_reply_s"] >= 0 and r["init_tries"] >= 1
    assert r["params_after_speaking"] is True
    reflection = r["reflection"]
    assert reflection["answered"] and reflection["cycles"] >= 3
    assert reflection["bytes_back"] <= r["limits"]["unverified_burst_bytes"]
    counts = r["counts"]
    # the ports the kernel did not drop, the hoarder, the player and the victim
    assert 3 <= counts["peers_seen"] <= 100 + 3
    assert counts["unidentified_evicted"] <= counts["peers_seen"]
    assert 0 < r["proxy_held_bytes_peak"] <= r["limits"]["held_bytes"]
    assert 0 < r["unidentified_files"] <= r["limits"]["unidentified_files"]
    assert 0 < r["unidentified_disk_bytes"] <= r["limits"]["unidentified_disk_bytes"]
    assert r["proxy_rss_idle_bytes"] > 0 and r["proxy_rss_delta_bytes"] is not None
