"""The Open Inference Protocol (KServe v2) REST routes against the real server, called with the
real ``tritonclient`` (binary tensors, its default, and JSON), compared with the v1 answer for
the same scene."""

from __future__ import annotations

import json

import numpy as np
import pytest

from model.saml.tail_metrics import METRIC_NAMES
from tests.service.scenes import highway_request

httpclient = pytest.importorskip("tritonclient.http")
from tritonclient.utils import InferenceServerException  # noqa: E402

KINEMATICS = ("vx", "vy", "heading", "length", "width")


def plain_scene() -> dict:
    """A v1 scene the tensors can describe exactly (positions and times only)."""
    req = highway_request(targets=["ego", "n1"], mc=True)
    for a in req["agents"]:
        for key in KINEMATICS:
            a.pop(key, None)
    return req


def scene_tensors(req: dict) -> dict[str, np.ndarray]:
    agents, lanes = req["agents"], req["lanes"]
    steps = max(len(a["t"]) for a in agents)
    xy = np.zeros((len(agents), steps, 2))
    t = np.zeros((len(agents), steps))
    mask = np.zeros((len(agents), steps), bool)
    for i, a in enumerate(agents):
        n = len(a["t"])
        xy[i, :n, 0], xy[i, :n, 1], t[i, :n], mask[i, :n] = a["x"], a["y"], a["t"], True
    points = max(len(lane["points"]) for lane in lanes)
    lane_xy = np.zeros((len(lanes), points, 2))
    lane_mask = np.zeros((len(lanes), points), bool)
    for j, lane in enumerate(lanes):
        lane_xy[j, :len(lane["points"])] = lane["points"]
        lane_mask[j, :len(lane["points"])] = True
    ids = [a["id"] for a in agents]
    return {"agent_xy": xy, "agent_t": t, "agent_mask": mask,
            "agent_type": np.array([a["type"].encode() for a in agents], dtype=object),
            "lanes": lane_xy, "lane_mask": lane_mask,
            "target_index": np.array([ids.index(x) for x in req["targets"]], np.int32)}


def infer_inputs(tensors: dict[str, np.ndarray], binary: bool) -> list:
    datatypes = {"agent_xy": "FP64", "agent_t": "FP64", "agent_mask": "BOOL", "agent_type": "BYTES",
                 "lanes": "FP64", "lane_mask": "BOOL", "target_index": "INT32"}
    out = []
    for name, arr in tensors.items():
        inp = httpclient.InferInput(name, list(arr.shape), datatypes[name])
        inp.set_data_from_numpy(arr, binary_data=binary)
        out.append(inp)
    return out


@pytest.fixture(scope="module")
def client(service):
    c = httpclient.InferenceServerClient(url=f"127.0.0.1:{service.runtime.http_port}", network_timeout=60)
    yield c
    c.close()


def test_health_and_metadata_routes(client):
    assert client.is_server_live() and client.is_server_ready() and client.is_model_ready("saml")
    meta = client.get_model_metadata("saml")
    outputs = {o["name"]: o for o in meta["outputs"]}
    assert outputs["loc"]["shape"] == [-1, 6, 25, 2] and outputs["tail_metrics"]["shape"] == [-1, len(METRIC_NAMES)]
    assert {i["name"] for i in meta["inputs"]} >= {"agent_xy", "agent_t", "lanes", "target_index"}


