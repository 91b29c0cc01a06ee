"""Both servers in one process: ``saml serve`` as a subprocess (SIGTERM drains an in-flight
request, health transitions, exit codes, env configuration) and fault handling in-process."""

from __future__ import annotations

import dataclasses
import gc
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import grpc
import httpx
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc

from model.inference.predictor import load_predictor
from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.dataplane import DataPlane
from service.observability import ServiceMetrics
from tests.service.conftest import GRPC_OPTIONS, make_settings, start_in_thread, stop_service
from tests.service.scenes import agent, highway_request
from tests.service.test_grpc_server import request_message

REPO = Path(__file__).resolve().parents[2]
SERVICE = "saml.v1.MotionForecaster"
LISTENING = re.compile(r"listening http=[\d.]+:(\d+) grpc=[\d.]+:(\d+)")
SERVING, NOT_SERVING = health_pb2.HealthCheckResponse.SERVING, health_pb2.HealthCheckResponse.NOT_SERVING


class ServeProcess:
    """``python -m service.cli serve ...`` with its stderr collected in a thread."""

    def __init__(self, args: list[str], env: dict[str, str] | None = None) -> None:
        full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        self.proc = subprocess.Popen([sys.executable, "-m", "service.cli", "serve", *args], cwd=REPO,
                                     env=full_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)

    @property
    def log(self) -> str:
        return "".join(self.lines)

    def ports(self, timeout: float = 90) -> tuple[int, int]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = LISTENING.search(self.log)
            if m:
                return int(m.group(1)), int(m.group(2))
            if self.proc.poll() is not None:
                raise AssertionError(f"serve exited {self.proc.returncode}:\n{self.log}")
            time.sleep(0.05)
        raise AssertionError(f"serve did not bind in {timeout} s:\n{self.log}")

    def wait(self, timeout: float = 60) -> int:
        rc = self.proc.wait(timeout)
        self._reader.join(5)
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


def serve_args(checkpoint: Path, *extra: str) -> list[str]:
    return ["--checkpoint", str(checkpoint), "--http-port", "0", "--grpc-port", "0", "--host", "127.0.0.1",
            "--intra-op-threads", "1", "--grace-period", "5", "--log-level", "info", *extra]


def read_http_response(sock: socket.socket) -> tuple[int, dict]:
    data = b""
    while True:
        chunk = sock.recv(65536)
        if not chunk:
            break
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), json.loads(body)


def test_sigterm_drains_an_in_flight_request_and_health_follows(tiny_checkpoint):
    server = ServeProcess(serve_args(tiny_checkpoint, "--warmup-iterations", "3"))
    try:
        http_port, grpc_port = server.ports()
        channel = grpc.insecure_channel(f"127.0.0.1:{grpc_port}", options=GRPC_OPTIONS)
        watch = health_pb2_grpc.HealthStub(channel).Watch(health_pb2.HealthCheckRequest(service=SERVICE), timeout=120)
        statuses = [next(watch).status]
        while statuses[-1] != SERVING:
            statuses.append(next(watch).status)
        http = httpx.Client(base_url=f"http://127.0.0.1:{http_port}", trust_env=False, timeout=30)
        assert http.get("/readyz").json() == {"ready": True}
        assert http.post("/predict", json=highway_request()).status_code == 200
        http.close()

        # a request in flight: headers and part of the body sent, the rest after SIGTERM
        body = json.dumps(highway_request()).encode()
        sock = socket.create_connection(("127.0.0.1", http_port), timeout=30)
        sock.sendall(b"POST /predict HTTP/1.1\r\nHost: test\r\nContent-Type: application/json\r\n"
                     b"Content-Length: %d\r\n\r\n" % len(body) + body[:200])
        time.sleep(0.3)
        server.proc.send_signal(signal.SIGTERM)
        statuses.append(next(watch).status)  # health goes NOT_SERVING at once
        watch.cancel()
        channel.close()
        time.sleep(0.3)
        with pytest.raises(OSError):  # no new connections while draining
            socket.create_connection(("127.0.0.1", http_port), timeout=2).close()
        sock.sendall(body[200:])
        status, answer = read_http_response(sock)
        sock.close()
        assert status == 200, answer
        assert answer["predictions"][0]["agent_id"] == "ego"
        assert server.wait(30) == 0, server.log
    finally:
        server.kill()
    if statuses[0] == NOT_SERVING:  # observed before warm-up finished
        assert statuses[:2] == [NOT_SERVING, SERVING]
    assert statuses[-2:] == [SERVING, NOT_SERVING]
    assert "shutting down" in server.log and "stopped" in server.log


def test_the_heap_is_frozen_after_the_warm_up_unless_turned_off(tiny_checkpoint):
    """``gc_freeze``: once warm, every object alive is in the collector's permanent generation
    (full collections no longer walk the model and the libraries); ``SAML_GC_FREEZE=false`` keeps
    the collector as it was."""
    gc.unfreeze()
    svc = start_in_thread(make_settings(tiny_checkpoint, gc_freeze=False))
    try:
        assert gc.get_freeze_count() == 0
    finally:
        stop_service(svc)
    svc = start_in_thread(make_settings(tiny_checkpoint))
    try:
        assert gc.get_freeze_count() > 10_000  # torch alone holds far more tracked objects
        assert svc.http.post("/predict", json=highway_request()).status_code == 200
    finally:
        stop_service(svc)


