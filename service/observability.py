"""Prometheus metrics of the service, one ``CollectorRegistry`` per app instance.

Under ``saml serve --processes N`` each process writes its values to the shared folder named by
``PROMETHEUS_MULTIPROC_DIR`` (prometheus_client's multiprocess mode), and any process's
``/metrics`` answers the sum over all of them: counters and histograms add up, the in-flight
gauges sum the live processes, ``saml_model_ready`` is the lowest of the live processes (1 only
when every one is ready).

Every series is named ``saml_*``. Label values come from small fixed sets (transport, endpoint,
status or code, backend, tail category); they never carry agent, scene or stream ids.

Latency buckets are fine between 1 and 25 ms with an edge at the 21 ms budget (the paper's
per-scene figure), so ``histogram_quantile`` and budget-miss ratios are exact there.
"""

from __future__ import annotations

import os
import time
from contextlib import contextmanager
from typing import Iterator

from prometheus_client import (CONTENT_TYPE_LATEST, CollectorRegistry, Counter, Gauge, Histogram, Info,
                               disable_created_metrics, generate_latest, multiprocess)

__all__ = ["CONTENT_TYPE_LATEST", "LATENCY_BUCKETS", "PREDICTION_ENDPOINTS", "ServiceMetrics", "Stopwatch"]

# ``*_created`` timestamps double the series count and no panel or alert reads them.
disable_created_metrics()

LATENCY_BUCKETS: tuple[float, ...] = (
    0.0005, 0.001, 0.002, 0.003, 0.004, 0.005, 0.0075, 0.01, 0.0125, 0.015, 0.0175, 0.021,
    0.025, 0.03, 0.04, 0.05, 0.075, 0.1, 0.25, 0.5, 1.0, 2.5,
)
TAIL_INDEX_BUCKETS: tuple[float, ...] = (
    0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 32.0,
)
TRANSPORTS = ("rest", "grpc")
# Endpoints that forecast (the latency budget applies to them, not to probes and scrapes).
PREDICTION_ENDPOINTS = ("/predict", "Predict", "StreamPredict", "/v2/models/saml/infer", "ModelInfer")
# Label values every labelled counter the dashboard and the alerts read starts with, at 0: a series
# that appears only at its first increment reads "No data" in Grafana and an absent series never
# fires a rate alert.
FORECAST_ENDPOINTS = (("rest", "/predict"), ("grpc", "Predict"), ("grpc", "StreamPredict"),
                      ("rest", "/v2/models/saml/infer"), ("grpc", "ModelInfer"))
OK_STATUS = {"rest": "200", "grpc": "OK"}
ERROR_CODES = {"rest": ("401", "408", "413", "415", "422", "429", "500", "503", "504"),
               "grpc": ("INVALID_ARGUMENT", "UNAUTHENTICATED", "RESOURCE_EXHAUSTED", "UNAVAILABLE",
                        "DEADLINE_EXCEEDED", "INTERNAL")}
REFUSAL_REASONS = ("unauthenticated", "rate_limited")  # service.security.Refusal.reason
FRAME_OUTCOMES = ("predicted", "skipped", "rejected")  # service.streaming.FrameAnswer.outcome
SKIP_REASONS = ("insufficient_history", "not_in_frame", "unknown_agent")  # service.streaming.SKIP_*
NO_TAIL_EVENT = "none"


