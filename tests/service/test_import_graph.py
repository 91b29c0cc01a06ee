"""The service depends on the inference runtime only: importing its serving modules, or running
``saml serve``'s code path up to the data plane, loads nothing from training, benchmarks or load
tests, nor the [train] extra's packages (the serving image has neither)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FORBIDDEN = ("model.training", "model.export", "model.data", "load_tests", "bench",
             # the [train] extra, which the serving install (core dependencies) does not have
             "pyarrow", "lxml", "matplotlib", "scipy")


def _modules_after(code: str) -> list[str]:
    probe = (f"import sys, json\n{code}\n"
             "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
             "('model', 'service', 'load_tests', 'bench', 'pyarrow', 'lxml', 'matplotlib', 'scipy'))))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True,
                         timeout=120, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _forbidden(modules: list[str]) -> list[str]:
    return [m for m in modules if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]


def test_the_serving_modules_import_nothing_from_training_benchmarks_or_load_tests():
    loaded = _modules_after("import service.server, service.rest, service.grpc_server, "
                            "service.dataplane, service.streaming")
    assert "model.inference.predictor" in loaded
    assert _forbidden(loaded) == []


def test_the_inference_runtime_imports_nothing_from_training():
    loaded = _modules_after("import model.inference.predictor, model.inference.manifest, "
                            "model.inference.checkpoint")
    assert _forbidden(loaded) == []


@pytest.fixture(scope="module")
def tiny_onnx(tiny_checkpoint: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from model.export.exporter import export

    out = tmp_path_factory.mktemp("onnx") / "tiny.onnx"
    export(tiny_checkpoint, "onnx", out)
    return out


@pytest.mark.parametrize("kind", ["checkpoint", "onnx"])
def test_serving_a_model_end_to_end_loads_no_training_code(kind, tiny_checkpoint, tiny_onnx):
    """A data plane on a checkpoint (eager backend) or an ONNX export answers a request without
    importing training, data or export code."""
    model = tiny_checkpoint if kind == "checkpoint" else tiny_onnx
    code = f"""
from service.dataplane import DataPlane
from service.observability import ServiceMetrics
from service.schemas import PredictRequest
from service.settings import ServiceSettings
from tests.service.scenes import highway_request
plane = DataPlane(ServiceSettings(model={str(model)!r}, intra_op_threads=1, warmup_iterations=1),
                  ServiceMetrics())
plane.load()
plane.warmup()
response = plane.predict_sync(lambda: PredictRequest.model_validate(highway_request()))
assert len(response.predictions) == 1, response
"""
    loaded = _modules_after(code)
    assert "model.saml.saml" in loaded if kind == "checkpoint" else "model.saml.saml" not in loaded
    assert _forbidden([m for m in loaded if not m.startswith("tests")]) == []


def test_the_saml_command_and_its_serve_parser_need_no_train_extra():
    loaded = _modules_after("from service.cli import build_parser\n"
                            "build_parser().parse_args(['serve', '--model', 'x.onnx'])")
    assert [m for m in loaded if m.split(".")[0] in ("pyarrow", "lxml", "matplotlib", "scipy")] == []
