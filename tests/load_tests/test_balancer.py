"""Two ``saml serve`` processes behind a real nginx (REST and gRPC), one killed mid-run: the
clients see no error beyond the calls the killed one had in flight, the survivor takes the
load, and the health reports follow."""

from __future__ import annotations

import threading
import time

import grpc
import httpx
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc

from load_tests.balancer import Nginx, nginx_binary
from load_tests.server_metrics import MetricsSnapshot
from load_tests.server_process import ServerProcess
from service._proto import forecaster_pb2_grpc as pb_grpc
from tests.load_tests.test_faults import CallLog, rest_worker
from tests.service.conftest import GRPC_OPTIONS
from tests.service.scenes import highway_request
from tests.service.test_grpc_server import request_message

pytestmark = pytest.mark.skipif(nginx_binary() is None, reason="nginx is not installed (apt-get install nginx-light)")

REST_WORKERS = 3


def grpc_worker(target: str, log: CallLog, stop: threading.Event) -> None:
    message = request_message(highway_request())
    with grpc.insecure_channel(target, options=GRPC_OPTIONS) as channel:
        stub = pb_grpc.MotionForecasterStub(channel)
        while not stop.is_set():
            t0 = time.perf_counter()
            try:
                stub.Predict(message, timeout=10)
                log.add(t0, "OK")
            except grpc.RpcError as e:
                log.add(t0, e.code().name)
                time.sleep(0.05)


def forecasts(server: ServerProcess) -> float:
    text = httpx.get(f"{server.http_url}/metrics", trust_env=False, timeout=10).text
    snap = MetricsSnapshot.parse(text)
    return (snap.value("saml_request_duration_seconds_count", endpoint="/predict", status="200")
            + snap.value("saml_request_duration_seconds_count", endpoint="Predict", status="OK"))


def test_a_server_killed_behind_nginx_costs_only_its_in_flight_calls(tiny_checkpoint):
    args = ["--checkpoint", str(tiny_checkpoint), "--intra-op-threads", "1", "--warmup-iterations", "1",
            "--log-level", "info"]
    body = httpx.Request("POST", "http://x", json=highway_request()).content
    with ServerProcess(args) as doomed, ServerProcess(args) as survivor:
        doomed.wait_ready()
        survivor.wait_ready()
        with Nginx([(doomed.http_port, doomed.grpc_port), (survivor.http_port, survivor.grpc_port)]) as lb:
            rest_log, grpc_log, stop = CallLog(), CallLog(), threading.Event()
            threads = [threading.Thread(target=rest_worker, args=(lb.http_url, [body], rest_log, stop))
                       for _ in range(REST_WORKERS)]
            threads.append(threading.Thread(target=grpc_worker, args=(lb.grpc_target, grpc_log, stop)))
            for t in threads:
                t.start()
            time.sleep(3.0)
            doomed_before = forecasts(doomed)
            survivor_before = forecasts(survivor)
            doomed.proc.kill()
            doomed.proc.wait(10)
            t_kill = time.perf_counter()  # dead: every call it had accepted began before this
            time.sleep(4.0)
            stop.set()
            for t in threads:
                t.join(30)
            survivor_after = forecasts(survivor)
            with httpx.Client(base_url=lb.http_url, trust_env=False, timeout=10) as http:
                ready_via_lb = [http.get("/readyz").status_code for _ in range(4)]
            with grpc.insecure_channel(lb.grpc_target, options=GRPC_OPTIONS) as channel:
                health = [health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(), timeout=5).status
                          for _ in range(4)]
            with pytest.raises(httpx.ConnectError):
                httpx.get(f"{doomed.http_url}/readyz", trust_env=False, timeout=2)
            nginx_log = lb.error_log()

    assert doomed_before > 0 and survivor_before > 0, "round-robin reached both servers before the kill"
    for name, log, ok, in_flight in (("rest", rest_log, "200", REST_WORKERS), ("grpc", grpc_log, "OK", 1)):
        failed = [(start, outcome) for start, _, outcome in log.calls if outcome != ok]
        after_kill = [c for c in log.calls if c[0] > t_kill]
        assert len(failed) <= in_flight, (name, failed, nginx_log)
        assert all(start < t_kill for start, _ in failed), (name, "a call sent after the kill failed", failed)
        assert len(after_kill) >= 10 and all(c[2] == ok for c in after_kill), name
    served_after = sum(1 for log in (rest_log, grpc_log) for c in log.calls if c[0] > t_kill)
    assert survivor_after - survivor_before >= served_after - REST_WORKERS - 1  # the survivor took the load
    assert ready_via_lb == [200] * 4
    assert health == [health_pb2.HealthCheckResponse.SERVING] * 4
