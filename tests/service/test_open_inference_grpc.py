"""``inference.GRPCInferenceService`` against the real grpc.aio server, called with stubs of the
protocol's own proto, compared with the v1 REST answer for the same scene (raw and typed
tensor contents)."""

from __future__ import annotations

import grpc
import numpy as np
import pytest

from model.saml.tail_metrics import METRIC_NAMES
from service._proto import grpc_predict_v2_pb2 as v2
from service._proto import grpc_predict_v2_pb2_grpc as v2_grpc
from tests.service.test_open_inference import plain_scene, scene_tensors

DATATYPES = {"agent_xy": "FP64", "agent_t": "FP64", "agent_mask": "BOOL", "agent_type": "BYTES",
             "lanes": "FP64", "lane_mask": "BOOL", "target_index": "INT32"}
CONTENTS = {"FP64": "fp64_contents", "BOOL": "bool_contents", "INT32": "int_contents", "BYTES": "bytes_contents"}


def infer_request(tensors: dict[str, np.ndarray], raw: bool) -> v2.ModelInferRequest:
    req = v2.ModelInferRequest(model_name="saml", id="scene-1")
    req.parameters["mc"].bool_param = True
    for name, arr in tensors.items():
        dtype = DATATYPES[name]
        tensor = req.inputs.add(name=name, datatype=dtype, shape=list(arr.shape))
        if raw:
            blob = (b"".join(len(b).to_bytes(4, "little") + b for b in arr) if dtype == "BYTES"
                    else np.ascontiguousarray(arr, {"FP64": "<f8", "BOOL": bool, "INT32": "<i4"}[dtype]).tobytes())
            req.raw_input_contents.append(blob)
        else:
            getattr(tensor.contents, CONTENTS[dtype]).extend(arr.ravel().tolist())
    return req


def outputs(resp: v2.ModelInferResponse) -> dict[str, np.ndarray]:
    dtypes = {"FP32": np.float32, "FP64": np.float64, "INT32": np.int32}
    return {o.name: np.frombuffer(raw, dtypes[o.datatype]).reshape(o.shape)
            for o, raw in zip(resp.outputs, resp.raw_output_contents, strict=True)}


@pytest.fixture(scope="module")
def stub(service):
    with service.channel() as channel:
        yield v2_grpc.GRPCInferenceServiceStub(channel)


def test_health_and_metadata(stub):
    assert stub.ServerLive(v2.ServerLiveRequest(), timeout=10).live
    assert stub.ServerReady(v2.ServerReadyRequest(), timeout=10).ready
    assert stub.ModelReady(v2.ModelReadyRequest(name="saml"), timeout=10).ready
    assert not stub.ModelReady(v2.ModelReadyRequest(name="other"), timeout=10).ready
    meta = stub.ModelMetadata(v2.ModelMetadataRequest(name="saml"), timeout=10)
    shapes = {o.name: list(o.shape) for o in meta.outputs}
    assert shapes["loc"] == [-1, 6, 25, 2] and shapes["tail_metrics"] == [-1, len(METRIC_NAMES)]


@pytest.mark.parametrize("raw", [True, False], ids=["raw", "contents"])
def test_model_infer_equals_v1_on_the_same_scene(service, stub, raw):
    scene = plain_scene()
    v1 = service.http.post("/predict", json=scene).json()["predictions"]
    resp = stub.ModelInfer(infer_request(scene_tensors(scene), raw), timeout=30)
    assert resp.model_name == "saml" and resp.id == "scene-1"
    out = outputs(resp)
    assert list(out["target_index"]) == [0, 2]
    for n, p in enumerate(v1):
        np.testing.assert_allclose(out["prob"][n], [m["probability"] for m in p["modes"]], rtol=1e-6)
        np.testing.assert_allclose(out["loc"][n, :, :, 0], [m["x"] for m in p["modes"]], rtol=1e-6, atol=1e-4)
        assert out["tail_index"][n] == pytest.approx(p["tail_index"], rel=1e-6)
        assert out["tail_index_std"][n] == pytest.approx(p["tail_index_std"], rel=1e-6)


