"""gRPC adapter against the real grpc.aio server: unary parity with REST, INVALID_ARGUMENT,
a 50-frame stream, health and reflection."""

from __future__ import annotations

import asyncio
import json
import math
import threading

import grpc
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc

from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.server import ServiceRuntime
from tests.service.conftest import GRPC_OPTIONS, make_settings, start_in_thread, stop_service
from tests.service.scenes import highway_request, modified

SERVICE = "saml.v1.MotionForecaster"


def request_message(payload: dict) -> pb.PredictRequest:
    """The v1 JSON as a ``PredictRequest`` (built field by field: NaN must pass through)."""
    msg = pb.PredictRequest(scene_id=payload.get("scene_id") or "", targets=payload.get("targets") or [])
    for key in ("num_modes", "mc"):
        if payload.get(key) is not None:
            setattr(msg, key, payload[key])
    for a in payload.get("agents", []):
        agent = msg.agents.add(id=a["id"], type=a["type"], t=a["t"], x=a["x"], y=a["y"],
                               vx=a.get("vx") or [], vy=a.get("vy") or [], heading=a.get("heading") or [])
        for key in ("length", "width"):
            if a.get(key) is not None:
                setattr(agent, key, a[key])
    for lane in payload.get("lanes", []):
        msg.lanes.add(id=lane["id"], points=[pb.Point(x=x, y=y) for x, y in lane["points"]])
    return msg


@pytest.fixture(scope="module")
def stub(service):
    with service.channel() as channel:
        yield pb_grpc.MotionForecasterStub(channel)


def test_unary_equals_rest_on_the_same_scene(service, stub):
    payload = highway_request(targets=["ego", "n1"], mc=True)
    rest = service.http.post("/predict", json=payload).json()
    resp = stub.Predict(request_message(payload), timeout=30)
    assert resp.model.profile == rest["model"]["profile"] == "highway"
    assert resp.model.backend == "torch" and resp.model.version == rest["model"]["version"]
    assert resp.scene_id == "test-scene"
    assert [p.agent_id for p in resp.predictions] == ["ego", "n1"]
    for g, r in zip(resp.predictions, rest["predictions"], strict=True):
        assert list(g.t) == pytest.approx(r["t"], rel=1e-12)
        assert g.tail_index == pytest.approx(r["tail_index"], rel=1e-12)
        assert g.HasField("tail_index_std") and g.tail_index_std == pytest.approx(r["tail_index_std"], rel=1e-12)
        assert g.tail_category == r["tail_category"]
        assert dict(g.metrics) == pytest.approx(r["metrics"], rel=1e-12)
        assert len(g.modes) == len(r["modes"]) == 6
        for gm, rm in zip(g.modes, r["modes"], strict=True):
            assert gm.probability == pytest.approx(rm["probability"], rel=1e-12)
            for key in ("x", "y", "scale_x", "scale_y", "scale_along", "scale_across"):
                assert list(getattr(gm, key)) == pytest.approx(rm[key], rel=1e-12)


def test_unary_without_mc_has_no_std(stub):
    resp = stub.Predict(request_message(highway_request(num_modes=3)), timeout=30)
    [p] = resp.predictions
    assert not p.HasField("tail_index_std") and len(p.modes) == 3


@pytest.mark.parametrize("payload, field", [
    (modified(highway_request(), ("agents", 1, "x", 2), float("nan")), "agents[1].x[2]"),
    (highway_request(targets=["ghost"]), "targets[0]"),
    (modified(highway_request(), ("agents", 0, "type"), "tank"), "agents[0].type"),
    (highway_request(num_modes=99), "num_modes"),
    (modified(highway_request(), ("agents", 0, "t"), [0.0] * 31), "agents[0].t"),
])
def test_bad_unary_request_is_invalid_argument_naming_the_field(stub, payload, field):
    with pytest.raises(grpc.RpcError) as info:
        stub.Predict(request_message(payload), timeout=30)
    err = info.value
    assert err.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert field in err.details()
    meta = dict(err.trailing_metadata())
    assert field in [e["field"] for e in json.loads(meta["saml-field-errors"])]


