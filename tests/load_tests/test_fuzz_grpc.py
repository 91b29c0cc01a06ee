"""Property-based fuzzing of the gRPC messages against the real ``grpc.aio`` server (the tiny
model): unary ``Predict`` with valid, corrupted and undecodable messages, and ``StreamPredict``
streams mixing valid, invalid and undecodable frames.

Properties: valid requests are forecast; anything else is INVALID_ARGUMENT naming the fields (or
RESOURCE_EXHAUSTED for a message over the size limit), never UNKNOWN / INTERNAL, with trailers
small enough for a default client (under ``grpc.max_metadata_size``'s 8 KiB: above it a client
drops the answer at random, RESOURCE_EXHAUSTED "received metadata size exceeds soft limit"); a
bad frame is answered and the stream goes on; no stream is left open. ~1 400 cases by default."""

from __future__ import annotations

import json
import math

import grpc
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from service._proto import forecaster_pb2 as pb
from service.grpc_server import MAX_DETAILS_BYTES, MAX_FIELD_ERRORS_BYTES, bounded_field_errors, wire_size
from service.schemas import FieldError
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
    assert wire_size(err.details()) <= MAX_DETAILS_BYTES  # trailers a default client always accepts
    if code == grpc.StatusCode.INVALID_ARGUMENT:
        payload = dict(err.trailing_metadata())["saml-field-errors"]
        assert len(payload) <= MAX_FIELD_ERRORS_BYTES
        fields = json.loads(payload)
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


def _track(agent_id: str, agent_type: str, t: list[float]) -> dict:
    return {"id": agent_id, "type": agent_type, "t": t, "x": [0.0] * len(t), "y": [0.0] * len(t)}


def many_errors_request() -> dict:
    """The fuzzer's find (``--hypothesis-seed=11``, 2000 cases): a bad type cloned into many agents
    gives dozens of field errors, whose unbounded trailers (~12 KB with 41 clones) made a default
    client drop the answer at random (RESOURCE_EXHAUSTED "received metadata size exceeds soft
    limit (11908 vs. 8192)"). Trimmed to ``max_agents`` (36 clones, 37 errors)."""
    hist = [-3.0, -2.5, -2.0, -1.5, -1.0, -0.5, 0.0]
    agents = [_track("0", "010", hist), _track("\xa0", "vehicle", hist), _track("\x03\x9e\x07", "vehicle", [-1.0]),
              _track("\U00021792", "vehicle", [-1.0])]
    # within max_agents: a request with too many agents is now refused on its count alone (issue 11)
    agents += [_track(f"clone{k}", "010", hist) for k in range(TEST_LIMITS["max_agents"] - len(agents))]
    return {"agents": agents, "lanes": [{"id": f"lane{k}", "points": [[0.0, 0.0], [1.0, 0.0]]} for k in range(2)],
            "mc": False, "targets": ["0", "ghost-0"]}


def long_duplicate_id_request(n: int = 1128) -> dict:
    """Two agents with one 1128-character id: each error echoing it is ~7 KB percent-encoded."""
    from tests.service.scenes import highway_request

    req = highway_request()
    req["agents"][0]["id"] = req["agents"][1]["id"] = "é" * n
    return req


@settings(max_examples=examples(400), **FUZZ)
@given(req=corrupted_requests(typed_only=True))
@example(req=many_errors_request())
@example(req=long_duplicate_id_request())
def test_corrupted_messages_are_invalid_argument(rpc, req):
    code, resp = call_predict(rpc, request_message(req).SerializeToString())
    if code != grpc.StatusCode.OK:
        assert_refusal_is_explained(code, resp)


@pytest.mark.parametrize("make", [many_errors_request, long_duplicate_id_request])
def test_many_or_long_field_errors_are_invalid_argument_every_time(rpc, make):
    # The client's refusal of big trailers is random between 8 and 16 KiB: one call may pass.
    data = request_message(make()).SerializeToString()
    for _ in range(20):
        code, resp = call_predict(rpc, data)
        assert code == grpc.StatusCode.INVALID_ARGUMENT, (code, resp.details())
        assert_refusal_is_explained(code, resp)
    fields = json.loads(dict(resp.trailing_metadata())["saml-field-errors"])
    if make is many_errors_request:  # the first errors, then one entry counting the rest
        assert fields[0]["field"] == "agents[0].type" and fields[-1]["field"] == "body"
        assert "more field errors not listed" in fields[-1]["message"]


def test_field_errors_trailer_is_bounded():
    errors = [FieldError(f"agents[{i}].id", "duplicate agent id " + repr("\U0001F697" * 500)) for i in range(300)]
    entries = bounded_field_errors(errors)
    assert len(json.dumps(entries)) <= MAX_FIELD_ERRORS_BYTES
    assert entries[-1]["field"] == "body" and entries[-1]["message"].startswith(f"{300 - len(entries) + 1} more")
    assert all(e["message"].endswith("...") for e in entries[:-1])
    few = [FieldError("num_modes", "must be in 1..6 (the model's K), got 0")]
    assert bounded_field_errors(few) == [{"field": "num_modes", "message": "must be in 1..6 (the model's K), got 0"}]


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
    failures = [line for line in text.splitlines() if line.startswith("saml_errors_total")
                and ('code="INTERNAL"' in line or 'code="UNKNOWN"' in line)]
    assert failures and all(line.endswith(" 0.0") for line in failures), failures  # series at 0, none counted


def test_a_stream_frame_with_an_absurd_speed_is_invalid_argument(rpc):
    frames = [pb.Frame(frame_id=i, timestamp=0.1 * i, agents=[pb.AgentState(
        id="ego", type="vehicle", x=2.0 * i, vx=1e300 if i == 29 else 20.0, vy=0.0)]) for i in range(30)]
    answers = list(rpc["stream"](iter(f.SerializeToString() for f in frames), timeout=60))
    assert answers[29].error.code == "INVALID_ARGUMENT"
    assert [f.field for f in answers[29].error.fields] == ["agents[0].vx"]
