"""Where the backends run: the CPU by default, CUDA where there is one, and a clear refusal
where there is not (the CPU-only checks run everywhere; the GPU parity ones need a GPU)."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch

from model.inference.device import DeviceUnavailable, onnx_providers, torch_device
from model.inference.predictor import load_predictor
from service.cli import main as saml_main
from service.server import EXIT_MODEL_ERROR
from tests.service.conftest import tiny_checkpoint  # noqa: F401 - the fixture
from tests.service.scenes import highway_request

GPU = torch.cuda.is_available()
no_gpu = pytest.mark.skipif(GPU, reason="checks the refusal on a machine without a GPU")
needs_gpu = pytest.mark.skipif(not GPU, reason="no CUDA GPU here (torch.cuda.is_available() is False)")


def test_onnx_providers_per_device():
    assert onnx_providers("cpu", ["CPUExecutionProvider"]) == ["CPUExecutionProvider"]
    assert onnx_providers("cuda", ["CUDAExecutionProvider", "CPUExecutionProvider"]) == [
        "CUDAExecutionProvider", "CPUExecutionProvider"]
    assert onnx_providers("cuda", ["TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider"]) == [
        "TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider"]
    with pytest.raises(DeviceUnavailable, match="no CUDAExecutionProvider.*onnxruntime-gpu"):
        onnx_providers("cuda", ["CPUExecutionProvider"])
    with pytest.raises(ValueError, match="device must be one of"):
        onnx_providers("tpu", ["CPUExecutionProvider"])


@no_gpu
def test_cuda_without_a_gpu_is_refused_naming_what_is_missing(tiny_checkpoint):  # noqa: F811
    with pytest.raises(DeviceUnavailable, match="device cuda: torch .* sees no GPU"):
        torch_device("cuda")
    with pytest.raises(DeviceUnavailable, match="device cuda"):
        load_predictor(tiny_checkpoint, device="cuda")


@no_gpu
def test_serve_and_bench_on_cuda_without_a_gpu_exit_with_the_reason(tiny_checkpoint, caplog, capsys):  # noqa: F811
    caplog.set_level(logging.ERROR, logger="saml")
    code = saml_main(["serve", "--checkpoint", str(tiny_checkpoint), "--device", "cuda",
                      "--http-port", "0", "--grpc-port", "0"])
    assert code == EXIT_MODEL_ERROR
    assert any("device cuda" in r.getMessage() for r in caplog.records)
    assert saml_main(["bench", "model", "--checkpoint", str(tiny_checkpoint), "--device", "cuda"]) == 2
    assert "saml bench model: error: device cuda" in capsys.readouterr().err


def predictions(predictor):
    from service.dataplane import build_scene
    from service.schemas import PredictRequest

    scene = build_scene(PredictRequest.model_validate(highway_request(num_neighbours=3, targets=["ego", "n0"])))
    preds = predictor.predict(scene, ["ego", "n0"])
    return np.stack([[np.stack([m.x, m.y]) for m in p.modes] for p in preds]), [p.tail_index for p in preds]


@needs_gpu
def test_the_torch_backend_on_cuda_matches_the_cpu(tiny_checkpoint):  # noqa: F811
    cpu_xy, cpu_ti = predictions(load_predictor(tiny_checkpoint))
    gpu_xy, gpu_ti = predictions(load_predictor(tiny_checkpoint, device="cuda"))
    np.testing.assert_allclose(gpu_xy, cpu_xy, atol=1e-3)
    np.testing.assert_allclose(gpu_ti, cpu_ti, atol=1e-4)


@needs_gpu
def test_the_onnx_backend_on_cuda_matches_the_cpu(tiny_checkpoint, tmp_path):  # noqa: F811
    import onnxruntime as ort

    if "CUDAExecutionProvider" not in ort.get_available_providers():
        pytest.skip("this onnxruntime has no CUDAExecutionProvider (onnxruntime-gpu is not installed)")
    from model.export.exporter import export

    out = tmp_path / "tiny.onnx"
    export(str(tiny_checkpoint), "onnx", str(out))
    cpu_xy, cpu_ti = predictions(load_predictor(out))
    gpu_xy, gpu_ti = predictions(load_predictor(out, device="cuda"))
    np.testing.assert_allclose(gpu_xy, cpu_xy, atol=1e-3)
    np.testing.assert_allclose(gpu_ti, cpu_ti, atol=1e-4)
