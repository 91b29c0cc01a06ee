"""The server's histograms read back from a real ``ServiceMetrics`` exposition."""

from __future__ import annotations

import numpy as np
import pytest

from load_tests.server_metrics import HistogramData, MetricsSnapshot, server_latency
from service.observability import ServiceMetrics


def snapshot(metrics: ServiceMetrics) -> MetricsSnapshot:
    return MetricsSnapshot.parse(metrics.exposition().decode())


def test_quantiles_interpolate_inside_buckets_as_prometheus():
    m = ServiceMetrics()
    for v in np.linspace(0.0021, 0.0029, 100):  # all in the (2 ms, 3 ms] bucket
        m.observe_request("rest", "/predict", "200", float(v))
    h = snapshot(m).histogram("saml_request_duration_seconds", transport="rest", endpoint="/predict")
    assert h.count == 100
    assert h.quantile(0.5) == pytest.approx(0.0025)  # 2 + (3 - 2) * 50 / 100 ms
    assert h.quantile(0.99) == pytest.approx(0.00299)
    assert h.mean() == pytest.approx(0.0025)


def test_difference_of_two_scrapes_is_the_window_between():
    m = ServiceMetrics()
    for _ in range(50):
        m.observe_request("grpc", "StreamPredict", "OK", 0.0008)  # (0.5, 1] ms
    before = snapshot(m)
    for _ in range(10):
        m.observe_request("grpc", "StreamPredict", "OK", 0.020)  # (17.5, 21] ms
    after = snapshot(m)
    window = (after.histogram("saml_request_duration_seconds", endpoint="StreamPredict")
              - before.histogram("saml_request_duration_seconds", endpoint="StreamPredict"))
    assert window.count == 10
    assert 0.0175 < window.quantile(0.5) <= 0.021


def test_labels_select_and_sum_series():
    m = ServiceMetrics()
    m.observe_request("rest", "/predict", "200", 0.004)
    m.observe_request("rest", "/predict", "503", 0.0004)
    m.observe_request("grpc", "Predict", "OK", 0.004)
    s = snapshot(m)
    assert s.histogram("saml_request_duration_seconds", transport="rest").count == 2
    assert s.histogram("saml_request_duration_seconds", transport="rest", status="503").count == 1
    assert s.histogram("saml_request_duration_seconds", endpoint="nope").count == 0
    assert s.value("saml_requests_in_flight", transport="rest") == 0.0


def test_quantile_edge_cases():
    empty = HistogramData(np.array([0.001, np.inf]), np.array([0.0, 0.0]), 0.0)
    assert empty.quantile(0.5) is None and empty.mean() is None
    over = HistogramData(np.array([0.001, 0.002, np.inf]), np.array([0.0, 0.0, 5.0]), 50.0)
    assert over.quantile(0.99) == 0.002  # in the +Inf bucket: the highest finite edge
    with pytest.raises(ValueError, match="quantile must be in"):
        over.quantile(1.5)
    with pytest.raises(ValueError, match="different buckets"):
        _ = over - HistogramData(np.array([0.001, np.inf]), np.array([0.0, 1.0]), 1.0)


def test_server_latency_breaks_time_down_by_stage():
    m = ServiceMetrics()
    before = snapshot(m)
    for _ in range(4):
        m.observe_request("rest", "/predict", "200", 0.012)
        m.observe_timing("onnx", 0.002, 0.008, 0.001)
    for _ in range(3):  # refused fast: not in the served calls' quantiles
        m.observe_request("rest", "/predict", "503", 0.0003)
    out = server_latency(before, snapshot(m), "rest", "/predict", "200")
    assert out["server_count"] == 4 and out["server_refused_count"] == 3
    assert 10.0 < out["server_p50_ms"] <= 12.5
    assert out["preprocess_mean_ms"] == pytest.approx(2.0)
    assert out["inference_mean_ms"] == pytest.approx(8.0)
    assert out["postprocess_mean_ms"] == pytest.approx(1.0)
    assert out["batch_targets_mean"] is None  # micro-batching off: nothing shared


def test_server_latency_averages_the_targets_of_shared_forwards():
    m = ServiceMetrics()
    before = snapshot(m)
    for shared in (4, 4, 8, 1):
        m.batch_targets.observe(shared)
    assert server_latency(before, snapshot(m), "rest", "/predict", "200")["batch_targets_mean"] == 4.25