def test_oversize_message_is_resource_exhausted(stub):
    payload = highway_request()
    payload["lanes"].append({"id": "pad", "points": [[1.5, 2.5]] * 20000})  # ~440 KB > 256 KiB
    with pytest.raises(grpc.RpcError) as info:
        stub.Predict(request_message(payload), timeout=30)
    assert info.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED


# ---- streaming --------------------------------------------------------------------------------
def state(agent_id: str, x: float, y: float, agent_type: str = "vehicle") -> pb.AgentState:
    return pb.AgentState(id=agent_id, type=agent_type, x=x, y=y)


LANES = [pb.Lane(id=f"l{k}", points=[pb.Point(x=-100.0, y=y), pb.Point(x=400.0, y=y)])
         for k, y in enumerate((-3.5, 0.0, 3.5))]


def stream_frames():
    """50 frames at 10 Hz. ``ego`` always; ``a`` frames 0-19; ``b`` from 10; ``c`` from 30;
    frame 40 has too many agents, frame 42 brings 6 new ones, frame 45 a NaN, frame 47 asks for
    an unknown target."""
    for i in range(50):
        t = round(0.1 * i, 6)
        agents = [state("ego", 20.0 * t, 0.0)]
        if i < 20:
            agents.append(state("a", 30.0 + 15.0 * t, 3.5))
        if i >= 10:
            agents.append(state("b", -20.0 + 22.0 * t, -3.5))
        if i >= 30 and i != 42:
            agents.append(state("c", 60.0 + 18.0 * t, 3.5))
        if i == 40:
            agents += [state(f"crowd{j}", 100.0 + 5 * j, 7.0) for j in range(10)]
        if i == 42:
            agents += [state(f"new{j}", 100.0 + 8 * j, -7.0, "pedestrian") for j in range(6)]
        if i == 45:
            agents[0].x = float("nan")
        frame = pb.Frame(frame_id=1000 + i, timestamp=t, agents=agents, lanes=LANES if i == 0 else [])
        if i == 47:
            frame.targets.extend(["ego", "ghost"])
        yield frame


def test_stream_of_50_frames(service, stub):
    answers = list(stub.StreamPredict(stream_frames(), timeout=120))
    assert [a.frame_id for a in answers] == [1000 + i for i in range(50)]
    by_i = {a.frame_id - 1000: a for a in answers}

    # before 2.8 s of history: no forecast, the targets skipped with the reason
    for i in range(28):
        a = by_i[i]
        assert not a.predictions and not a.HasField("error")
        skipped = {s.agent_id: s for s in a.skipped}
        assert skipped["ego"].reason == "insufficient_history"
        assert skipped["ego"].history_seconds == pytest.approx(0.1 * i, abs=1e-6)
        assert skipped["ego"].required_seconds == pytest.approx(2.8)
    # from frame 28 ego has the whole history; b (from frame 10) from frame 38
    assert [p.agent_id for p in by_i[28].predictions] == ["ego"]
    assert sorted(p.agent_id for p in by_i[38].predictions) == ["b", "ego"]
    p = by_i[30].predictions[0]
    assert list(p.t) == pytest.approx([3.0 + 0.2 * k for k in range(1, 26)], abs=1e-9)
    assert len(p.modes) == 6 and all(math.isfinite(v) for v in p.modes[0].x)
    assert abs(p.modes[0].x[0] - 60.0) < 25.0  # world frame: ego is at 60 m at t = 3 s
    assert by_i[30].model.profile == "highway"

    # eviction: a is last seen at frame 19 (1.9 s) and evicted 0.5 s later, at frame 25
    tracked = [by_i[i].tracked_agents for i in range(40)]
    assert tracked[:10] == [2] * 10 and tracked[10:25] == [3] * 15
    assert tracked[25:30] == [2] * 5 and tracked[30:40] == [3] * 10

    # a frame over the per-stream agent bound is rejected, and the stream goes on
    assert by_i[40].error.code == "INVALID_ARGUMENT" and by_i[40].error.fields[0].field == "agents"
    assert by_i[40].tracked_agents == 3 and by_i[41].predictions
    # 6 new agents: the bound (8) evicts the least recently seen absent agent (c)
    assert by_i[42].tracked_agents == 8 and not by_i[42].HasField("error")
    assert by_i[43].tracked_agents == 8  # c is back, the oldest new pedestrian goes
    # a NaN frame is rejected naming the field; the state is unchanged; the stream goes on
    assert by_i[45].error.code == "INVALID_ARGUMENT"
    assert [f.field for f in by_i[45].error.fields] == ["agents[0].x"]
    assert by_i[46].predictions and not by_i[46].HasField("error")
    # an explicit target the stream does not know is skipped with a reason
    assert {s.agent_id: s.reason for s in by_i[47].skipped} == {"ghost": "unknown_agent"}
    assert [p.agent_id for p in by_i[47].predictions] == ["ego"]
    assert max(a.tracked_agents for a in answers) <= 8


