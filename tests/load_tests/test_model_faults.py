"""Model-file faults of ``saml serve`` not covered by ``tests/service/test_server.py`` (which has
a missing checkpoint exiting and a corrupt one staying up not ready): a checkpoint whose weights
were changed after saving, an exported ONNX graph that does not match its manifest, and a
missing model with ``on_model_error=not_ready``. Never serve a model that fails its checks."""

from __future__ import annotations

import json

import grpc
import httpx
import pytest
import torch

from load_tests.server_process import ServerProcess
from model.inference.manifest import FORMAT as EXPORT_FORMAT
from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from tests.service.conftest import GRPC_OPTIONS
from tests.service.scenes import highway_request
from tests.service.test_grpc_server import request_message

BASE = ["--intra-op-threads", "1", "--grace-period", "1", "--log-level", "info"]


def exits_with(args: list[str], code: int, timeout: float = 90) -> str:
    server = ServerProcess([*args, *BASE])
    try:
        assert server.wait(timeout) == code, server.log
    finally:
        server.stop()
    return server.log


def test_a_checkpoint_with_edited_weights_is_refused(tiny_checkpoint, tmp_path):
    raw = torch.load(tiny_checkpoint, map_location="cpu", weights_only=False)
    name = sorted(raw["state_dict"])[0]
    raw["state_dict"][name] = raw["state_dict"][name] + 1.0  # the manifest still has the old sha256
    edited = tmp_path / "edited.pt"
    torch.save(raw, edited)
    log = exits_with(["--checkpoint", str(edited)], 3)
    assert "weights do not match the sha256 manifest" in log and name in log and "edited.pt" in log
    assert "listening" not in log  # the servers never came up


def test_an_onnx_graph_that_does_not_match_its_manifest_is_refused(tmp_path):
    graph = tmp_path / "model.onnx"
    graph.write_bytes(b"\x08\x07" + b"\x00" * 64)
    manifest = {"format": EXPORT_FORMAT, "files": {"full": {"file": "model.onnx", "sha256": "0" * 64}}}
    (tmp_path / "model.onnx.manifest.json").write_text(json.dumps(manifest))
    log = exits_with(["--model", str(graph)], 3)
    assert "model.onnx: sha256 does not match the manifest (corrupt or replaced)" in log


def test_an_onnx_file_without_its_manifest_is_refused(tmp_path):
    graph = tmp_path / "lonely.onnx"
    graph.write_bytes(b"not a graph")
    log = exits_with(["--model", str(graph)], 3)
    assert "manifest lonely.onnx.manifest.json is missing" in log


def test_a_missing_model_can_stay_up_not_ready_and_refuses_with_a_retry_hint(tmp_path):
    missing = tmp_path / "nowhere.pt"
    server = ServerProcess(["--checkpoint", str(missing), "--on-model-error", "not_ready", *BASE])
    try:
        server.wait_listening()
        with httpx.Client(base_url=server.http_url, trust_env=False, timeout=10) as http:
            assert http.get("/healthz").status_code == 200
            ready = http.get("/readyz")
            assert ready.status_code == 503 and ready.json()["reason"] == f"model file not found: {missing}"
            r = http.post("/predict", json=highway_request())
            assert r.status_code == 503 and r.json()["error"] == "unavailable"
            assert r.headers["retry-after"] == "1"
        with grpc.insecure_channel(server.grpc_target, options=GRPC_OPTIONS) as ch:
            stub = pb_grpc.MotionForecasterStub(ch)
            with pytest.raises(grpc.RpcError) as unary:
                stub.Predict(request_message(highway_request()), timeout=10)
            with pytest.raises(grpc.RpcError) as stream:
                list(stub.StreamPredict(iter([pb.Frame(frame_id=0, timestamp=0.0)]), timeout=10))
        for err in (unary.value, stream.value):
            assert err.code() == grpc.StatusCode.UNAVAILABLE and "model file not found" in err.details()
            assert dict(err.trailing_metadata())["retry-after"] == "1"
        assert server.stop() == 0
    finally:
        server.stop()
    assert "serving without a model (never ready)" in server.log
