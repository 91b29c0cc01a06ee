"""Service settings: environment variables ``SAML_<FIELD>`` (e.g. ``SAML_HTTP_PORT=8000``,
``SAML_TAIL_THRESHOLDS='{"high": 4}'``), overridden by ``saml serve`` flags."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

Backend = Literal["onnx", "torchscript", "torch"]
SUFFIX_BACKEND: dict[str, Backend] = {".onnx": "onnx", ".ts": "torchscript", ".pt": "torch"}


class ServiceSettings(BaseSettings):
    """Everything ``saml serve`` can be told. Limits bound what one request may carry."""

    model_config = SettingsConfigDict(env_prefix="SAML_", extra="forbid", validate_default=True)

    # --- the model ---------------------------------------------------------------------------
    checkpoint: Path | None = Field(None, description="training checkpoint (.pt, torch backend)")
    model: Path | None = Field(None, description="exported model (.onnx / .ts) or checkpoint")
    backend: Backend | None = Field(None, description="default: from the file's suffix")
    export_cache: Path | None = Field(None, description="folder of the exports of a checkpoint served with "
                                                        "backend onnx or torchscript (default "
                                                        "$XDG_CACHE_HOME/saml/exports, ~/.cache/saml/exports)")
    mc_samples: int | None = Field(None, ge=1, le=256, description="Monte-Carlo samples (default: the checkpoint's)")
    max_neighbours: int | None = Field(None, ge=1, description="neighbours each target's forecast sees, nearest "
                                                               "first (default: the model profile's, 32 on "
                                                               "highway); fewer is a faster forward over many "
                                                               "targets at a small cost in accuracy (README)")
    mc: bool = Field(False, description="Monte-Carlo Tail-Index std when a request does not say")
    warmup_iterations: int = Field(3, ge=0, le=100)
    on_model_error: Literal["exit", "not_ready"] = Field(
        "exit", description="a missing/corrupt model: exit non-zero, or stay up and never get ready")

    # --- network -----------------------------------------------------------------------------
    host: str = "127.0.0.1"
    http_port: int = Field(8000, ge=0, le=65535, description="0: any free port (logged)")
    grpc_port: int = Field(50051, ge=0, le=65535, description="0: any free port (logged)")
    grace_period_s: float = Field(10.0, ge=0, description="drain time for in-flight calls on SIGTERM")

    # --- security ----------------------------------------------------------------------------
    tls_cert: Path | None = Field(None, description="PEM certificate (chain) of the server: HTTPS and gRPC over TLS")
    tls_key: Path | None = Field(None, description="PEM private key of tls_cert")
    tls_client_ca: Path | None = Field(None, description="PEM CA bundle: clients must present a certificate it "
                                                         "signed (mutual TLS)")
    auth_token_file: Path | None = Field(None, description="bearer tokens, one a line (re-read when it changes); "
                                                           "with it or SAML_AUTH_TOKENS every route but the "
                                                           "health probes needs 'Authorization: Bearer <token>'")
    metrics_open: bool = Field(True, description="/metrics answers without a token when authentication is on")
    docs: bool = Field(True, description="serve /docs, /redoc and /openapi.json")
    rate_limit: float | None = Field(None, gt=0, description="calls per second per client (its token, else its "
                                                             "address); past it 429 / RESOURCE_EXHAUSTED")
    rate_burst: int | None = Field(None, ge=1, description="calls a client may make at once (default: "
                                                           "max(1, rate_limit))")

    # --- CPU work ----------------------------------------------------------------------------
    workers: int = Field(1, ge=0, le=64, description="inference threads (the bounded executor); 0: each call "
                         "runs on the event loop's thread, without a thread hand-off (for one core)")
    device: Literal["cpu", "cuda"] = Field("cpu", description="where the model runs: cuda is ONNX Runtime's "
                                           "CUDA provider (TensorRT's where installed) or torch on the GPU")
    processes: int = Field(1, ge=1, le=64, description="server processes sharing the two ports (SO_REUSEPORT), "
                           "each with its own workers; /metrics sums them")
    reuse_port: bool = Field(False, description="bind both ports with SO_REUSEPORT (set in the processes of "
                             "processes > 1)")
    intra_op_threads: int | None = Field(None, ge=1, le=256,
                                         description="torch/ORT intra-op threads; default cores // (workers x processes)")
    gc_freeze: bool = Field(True, description="after the warm-up, move every object alive to the garbage "
                            "collector's permanent generation (full collections stop walking the model "
                            "and libraries: no ~100 ms pauses under load)")
    max_pending: int = Field(64, ge=1, description="queued + running predictions before 503 / RESOURCE_EXHAUSTED")
    batch_wait_ms: float = Field(0.0, ge=0, le=50, description="micro-batching: calls reaching the forward "
                                 "within this many ms of each other share one (0: off; needs workers >= 2; "
                                 "service.micro_batcher)")
    batch_max_targets: int = Field(64, ge=1, le=4096, description="a shared forward gathers at most this many "
                                                                  "targets")
    retry_after_s: int = Field(1, ge=1, le=3600, description="retry hint of a refused call: REST Retry-After, "
                                                            "gRPC trailing metadata retry-after (seconds)")

    # --- request limits ----------------------------------------------------------------------
    max_body_bytes: int | None = Field(None, ge=1024,
                                       description="request size limit (REST body, gRPC message); default: the "
                                                   "largest request the other limits allow "
                                                   "(``largest_request_bytes``, 9.7 MiB with the defaults)")
    max_agents: int = Field(256, ge=1)
    max_lanes: int = Field(512, ge=0)
    max_lane_points: int = Field(1000, ge=2, description="points per lane")
    max_history_points: int = Field(400, ge=1, description="timestamps per agent")
    max_total_history_points: int = Field(32768, ge=1, description="timestamps of all agents of a request together")
    max_total_lane_points: int = Field(65536, ge=2, description="points of all lanes of a request together")
    max_targets: int = Field(64, ge=1)
    max_coordinate: float = Field(1e7, gt=0, description="|x|, |y| limit in metres")
    max_speed: float = Field(200.0, gt=0, description="|vx|, |vy| limit in m/s (absurd speeds overflow the "
                                                      "network's float32 inputs)")
    max_timestamp_s: float = Field(1e9, gt=0, description="|t| limit in seconds (at 1e16 s float64 steps are 2 s: "
                                                          "every future time would collapse)")
    max_id_length: int = Field(128, ge=1, description="characters of an agent or lane id")
    request_timeout_s: float = Field(5.0, gt=0, description="deadline of one prediction (queue + work) once its "
                                                            "request is read; past it REST 503 / gRPC "
                                                            "DEADLINE_EXCEEDED and the work is dropped")

    # --- lanes -------------------------------------------------------------------------------
    lane_crop_radius_m: float = Field(200.0, gt=0, description="lanes are cut to the box this far around the "
                                                               "targets before resampling (never less than the "
                                                               "profile's radius plus one lane segment)")
    max_lane_length_m: float = Field(100_000.0, gt=0, description="metres of lane left after cropping, all lanes "
                                                                  "of a request or stream together")
    max_lane_segments: int = Field(4096, ge=1, description="lane segments left after cropping and resampling")
    lane_cache_bytes: int = Field(64 * 1024 * 1024, ge=0, description="memory of the per-map lane cache (LRU)")

    # --- HTTP connections --------------------------------------------------------------------
    http_header_timeout_s: float = Field(5.0, gt=0, description="a connection must finish a request's headers "
                                                                "this long after opening or starting it")
    http_body_timeout_s: float = Field(10.0, gt=0, description="a request body must arrive within this time (408)")
    http_keepalive_timeout_s: float = Field(5.0, gt=0, description="an idle keep-alive connection is closed after it")
    http_max_connections: int = Field(256, ge=1, description="open HTTP connections; past it a new one is answered "
                                                             "503 and closed at once")
    max_buffered_body_bytes: int = Field(64 * 1024 * 1024, ge=1024,
                                         description="request bodies held in memory by all connections together; "
                                                     "past it 503 + Retry-After")

    # --- gRPC connections --------------------------------------------------------------------
    grpc_max_concurrent_streams: int = Field(100, ge=1, description="HTTP/2 streams per connection (calls beyond it "
                                                                    "wait in the client)")
    grpc_max_streams: int = Field(256, ge=1, description="open StreamPredict streams on the server")
    grpc_max_streams_per_peer: int = Field(64, ge=1, description="open StreamPredict streams per client address")
    grpc_keepalive_time_s: float = Field(60.0, gt=0, description="the server pings an idle connection this often")
    grpc_keepalive_timeout_s: float = Field(20.0, gt=0, description="and closes it when a ping is not answered in time")
    grpc_max_connection_idle_s: float = Field(300.0, gt=0, description="a connection without calls is closed after it")
    grpc_max_connection_age_s: float | None = Field(
        None, gt=0, description="connections are closed after this age (None: never; set it behind a balancer: a "
                                "closed stream loses its track history)")
    grpc_max_connection_age_grace_s: float = Field(30.0, ge=0, description="calls get this long to end after the age")

    # --- streaming ---------------------------------------------------------------------------
    stream_max_agents: int = Field(128, ge=1, description="agents one stream may track")
    stream_evict_after_s: float = Field(1.0, gt=0, description="stream time an agent may go unseen")
    stream_history_slack_s: float = Field(1.0, ge=0, description="history kept beyond the profile's")
    stream_max_points_per_agent: int = Field(256, ge=2, description="ring-buffer length cap")
    stream_idle_timeout_s: float = Field(10.0, gt=0, description="a stream with no frame this long after its last "
                                                                 "answer is closed (DEADLINE_EXCEEDED)")
    stream_batch_max_frames: int = Field(
        32, ge=1, le=256, description="frames of different streams waiting for the inference pool at the same "
                                     "moment go to it as one job of at most this many, with shared forwards "
                                     "(1: one frame a job; service.stream_batcher)")
    stream_max_backlog: int | None = Field(
        None, ge=0, description="frames of one stream that may wait to be answered; past it the oldest is "
                                "answered RESOURCE_EXHAUSTED unprocessed (None: all are answered in order, "
                                "e.g. for log replays; live 10 Hz feeds: 2)")

    # --- browser views -----------------------------------------------------------------------
    viz: bool = Field(True, description="serve the forecast view /viz and the tail-event table /viz/tail")
    grafana_url: str | None = Field(None, description="link from /viz/tail to the Grafana tail-event panel")

    # --- tail-event explorer -----------------------------------------------------------------
    tail_events_capacity: int = Field(200, ge=0, description="forecasts in the top Tail-Index categories kept for "
                                                             "GET /v1/tail-events (0: off)")
    tail_events_top_categories: int = Field(2, ge=1, description="how many of the model's highest categories count "
                                                                 "as tail events")
    tail_events_max_request_bytes: int = Field(256 * 1024, ge=0, description="a tail event keeps its request (to "
                                                                            "show it again) up to this JSON size")

    # --- observability -----------------------------------------------------------------------
    latency_budget_s: float = Field(0.021, gt=0, description="per-request budget (the paper's 21 ms)")
    tail_thresholds: dict[str, float] = Field(
        default_factory=lambda: {"elevated": 2.0, "high": 4.0, "extreme": 8.0},
        description="tail-event category -> Tail-Index threshold (TI is trained on the ADE scale, metres)")
    log_level: Literal["critical", "error", "warning", "info", "debug"] = "info"

    @field_validator("tail_thresholds")
    @classmethod
    def _thresholds_finite(cls, v: dict[str, float]) -> dict[str, float]:
        for name, thr in v.items():
            if not name or not (thr == thr) or thr in (float("inf"), float("-inf")):
                raise ValueError(f"tail_thresholds[{name!r}] must be a finite number, got {thr}")
        return dict(sorted(v.items(), key=lambda kv: kv[1]))

    @model_validator(mode="after")
    def _one_model(self) -> "ServiceSettings":
        if self.checkpoint is not None and self.model is not None:
            raise ValueError("give either checkpoint or model, not both")
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ValueError("give tls_cert and tls_key together")
        if self.tls_client_ca is not None and self.tls_cert is None:
            raise ValueError("tls_client_ca needs tls_cert and tls_key")
        if self.rate_burst is not None and self.rate_limit is None:
            raise ValueError("rate_burst needs rate_limit")
        if self.max_body_bytes is None:
            self.max_body_bytes = self.largest_request_bytes()
        return self

    # ------------------------------------------------------------------------------------------
    def total_history_points(self) -> int:
        """Timestamps one request may carry, all agents together."""
        return min(self.max_total_history_points, self.max_agents * self.max_history_points)

    def total_lane_points(self) -> int:
        """Lane points one request may carry, all lanes together."""
        return min(self.max_total_lane_points, self.max_lanes * self.max_lane_points)

    def largest_request_bytes(self) -> int:
        """Bytes of the largest JSON request within the limits, written as ``json.dumps`` writes
        it: every number at its longest (24 characters, ``-1.2345678901234567e-100``), every id
        and the scene id at full length in characters that JSON escapes as surrogate pairs
        (12 bytes each), every optional field present. (Whitespace beyond ``json.dumps``' own is
        not counted: JSON allows any amount.)"""
        number = 24 + 2  # and ", "

        def keys(*names: str) -> int:  # '"name": ' and ', '
            return sum(len(n) + 6 for n in names)

        def string(chars: int) -> int:
            return 12 * chars + 2

        agent = (2 + keys("id", "type", "t", "x", "y", "vx", "vy", "heading", "length", "width")
                 + string(self.max_id_length) + len('"unknown"') + 2 * number + 6 * 2 + 2)
        lane = 2 + keys("id", "points") + string(self.max_id_length) + 2 + 2
        point = 2 + 2 * number + 2
        root = 2 + keys("scene_id", "agents", "lanes", "targets", "num_modes", "mc") + string(256) + 3 * 2 + number + 5
        return (root + self.max_agents * agent + 6 * number * self.total_history_points()
                + self.max_lanes * lane + point * self.total_lane_points()
                + self.max_targets * (string(self.max_id_length) + 2))

    # ------------------------------------------------------------------------------------------
    def resolved_rate_burst(self) -> int:
        if self.rate_burst is not None:
            return self.rate_burst
        return max(1, round(self.rate_limit or 1))

    def model_path(self) -> Path | None:
        return self.checkpoint if self.checkpoint is not None else self.model

    def resolved_backend(self) -> Backend:
        """The backend asked for, else the one the file's suffix implies (torch for ``.pt``)."""
        if self.backend is not None:
            return self.backend
        path = self.model_path()
        return SUFFIX_BACKEND.get(path.suffix, "torch") if path is not None else "torch"

    def resolved_intra_op_threads(self) -> int:
        if self.intra_op_threads is not None:
            return self.intra_op_threads
        return max(1, (os.cpu_count() or 1) // (max(self.workers, 1) * self.processes))
