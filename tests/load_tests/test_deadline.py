"""The per-call deadline (issue 11): past ``request_timeout_s`` (or a gRPC client's shorter
deadline) a call is answered 503 / DEADLINE_EXCEEDED at once and its work is dropped (a queued
call never runs); a gRPC client that cancels mid-call is a disconnect, not an error.

One inference thread and a real predictor that sleeps ``SERVICE_S`` per forecast, so the
deadline is passed on purpose and the dropped work can be counted."""

from __future__ import annotations

import asyncio
import json
import logging
import threading
import time

import grpc
import httpx
import pytest

from load_tests.server_metrics import MetricsSnapshot
from model.inference.predictor import load_predictor
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.dataplane import DataPlane
from service.observability import ServiceMetrics
from tests.load_tests.conftest import SlowPredictor
from tests.service.conftest import make_settings, start_in_thread, stop_service
from tests.service.scenes import highway_request
from tests.service.test_grpc_server import request_message

SERVICE_S = 0.8
DEADLINE_S = 0.4


class CountingPredictor(SlowPredictor):
    """``SlowPredictor`` that counts the forecasts it was asked for."""

    def __init__(self, inner, delay_s: float) -> None:
        super().__init__(inner, delay_s)
        self.calls = 0
        self.lock = threading.Lock()

    def predict(self, *args, **kwargs):
        with self.lock:
            self.calls += 1
        return super().predict(*args, **kwargs)


@pytest.fixture(scope="module")
def deadline_service(tiny_checkpoint):
    settings = make_settings(tiny_checkpoint, workers=1, request_timeout_s=DEADLINE_S, warmup_iterations=0)
    dp = DataPlane(settings, ServiceMetrics(settings.latency_budget_s, settings.tail_thresholds))
    predictor = CountingPredictor(load_predictor(tiny_checkpoint), SERVICE_S)
    dp.set_predictor(predictor)
    svc = start_in_thread(settings, dataplane=dp)
    svc.predictor = predictor  # type: ignore[attr-defined]
    yield svc
    stop_service(svc)


def idle(svc, seconds: float = SERVICE_S + 0.3) -> int:
    """Let the worker finish what it runs; the predictor's call count then."""
    time.sleep(seconds)
    return svc.predictor.calls


def test_calls_past_the_deadline_are_503_at_once_and_queued_work_is_dropped(deadline_service):
    body = json.dumps(highway_request()).encode()
    calls0 = idle(deadline_service)

    async def three():
        async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{deadline_service.runtime.http_port}",
                                     trust_env=False, timeout=30) as http:
            async def one():
                t0 = time.perf_counter()
                r = await http.post("/predict", content=body, headers={"content-type": "application/json"})
                return r, time.perf_counter() - t0
            return await asyncio.gather(*(one() for _ in range(3)))

    answers = asyncio.run(three())
    for r, secs in answers:
        assert r.status_code == 503 and r.json()["error"] == "deadline_exceeded", r.text
        assert r.headers["retry-after"] == "1"
        assert secs < SERVICE_S  # answered at the deadline, not when the work would have ended
    assert idle(deadline_service) - calls0 == 1  # the running call finished; the two queued never ran
    snap = MetricsSnapshot.parse(deadline_service.metrics_text())
    assert snap.value("saml_errors_total", transport="rest", code="503") >= 3


def test_grpc_calls_get_the_servers_deadline_and_the_clients_shorter_one(deadline_service):
    calls0 = idle(deadline_service)
    with deadline_service.channel() as channel:
        stub = pb_grpc.MotionForecasterStub(channel)
        with pytest.raises(grpc.RpcError) as server_deadline:
            stub.Predict(request_message(highway_request()), timeout=30)
        assert server_deadline.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
        assert dict(server_deadline.value.trailing_metadata())["retry-after"] == "1"
        assert "deadline of 0.4 s" in server_deadline.value.details()
        idle(deadline_service)  # the first call's forecast ends
        busy = stub.Predict.future(request_message(highway_request()), timeout=30)  # occupies the worker
        time.sleep(0.1)
        with pytest.raises(grpc.RpcError) as client_deadline:
            stub.Predict(request_message(highway_request()), timeout=0.2)
        assert client_deadline.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
        with pytest.raises(grpc.RpcError):
            busy.result()
    # the first and the busy call ran; the one queued behind with a 0.2 s client deadline did not
    assert idle(deadline_service) - calls0 == 2


def test_a_grpc_client_cancelling_mid_call_is_a_disconnect_not_an_error(deadline_service, caplog):
    caplog.set_level(logging.INFO, logger="saml")
    idle(deadline_service)
    before = MetricsSnapshot.parse(deadline_service.metrics_text())
    with deadline_service.channel() as channel:
        call = pb_grpc.MotionForecasterStub(channel).Predict.future(request_message(highway_request()), timeout=30)
        time.sleep(0.15)
        call.cancel()
    deadline = time.monotonic() + 10
    key = dict(transport="grpc")
    while MetricsSnapshot.parse(deadline_service.metrics_text()).value("saml_client_disconnects_total", **key) == \
            before.value("saml_client_disconnects_total", **key):
        assert time.monotonic() < deadline, "the cancelled call was not counted"
        time.sleep(0.05)
    after = MetricsSnapshot.parse(deadline_service.metrics_text())
    assert after.value("saml_errors_total", **key) == before.value("saml_errors_total", **key)
    assert after.value("saml_request_duration_seconds_count", endpoint="Predict", status="CANCELLED") == \
        before.value("saml_request_duration_seconds_count", endpoint="Predict", status="CANCELLED") + 1
    gone = [r for r in caplog.records if "went away during Predict" in r.getMessage()]
    assert len(gone) == 1 and gone[0].levelno == logging.INFO
    assert deadline_service.http.get("/healthz").status_code == 200


def test_the_warm_up_is_not_held_to_a_request_deadline(tiny_checkpoint):
    """A 10 ms request deadline, a warm-up that takes longer: the service still gets ready."""
    svc = start_in_thread(make_settings(tiny_checkpoint, request_timeout_s=0.01, warmup_iterations=3))
    try:
        assert svc.http.get("/readyz").json() == {"ready": True}
    finally:
        stop_service(svc)
