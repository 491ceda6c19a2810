"""What ``/metrics`` tells Prometheus about this process (``prometheus-client``).

* ``lagrangelab_live_sessions`` — live simulation sessions;
* ``lagrangelab_tick_seconds{quantile="0.5"|"0.95"}`` — wall time of the session ticker's
  recent frames (the last 600: 10 s at 60 Hz), ``lagrangelab_frames_total`` and
  ``lagrangelab_late_frames_total`` (a frame is late when it ends after its deadline), and
  ``lagrangelab_late_frame_fraction`` since start;
* ``lagrangelab_check_seconds`` — a histogram of the answer checks' latency (the whole
  request: the queue for a checker, the check, storing the attempt), and
  ``lagrangelab_check_queue_depth`` — checks waiting for a free checker now;
* ``lagrangelab_attempts_stored_total`` — attempts this process committed, and
  ``lagrangelab_attempts_failed_total`` — those the database refused (alert on it);
* ``process_*`` — CPU, memory and open files of the process.

The registry is the process's own (one per app, so that tests may build many apps): with
several workers, Prometheus scrapes each worker — each pod in Kubernetes (its
``prometheus.io/scrape`` annotation), each worker's own port behind ``serve --workers`` —
and adds them up (``sum(lagrangelab_live_sessions)``, ``sum(rate(…_total[1m]))``);
quantiles are per worker. Scraping through a load balancer would see one worker at a time.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.exposition import CONTENT_TYPE_LATEST
from prometheus_client.process_collector import ProcessCollector
from prometheus_client.registry import Collector

from ...exercises.sandbox import SandboxPool
from ...simulation import SessionManager

__all__ = ["CONTENT_TYPE_LATEST", "AppMetrics", "quantile"]

CHECK_BUCKETS = (0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0)
"""Seconds: a quick check takes tens of ms, the checker's timeout is 3 s by default."""


def quantile(values: list[float], q: float) -> float:
    """The ``q`` quantile of ``values`` (nearest rank; 0 when empty).

    >>> quantile([4.0, 1.0, 3.0, 2.0], 0.5), quantile([4.0, 1.0, 3.0, 2.0], 0.95)
    (3.0, 4.0)
    """
    if not values:
        return 0.0
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


class _Live(Collector):
    """The gauges read at each scrape from the sessions' ticker and the checkers' queue."""

    def __init__(self, sessions: SessionManager, sandbox: SandboxPool):
        self.sessions, self.sandbox = sessions, sandbox

    def collect(self) -> Iterator[Any]:
        st = self.sessions.stats
        yield GaugeMetricFamily(
            "lagrangelab_live_sessions", "live simulation sessions", value=len(self.sessions)
        )
        tick = GaugeMetricFamily(
            "lagrangelab_tick_seconds",
            "wall time of the ticker's recent frames (last 600)",
            labels=["quantile"],
        )
        recent = [wall for wall, _ in list(st.recent)]
        for q in (0.5, 0.95):
            tick.add_metric([str(q)], quantile(recent, q))
        yield tick
        yield CounterMetricFamily("lagrangelab_frames", "ticker frames run", value=st.frames)
        yield CounterMetricFamily(
            "lagrangelab_late_frames", "frames that ended after their deadline", value=st.late
        )
        yield GaugeMetricFamily(
            "lagrangelab_late_frame_fraction", "late frames / frames", value=st.late_fraction
        )
        yield GaugeMetricFamily(
            "lagrangelab_check_queue_depth",
            "answer checks waiting for a free checker",
            value=self.sandbox.queued,
        )


class AppMetrics:
    """The registry of one app: the live gauges, the checks' latency, the stored attempts."""

    def __init__(self, sessions: SessionManager, sandbox: SandboxPool):
        self.registry = CollectorRegistry(auto_describe=True)
        self.registry.register(_Live(sessions, sandbox))
        ProcessCollector(registry=self.registry)
        self.check_seconds = Histogram(
            "lagrangelab_check_seconds",
            "latency of an answer check (queue, check, storing the attempt)",
            buckets=CHECK_BUCKETS,
            registry=self.registry,
        )
        self.attempts_stored = Counter(
            "lagrangelab_attempts_stored", "attempts committed", registry=self.registry
        )
        self.attempts_failed = Counter(
            "lagrangelab_attempts_failed",
            "attempts the database refused (the student still got the answer)",
            registry=self.registry,
        )

    def exposition(self) -> bytes:
        """The text format Prometheus scrapes."""
        return generate_latest(self.registry)
