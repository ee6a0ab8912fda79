"""Prometheus metrics, one registry per app (so that several apps can live in one process)."""

from __future__ import annotations

from dataclasses import dataclass, field

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

__all__ = ["Metrics"]

_LATENCY_BUCKETS = (
    0.0005,
    0.001,
    0.002,
    0.004,
    0.006,
    0.008,
    0.01,
    0.015,
    0.025,
    0.05,
    0.1,
    0.25,
    0.5,
    1.0,
    2.5,
    10.0,
)


@dataclass
class Metrics:
    registry: CollectorRegistry = field(default_factory=CollectorRegistry)

    def __post_init__(self) -> None:
        r = self.registry
        self.latency = Histogram(
            "understudy_http_request_duration_seconds",
            "HTTP request latency",
            ["method", "route", "status"],
            buckets=_LATENCY_BUCKETS,
            registry=r,
        )
        self.retrievals = Counter("understudy_retrievals_total", "scenes answered", registry=r)
        self.index_cases = Gauge(
            "understudy_index_cases", "cases in a loaded index", ["case_base_id"], registry=r
        )
        self.index_bytes = Gauge(
            "understudy_index_bytes", "memory a loaded index holds", ["case_base_id"], registry=r
        )
        self.index_build = Histogram(
            "understudy_index_build_seconds",
            "time to load and build an index",
            registry=r,
            buckets=(0.01, 0.1, 0.5, 1, 2.5, 5, 10, 30, 60, 120),
        )
        self.index_evictions = Counter(
            "understudy_index_evictions_total",
            "indexes evicted under the memory budget",
            registry=r,
        )
