"""REST adapter against the real uvicorn server and the tiny real model."""

from __future__ import annotations

import json
import math
import socket

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from model.saml.tail_metrics import METRIC_NAMES
from service.dataplane import build_scene
from service.schemas import SPEC_REQUEST_EXAMPLE, PredictRequest
from tests.service.conftest import TEST_LIMITS
from tests.service.scenes import agent, highway_request, modified


def post(service, payload) -> tuple[int, dict]:
    r = service.http.post("/predict", json=payload)
    return r.status_code, r.json()


# ---- the v1 JSON contract ---------------------------------------------------------------------
def test_predict_contract_field_by_field(service):
    status, body = post(service, highway_request())
    assert status == 200, body
    assert set(body) == {"model", "scene_id", "predictions"}
    assert body["model"] == {"name": "saml", "version": body["model"]["version"], "profile": "highway",
                             "backend": "torch"}
    assert body["model"]["version"].startswith("0.1.0")
    assert body["scene_id"] == "test-scene"
    [pred] = body["predictions"]
    assert set(pred) == {"agent_id", "t", "modes", "tail_index", "tail_index_std", "tail_category", "metrics"}
    assert pred["agent_id"] == "ego"
    # future times are absolute: t_now = 3.0 (the latest timestamp), highway = 25 steps of 0.2 s
    assert pred["t"] == pytest.approx([3.0 + 0.2 * k for k in range(1, 26)], abs=1e-9)
    assert len(pred["modes"]) == 6
    probs = [m["probability"] for m in pred["modes"]]
    assert probs == sorted(probs, reverse=True)
    assert sum(probs) == pytest.approx(1.0, abs=1e-5) and all(0 <= p <= 1 for p in probs)
    for m in pred["modes"]:
        assert set(m) == {"probability", "x", "y", "scale_x", "scale_y", "scale_along", "scale_across"}
        for key in ("x", "y", "scale_x", "scale_y", "scale_along", "scale_across"):
            assert len(m[key]) == 25 and all(math.isfinite(v) for v in m[key])
        assert min(m["scale_x"] + m["scale_y"]) > 0
    # positions come back in the caller's frame: ego is at x = 60 m at t_now (20 m/s for 3 s)
    first_x = np.array([m["x"][0] for m in pred["modes"]])
    assert np.all(np.abs(first_x - 60.0) < 25.0), first_x
    assert pred["tail_index"] >= 0 and pred["tail_index_std"] is None
    assert isinstance(pred["tail_category"], int) and 0 <= pred["tail_category"] < 5
    assert list(pred["metrics"]) == list(METRIC_NAMES) and len(METRIC_NAMES) == 14


def test_response_is_the_predictors_output(service):
    payload = highway_request()
    _, body = post(service, payload)
    predictor = service.runtime.dataplane.predictor
    scene = build_scene(PredictRequest.model_validate(payload))
    [direct] = predictor.predict(scene, ["ego"], 6, False)
    [pred] = body["predictions"]
    assert pred["tail_index"] == pytest.approx(direct.tail_index, rel=1e-6)
    assert pred["modes"][0]["x"] == pytest.approx(direct.modes[0].x.tolist(), rel=1e-6)
    assert pred["modes"][2]["scale_y"] == pytest.approx(direct.modes[2].scale_y.tolist(), rel=1e-6)
    assert pred["metrics"]["C_v"] == pytest.approx(direct.metrics["C_v"], rel=1e-6)


def test_num_modes_and_mc(service):
    _, body = post(service, highway_request(num_modes=2, mc=True))
    [pred] = body["predictions"]
    assert len(pred["modes"]) == 2
    assert pred["tail_index_std"] is not None and pred["tail_index_std"] >= 0


def test_targets_absent_means_every_vehicle_with_enough_history(service):
    req = highway_request(num_neighbours=2, targets=None)
    req["agents"].append(agent("ped", 5.0, 8.0, 1.4, agent_type="pedestrian"))
    req["agents"].append(agent("late", 40.0, -3.5, 20.0, seconds=1.0, t0=2.0))  # 1 s of history
    status, body = post(service, req)
    assert status == 200, body
    assert sorted(p["agent_id"] for p in body["predictions"]) == ["ego", "n0", "n1"]


def test_many_targets_in_one_request(service):
    status, body = post(service, highway_request(targets=["n1", "ego", "n0"]))
    assert status == 200
    assert [p["agent_id"] for p in body["predictions"]] == ["n1", "ego", "n0"]


def test_histories_in_another_rate_are_resampled(service):
    """25 Hz input with derived kinematics gives the same forecast as 10 Hz (same straight line)."""
    def scene(hz):
        return {"agents": [agent("ego", 0.0, 0.0, 20.0, hz=hz), agent("n", 30.0, 3.5, 18.0, hz=hz)],
                "lanes": [{"id": "l", "points": [[-100.0, 0.0], [200.0, 0.0]]}], "targets": ["ego"]}
    _, a = post(service, scene(10))
    _, b = post(service, scene(25))
    xa, xb = a["predictions"][0]["modes"][0]["x"], b["predictions"][0]["modes"][0]["x"]
    assert xa == pytest.approx(xb, abs=0.05)