def test_workers_0_answers_on_the_event_loop_alike(service, stub, tiny_checkpoint):
    """``workers = 0`` (no pool: each call runs on the event loop's thread) gives the same
    answers over REST and a stream as the pooled server, and releases every admitted call."""
    inline = start_in_thread(make_settings(tiny_checkpoint, workers=0))
    try:
        assert inline.runtime.dataplane._executor is None
        payload = highway_request(targets=["ego", "n1"])
        pooled_rest = service.http.post("/predict", json=payload).json()
        inline_rest = inline.http.post("/predict", json=payload).json()
        assert [p["modes"] for p in inline_rest["predictions"]] == [p["modes"] for p in pooled_rest["predictions"]]
        with inline.channel() as channel:
            inline_answers = list(pb_grpc.MotionForecasterStub(channel).StreamPredict(stream_frames(), timeout=120))
        pooled_answers = list(stub.StreamPredict(stream_frames(), timeout=120))
        assert [a.SerializeToString() for a in inline_answers] == [a.SerializeToString() for a in pooled_answers]
        assert inline.runtime.dataplane._pending == 0
    finally:
        stop_service(inline)


def _same_answer(got: pb.FrameResult, want: pb.FrameResult) -> None:
    """Equal but for float rounding (a forward over other scenes' padding may round otherwise)."""
    assert (got.frame_id, got.tracked_agents, got.HasField("error")) == \
        (want.frame_id, want.tracked_agents, want.HasField("error"))
    assert got.error.SerializeToString() == want.error.SerializeToString()
    assert [s.SerializeToString() for s in got.skipped] == [s.SerializeToString() for s in want.skipped]
    assert [p.agent_id for p in got.predictions] == [p.agent_id for p in want.predictions]
    for g, w in zip(got.predictions, want.predictions):
        assert g.tail_index == pytest.approx(w.tail_index, rel=1e-4, abs=1e-5)
        for gm, wm in zip(g.modes, w.modes, strict=True):
            assert gm.probability == pytest.approx(wm.probability, abs=1e-5)
            assert list(gm.x) == pytest.approx(list(wm.x), abs=1e-4)
            assert list(gm.y) == pytest.approx(list(wm.y), abs=1e-4)


def test_frames_of_concurrent_streams_share_inference_jobs_and_answer_alike(service, stub, tiny_checkpoint):
    """With ``stream_batch_max_frames`` the frames of 8 concurrent streams that wait together go
    to the pool as one job; every stream gets, in order, what a lone stream gets, and every
    admitted frame is released."""
    batched = start_in_thread(make_settings(tiny_checkpoint, workers=1, stream_batch_max_frames=8))
    want = list(stub.StreamPredict(stream_frames(), timeout=120))
    results: dict[int, list[pb.FrameResult]] = {}
    try:
        with batched.channel() as channel:
            batched_stub = pb_grpc.MotionForecasterStub(channel)

            def run(k: int) -> None:
                results[k] = list(batched_stub.StreamPredict(stream_frames(), timeout=120))

            threads = [threading.Thread(target=run, args=(k,)) for k in range(8)]
            for t in threads:
                t.start()
            for t in threads:
                t.join(180)
        assert sorted(results) == list(range(8))
        for answers in results.values():
            assert len(answers) == len(want)
            for got, w in zip(answers, want):
                _same_answer(got, w)
        text = batched.metrics_text()
        count = float(text.split("saml_stream_batch_frames_count ")[1].split()[0])
        alone = float(text.split('saml_stream_batch_frames_bucket{le="1.0"} ')[1].split()[0])
        assert count < 8 * 50 and alone < count  # some jobs carried several frames
        assert batched.runtime.dataplane._pending == 0
    finally:
        stop_service(batched)


