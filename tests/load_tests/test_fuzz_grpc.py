"""Property-based fuzzing of the gRPC messages against the real ``grpc.aio`` server (the tiny
model): unary ``Predict`` with valid, corrupted and undecodable messages, and ``StreamPredict``
streams mixing valid, invalid and undecodable frames.

Properties: valid requests are forecast; anything else is INVALID_ARGUMENT naming the fields (or
RESOURCE_EXHAUSTED for a message over the size limit), never UNKNOWN / INTERNAL; a bad frame is
answered and the stream goes on; no stream is left open. ~1 400 cases by default."""

from __future__ import annotations

import json
import math

import grpc
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service._proto import forecaster_pb2 as pb
from tests.load_tests.strategies import corrupted_requests, examples, valid_requests
from tests.load_tests.test_fuzz_rest import expected_targets
from tests.service.conftest import TEST_LIMITS
from tests.service.test_grpc_server import request_message

FUZZ = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                  HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
PREDICT = "/saml.v1.MotionForecaster/Predict"
STREAM = "/saml.v1.MotionForecaster/StreamPredict"
ALLOWED = {grpc.StatusCode.OK, grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.RESOURCE_EXHAUSTED}


@pytest.fixture(scope="module")
def rpc(service):
    with service.channel() as channel:
        yield {"predict": channel.unary_unary(PREDICT, request_serializer=None,
                                              response_deserializer=pb.PredictResponse.FromString),
               "stream": channel.stream_stream(STREAM, request_serializer=None,
                                               response_deserializer=pb.FrameResult.FromString)}


def call_predict(rpc, data: bytes) -> tuple[grpc.StatusCode, object]:
    try:
        return grpc.StatusCode.OK, rpc["predict"](data, timeout=30)
    except grpc.RpcError as e:
        return e.code(), e


def assert_refusal_is_explained(code: grpc.StatusCode, err) -> None:
    assert code in ALLOWED, (code, err.details())
    if code == grpc.StatusCode.INVALID_ARGUMENT:
        fields = json.loads(dict(err.trailing_metadata())["saml-field-errors"])
        assert fields and all(f["field"] and f["message"] for f in fields)
    elif code == grpc.StatusCode.RESOURCE_EXHAUSTED:  # only a message over the size limit
        assert "larger than max" in err.details() or "exceeds the limit" in err.details()


@settings(max_examples=examples(200), **FUZZ)
@given(req=valid_requests())
def test_valid_messages_are_forecast(rpc, req):
    code, resp = call_predict(rpc, request_message(req).SerializeToString())
    assert code == grpc.StatusCode.OK, resp.details()
    assert [p.agent_id for p in resp.predictions] == expected_targets(req)
    assert all(math.isfinite(p.tail_index) for p in resp.predictions)


@settings(max_examples=examples(400), **FUZZ)
@given(req=corrupted_requests(typed_only=True))
def test_corrupted_messages_are_invalid_argument(rpc, req):
    code, resp = call_predict(rpc, request_message(req).SerializeToString())
    if code != grpc.StatusCode.OK:
        assert_refusal_is_explained(code, resp)


@st.composite
def undecodable(draw) -> bytes:
    kind = draw(st.sampled_from(["binary", "truncated", "flipped"]))
    if kind == "binary":
        return draw(st.binary(min_size=1, max_size=500))
    data = bytearray(request_message(draw(valid_requests())).SerializeToString())
    if kind == "truncated":
        return bytes(data[:draw(st.integers(1, len(data) - 1))])
    for _ in range(draw(st.integers(1, 8))):
        i = draw(st.integers(0, len(data) - 1))
        data[i] ^= 1 << draw(st.integers(0, 7))
    return bytes(data)


@settings(max_examples=examples(200), **FUZZ)
@given(data=undecodable())
def test_undecodable_bytes_are_invalid_argument_not_unknown(rpc, data):
    code, resp = call_predict(rpc, data)
    if code != grpc.StatusCode.OK:
        assert_refusal_is_explained(code, resp)