# ---- bad input: one case per class, each 422 naming the field --------------------------------
def _short_history():
    req = highway_request()
    req["agents"][0] = agent("ego", 0.0, 0.0, 20.0, seconds=0.4, t0=2.6)
    return req


def _too_many(key):
    req = highway_request()
    if key == "agents":
        req["agents"] += [agent(f"x{i}", 500.0 + 10 * i, 20.0, 10.0) for i in range(TEST_LIMITS["max_agents"])]
    elif key == "lanes":
        req["lanes"] = [{"id": f"l{i}", "points": [[0.0, i], [10.0, i]]} for i in range(TEST_LIMITS["max_lanes"] + 1)]
    elif key == "points":
        req["lanes"][0]["points"] = [[float(i), 0.0] for i in range(TEST_LIMITS["max_lane_points"] + 1)]
    elif key == "history":
        req["agents"][1] = agent("n0", -30.0, -3.5, 18.0, seconds=13.0, hz=10.0)  # 131 > 120 timestamps
    elif key == "targets":
        req["agents"] += [agent(f"x{i}", 100.0 + 10 * i, 7.0, 10.0) for i in range(6)]
        req["targets"] = [f"x{i}" for i in range(6)] + ["ego"]
    return req


def _unequal():
    return modified(highway_request(), ("agents", 1, "x"), [0.0] * 30)


def _unsorted():
    req = highway_request()
    t = req["agents"][1]["t"]
    t[5], t[6] = t[6], t[5]
    return req


def _duplicate_time():
    req = highway_request()
    req["agents"][2]["t"][7] = req["agents"][2]["t"][6]
    return req


def _empty():
    req = highway_request()
    req["agents"][3].update(t=[], x=[], y=[])
    return req


def _duplicate_agent():
    req = highway_request()
    req["agents"][2]["id"] = "n0"
    return req