def test_stream_rejects_time_going_backwards_and_keeps_going(stub):
    frames = [pb.Frame(frame_id=i, timestamp=t, agents=[state("ego", 20.0 * t, 0.0)])
              for i, t in enumerate([0.0, 0.1, 0.1, 0.05, 0.2])]
    answers = list(stub.StreamPredict(iter(frames), timeout=30))
    assert [a.frame_id for a in answers] == [0, 1, 2, 3, 4]
    assert [a.error.fields[0].field if a.HasField("error") else None for a in answers] == \
        [None, None, "timestamp", "timestamp", None]
    assert answers[4].skipped[0].history_seconds == pytest.approx(0.2)


def test_stream_metrics_and_gauges(service, stub):
    frames = [pb.Frame(frame_id=i, timestamp=0.1 * i, agents=[state("ego", 2.0 * i, 0.0)]) for i in range(3)]
    list(stub.StreamPredict(iter(frames), timeout=30))
    text = service.metrics_text()
    assert "saml_active_streams 0.0" in text
    assert "saml_stream_tracked_agents 0.0" in text
    assert 'saml_stream_frames_total{outcome="skipped"}' in text
    assert 'saml_skipped_targets_total{reason="insufficient_history"}' in text
    assert 'saml_request_duration_seconds_count{endpoint="StreamPredict",status="OK",transport="grpc"}' in text


# ---- health and reflection ---------------------------------------------------------------------
def test_health_serving_and_reflection(service):
    with service.channel() as channel:
        health = health_pb2_grpc.HealthStub(channel)
        for name in ("", SERVICE):
            resp = health.Check(health_pb2.HealthCheckRequest(service=name), timeout=10)
            assert resp.status == health_pb2.HealthCheckResponse.SERVING
        refl = reflection_pb2_grpc.ServerReflectionStub(channel)
        [listing] = list(refl.ServerReflectionInfo(iter([reflection_pb2.ServerReflectionRequest(list_services="")]),
                                                   timeout=10))
        names = {s.name for s in listing.list_services_response.service}
        assert {SERVICE, "grpc.health.v1.Health", "grpc.reflection.v1alpha.ServerReflection"} <= names
        [sym] = list(refl.ServerReflectionInfo(iter([reflection_pb2.ServerReflectionRequest(
            file_containing_symbol=SERVICE)]), timeout=10))
        assert sym.file_descriptor_response.file_descriptor_proto


def test_health_not_serving_before_warmup_and_after_shutdown(tiny_checkpoint):
    """Driven step by step: bind (NOT_SERVING) -> warm up (SERVING) -> stop (NOT_SERVING)."""
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()

    def run(coro):
        return asyncio.run_coroutine_threadsafe(coro, loop).result(60)

    runtime = ServiceRuntime(make_settings(tiny_checkpoint, grace_period_s=1.0))
    runtime.dataplane.load()
    try:
        run(runtime.start())
        with grpc.insecure_channel(f"127.0.0.1:{runtime.grpc_port}", options=GRPC_OPTIONS) as channel:
            health = health_pb2_grpc.HealthStub(channel)
            check = lambda: health.Check(health_pb2.HealthCheckRequest(service=SERVICE), timeout=10).status  # noqa: E731
            assert check() == health_pb2.HealthCheckResponse.NOT_SERVING
            with pytest.raises(grpc.RpcError) as info:
                pb_grpc.MotionForecasterStub(channel).Predict(request_message(highway_request()), timeout=10)
            assert info.value.code() == grpc.StatusCode.UNAVAILABLE
            run(runtime.warmup())
            assert check() == health_pb2.HealthCheckResponse.SERVING
            watch = health.Watch(health_pb2.HealthCheckRequest(service=SERVICE), timeout=30)
            assert next(watch).status == health_pb2.HealthCheckResponse.SERVING
            stopping = asyncio.run_coroutine_threadsafe(runtime.stop(), loop)
            assert next(watch).status == health_pb2.HealthCheckResponse.NOT_SERVING
            watch.cancel()
            stopping.result(30)
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(10)
