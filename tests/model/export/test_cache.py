"""``saml serve --checkpoint X.pt --backend onnx|torchscript``: one export per checkpoint, reused."""

from pathlib import Path

import pytest

from model.export.cache import cached_export
from model.inference.manifest import read_manifest
from model.inference.predictor import load_predictor
from model.training.trainer import TrainConfig, train
from service.cli import build_parser, serve_settings, with_exported_checkpoint
from tests.synthetic import SMALL_MODEL, write_synthetic_shards


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("cache")
    shards = write_synthetic_shards(root / "sim", n=48)
    train(TrainConfig(data=[f"sim:{shards}"], out=str(root / "run"), epochs=1, batch_size=16,
                      max_steps=2, progress=False, model_overrides=SMALL_MODEL))
    return root / "run" / "best.pt"


@pytest.mark.parametrize("fmt", ["onnx", "torchscript"])
def test_a_checkpoint_is_exported_once_and_then_served_from_the_cache(checkpoint, tmp_path, fmt):
    model, fresh = cached_export(checkpoint, fmt, tmp_path)
    assert fresh and model.parent.parent == tmp_path and model.is_file()
    assert read_manifest(model)["backend_format"] == fmt
    stamp = model.stat().st_mtime_ns
    again, fresh_again = cached_export(checkpoint, fmt, tmp_path)
    assert (again, fresh_again) == (model, False) and model.stat().st_mtime_ns == stamp
    assert load_predictor(again).info["backend"] == fmt
    assert [p.name for p in tmp_path.iterdir()] == [model.parent.name]  # no temporary folder left


def test_a_damaged_cache_entry_is_exported_again(checkpoint, tmp_path):
    model, _ = cached_export(checkpoint, "onnx", tmp_path)
    model.write_bytes(b"not a graph")
    repaired, fresh = cached_export(checkpoint, "onnx", tmp_path)
    assert fresh and repaired == model
    read_manifest(repaired)  # verifies every graph's sha256


def test_serve_with_a_checkpoint_and_the_onnx_backend_serves_its_export(checkpoint, tmp_path):
    args = build_parser().parse_args(["serve", "--checkpoint", str(checkpoint), "--backend", "onnx",
                                      "--export-cache", str(tmp_path)])
    settings = with_exported_checkpoint(serve_settings(args))
    assert settings.checkpoint is None and settings.model.suffix == ".onnx"
    assert settings.model.parent.parent == tmp_path and settings.resolved_backend() == "onnx"
    plain = serve_settings(build_parser().parse_args(["serve", "--checkpoint", str(checkpoint),
                                                      "--export-cache", str(tmp_path)]))
    assert with_exported_checkpoint(plain) == plain  # torch backend: served as it is