def test_missing_model_exits_non_zero_with_a_clear_message(tmp_path):
    server = ServeProcess(["--checkpoint", str(tmp_path / "missing.pt"), "--http-port", "0", "--grpc-port", "0"])
    try:
        assert server.wait(60) == 3
    finally:
        server.kill()
    assert f"model file not found: {tmp_path / 'missing.pt'}" in server.log


def test_corrupt_model_can_stay_up_not_ready(tiny_checkpoint, tmp_path):
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a checkpoint")
    env = {"SAML_CHECKPOINT": str(corrupt), "SAML_ON_MODEL_ERROR": "not_ready", "SAML_HTTP_PORT": "0",
           "SAML_GRPC_PORT": "0", "SAML_GRACE_PERIOD_S": "1"}
    server = ServeProcess([], env=env)
    try:
        http_port, grpc_port = server.ports()
        http = httpx.Client(base_url=f"http://127.0.0.1:{http_port}", trust_env=False, timeout=30)
        assert http.get("/healthz").status_code == 200
        ready = http.get("/readyz")
        assert ready.status_code == 503 and "cannot load model" in ready.json()["reason"]
        r = http.post("/predict", json=highway_request())
        assert r.status_code == 503 and r.json()["error"] == "unavailable"
        assert http.get("/v1/model").status_code == 503
        http.close()
        with grpc.insecure_channel(f"127.0.0.1:{grpc_port}", options=GRPC_OPTIONS) as channel:
            health = health_pb2_grpc.HealthStub(channel)
            assert health.Check(health_pb2.HealthCheckRequest(service=SERVICE), timeout=10).status == NOT_SERVING
        server.proc.send_signal(signal.SIGTERM)
        assert server.wait(30) == 0
    finally:
        server.kill()
    assert "cannot load model" in server.log and "corrupt.pt" in server.log


def _broken_plane(tiny_checkpoint, **overrides) -> tuple[DataPlane, object]:
    settings = make_settings(tiny_checkpoint, **overrides)
    real = load_predictor(tiny_checkpoint)
    dp = DataPlane(settings, ServiceMetrics(settings.latency_budget_s, settings.tail_thresholds))
    dp.set_predictor(dataclasses.replace(real, profile=dataclasses.replace(real.profile, history_steps=40)))
    return dp, settings


def test_a_failing_model_answers_503_and_internal_and_keeps_serving(tiny_checkpoint):
    """A real predictor whose profile does not fit its network raises on every call (no warm-up,
    so the fault shows only once serving)."""
    dp, settings = _broken_plane(tiny_checkpoint, warmup_iterations=0)
    svc = start_in_thread(settings, dataplane=dp)
    try:
        req = highway_request()
        req["agents"][0] = agent("ego", 0.0, 0.0, 20.0, seconds=8.0)
        for _ in range(2):
            r = svc.http.post("/predict", json=req)
            assert r.status_code == 503 and r.json()["error"] == "internal"
            assert "prediction failed" in r.json()["message"] and "error id" in r.json()["message"]
            assert "RuntimeError" not in r.text  # exception classes stay in the log (issue 11)
        with svc.channel() as channel:
            stub = pb_grpc.MotionForecasterStub(channel)
            with pytest.raises(grpc.RpcError) as info:
                stub.Predict(request_message(req), timeout=30)
            assert info.value.code() == grpc.StatusCode.INTERNAL
            frames = [pb.Frame(frame_id=i, timestamp=0.2 * i,
                               agents=[pb.AgentState(id="ego", type="vehicle", x=4.0 * i)]) for i in range(42)]
            answers = list(stub.StreamPredict(iter(frames), timeout=60))
        assert len(answers) == 42
        assert answers[-1].error.code == "INTERNAL"  # 8 s of history: the network ran and failed
        assert not answers[10].HasField("error")
        assert svc.http.get("/healthz").status_code == 200
        assert 'saml_errors_total{code="503",transport="rest"} 2.0' in svc.metrics_text()
    finally:
        stop_service(svc)


def test_a_backend_failing_at_warmup_exits_or_stays_not_ready(tiny_checkpoint):
    dp, settings = _broken_plane(tiny_checkpoint, on_model_error="exit")
    svc = start_in_thread(settings, wait_ready=False, dataplane=dp)
    svc.thread.join(30)
    assert not svc.thread.is_alive() and svc.runtime.exit_code == 3
    svc.http.close()

    dp, settings = _broken_plane(tiny_checkpoint, on_model_error="not_ready")
    svc = start_in_thread(settings, wait_ready=False, dataplane=dp)
    try:
        deadline = time.monotonic() + 30
        while "warm-up failed" not in svc.http.get("/readyz").json()["reason"]:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        ready = svc.http.get("/readyz")
        assert ready.status_code == 503 and "see the server log" in ready.json()["reason"]
        assert "RuntimeError" not in ready.text
        assert svc.http.post("/predict", json=highway_request()).status_code == 503
        with svc.channel() as channel:
            status = health_pb2_grpc.HealthStub(channel).Check(
                health_pb2.HealthCheckRequest(service=SERVICE), timeout=10).status
        assert status == NOT_SERVING
    finally:
        stop_service(svc)
    assert svc.runtime.exit_code == 0