# ---- streams ----------------------------------------------------------------------------------------
def state(agent_id: str, x: float, y: float = 0.0) -> pb.AgentState:
    return pb.AgentState(id=agent_id, type="vehicle", x=x, y=y)


@st.composite
def stream_items(draw) -> list[tuple[str, bytes, int]]:
    """(kind, bytes sent, frame_id) per frame: valid frames move two cars forward 10 Hz."""
    items = []
    n = draw(st.integers(3, 14))
    t = 0.0
    for k in range(n):
        t += 0.1
        frame = pb.Frame(frame_id=k + 1, timestamp=round(t, 6),
                         agents=[state("ego", 20.0 * t), state("lead", 30.0 + 18.0 * t, 3.5)])
        if k == 0:
            frame.lanes.add(id="l", points=[pb.Point(x=-100.0, y=0.0), pb.Point(x=300.0, y=0.0)])
        kind = draw(st.sampled_from(["valid", "valid", "nan", "duplicate", "backwards", "type", "crowd",
                                     "num_modes", "lane", "unicode", "raw"]))
        if kind == "nan":
            frame.agents[0].x = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        elif kind == "duplicate":
            frame.agents.append(state("ego", 1.0))
        elif kind == "backwards":
            frame.timestamp = -draw(st.floats(0.0, 1e6))
        elif kind == "type":
            frame.agents[1].type = draw(st.text(max_size=8))
        elif kind == "crowd":
            frame.agents.extend(state(f"c{j}", 5.0 * j) for j in range(TEST_LIMITS["stream_max_agents"] + 1))
        elif kind == "num_modes":
            frame.num_modes = draw(st.sampled_from([0, -3, 99]))
        elif kind == "lane":
            frame.lanes.add(id="", points=[pb.Point(x=math.nan, y=0.0)])
        elif kind == "unicode":
            frame.agents[1].id = draw(st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)),
                                              min_size=0, max_size=300))
        data = frame.SerializeToString()
        if kind == "raw":
            data = draw(st.binary(min_size=1, max_size=200))
        items.append((kind, data, k + 1))
    return items


@settings(max_examples=examples(80), **FUZZ)
@given(items=stream_items())
def test_streams_answer_every_frame_and_go_on(rpc, items):
    answers = list(rpc["stream"](iter([data for _, data, _ in items]), timeout=60))  # raises if the stream dies
    assert len(answers) == len(items)
    for (kind, _, frame_id), a in zip(items, answers, strict=True):
        assert a.error.code in ("", "INVALID_ARGUMENT"), (kind, a.error)
        if a.error.code:
            assert a.error.fields and all(f.field for f in a.error.fields)
        if kind == "valid":
            assert a.frame_id == frame_id
        if kind in ("nan", "duplicate", "type", "crowd", "num_modes", "lane"):
            assert a.error.code == "INVALID_ARGUMENT", kind
        assert 0 <= a.tracked_agents <= TEST_LIMITS["stream_max_agents"]


def test_nothing_is_left_open_and_the_server_still_serves(service, rpc):
    from tests.service.scenes import highway_request

    code, resp = call_predict(rpc, request_message(highway_request()).SerializeToString())
    assert code == grpc.StatusCode.OK and [p.agent_id for p in resp.predictions] == ["ego"]
    text = service.metrics_text()
    assert "saml_active_streams 0.0" in text and "saml_stream_tracked_agents 0.0" in text
    assert 'code="INTERNAL"' not in text and 'code="UNKNOWN"' not in text


def test_a_stream_frame_with_an_absurd_speed_is_invalid_argument(rpc):
    frames = [pb.Frame(frame_id=i, timestamp=0.1 * i, agents=[pb.AgentState(
        id="ego", type="vehicle", x=2.0 * i, vx=1e300 if i == 29 else 20.0, vy=0.0)]) for i in range(30)]
    answers = list(rpc["stream"](iter(f.SerializeToString() for f in frames), timeout=60))
    assert answers[29].error.code == "INVALID_ARGUMENT"
    assert [f.field for f in answers[29].error.fields] == ["agents[0].vx"]
