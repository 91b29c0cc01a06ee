"""Fixtures of the service tests: a tiny real checkpoint (trained in seconds) and the real REST
and gRPC servers on free loopback ports, in a thread of the test process."""

from __future__ import annotations

import asyncio
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import grpc
import httpx
import pytest

from service.dataplane import DataPlane
from service.server import ServiceRuntime
from service.settings import ServiceSettings

TEST_LIMITS = dict(max_agents=40, max_lanes=12, max_lane_points=60, max_history_points=120, max_targets=6,
                   max_coordinate=1e5, max_body_bytes=256 * 1024, stream_max_agents=8,
                   stream_evict_after_s=0.5, stream_history_slack_s=0.5)
GRPC_OPTIONS = [("grpc.enable_http_proxy", 0)]


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real SAML checkpoint (highway profile, d_model 32) trained for 3 steps."""
    from model.training.trainer import TrainConfig, train
    from tests.synthetic import write_synthetic_shards

    root = tmp_path_factory.mktemp("tiny-model")
    data = write_synthetic_shards(root / "shards", n=48)
    train(TrainConfig(data=[f"sim:{data}"], out=str(root / "run"), epochs=1, batch_size=16, max_steps=3,
                      progress=False, model_overrides={"d_model": 32, "btp_hidden": 32, "btp_latent": 16}))
    return root / "run" / "best.pt"


def make_settings(checkpoint: Path, **overrides) -> ServiceSettings:
    base = dict(checkpoint=checkpoint, http_port=0, grpc_port=0, intra_op_threads=1, warmup_iterations=1,
                grace_period_s=2.0, log_level="warning", **TEST_LIMITS)
    base.update(overrides)
    return ServiceSettings(**base)


@dataclass
class RunningService:
    runtime: ServiceRuntime
    thread: threading.Thread
    http: httpx.Client

    @property
    def grpc_target(self) -> str:
        return f"127.0.0.1:{self.runtime.grpc_port}"

    def channel(self) -> grpc.Channel:
        return grpc.insecure_channel(self.grpc_target, options=GRPC_OPTIONS)

    def metrics_text(self) -> str:
        return self.http.get("/metrics").text


def start_in_thread(settings: ServiceSettings, wait_ready: bool = True,
                    dataplane: DataPlane | None = None) -> RunningService:
    """Serve in a thread of this process; with ``dataplane``, over that one (already loaded)."""
    runtime = ServiceRuntime(settings, dataplane)
    if dataplane is None:
        runtime.dataplane.load()
    thread = threading.Thread(target=lambda: asyncio.run(runtime.serve(install_signal_handlers=False)),
                              name="saml-test-service", daemon=True)
    thread.start()
    if not runtime.bound.wait(30):
        raise RuntimeError("the test service did not bind its ports in 30 s")
    http = httpx.Client(base_url=f"http://127.0.0.1:{runtime.http_port}", trust_env=False, timeout=30)
    if wait_ready:
        deadline = time.monotonic() + 60
        while http.get("/readyz").status_code != 200:
            if time.monotonic() > deadline:
                raise RuntimeError("the test service did not get ready in 60 s")
            time.sleep(0.05)
    return RunningService(runtime, thread, http)


def stop_service(svc: RunningService) -> None:
    svc.http.close()
    svc.runtime.request_stop()
    svc.thread.join(30)


@pytest.fixture(scope="session")
def service(tiny_checkpoint: Path) -> Iterator[RunningService]:
    """Both servers over the tiny model, ready."""
    svc = start_in_thread(make_settings(tiny_checkpoint))
    yield svc
    stop_service(svc)
