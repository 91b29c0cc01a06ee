"""Metric families: buckets, labels without ids, budget misses, tail-event categories."""

from __future__ import annotations

import pytest

from service.observability import LATENCY_BUCKETS, ServiceMetrics


def sample(metrics: ServiceMetrics, name: str, labels: dict[str, str] | None = None) -> float:
    value = metrics.registry.get_sample_value(name, labels or {})
    return 0.0 if value is None else value


def test_latency_buckets_are_fine_around_the_budget():
    assert 0.021 in LATENCY_BUCKETS
    assert list(LATENCY_BUCKETS) == sorted(LATENCY_BUCKETS)
    between = [b for b in LATENCY_BUCKETS if 0.001 <= b <= 0.025]
    assert len(between) >= 12
    assert max(b2 / b1 for b1, b2 in zip(between, between[1:], strict=False)) <= 2.0


def test_registries_are_per_instance():
    a, b = ServiceMetrics(), ServiceMetrics()
    a.observe_request("rest", "/predict", "200", 0.003)
    assert sample(a, "saml_request_duration_seconds_count",
                  {"transport": "rest", "endpoint": "/predict", "status": "200"}) == 1
    assert sample(b, "saml_request_duration_seconds_count",
                  {"transport": "rest", "endpoint": "/predict", "status": "200"}) == 0


def test_budget_misses_count_only_slow_forecasts():
    m = ServiceMetrics(latency_budget_s=0.021)
    for seconds in (0.005, 0.0209, 0.0211, 0.3):
        m.observe_request("grpc", "Predict", "OK", seconds)
    m.observe_request("rest", "/metrics", "200", 0.5)  # a slow scrape is no forecast
    assert sample(m, "saml_latency_budget_miss_total", {"transport": "grpc", "endpoint": "Predict"}) == 2
    assert sample(m, "saml_latency_budget_miss_total", {"transport": "rest", "endpoint": "/metrics"}) == 0
    le = sample(m, "saml_request_duration_seconds_bucket",
                {"transport": "grpc", "endpoint": "Predict", "status": "OK", "le": "0.021"})
    assert le == 2


@pytest.mark.parametrize("ti, category", [(0.5, "none"), (2.0, "elevated"), (3.9, "elevated"),
                                          (4.0, "high"), (100.0, "extreme")])
def test_tail_event_category_is_the_highest_threshold_reached(ti, category):
    m = ServiceMetrics(tail_thresholds={"high": 4.0, "elevated": 2.0, "extreme": 8.0})
    assert m.tail_event_category(ti) == category
    m.observe_prediction(ti, 3)
    assert sample(m, "saml_tail_index_count") == 1
    assert sample(m, "saml_predictions_total", {"tail_category": "3"}) == 1
    for name in ("elevated", "high", "extreme"):
        assert sample(m, "saml_tail_events_total", {"category": name}) == (1 if name == category else 0)


def test_labels_never_carry_ids():
    m = ServiceMetrics(tail_thresholds={"high": 1.0})
    m.observe_request("rest", "/predict", "200", 0.01)
    m.observe_prediction(2.0, 1)
    m.observe_timing("torch", 0.001, 0.002, 0.0005)
    m.set_model("saml", "0.1.0", "highway", "torch")
    allowed = {"transport", "endpoint", "status", "code", "backend", "category", "tail_category", "outcome",
               "reason", "name", "version", "profile", "le"}
    for family in m.registry.collect():
        for s in family.samples:
            assert set(s.labels) <= allowed, (family.name, s.labels)


def test_model_info_and_in_flight():
    m = ServiceMetrics()
    m.set_model("saml", "0.1.0+abc", "urban", "onnx")
    assert sample(m, "saml_model_info", {"name": "saml", "version": "0.1.0+abc", "profile": "urban",
                                         "backend": "onnx"}) == 1
    with m.track_in_flight("grpc"):
        assert sample(m, "saml_requests_in_flight", {"transport": "grpc"}) == 1
    assert sample(m, "saml_requests_in_flight", {"transport": "grpc"}) == 0


def test_a_fresh_server_exports_every_series_the_dashboard_and_the_alerts_read(tiny_checkpoint):
    """Grafana shows "No data" for a series that does not exist yet, and a rate alert on it never
    fires: every metric name the dashboard JSON and alerts.yml use has a sample on a server that
    has served nothing."""
    import re
    from pathlib import Path

    from service import streaming
    from tests.service.conftest import make_settings, start_in_thread, stop_service

    repo = Path(__file__).resolve().parents[2]
    import yaml

    alerts = yaml.safe_load((repo / "deploy/prometheus/alerts.yml").read_text())
    queries = [rule["expr"] for group in alerts["groups"] for rule in group["rules"]]
    for path in repo.glob("deploy/grafana/dashboards/*.json"):
        queries += re.findall(r'"expr":\s*"((?:[^"\\]|\\.)*)"', path.read_text())
    used = {name for q in queries for name in re.findall(r"\bsaml_[a-z_]+", q)}
    assert {"saml_errors_total", "saml_latency_budget_miss_total", "saml_skipped_targets_total",
            "saml_stream_frames_total"} <= used
    svc = start_in_thread(make_settings(tiny_checkpoint))
    try:
        text = svc.metrics_text()
    finally:
        stop_service(svc)
    exported = {line.split("{")[0].split(" ")[0] for line in text.splitlines()
                if line and not line.startswith("#")}
    assert sorted(used - exported) == []
    for reason in ("insufficient_history", "not_in_frame", "unknown_agent"):
        assert f'saml_skipped_targets_total{{reason="{reason}"}} 0.0' in text
    assert 'saml_predictions_total{tail_category="0"} 0.0' in text
    from service.observability import SKIP_REASONS
    assert set(SKIP_REASONS) == {v for k, v in vars(streaming).items() if k.startswith("SKIP_")}
