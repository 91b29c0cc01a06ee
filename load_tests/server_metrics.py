"""The server's own view of a load run: scrape ``GET /metrics`` before and after, subtract, and
read quantiles off the latency histograms the way Prometheus' ``histogram_quantile`` does
(linear inside a bucket), so the client's and the server's numbers can sit side by side.

A histogram quantile is only as fine as the buckets (``service.observability.LATENCY_BUCKETS``:
1 ms steps up to 5 ms, then 7.5, 10, 12.5 ... ms); the client's are exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import httpx
import numpy as np
from prometheus_client.parser import text_string_to_metric_families

Labels = tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class HistogramData:
    """Cumulative bucket counts. ``bounds`` ``[B]`` ascending upper edges, the last ``inf``."""

    bounds: np.ndarray
    counts: np.ndarray
    sum: float

    @property
    def count(self) -> float:
        return float(self.counts[-1]) if self.counts.size else 0.0

    def __sub__(self, earlier: "HistogramData") -> "HistogramData":
        if earlier.counts.size == 0:
            return self
        if not np.array_equal(self.bounds, earlier.bounds):
            raise ValueError("cannot subtract histograms with different buckets")
        return HistogramData(self.bounds, self.counts - earlier.counts, self.sum - earlier.sum)

    def quantile(self, q: float) -> float | None:
        """``histogram_quantile(q)`` in the histogram's unit; None when empty. A quantile in the
        ``+Inf`` bucket is the highest finite edge (Prometheus' convention)."""
        if not 0.0 <= q <= 1.0:
            raise ValueError(f"quantile must be in [0, 1], got {q}")
        total = self.count
        if total <= 0:
            return None
        rank = q * total
        i = int(np.searchsorted(self.counts, rank, side="left"))
        i = min(i, len(self.counts) - 1)
        if math.isinf(self.bounds[i]):
            return float(self.bounds[i - 1]) if i > 0 else None
        lo = 0.0 if i == 0 else float(self.bounds[i - 1])
        below = 0.0 if i == 0 else float(self.counts[i - 1])
        in_bucket = float(self.counts[i]) - below
        if in_bucket <= 0:
            return float(self.bounds[i])
        return lo + (float(self.bounds[i]) - lo) * (rank - below) / in_bucket

    def mean(self) -> float | None:
        return self.sum / self.count if self.count > 0 else None


EMPTY = HistogramData(np.zeros(0), np.zeros(0), 0.0)


class MetricsSnapshot:
    """Every sample of one scrape: ``(sample name, labels) -> value``."""

    def __init__(self, samples: dict[tuple[str, Labels], float]) -> None:
        self.samples = samples

    @classmethod
    def parse(cls, text: str) -> "MetricsSnapshot":
        samples: dict[tuple[str, Labels], float] = {}
        for family in text_string_to_metric_families(text):
            for s in family.samples:
                samples[(s.name, tuple(sorted(s.labels.items())))] = float(s.value)
        return cls(samples)

    def _matching(self, name: str, labels: dict[str, str]) -> Iterable[tuple[Labels, float]]:
        want = set(labels.items())
        for (n, lab), v in self.samples.items():
            if n == name and want <= set(lab):
                yield lab, v

    def value(self, name: str, **labels: str) -> float:
        """The sum over the series of sample ``name`` whose labels include ``labels``."""
        return sum(v for _, v in self._matching(name, labels))

    def histogram(self, family: str, **labels: str) -> HistogramData:
        """Histogram ``family`` summed over the series whose labels include ``labels``."""
        by_edge: dict[float, float] = {}
        for lab, v in self._matching(f"{family}_bucket", labels):
            edge = float(dict(lab)["le"])
            by_edge[edge] = by_edge.get(edge, 0.0) + v
        if not by_edge:
            return EMPTY
        bounds = np.array(sorted(by_edge))
        return HistogramData(bounds, np.array([by_edge[b] for b in bounds]),
                             sum(v for _, v in self._matching(f"{family}_sum", labels)))


def scrape(base_url: str, timeout: float = 10.0) -> MetricsSnapshot:
    """``GET {base_url}/metrics``."""
    r = httpx.get(f"{base_url}/metrics", timeout=timeout, trust_env=False)
    r.raise_for_status()
    return MetricsSnapshot.parse(r.text)


def server_latency(before: MetricsSnapshot, after: MetricsSnapshot, transport: str, endpoint: str,
                   ok_status: str) -> dict[str, float | None]:
    """The server's latency for ``endpoint`` between two scrapes: of the calls answered
    ``ok_status`` (``200``, ``OK``; a stream frame's status is its error code), the count of the
    others, and where the time went (preprocess = scene to batch, inference = the network; per
    predictor call), in ms."""
    def ms(h: HistogramData, q: float) -> float | None:
        v = h.quantile(q)
        return None if v is None else round(v * 1e3, 3)

    labels = dict(transport=transport, endpoint=endpoint)
    every = (after.histogram("saml_request_duration_seconds", **labels)
             - before.histogram("saml_request_duration_seconds", **labels))
    req = (after.histogram("saml_request_duration_seconds", **labels, status=ok_status)
           - before.histogram("saml_request_duration_seconds", **labels, status=ok_status))
    pre = after.histogram("saml_preprocess_duration_seconds") - before.histogram("saml_preprocess_duration_seconds")
    inf = after.histogram("saml_inference_duration_seconds") - before.histogram("saml_inference_duration_seconds")
    post = (after.histogram("saml_postprocess_duration_seconds")
            - before.histogram("saml_postprocess_duration_seconds"))
    batched = after.histogram("saml_batch_targets") - before.histogram("saml_batch_targets")
    def mean(h: HistogramData) -> float | None:
        return None if h.mean() is None else round(h.mean() * 1e3, 3)

    return {"server_count": req.count, "server_refused_count": every.count - req.count,
            "server_p50_ms": ms(req, 0.5), "server_p99_ms": ms(req, 0.99),
            "server_mean_ms": mean(req), "preprocess_mean_ms": mean(pre), "inference_mean_ms": mean(inf),
            "inference_p99_ms": ms(inf, 0.99), "postprocess_mean_ms": mean(post),
            # micro-batching on: the targets of the forward a call shared, averaged over the calls
            "batch_targets_mean": None if batched.mean() is None else round(batched.mean(), 2)}
