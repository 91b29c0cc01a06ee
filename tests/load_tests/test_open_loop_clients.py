"""The load clients are open loop: sends keep their schedule while answers are slow, and latency
is counted from the scheduled send time (so a stall shows in the calls queued behind it)."""

from __future__ import annotations

import asyncio
import json
import threading

import grpc
import numpy as np
import pytest
import uvicorn

from load_tests.grpc_stream_client import StreamLoadConfig, run_stream_load
from load_tests.report import summarize
from load_tests.rest_client import RestLoadConfig, run_rest_load
from load_tests.scenes import SceneBank
from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.server import bind_socket

STALL_S = 0.4


# ---- REST -----------------------------------------------------------------------------------------
async def stalling_app(scope, receive, send) -> None:
    """Answers ``{}`` at once, except the POST whose body has ``seq`` 5: after ``STALL_S``."""
    assert scope["type"] == "http"
    body = b""
    while True:
        msg = await receive()
        body += msg.get("body", b"")
        if not msg.get("more_body"):
            break
    if scope["method"] == "POST" and json.loads(body)["seq"] == 5:
        await asyncio.sleep(STALL_S)
    await send({"type": "http.response.start", "status": 200, "headers": [(b"content-type", b"application/json")]})
    await send({"type": "http.response.body", "body": b"{}"})


@pytest.fixture(scope="module")
def stalling_http():
    sock = bind_socket("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn.Config(stalling_app, lifespan="off", log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    while not server.started:
        thread.join(0.02)
    yield f"http://127.0.0.1:{sock.getsockname()[1]}"
    server.should_exit = True
    thread.join(10)


def test_rest_sends_on_schedule_while_an_answer_stalls(stalling_http):
    bodies = [json.dumps({"seq": i}).encode() for i in range(30)]
    cfg = RestLoadConfig(stalling_http, rate=20.0, duration_s=1.5, warmup_s=0.0)
    rec = asyncio.run(run_rest_load(bodies, cfg))
    assert len(rec.scheduled) == 30
    np.testing.assert_allclose(rec.scheduled, np.arange(30) / 20.0)
    assert set(rec.outcome) == {"ok"}
    assert rec.latency[5] >= STALL_S
    assert rec.latency[6] < STALL_S / 2  # sent 50 ms after #5, on its own connection: not held up
    assert np.nanmax(rec.send_lag) < 0.1  # nothing waited for an answer before being sent
    s = summarize(rec)
    assert s["errors"] == 0 and s["max_ms"] >= STALL_S * 1e3


def test_poisson_arrivals_are_seeded_and_bounded():
    cfg = RestLoadConfig("http://127.0.0.1:1", rate=100.0, duration_s=2.0, arrival="poisson", seed=3)
    a, b = cfg.schedule(), cfg.schedule()
    assert np.array_equal(a, b) and a[-1] < 2.0 and 150 < len(a) < 250
    assert np.all(np.diff(a) > 0)


def test_refused_connections_are_counted_as_errors():
    sock = bind_socket("127.0.0.1", 0)  # a port nobody serves on once closed
    port = sock.getsockname()[1]
    sock.close()
    rec = asyncio.run(run_rest_load([b"{}"], RestLoadConfig(f"http://127.0.0.1:{port}", rate=20.0, duration_s=0.5,
                                                            warmup_s=0.0, timeout_s=2.0)))
    s = summarize(rec)
    assert s["served"] == 0 and s["errors"] == 10
    assert list(s["errors_by_kind"]) == ["transport_ConnectError"]


# ---- gRPC -----------------------------------------------------------------------------------------
class StallingForecaster(pb_grpc.MotionForecasterServicer):
    """Answers each frame in order; frame 3 takes ``STALL_S`` (the frames behind it wait)."""

    async def StreamPredict(self, request_iterator, context):
        async for frame in request_iterator:
            if frame.frame_id == 3:
                await asyncio.sleep(STALL_S)
            yield pb.FrameResult(frame_id=frame.frame_id, timestamp=frame.timestamp)


@pytest.fixture(scope="module")
def stalling_grpc():
    ready = threading.Event()
    state: dict = {}

    async def serve() -> None:
        server = grpc.aio.server()
        pb_grpc.add_MotionForecasterServicer_to_server(StallingForecaster(), server)
        state["port"] = server.add_insecure_port("127.0.0.1:0")
        await server.start()
        state["stop"] = asyncio.Event()
        ready.set()
        await state["stop"].wait()
        await server.stop(0)

    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_until_complete, args=(serve(),), daemon=True)
    thread.start()
    assert ready.wait(30)
    yield f"127.0.0.1:{state['port']}"
    loop.call_soon_threadsafe(state["stop"].set)
    thread.join(10)


def test_streams_keep_their_schedule_and_count_queueing(stalling_grpc, scene_shards):
    scenes = SceneBank(scene_shards).windows("small")
    cfg = StreamLoadConfig(stalling_grpc, streams=2, hz=10.0, duration_s=1.5, warmup_s=0.0, phase="staggered")
    np.testing.assert_allclose(cfg.offsets(), [0.0, 0.05])
    rec = asyncio.run(run_stream_load(scenes, cfg))
    assert len(rec.scheduled) == 15 + 14  # stream 1 starts 50 ms later: its 15th frame is past 1.5 s
    assert set(rec.outcome) == {"skipped"}  # the fake answers carry no predictions
    for stream in (0, 1):
        mine = rec.stream == stream
        lat, lag = rec.latency[mine], rec.send_lag[mine]
        assert lat[3] >= STALL_S
        # frames 4 and 5 were sent on time but answered only after frame 3: open loop shows it
        assert lat[4] >= STALL_S - 0.1 - 0.02 and lat[5] >= STALL_S - 0.2 - 0.02
        assert np.nanmax(lag) < 0.1
        assert lat[-1] < STALL_S / 2  # the stream caught up


def test_aligned_and_random_phases():
    aligned = StreamLoadConfig("127.0.0.1:1", streams=4, hz=10.0, phase="aligned")
    assert np.array_equal(aligned.offsets(), np.zeros(4))
    rnd = StreamLoadConfig("127.0.0.1:1", streams=64, hz=10.0, phase="random", seed=1)
    off = rnd.offsets()
    assert off.min() >= 0 and off.max() < 0.1 and len(np.unique(off)) == 64
    with pytest.raises(ValueError, match="phase must be"):
        StreamLoadConfig("127.0.0.1:1", phase="sync")


def test_streams_against_the_real_service(load_service, scene_shards):
    """Two streams of small windows: skipped until 2.8 s of history, then forecast every frame."""
    scenes = SceneBank(scene_shards).windows("small")
    cfg = StreamLoadConfig(load_service.grpc_target, streams=2, hz=10.0, duration_s=4.0, warmup_s=3.0)
    rec = asyncio.run(run_stream_load(scenes, cfg))
    s = summarize(rec)
    assert s["errors"] == 0 and s["outcomes"] == {"predicted": s["calls"]}
    for stream in (0, 1):
        out = rec.outcome[rec.stream == stream]
        assert list(out[:28]) == ["skipped"] * 28 and set(out[28:]) == {"predicted"}
    assert "saml_active_streams 0.0" in load_service.metrics_text()
