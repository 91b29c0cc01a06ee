"""A burst above capacity: past ``max_pending`` calls are refused at once (REST 503 + Retry-After,
gRPC RESOURCE_EXHAUSTED + ``retry-after`` trailing metadata, a stream frame answered with
RESOURCE_EXHAUSTED while the stream goes on), and the service recovers when the burst is over.

Capacity is made small and slow on purpose: one inference thread, ``max_pending=2``, and a real
predictor that sleeps ``SERVICE_S`` per forecast, so "fast" can be judged against it."""

from __future__ import annotations

import asyncio
import json
import time

import grpc
import httpx
import pytest

from model.inference.predictor import load_predictor
from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.dataplane import DataPlane
from service.observability import ServiceMetrics
from tests.load_tests.conftest import SlowPredictor
from tests.service.conftest import GRPC_OPTIONS, make_settings, start_in_thread, stop_service
from tests.service.scenes import highway_request
from tests.service.test_grpc_server import request_message

SERVICE_S = 1.0
BURST = 12
RETRY_AFTER_S = 7


@pytest.fixture(scope="module")
def slow_service(tiny_checkpoint):
    settings = make_settings(tiny_checkpoint, workers=1, max_pending=2, retry_after_s=RETRY_AFTER_S)
    dp = DataPlane(settings, ServiceMetrics(settings.latency_budget_s, settings.tail_thresholds))
    dp.set_predictor(SlowPredictor(load_predictor(tiny_checkpoint), SERVICE_S))
    svc = start_in_thread(settings, dataplane=dp)
    yield svc
    stop_service(svc)


def _url(svc) -> str:
    return f"http://127.0.0.1:{svc.runtime.http_port}"


async def _timed(coro):
    t0 = time.perf_counter()
    result = await coro
    return result, time.perf_counter() - t0


def test_rest_burst_is_refused_fast_with_retry_after_and_recovers(slow_service):
    body = json.dumps(highway_request()).encode()

    async def burst():
        async with httpx.AsyncClient(base_url=_url(slow_service), trust_env=False, timeout=30) as client:
            post = lambda: client.post("/predict", content=body, headers={"content-type": "application/json"})  # noqa: E731
            return await asyncio.gather(*(_timed(post()) for _ in range(BURST)))

    answers = asyncio.run(burst())
    ok = [(r, dt) for r, dt in answers if r.status_code == 200]
    refused = [(r, dt) for r, dt in answers if r.status_code != 200]
    assert 2 <= len(ok) <= 3, [r.status_code for r, _ in answers]  # one running + one queued
    assert all(dt >= SERVICE_S for _, dt in ok)
    for r, dt in refused:
        assert r.status_code == 503 and r.json()["error"] == "overloaded"
        assert "server busy" in r.json()["message"] and "limit 2" in r.json()["message"]
        assert r.headers["retry-after"] == str(RETRY_AFTER_S)
        assert dt < SERVICE_S / 2  # refused at once, not after waiting for capacity
    # recovered: the next calls are served, nothing is left in flight
    for _ in range(2):
        assert slow_service.http.post("/predict", json=highway_request()).status_code == 200
    # nothing left in flight but the /metrics scrape itself (a call's gauge is decremented just
    # after its answer is sent, so the last one may still be on its way out)
    deadline = time.monotonic() + 5
    while 'saml_requests_in_flight{transport="rest"} 1.0' not in (text := slow_service.metrics_text()):
        assert time.monotonic() < deadline, text
        time.sleep(0.05)
    assert f'saml_errors_total{{code="503",transport="rest"}} {float(len(refused))}' in text


def test_grpc_burst_is_resource_exhausted_with_a_retry_hint_and_recovers(slow_service):
    msg = request_message(highway_request())

    async def burst():
        async with grpc.aio.insecure_channel(slow_service.grpc_target, options=GRPC_OPTIONS) as ch:
            # connected before the clock starts: the refusals' time, not the connection's, is judged
            await asyncio.wait_for(ch.channel_ready(), 10)
            stub = pb_grpc.MotionForecasterStub(ch)

            async def one():
                try:
                    await stub.Predict(msg, timeout=30)
                    return "OK", None
                except grpc.aio.AioRpcError as e:
                    return e.code().name, (e.details(), dict(e.trailing_metadata() or ()))

            return await asyncio.gather(*(_timed(one()) for _ in range(BURST)))

    answers = asyncio.run(burst())
    codes = [code for (code, _), _ in answers]
    assert 2 <= codes.count("OK") <= 3, codes
    for (code, info), dt in answers:
        if code == "OK":
            assert dt >= SERVICE_S
            continue
        details, trailing = info
        assert code == "RESOURCE_EXHAUSTED" and "server busy" in details
        assert trailing["retry-after"] == str(RETRY_AFTER_S)
        assert dt < SERVICE_S / 2
    with slow_service.channel() as ch:
        resp = pb_grpc.MotionForecasterStub(ch).Predict(msg, timeout=30)
    assert [p.agent_id for p in resp.predictions] == ["ego"]