def test_bad_tensors_are_invalid_argument_naming_the_tensor(stub):
    tensors = scene_tensors(plain_scene())
    tensors["agent_xy"] = tensors["agent_xy"][:, :, :1]
    with pytest.raises(grpc.RpcError) as err:
        stub.ModelInfer(infer_request(tensors, raw=True), timeout=30)
    assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "inputs[agent_xy].shape" in err.value.details()
    wrong_model = infer_request(scene_tensors(plain_scene()), raw=True)
    wrong_model.model_name = "resnet"
    with pytest.raises(grpc.RpcError) as err:
        stub.ModelInfer(wrong_model, timeout=30)
    assert err.value.code() == grpc.StatusCode.NOT_FOUND


# ---- the real tritonclient.grpc, in an environment of its own (it pins protobuf<7) -------------
TRITON_GRPC_SCRIPT = r"""
import json, sys
import numpy as np
import tritonclient.grpc as g
target, tensors = sys.argv[1], json.loads(sys.stdin.read())
client = g.InferenceServerClient(target)
assert client.is_server_live() and client.is_model_ready("saml")
inputs = []
for name, (dtype, shape, data) in tensors.items():
    arr = np.array([d.encode() for d in data], dtype=object) if dtype == "BYTES" else np.array(data)
    arr = arr.reshape(shape).astype({"FP64": np.float64, "BOOL": bool, "INT32": np.int32, "BYTES": object}[dtype])
    inp = g.InferInput(name, shape, dtype)
    inp.set_data_from_numpy(arr)
    inputs.append(inp)
result = client.infer("saml", inputs, parameters={"mc": True})
print(json.dumps({n: result.as_numpy(n).tolist() for n in ("target_index", "prob", "tail_index")}))
"""


@pytest.fixture(scope="session")
def triton_grpc_python(tmp_path_factory) -> str:
    import subprocess
    import sys
    import venv

    env_dir = tmp_path_factory.mktemp("tritonclient-grpc")
    venv.create(env_dir, with_pip=True)
    python = str(env_dir / "bin" / "python")
    pip = subprocess.run([python, "-m", "pip", "install", "-q", "tritonclient[grpc]>=2.50,<3"],
                         capture_output=True, text=True, timeout=600)
    if pip.returncode != 0:
        pytest.skip(f"cannot install tritonclient[grpc] in its own environment: {pip.stderr[-300:]}")
    assert sys.executable != python
    return python


def test_the_real_tritonclient_grpc_gets_the_v1_answer(service, triton_grpc_python):
    import json
    import subprocess

    scene = plain_scene()
    v1 = service.http.post("/predict", json=scene).json()["predictions"]
    tensors = {name: (DATATYPES[name], list(arr.shape),
                      [x.decode() for x in arr] if DATATYPES[name] == "BYTES" else arr.ravel().tolist())
               for name, arr in scene_tensors(scene).items()}
    run = subprocess.run([triton_grpc_python, "-c", TRITON_GRPC_SCRIPT, service.grpc_target],
                         input=json.dumps(tensors), capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["target_index"] == [0, 2]
    for n, p in enumerate(v1):
        np.testing.assert_allclose(out["prob"][n], [m["probability"] for m in p["modes"]], rtol=1e-6)
        assert out["tail_index"][n] == pytest.approx(p["tail_index"], rel=1e-6)


def test_an_unknown_output_is_invalid_argument(stub):
    req = infer_request(scene_tensors(plain_scene()), raw=True)
    req.outputs.add(name="nope")
    with pytest.raises(grpc.RpcError) as err:
        stub.ModelInfer(req, timeout=30)
    assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "unknown output" in err.value.details()