@pytest.mark.parametrize("binary", [True, False], ids=["binary", "json"])
def test_infer_equals_v1_on_the_same_scene(service, client, binary):
    req = plain_scene()
    v1 = service.http.post("/predict", json=req).json()["predictions"]
    wanted = [httpclient.InferRequestedOutput(n, binary_data=binary)
              for n in ("target_index", "t", "loc", "scale", "prob", "tail_index", "tail_index_std", "tail_metrics")]
    result = client.infer("saml", infer_inputs(scene_tensors(req), binary), outputs=wanted,
                          parameters={"mc": True, "num_modes": 6})
    assert list(result.as_numpy("target_index")) == [0, 2]  # ego, n1
    loc, scale, prob = result.as_numpy("loc"), result.as_numpy("scale"), result.as_numpy("prob")
    assert loc.shape == scale.shape == (2, 6, 25, 2) and prob.shape == (2, 6)
    for n, p in enumerate(v1):
        np.testing.assert_allclose(result.as_numpy("t")[n], p["t"], rtol=1e-12)
        np.testing.assert_allclose(prob[n], [m["probability"] for m in p["modes"]], rtol=1e-6)
        np.testing.assert_allclose(loc[n, :, :, 0], [m["x"] for m in p["modes"]], rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(loc[n, :, :, 1], [m["y"] for m in p["modes"]], rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(scale[n, :, :, 0], [m["scale_x"] for m in p["modes"]], rtol=1e-6)
        assert result.as_numpy("tail_index")[n] == pytest.approx(p["tail_index"], rel=1e-6)
        assert result.as_numpy("tail_index_std")[n] == pytest.approx(p["tail_index_std"], rel=1e-6)
        np.testing.assert_allclose(result.as_numpy("tail_metrics")[n], [p["metrics"][m] for m in METRIC_NAMES],
                                   rtol=1e-6, atol=1e-6)


def test_one_bytes_tensor_may_carry_a_v1_request(service, client):
    req = highway_request(targets=["ego"])
    v1 = service.http.post("/predict", json=req).json()["predictions"][0]
    inp = httpclient.InferInput("request", [1], "BYTES")
    inp.set_data_from_numpy(np.array([json.dumps(req).encode()], dtype=object))
    result = client.infer("saml", [inp])
    assert result.as_numpy("tail_index")[0] == pytest.approx(v1["tail_index"], rel=1e-6)
    assert list(result.as_numpy("target_index")) == [-1]  # v1 ids are not tensor rows


@pytest.mark.parametrize("drop, reshape, field", [
    ("agent_t", None, "inputs[agent_t]: required"),
    (None, ("agent_xy", (4, 31, 1)), "inputs[agent_xy].shape"),
    (None, ("target_index", (1,)), None),
])
def test_bad_tensors_are_400_naming_the_tensor(service, client, drop, reshape, field):
    tensors = scene_tensors(plain_scene())
    if drop:
        del tensors[drop]
    if reshape:
        name, shape = reshape
        tensors[name] = np.resize(tensors[name], shape) if name != "target_index" else np.array([9], np.int32)
        field = field or "inputs[target_index].data"
    with pytest.raises(InferenceServerException) as err:
        client.infer("saml", infer_inputs(tensors, binary=True))
    assert err.value.status() == "400" and field in err.value.message()
    assert "Traceback" not in err.value.message() and "/" not in err.value.message().split(":")[0]


def test_bad_body_is_400_and_the_server_keeps_serving(service):
    http = service.http
    r = http.post("/v2/models/saml/infer", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 400 and set(r.json()) == {"error"}
    r = http.post("/v2/models/saml/infer", json={"inputs": [{"name": "agent_xy", "datatype": "FP64", "shape": [1, 1, 2],
                                                         "parameters": {"binary_data_size": 16}}]})
    assert r.status_code == 400 and "binary_data_size" in r.json()["error"]
    assert http.get("/v2/health/ready").json() == {"ready": True}


def test_a_wrong_datatype_or_an_unknown_output_is_400_naming_it(service):
    http = service.http
    tensors = scene_tensors(plain_scene())
    body = {"inputs": [{"name": "agent_xy", "datatype": "FP64", "shape": list(tensors["agent_xy"].shape),
                        "data": tensors["agent_xy"].ravel().tolist()},
                       {"name": "agent_t", "datatype": "INT32", "shape": list(tensors["agent_t"].shape),
                        "data": [0] * tensors["agent_t"].size}]}
    r = http.post("/v2/models/saml/infer", json=body)
    assert r.status_code == 400 and "inputs[agent_t].datatype" in r.json()["error"]
    body["inputs"][1].update(datatype="FP64", data=tensors["agent_t"].ravel().tolist())
    r = http.post("/v2/models/saml/infer", json={**body, "outputs": [{"name": "nope"}]})
    assert r.status_code == 400 and "unknown output 'nope'" in r.json()["error"]