BAD_INPUTS = {
    "nan": (lambda: modified(highway_request(), ("agents", 0, "x", 3), float("nan")), "agents[0].x[3]", "finite"),
    "inf": (lambda: modified(highway_request(), ("agents", 1, "y", 0), float("inf")), "agents[1].y[0]", "finite"),
    "empty_history": (_empty, "agents[3].t", "empty history"),
    "too_short_history": (_short_history, "agents[0].t", "needs 2.800 s"),
    "unsorted_timestamps": (_unsorted, "agents[1].t", "timestamps must increase"),
    "duplicate_timestamps": (_duplicate_time, "agents[2].t", "duplicate timestamp"),
    "unequal_lengths": (_unequal, "agents[1].x", "has 30 values, t has 31"),
    "too_many_agents": (lambda: _too_many("agents"), "agents", "the limit is 40"),
    "too_many_lanes": (lambda: _too_many("lanes"), "lanes", "the limit is 12"),
    "too_many_lane_points": (lambda: _too_many("points"), "lanes[0].points", "the limit is 60"),
    "too_many_history_points": (lambda: _too_many("history"), "agents[1].t", "the limit is 120"),
    "too_many_targets": (lambda: _too_many("targets"), "targets", "the limit is 6"),
    "absurd_coordinates": (lambda: modified(highway_request(), ("agents", 2, "x", 4), 3e5), "agents[2].x[4]",
                           "exceeds the coordinate limit"),
    "absurd_lane_coordinates": (lambda: modified(highway_request(), ("lanes", 1, "points", 1), [0.0, -2e5]),
                                "lanes[1].points[1]", "exceeds the limit"),
    "unknown_target": (lambda: highway_request(targets=["ego", "ghost"]), "targets[1]", "unknown target id 'ghost'"),
    "unknown_agent_type": (lambda: modified(highway_request(), ("agents", 1, "type"), "truck"), "agents[1].type",
                           "'vehicle', 'pedestrian', 'cyclist' or 'unknown'"),
    "num_modes_zero": (lambda: highway_request(num_modes=0), "num_modes", "must be in 1..6"),
    "num_modes_too_many": (lambda: highway_request(num_modes=7), "num_modes", "must be in 1..6"),
    "duplicate_agent_ids": (_duplicate_agent, "agents[2].id", "duplicate agent id 'n0'"),
    "target_not_at_current_time": (lambda: modified(highway_request(), ("agents", 1, "t", 30), 3.5),
                                   "agents[0].t", "before the scene's current time"),
    "unknown_field": (lambda: modified(highway_request(), ("agents", 0, "speed"), 3.0), "agents[0].speed",
                      "Extra inputs"),
    "missing_agents": (lambda: {"targets": ["ego"]}, "agents", "Field required"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_422_naming_the_field(service, case):
    make, field, needle = BAD_INPUTS[case]
    r = service.http.post("/predict", content=json.dumps(make()), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["error"] == "invalid_argument"
    fields = {d["field"]: d["message"] for d in body["detail"]}
    assert field in fields, fields
    assert needle in fields[field], fields[field]
    assert field in body["message"]


def test_invalid_json_is_422_naming_the_body(service):
    r = service.http.post("/predict", content=b'{"agents": [', headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "body"


def test_oversize_body_is_413_by_content_length(service):
    big = highway_request()
    big["scene_id"] = "x" * 10
    big["lanes"].append({"id": "pad", "points": [[0.0, 0.0]] * 40000})
    r = service.http.post("/predict", content=json.dumps(big).encode(), headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert r.json()["detail"][0]["field"] == "body"
    assert "exceeds the limit of 262144 bytes" in r.json()["message"]


def test_oversize_chunked_body_is_413_while_streaming(service):
    def chunks():  # whitespace: too big, but no more values than a request may hold (that is a 422)
        yield b'{"agents": ['
        for _ in range(400):
            yield b" " * 1000
    r = service.http.post("/predict", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert r.json()["error"] == "payload_too_large"


def test_malformed_content_length_is_rejected(service):
    with socket.create_connection(("127.0.0.1", service.runtime.http_port), timeout=10) as s:
        s.sendall(b"POST /predict HTTP/1.1\r\nHost: x\r\nContent-Length: 12abc\r\n\r\n{}")
        head = s.recv(4096).split(b"\r\n", 1)[0]
    assert head.split()[1] in (b"400", b"422")


# ---- fuzzing: whatever the body, never a 500 ------------------------------------------------
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**12, 10**12) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=4),
    max_leaves=8)


def _paths(node, prefix=()):
    """Every path to a value inside a JSON document."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:3]):
            yield from _paths(v, prefix + (i,))


VALID = highway_request(num_neighbours=1)
PATHS = [p for p in _paths(VALID) if p]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.sampled_from(PATHS), JSON_VALUES), min_size=1, max_size=3))
def test_mutated_requests_never_get_a_500(service, edits):
    req = VALID
    for path, value in edits:
        try:
            req = modified(req, path, value)
        except (KeyError, IndexError, TypeError):  # an earlier edit removed the path
            continue
    r = service.http.post("/predict", content=json.dumps(req).encode(), headers={"content-type": "application/json"})
    assert r.status_code in (200, 422), r.text
    body = r.json()
    if r.status_code == 422:
        assert body["detail"] and all(d["field"] for d in body["detail"])


# ---- the other endpoints -----------------------------------------------------------------------
def test_health_ready_and_model_card(service):
    assert service.http.get("/healthz").json() == {"status": "alive"}
    assert service.http.get("/readyz").json() == {"ready": True}
    card = service.http.get("/v1/model").json()
    assert card["profile"] == "highway" and card["backend"] == "torch" and card["name"] == "saml"
    assert card["num_modes"] == 6 and card["dt"] == pytest.approx(0.2)
    assert card["history_seconds"] == pytest.approx(2.8) and card["future_seconds"] == pytest.approx(5.0)
    assert len(card["sha256"]) == 64
    assert card["card"]["data"]["sources"][0].startswith("sim:")
    assert "minADE_5" in card["card"]["metrics"]


def test_openapi_documents_the_contract_with_examples(service):
    spec = service.http.get("/openapi.json").json()
    op = spec["paths"]["/predict"]["post"]
    content = op["requestBody"]["content"]["application/json"]
    assert content["schema"] == {"$ref": "#/components/schemas/PredictRequest"}
    assert content["examples"]["spec"]["value"] == SPEC_REQUEST_EXAMPLE
    schemas = spec["components"]["schemas"]
    assert {"PredictRequest", "AgentIn", "LaneIn", "PredictResponse", "PredictionOut", "ModeOut"} <= set(schemas)
    assert set(op["responses"]) >= {"200", "413", "422", "503"}
    assert "example" in op["responses"]["200"]["content"]["application/json"]
    assert service.http.get("/docs").status_code == 200


def test_metrics_show_the_requests_just_made(service):
    def count(text, series):
        for line in text.splitlines():
            if line.startswith(series + " "):
                return float(line.split()[-1])
        return 0.0

    ok = 'saml_request_duration_seconds_count{endpoint="/predict",status="200",transport="rest"}'
    bad = 'saml_request_duration_seconds_count{endpoint="/predict",status="422",transport="rest"}'
    err = 'saml_errors_total{code="422",transport="rest"}'
    before = service.metrics_text()
    for _ in range(3):
        post(service, highway_request())
    post(service, highway_request(num_modes=0))
    after = service.metrics_text()
    assert count(after, ok) - count(before, ok) == 3
    assert count(after, bad) - count(before, bad) == 1
    assert count(after, err) - count(before, err) == 1
    assert count(after, "saml_inference_duration_seconds_count{backend=\"torch\"}") >= 3
    assert count(after, "saml_tail_index_count") - count(before, "saml_tail_index_count") == 3
    assert 'saml_model_info{backend="torch",name="saml",profile="highway"' in after
    assert count(after, "saml_model_ready") == 1.0
    assert count(after, 'saml_requests_in_flight{transport="rest"}') == 1.0  # this scrape itself
