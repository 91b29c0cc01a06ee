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
    mc_samples: int | None = Field(None, ge=1, le=256, description="Monte-Carlo samples (default: the checkpoint's)")
    mc: bool = Field(False, description="Monte-Carlo Tail-Index std when a request does not say")
    warmup_iterations: int = Field(3, ge=0, le=100)
    on_model_error: Literal["exit", "not_ready"] = Field(
        "exit", description="a missing/corrupt model: exit non-zero, or stay up and never get ready")

    # --- network -----------------------------------------------------------------------------
    host: str = "127.0.0.1"
    http_port: int = Field(8000, ge=0, le=65535, description="0: any free port (logged)")
    grpc_port: int = Field(50051, ge=0, le=65535, description="0: any free port (logged)")
    grace_period_s: float = Field(10.0, ge=0, description="drain time for in-flight calls on SIGTERM")

    # --- CPU work ----------------------------------------------------------------------------
    workers: int = Field(1, ge=1, le=64, description="inference threads (the bounded executor)")
    intra_op_threads: int | None = Field(None, ge=1, le=256,
                                         description="torch/ORT intra-op threads; default cores // workers")
    max_pending: int = Field(64, ge=1, description="queued + running predictions before 503 / RESOURCE_EXHAUSTED")
    retry_after_s: int = Field(1, ge=1, le=3600, description="retry hint of a refused call: REST Retry-After, "
                                                            "gRPC trailing metadata retry-after (seconds)")

    # --- request limits ----------------------------------------------------------------------
    max_body_bytes: int = Field(8 * 1024 * 1024, ge=1024)
    max_agents: int = Field(256, ge=1)
    max_lanes: int = Field(512, ge=0)
    max_lane_points: int = Field(1000, ge=2, description="points per lane")
    max_history_points: int = Field(400, ge=1, description="timestamps per agent")
    max_targets: int = Field(64, ge=1)
    max_coordinate: float = Field(1e7, gt=0, description="|x|, |y| limit in metres")
    max_speed: float = Field(200.0, gt=0, description="|vx|, |vy| limit in m/s (absurd speeds overflow the "
                                                      "network's float32 inputs)")
    max_id_length: int = Field(128, ge=1)

    # --- streaming ---------------------------------------------------------------------------
    stream_max_agents: int = Field(128, ge=1, description="agents one stream may track")
    stream_evict_after_s: float = Field(1.0, gt=0, description="stream time an agent may go unseen")
    stream_history_slack_s: float = Field(1.0, ge=0, description="history kept beyond the profile's")
    stream_max_points_per_agent: int = Field(256, ge=2, description="ring-buffer length cap")
    stream_max_backlog: int | None = Field(
        None, ge=0, description="frames of one stream that may wait to be answered; past it the oldest is "
                                "answered RESOURCE_EXHAUSTED unprocessed (None: all are answered in order, "
                                "e.g. for log replays; live 10 Hz feeds: 2)")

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
        return self

    # ------------------------------------------------------------------------------------------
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
        return max(1, (os.cpu_count() or 1) // self.workers)