def test_a_stream_frame_is_refused_under_overload_and_the_stream_goes_on(slow_service):
    body = json.dumps(highway_request()).encode()

    def frame(i: int) -> pb.Frame:
        return pb.Frame(frame_id=i, timestamp=0.1 * i, agents=[pb.AgentState(id="ego", type="vehicle", x=2.0 * i)])

    async def scenario():
        async with grpc.aio.insecure_channel(slow_service.grpc_target, options=GRPC_OPTIONS) as ch, \
                httpx.AsyncClient(base_url=_url(slow_service), trust_env=False, timeout=30) as http:
            call = pb_grpc.MotionForecasterStub(ch).StreamPredict(timeout=60)
            await call.write(frame(0))
            first = await call.read()
            post = lambda: http.post("/predict", content=body, headers={"content-type": "application/json"})  # noqa: E731
            hold = [asyncio.create_task(post()) for _ in range(2)]  # both slots taken for ~SERVICE_S
            await asyncio.sleep(0.3)
            await call.write(frame(1))
            refused, dt = await _timed(call.read())
            await asyncio.gather(*hold)
            await call.write(frame(1))  # the client retries the refused frame
            retried = await call.read()
            await call.write(frame(2))
            after = await call.read()
            await call.done_writing()
            assert await call.read() == grpc.aio.EOF and await call.code() == grpc.StatusCode.OK
            return first, refused, dt, retried, after, [h.result().status_code for h in hold]

    first, refused, dt, retried, after, held = asyncio.run(scenario())
    assert held == [200, 200]
    assert not first.HasField("error") and first.tracked_agents == 1
    assert refused.frame_id == 1 and refused.error.code == "RESOURCE_EXHAUSTED"
    assert "retry later" in refused.error.message and dt < SERVICE_S / 2
    # the refused frame left the state as it was: its retry (same timestamp) is accepted
    assert retried.frame_id == 1 and not retried.HasField("error")
    assert after.frame_id == 2 and not after.HasField("error")
    assert after.skipped[0].history_seconds == pytest.approx(0.2)
    assert "saml_active_streams 0.0" in slow_service.metrics_text()


@pytest.fixture(scope="module")
def backlog_service(tiny_checkpoint):
    settings = make_settings(tiny_checkpoint, workers=1, stream_max_backlog=1)
    dp = DataPlane(settings, ServiceMetrics(settings.latency_budget_s, settings.tail_thresholds))
    slow = SlowPredictor(load_predictor(tiny_checkpoint), 0.3)
    dp.set_predictor(slow)
    svc = start_in_thread(settings, dataplane=dp)
    yield svc, slow
    stop_service(svc)


def test_a_stream_that_sends_faster_than_it_is_answered_has_its_oldest_frames_dropped(backlog_service):
    service, slow = backlog_service

    def frame(i: int) -> pb.Frame:
        return pb.Frame(frame_id=i, timestamp=0.1 * i, agents=[pb.AgentState(id="ego", type="vehicle", x=2.0 * i)])

    async def scenario():
        async with grpc.aio.insecure_channel(service.grpc_target, options=GRPC_OPTIONS) as ch:
            call = pb_grpc.MotionForecasterStub(ch).StreamPredict(timeout=60)
            for i in range(29):  # 2.8 s of history; no forecast yet, so these are fast
                await call.write(frame(i))
                await call.read()
            slow.started.clear()
            await call.write(frame(29))  # its forecast takes 0.3 s; 30 ... 34 pile up behind it
            assert await asyncio.get_running_loop().run_in_executor(None, slow.started.wait, 10.0)
            for i in range(30, 35):
                await call.write(frame(i))
            answers = [await call.read() for _ in range(6)]
            await call.done_writing()
            assert await call.read() == grpc.aio.EOF
            return answers

    answers = asyncio.run(scenario())
    assert [a.frame_id for a in answers] == list(range(29, 35))  # every frame answered, in order
    codes = [a.error.code for a in answers]
    # 29 forecast; 30, 31, 32 each had more than 1 newer frame waiting: dropped; 33 and 34 forecast
    assert codes == ["", "RESOURCE_EXHAUSTED", "RESOURCE_EXHAUSTED", "RESOURCE_EXHAUSTED", "", ""], codes
    assert "frames behind (limit 1)" in answers[1].error.message
    assert [len(a.predictions) for a in answers] == [1, 0, 0, 0, 1, 1]
    # a dropped frame left the stream state as it was: 33 follows 29 in the track
    assert answers[4].tracked_agents == 1
