"""Hostile-client hardening (issue 11), each finding against the real REST and gRPC servers on
loopback, with limits small enough that every test is bounded to a few seconds:

1. lane-length bombs are cropped (or refused past the lane budget), on every path;
2. oversize requests are refused on their counts, before anything parses them;
3. HTTP header/body/keep-alive timeouts, the connection cap, the body budget; gRPC stream caps
   and idle streams;
4. a client hang-up is one INFO line and a 499 / CANCELLED outcome, never a server error;
5. only application/json, bounded timestamps.
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import socket
import time
from typing import Iterator

import grpc
import numpy as np
import pytest

from load_tests.server_metrics import MetricsSnapshot
from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.grpc_server import StreamSlots, peer_address, server_options
from service.settings import ServiceSettings
from tests.service.conftest import (GRPC_OPTIONS, TEST_LIMITS, RunningService, make_settings, start_in_thread,
                                    stop_service)
from tests.service.scenes import highway_request
from tests.service.test_grpc_server import request_message

HEADER_TIMEOUT_S, BODY_TIMEOUT_S, KEEPALIVE_S, IDLE_STREAM_S = 0.5, 1.0, 0.5, 0.6
MAX_CONNECTIONS, PER_PEER_STREAMS, MAX_LANE_M = 24, 4, 20_000.0
HARDENED = dict(http_header_timeout_s=HEADER_TIMEOUT_S, http_body_timeout_s=BODY_TIMEOUT_S,
                http_keepalive_timeout_s=KEEPALIVE_S, http_max_connections=MAX_CONNECTIONS,
                max_body_bytes=None, max_buffered_body_bytes=2_000_000, grpc_max_streams=32,
                grpc_max_streams_per_peer=PER_PEER_STREAMS, stream_idle_timeout_s=IDLE_STREAM_S,
                max_lane_length_m=MAX_LANE_M, lane_cache_bytes=2_000_000)
BOMB = [[9e4, 9e4], [-9e4, -9e4]]  # the diagonal, scaled to the test's coordinate limit (1e5)
SLACK_S = 2.5  # a loaded 2-core machine: timers fire late, never early


@pytest.fixture(scope="module")
def hardened(tiny_checkpoint) -> Iterator[RunningService]:
    svc = start_in_thread(make_settings(tiny_checkpoint, **HARDENED))
    yield svc
    stop_service(svc)


def metrics(svc: RunningService) -> MetricsSnapshot:
    return MetricsSnapshot.parse(svc.metrics_text())


def post(svc: RunningService, body: bytes | dict, content_type: str | None = "application/json"):
    content = body if isinstance(body, bytes) else json.dumps(body).encode()
    headers = {} if content_type is None else {"content-type": content_type}
    return svc.http.post("/predict", content=content, headers=headers)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


# ---- raw connections ------------------------------------------------------------------------------
def connect(svc: RunningService, data: bytes = b"") -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", svc.runtime.http_port), timeout=10)
    if data:
        sock.sendall(data)
    return sock


def until_closed(sock: socket.socket, t0: float, limit_s: float = 10.0) -> tuple[bytes, float]:
    """Everything the server sends until it closes, and the seconds from ``t0`` to the close."""
    sock.settimeout(limit_s)
    data = b""
    try:
        while chunk := sock.recv(65536):
            data += chunk
    except (ConnectionResetError, socket.timeout):
        pass
    finally:
        sock.close()
    return data, time.monotonic() - t0


def head(content_length: int, content_type: str = "application/json") -> bytes:
    return (f"POST /predict HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: {content_type}\r\n"
            f"Content-Length: {content_length}\r\n\r\n").encode()


# ---- 1. lane-length bombs ---------------------------------------------------------------------------
def test_rest_lane_bomb_is_cropped_and_served(hardened):
    req = highway_request()
    req["lanes"] = [{"id": "bomb", "points": BOMB}]
    r, secs = timed(lambda: post(hardened, req))
    assert r.status_code == 200, r.text
    assert [p["agent_id"] for p in r.json()["predictions"]] == ["ego"]
    assert secs < SLACK_S  # 52.8 s and 16 GB before, at the 9e6 m
    cache = hardened.runtime.dataplane.predictor.lane_cache
    assert cache.nbytes <= 2_000_000


def test_lanes_past_the_budget_are_422_naming_the_lane(hardened):
    """Two 60-point zigzags inside the crop box: 17.7 km each, 20 km allowed."""
    zigzag = [[-150.0 + 5.0 * i, 150.0 * (-1) ** i] for i in range(60)]
    req = highway_request()
    req["lanes"] = [{"id": "z0", "points": zigzag}, {"id": "z1", "points": zigzag}]
    r = post(hardened, req)
    assert r.status_code == 422, r.text
    [err] = r.json()["detail"]
    assert err["field"] == "lanes[1].points" and "max_lane_length_m" in err["message"]


def test_grpc_unary_lane_bomb_is_cropped(hardened):
    req = highway_request()
    req["lanes"] = [{"id": "bomb", "points": BOMB}]
    with hardened.channel() as channel:
        resp, secs = timed(lambda: pb_grpc.MotionForecasterStub(channel).Predict(request_message(req), timeout=30))
    assert [p.agent_id for p in resp.predictions] == ["ego"] and secs < SLACK_S


def frame(i: int, lanes: list | None = None, t0: float = 0.0, **extra) -> pb.Frame:
    msg = pb.Frame(frame_id=i, timestamp=t0 + 0.2 * i, agents=[pb.AgentState(id="ego", type="vehicle", x=4.0 * i)],
                   **extra)
    for k, points in enumerate(lanes or []):
        msg.lanes.add(id=f"l{k}", points=[pb.Point(x=x, y=y) for x, y in points])
    return msg


def test_stream_lane_bomb_is_cropped_and_lanes_past_the_budget_are_refused(hardened):
    """15 frames of history, then a frame with the bomb lane (answered with a forecast), then one
    with lanes past the budget (refused, naming them; the stream and its state go on)."""
    zigzag = [[-150.0 + 5.0 * i, 150.0 * (-1) ** i] for i in range(60)]
    frames = [frame(i) for i in range(15)] + [frame(15, [BOMB]), frame(16, [zigzag, zigzag]), frame(17)]
    with hardened.channel() as channel:
        answers = list(pb_grpc.MotionForecasterStub(channel).StreamPredict(iter(frames), timeout=60))
    bomb, over, after = answers[15], answers[16], answers[17]
    assert not bomb.HasField("error") and [p.agent_id for p in bomb.predictions] == ["ego"]
    assert over.error.code == "INVALID_ARGUMENT"
    assert [f.field for f in over.error.fields] == ["lanes[1].points"]
    assert not after.HasField("error") and len(after.predictions) == 1  # the bomb's cropped map is kept


# ---- 2. counted before parsed ---------------------------------------------------------------------
def minimal_agents(n: int) -> bytes:
    agents = ",".join(f'{{"id":"{i}","type":"vehicle","t":[0],"x":[0],"y":[0]}}' for i in range(n))
    return f'{{"agents":[{agents}]}}'.encode()


def test_too_many_agents_are_refused_while_the_body_is_read(hardened):
    body = minimal_agents(10_000)  # 560 kB, within the body limit; 40 agents allowed
    assert len(body) < hardened.runtime.settings.max_body_bytes
    r, secs = timed(lambda: post(hardened, body))
    assert r.status_code == 422
    [err] = r.json()["detail"]
    assert err["field"] == "agents" and "counted while the body was read" in err["message"]
    assert secs < SLACK_S


def test_more_values_than_a_valid_request_holds_are_refused_unparsed(hardened):
    body = b'{"agents": [{"id": "a", "type": "vehicle", "t": [' + b"0," * 60_000 + b'0], "x": [0], "y": [0]}]}'
    r = post(hardened, body)
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "body" and "JSON values" in r.json()["detail"][0]["message"]


def test_an_answer_before_the_body_ends_closes_the_connection_and_the_pool_goes_on(hardened):
    """The early 422 says ``Connection: close`` (the rest of the body is never read), so the
    client's pool opens a new connection for the next request instead of reusing the half-closed
    one; a request read to its end keeps its connection."""
    for _ in range(5):
        r = post(hardened, minimal_agents(10_000))
        assert r.status_code == 422 and r.headers["connection"] == "close"
        ok = post(hardened, highway_request())
        assert ok.status_code == 200 and ok.headers.get("connection") != "close"


def test_grpc_request_with_too_many_agents_is_refused_on_its_count(hardened):
    msg = pb.PredictRequest(agents=[pb.Agent(id=str(i), type="vehicle", t=[0.0], x=[0.0], y=[0.0])
                                    for i in range(5_000)])
    with hardened.channel() as channel, pytest.raises(grpc.RpcError) as info:
        pb_grpc.MotionForecasterStub(channel).Predict(msg, timeout=30)
    assert info.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    fields = json.loads(dict(info.value.trailing_metadata())["saml-field-errors"])
    assert fields == [{"field": "agents", "message": "5000 agents; the limit is 40"}]


def test_total_history_points_are_limited_per_request():
    """``max_total_history_points`` names the agent at which the total runs past it."""
    from service.dataplane import Limits, RequestShape, check_shape

    limits = Limits(max_history_points=100, max_total_history_points=250)
    [err] = check_shape(RequestShape(4, 0, history_points=lambda: [90, 90, 90, 90]), limits)
    assert err.field == "agents[2].t" and "270 timestamps up to this one" in err.message


def largest_request(settings: ServiceSettings) -> bytes:
    """A request at every count limit of ``settings``, every number 24 characters long and every
    id full of characters JSON escapes as surrogate pairs (``json.dumps`` as a client would)."""
    n = "-1.2345678901234567e-100"
    num = float(n)
    long_id = "\U0001F697" * settings.max_id_length
    per_agent = settings.total_history_points() // settings.max_agents
    agents = [{"id": long_id, "type": "unknown", "t": [num] * per_agent, "x": [num] * per_agent, "y": [num] * per_agent,
               "vx": [num] * per_agent, "vy": [num] * per_agent, "heading": [num] * per_agent, "length": num,
               "width": num} for _ in range(settings.max_agents)]
    per_lane = settings.total_lane_points() // settings.max_lanes
    lanes = [{"id": long_id, "points": [[num, num]] * per_lane} for _ in range(settings.max_lanes)]
    body = json.dumps({"scene_id": "\U0001F697" * 256, "agents": agents, "lanes": lanes,
                       "targets": [long_id] * settings.max_targets, "num_modes": -1234567890, "mc": False})
    assert len(n) == 24 and n in body
    return body.encode()


@pytest.mark.parametrize("limits", [TEST_LIMITS | {"max_body_bytes": None}, {}], ids=["test-limits", "defaults"])
def test_the_default_body_limit_holds_the_largest_request_the_limits_allow(limits):
    settings = ServiceSettings(**limits)
    size = len(largest_request(settings))
    assert size <= settings.max_body_bytes <= 1.05 * size  # sized to it, not far above


# ---- 3. timeouts and caps -----------------------------------------------------------------------
def test_connections_that_stall_their_headers_are_closed_after_the_header_timeout(hardened):
    t0 = time.monotonic()
    stalled = [connect(hardened, b"POST /predict HTTP/1.1\r\nHost: x\r\n") for _ in range(5)]
    idle = [connect(hardened) for _ in range(5)]
    for sock in stalled + idle:
        data, secs = until_closed(sock, t0)
        assert HEADER_TIMEOUT_S * 0.9 <= secs <= HEADER_TIMEOUT_S + SLACK_S
        assert data.startswith(b"HTTP/1.1 408")
    assert metrics(hardened).value("saml_connections_closed_total", reason="header_timeout") >= 10


def test_a_body_that_stalls_is_408_after_the_body_timeout(hardened):
    t0 = time.monotonic()
    data, secs = until_closed(connect(hardened, head(1000) + b'{"agents": ['), t0)
    assert data.startswith(b"HTTP/1.1 408") and b"did not arrive within" in data
    assert BODY_TIMEOUT_S * 0.9 <= secs <= BODY_TIMEOUT_S + SLACK_S


def test_an_idle_keep_alive_connection_is_closed(hardened):
    t0 = time.monotonic()
    sock = connect(hardened, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
    data, secs = until_closed(sock, t0)
    assert data.startswith(b"HTTP/1.1 200") and KEEPALIVE_S * 0.9 <= secs <= KEEPALIVE_S + SLACK_S


def test_an_answered_body_that_keeps_coming_is_cut_after_the_body_timeout(hardened):
    """415 is answered before the body is read; the rest is discarded unparsed (the server shuts
    its side after the answer) and a client trickling a byte every 0.1 s is cut once the body
    timeout has passed."""
    t0 = time.monotonic()
    sock = connect(hardened, head(1000, "text/plain") + b"x")
    sock.settimeout(0.1)
    answer, eof = b"", False
    try:
        while time.monotonic() - t0 < BODY_TIMEOUT_S + SLACK_S:
            sock.sendall(b"x")
            try:
                chunk = sock.recv(65536)
                answer, eof = answer + chunk, eof or not chunk
            except socket.timeout:
                pass
            time.sleep(0.1)
    except (BrokenPipeError, ConnectionResetError):
        pass
    secs = time.monotonic() - t0
    sock.close()
    assert answer.startswith(b"HTTP/1.1 415") and eof  # the answer, then the server's end of writing
    assert BODY_TIMEOUT_S * 0.9 <= secs <= BODY_TIMEOUT_S + SLACK_S
    assert metrics(hardened).value("saml_connections_closed_total", reason="body_timeout") >= 1


def test_connections_past_the_cap_are_refused_at_once_and_the_service_recovers(hardened):
    t0 = time.monotonic()
    socks = [connect(hardened) for _ in range(MAX_CONNECTIONS + 6)]
    outcomes = [until_closed(s, t0) for s in socks]
    refused = [secs for data, secs in outcomes if data.startswith(b"HTTP/1.1 503")]
    assert len(refused) >= 6 and all(b"Retry-After: 1" in d for d, _ in outcomes if d.startswith(b"HTTP/1.1 503"))
    assert len(outcomes) - len(refused) <= MAX_CONNECTIONS
    assert metrics(hardened).value("saml_connections_closed_total", reason="connection_limit") >= 6
    assert post(hardened, highway_request()).status_code == 200


def test_bodies_past_the_buffer_budget_are_503_at_once(hardened):
    """Four 700 kB bodies declared, one byte sent: two fit the 2 MB budget, the others are
    refused before their bytes are held; the two are cut by the body timeout."""
    t0 = time.monotonic()
    socks = []
    for _ in range(4):
        socks.append(connect(hardened, head(700_000) + b"{"))
        time.sleep(0.05)
    outcomes = [until_closed(s, t0) for s in socks]
    codes = sorted(d.split(b" ", 2)[1] for d, _ in outcomes)
    assert codes == [b"408", b"408", b"503", b"503"], outcomes
    assert post(hardened, highway_request()).status_code == 200  # the budget is given back


def test_a_valid_request_is_served_while_slow_clients_hold_connections(hardened):
    """Loose bound (the benchmark figure is the probe's): 15 stalled connections cost a valid
    request nothing measurable."""
    post(hardened, highway_request())
    alone = [timed(lambda: post(hardened, highway_request()))[1] for _ in range(10)]
    stalled = [connect(hardened, b"POST /predict HTTP/1.1\r\n") for _ in range(10)]
    stalled += [connect(hardened, head(1000) + b"{") for _ in range(5)]
    loaded = []
    for _ in range(10):
        r, secs = timed(lambda: post(hardened, highway_request()))
        assert r.status_code == 200
        loaded.append(secs)
    for s in stalled:
        s.close()
    assert np.median(loaded) <= max(4 * np.median(alone), 0.5)


def test_stream_caps_per_peer_and_idle_streams_are_closed(hardened):
    async def scenario():
        async with grpc.aio.insecure_channel(hardened.grpc_target, options=GRPC_OPTIONS) as channel:
            stub = pb_grpc.MotionForecasterStub(channel)
            outcomes, answered = [], []
            for _ in range(PER_PEER_STREAMS):
                call = stub.StreamPredict(timeout=30)
                await call.write(frame(0))
                await call.read()
                outcomes.append("answered")
                answered.append(call)
            # past the quota: refused when the stream opens. No frame is written: a write racing
            # the refusal is reported by the client library as INTERNAL, not as the server's status.
            for _ in range(2):
                call = stub.StreamPredict(timeout=30)
                outcomes.append((await call.code()).name)
                assert dict(await call.trailing_metadata())["retry-after"] == "1"
            open_now = metrics(hardened).value("saml_active_streams")
            t0 = time.monotonic()
            ended = []
            for call in answered:  # silent from here on
                with pytest.raises(grpc.aio.AioRpcError) as info:
                    await call.read()
                ended.append((info.value.code(), time.monotonic() - t0))
            return sorted(outcomes), open_now, ended

    before = metrics(hardened)
    outcomes, open_now, ended = asyncio.run(scenario())
    assert outcomes == ["RESOURCE_EXHAUSTED"] * 2 + ["answered"] * PER_PEER_STREAMS
    assert open_now == PER_PEER_STREAMS
    assert all(code == grpc.StatusCode.DEADLINE_EXCEEDED and secs <= IDLE_STREAM_S + SLACK_S for code, secs in ended)
    after = metrics(hardened)
    assert after.value("saml_active_streams") == 0
    grew = lambda name, **lab: after.value(name, **lab) - before.value(name, **lab)  # noqa: E731
    assert grew("saml_streams_ended_total", reason="idle") == PER_PEER_STREAMS
    assert grew("saml_streams_ended_total", reason="peer_limit") == 2
    assert grew("saml_errors_total", transport="grpc") == 0  # one client over its quota is not a server error


def test_stream_slots_refuse_past_the_server_and_the_peer_limits():
    slots = StreamSlots(max_streams=3, max_per_peer=2)
    assert [slots.acquire("a"), slots.acquire("a"), slots.acquire("a")] == [None, None, "peer_limit"]
    assert slots.acquire("b") is None and slots.acquire("c") == "server_limit"
    slots.release("a")
    assert slots.acquire("c") is None and slots.per_peer == {"a": 1, "b": 1, "c": 1}


def test_peer_address_drops_the_port():
    assert peer_address("ipv4:127.0.0.1:50123") == "127.0.0.1"
    assert peer_address("ipv6:[::1]:50123") == "[::1]"
    assert peer_address("unix:/tmp/s") == "unix:/tmp/s"


def test_grpc_server_options_carry_the_connection_limits():
    options = dict(server_options(ServiceSettings(grpc_max_connection_age_s=60.0)))
    assert options["grpc.max_concurrent_streams"] == 100
    assert options["grpc.keepalive_time_ms"] == 60_000 and options["grpc.keepalive_timeout_ms"] == 20_000
    assert options["grpc.max_connection_idle_ms"] == 300_000
    assert options["grpc.server_handshake_timeout_ms"] == 5_000
    assert options["grpc.max_connection_age_ms"] == 60_000 and options["grpc.max_connection_age_grace_ms"] == 30_000
    assert "grpc.max_connection_age_ms" not in dict(server_options(ServiceSettings()))


# ---- 4. client hang-ups -----------------------------------------------------------------------------
def test_a_client_hanging_up_mid_body_is_one_info_line_and_a_499(hardened, caplog):
    caplog.set_level(logging.INFO, logger="saml")
    before = metrics(hardened)
    sock = connect(hardened, head(100_000) + b"{" + b" " * 49_999)
    sock.close()
    deadline = time.monotonic() + 10
    while metrics(hardened).value("saml_client_disconnects_total", transport="rest") == \
            before.value("saml_client_disconnects_total", transport="rest"):
        assert time.monotonic() < deadline, "the disconnect was not counted"
        time.sleep(0.05)
    after = metrics(hardened)
    assert after.value("saml_errors_total", transport="rest") == before.value("saml_errors_total", transport="rest")
    assert after.value("saml_request_duration_seconds_count", status="499") == \
        before.value("saml_request_duration_seconds_count", status="499") + 1
    records = [r for r in caplog.records if "went away" in r.getMessage()]
    assert len(records) == 1 and records[0].levelno == logging.INFO and records[0].exc_info is None
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]  # no traceback, uvicorn's included


def test_a_grpc_client_cancelling_its_stream_is_one_info_line_and_no_error(hardened, caplog):
    caplog.set_level(logging.INFO, logger="saml")

    async def scenario():
        async with grpc.aio.insecure_channel(hardened.grpc_target, options=GRPC_OPTIONS) as channel:
            call = pb_grpc.MotionForecasterStub(channel).StreamPredict(timeout=30)
            await call.write(frame(0))
            await call.read()
            call.cancel()

    def client_ends(m) -> float:
        # the handler sees the end of the client's side, or (a busy loop) is cancelled first
        return (m.value("saml_streams_ended_total", reason="client_closed")
                + m.value("saml_streams_ended_total", reason="cancelled"))

    before = metrics(hardened)
    asyncio.run(scenario())
    deadline = time.monotonic() + 10
    while client_ends(metrics(hardened)) == client_ends(before):
        assert time.monotonic() < deadline, "the stream's end was not counted"
        time.sleep(0.05)
    after = metrics(hardened)
    assert after.value("saml_errors_total", transport="grpc") == before.value("saml_errors_total", transport="grpc")
    assert after.value("saml_active_streams") == 0
    ends = [r for r in caplog.records if r.getMessage().startswith("stream from")]
    assert len(ends) == 1 and ends[0].levelno == logging.INFO
    assert re.search(r"\((client_closed|cancelled)\) after 1 frames", ends[0].getMessage()), ends[0].getMessage()
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING and r.name.startswith("saml")]


# ---- 5. loose edges ----------------------------------------------------------------------------------
@pytest.mark.parametrize("content_type", ["text/plain", "application/x-www-form-urlencoded",
                                          "multipart/form-data; boundary=x", None])
def test_predict_takes_only_json(hardened, content_type):
    r = post(hardened, highway_request(), content_type)
    assert r.status_code == 415
    assert r.json()["error"] == "unsupported_media_type" and r.json()["detail"][0]["field"] == "content-type"


def test_json_with_a_charset_is_json(hardened):
    assert post(hardened, highway_request(), "application/json; charset=utf-8").status_code == 200


def test_timestamps_past_the_limit_are_422_naming_the_field(hardened):
    req = highway_request()
    for a in req["agents"]:
        a["t"] = [1e16 + 2.0 * k for k in range(len(a["t"]))]
    r = post(hardened, req)
    assert r.status_code == 422
    fields = {d["field"]: d["message"] for d in r.json()["detail"]}
    assert "agents[0].t[0]" in fields and "max_timestamp_s" in fields["agents[0].t[0]"]


def test_a_stream_frame_past_the_timestamp_limit_is_refused(hardened):
    with hardened.channel() as channel:
        [answer] = pb_grpc.MotionForecasterStub(channel).StreamPredict(iter([frame(0, t0=2e9)]), timeout=30)
    assert answer.error.code == "INVALID_ARGUMENT" and [f.field for f in answer.error.fields] == ["timestamp"]