class ServiceMetrics:
    """The service's metric families.

    Attributes (Prometheus names):
        request_latency: ``saml_request_duration_seconds{transport, endpoint, status}``.
        inference_latency: ``saml_inference_duration_seconds{backend}`` (network only).
        preprocess_latency: ``saml_preprocess_duration_seconds{backend}`` (scene -> batch).
        postprocess_latency: ``saml_postprocess_duration_seconds{backend}`` (batch -> world frame).
        in_flight: ``saml_requests_in_flight{transport}``.
        active_streams: ``saml_active_streams``.
        stream_agents: ``saml_stream_tracked_agents`` (all streams together).
        frames: ``saml_stream_frames_total{outcome}`` (predicted, skipped, rejected).
        errors: ``saml_errors_total{transport, code}`` (not client hang-ups: those are
            ``client_disconnects``).
        client_disconnects: ``saml_client_disconnects_total{transport}``: calls whose client went
            away before the answer (REST status 499, gRPC CANCELLED).
        streams_ended: ``saml_streams_ended_total{reason}``: client_closed (the client closed its
            side or cancelled: grpc.aio shows both as the end of the request stream), cancelled
            (the client went away while a frame was being answered), idle (no frame for
            ``stream_idle_timeout_s``), server_limit / peer_limit (refused at open), unavailable
            (no model), shutdown (cut by a graceful shutdown's end).
        connections_closed: ``saml_connections_closed_total{reason}``: HTTP connections the server
            closed: connection_limit (refused at open), header_timeout, body_timeout.
        budget_misses: ``saml_latency_budget_miss_total{transport, endpoint}`` (forecasting
            endpoints slower than ``latency_budget_s``).
        tail_index: ``saml_tail_index`` histogram of predicted Tail Indices.
        tail_events: ``saml_tail_events_total{category}`` (highest TI threshold exceeded).
        predictions: ``saml_predictions_total{tail_category}`` (the model's category 0..C-1).
        skipped_targets: ``saml_skipped_targets_total{reason}`` (stream targets not forecast).
        model_info: ``saml_model_info{name, version, profile, backend}`` = 1.
        model_ready: ``saml_model_ready`` 1 once loaded and warmed up.
    """

    def __init__(self, latency_budget_s: float = 0.021,
                 tail_thresholds: dict[str, float] | None = None) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        self.latency_budget_s = latency_budget_s
        self.tail_thresholds = sorted((tail_thresholds or {}).items(), key=lambda kv: kv[1])
        r = self.registry
        self.request_latency = Histogram(
            "saml_request_duration_seconds", "End-to-end request latency inside the server.",
            ["transport", "endpoint", "status"], buckets=LATENCY_BUCKETS, registry=r)
        self.inference_latency = Histogram(
            "saml_inference_duration_seconds", "Backend (network) time per predictor call.",
            ["backend"], buckets=LATENCY_BUCKETS, registry=r)
        self.preprocess_latency = Histogram(
            "saml_preprocess_duration_seconds", "Scene to padded batch time per predictor call.",
            ["backend"], buckets=LATENCY_BUCKETS, registry=r)
        self.postprocess_latency = Histogram(
            "saml_postprocess_duration_seconds", "Outputs back to the world frame per predictor call.",
            ["backend"], buckets=LATENCY_BUCKETS, registry=r)
        self.in_flight = Gauge("saml_requests_in_flight", "Requests being served.", ["transport"],
                               registry=r, multiprocess_mode="livesum")
        self.active_streams = Gauge("saml_active_streams", "Open StreamPredict streams.", registry=r,
                                    multiprocess_mode="livesum")
        self.stream_agents = Gauge("saml_stream_tracked_agents",
                                   "Agents tracked by all open streams together.", registry=r,
                                   multiprocess_mode="livesum")
        self.frames = Counter("saml_stream_frames", "Stream frames processed, by outcome.",
                              ["outcome"], registry=r)
        self.errors = Counter("saml_errors", "Failed requests and frames, by status code.",
                              ["transport", "code"], registry=r)
        self.client_disconnects = Counter("saml_client_disconnects",
                                          "Calls whose client went away before the answer (REST 499, gRPC "
                                          "CANCELLED); not errors.", ["transport"], registry=r)
        self.refused = Counter("saml_refused", "Calls refused before any work: no valid token, or over "
                               "the client's rate limit.", ["transport", "reason"], registry=r)
        self.streams_ended = Counter("saml_streams_ended", "StreamPredict streams by how they ended.",
                                     ["reason"], registry=r)
        self.connections_closed = Counter("saml_connections_closed",
                                          "HTTP connections closed by the server's limits, by reason.",
                                          ["reason"], registry=r)
        self.budget_misses = Counter("saml_latency_budget_miss",
                                     "Requests slower than the latency budget.",
                                     ["transport", "endpoint"], registry=r)
        self.budget = Gauge("saml_latency_budget_seconds", "The configured latency budget.",
                            registry=r, multiprocess_mode="max")
        self.budget.set(latency_budget_s)
        self.tail_index = Histogram("saml_tail_index", "Predicted Tail Index per target.",
                                    buckets=TAIL_INDEX_BUCKETS, registry=r)
        self.batch_targets = Histogram("saml_batch_targets",
                                       "Targets of the forward each call shared (micro-batching or stream "
                                       "batching on).", buckets=(1, 2, 4, 8, 16, 32, 64, 128, 256), registry=r)
        self.stream_batch_frames = Histogram("saml_stream_batch_frames",
                                             "Stream frames of each inference job (stream batching on).",
                                             buckets=(1, 2, 4, 8, 16, 32, 64), registry=r)
        self.tail_events = Counter("saml_tail_events",
                                   "Targets whose Tail Index exceeds a configured threshold, by the "
                                   "highest threshold exceeded.", ["category"], registry=r)
        self.predictions = Counter("saml_predictions", "Targets forecast, by the model's tail category.",
                                   ["tail_category"], registry=r)
        self.skipped_targets = Counter("saml_skipped_targets",
                                       "Stream targets not forecast, by reason.", ["reason"], registry=r)
        self.model_info = Info("saml_model", "The served model.", registry=r)
        self.model_ready = Gauge("saml_model_ready", "1 once the model is loaded and warmed up.",
                                 registry=r, multiprocess_mode="livemin")
        for transport in TRANSPORTS:
            self.in_flight.labels(transport)
            self.client_disconnects.labels(transport)
            for code in ERROR_CODES[transport]:
                self.errors.labels(transport, code)
            for reason in REFUSAL_REASONS:
                self.refused.labels(transport, reason)
        for transport, endpoint in FORECAST_ENDPOINTS:
            self.budget_misses.labels(transport, endpoint)
            self.request_latency.labels(transport, endpoint, OK_STATUS[transport])
        for outcome in FRAME_OUTCOMES:
            self.frames.labels(outcome)
        for reason in SKIP_REASONS:
            self.skipped_targets.labels(reason)
        for name, _ in self.tail_thresholds:
            self.tail_events.labels(name)

    # ------------------------------------------------------------------------------------------
    def set_model(self, name: str, version: str, profile: str, backend: str, tail_categories: int = 0) -> None:
        """The served model's info; its backend's stage histograms and its ``tail_categories``
        prediction counters start at 0."""
        self.model_info.info({"name": name, "version": version, "profile": profile, "backend": backend})
        for histogram in (self.inference_latency, self.preprocess_latency, self.postprocess_latency):
            histogram.labels(backend)
        for category in range(tail_categories):
            self.predictions.labels(str(category))

    def observe_request(self, transport: str, endpoint: str, status: str, seconds: float) -> None:
        self.request_latency.labels(transport, endpoint, status).observe(seconds)
        if endpoint in PREDICTION_ENDPOINTS and seconds > self.latency_budget_s:
            self.budget_misses.labels(transport, endpoint).inc()

    @contextmanager
    def track_in_flight(self, transport: str) -> Iterator[None]:
        gauge = self.in_flight.labels(transport)
        gauge.inc()
        try:
            yield
        finally:
            gauge.dec()

    def tail_event_category(self, tail_index: float) -> str:
        """The name of the highest threshold ``tail_index`` reaches, else ``"none"``."""
        category = NO_TAIL_EVENT
        for name, threshold in self.tail_thresholds:
            if tail_index >= threshold:
                category = name
        return category

    def observe_prediction(self, tail_index: float, tail_category: int) -> None:
        self.tail_index.observe(tail_index)
        self.predictions.labels(str(tail_category)).inc()
        category = self.tail_event_category(tail_index)
        if category != NO_TAIL_EVENT:
            self.tail_events.labels(category).inc()

    def observe_timing(self, backend: str, preprocess: float, inference: float, postprocess: float) -> None:
        self.preprocess_latency.labels(backend).observe(preprocess)
        self.inference_latency.labels(backend).observe(inference)
        self.postprocess_latency.labels(backend).observe(postprocess)

    def exposition(self) -> bytes:
        """The registry in the Prometheus text format (in multiprocess mode: the sum over the
        processes, and this process's ``saml_model_info``, the same in all)."""
        folder = os.environ.get("PROMETHEUS_MULTIPROC_DIR")
        if not folder:
            return generate_latest(self.registry)
        everyone = CollectorRegistry()
        multiprocess.MultiProcessCollector(everyone, folder)
        return generate_latest(everyone) + generate_latest(self.registry.restricted_registry(["saml_model_info"]))


class Stopwatch:
    """``perf_counter`` seconds since construction."""

    def __init__(self) -> None:
        self.start = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.start
