"""The data plane with the tiny real model, without a transport."""

from __future__ import annotations

import asyncio
import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from model.config import get_profile
from model.inference.predictor import load_predictor
from service.dataplane import (DataPlane, Limits, ModelLoadError, ModelUnavailable, Overloaded, PredictionFailed,
                               build_scene, prepare)
from service.observability import ServiceMetrics
from service.schemas import InvalidRequest, PredictRequest
from tests.service.conftest import make_settings
from tests.service.scenes import agent, highway_request


@pytest.fixture(scope="module")
def predictor(tiny_checkpoint):
    return load_predictor(tiny_checkpoint)


@pytest.fixture(scope="module")
def exported(tiny_checkpoint, tmp_path_factory) -> dict[str, Path]:
    """The tiny checkpoint exported by ``saml export`` to ONNX and TorchScript."""
    from model.export.exporter import export

    out = tmp_path_factory.mktemp("exported")
    paths = {"onnx": out / "tiny.onnx", "torchscript": out / "tiny.ts"}
    for fmt, path in paths.items():
        export(tiny_checkpoint, fmt, path)
    return paths


def plane(tiny_checkpoint, predictor=None, **kw) -> DataPlane:
    s = make_settings(tiny_checkpoint, **kw)
    dp = DataPlane(s, ServiceMetrics(s.latency_budget_s, s.tail_thresholds))
    if predictor is not None:
        dp.set_predictor(predictor)
        dp.warmed = True
    return dp


def parse(payload):
    return lambda: PredictRequest.model_validate(payload)


def test_scene_uses_the_latest_time_and_type_sizes():
    req = highway_request()
    req["agents"].append(agent("p", 3.0, 9.0, 1.2, agent_type="pedestrian", seconds=1.0, t0=2.5))
    scene = build_scene(PredictRequest.model_validate(req))
    assert scene.t_now == pytest.approx(3.5)
    ego, ped = scene.agent("ego"), scene.agent("p")
    assert (ego.length, ego.width) == (4.6, 1.9) and (ped.length, ped.width) == (0.5, 0.5)
    assert ego.vx is not None and scene.agent("n0").vx is None
    assert [lane.points.shape for lane in scene.lanes] == [(3, 2)] * 3


def test_prepare_picks_eligible_vehicles_and_the_mc_default(predictor):
    req = PredictRequest.model_validate(highway_request(targets=None))
    p = prepare(req, Limits(), predictor.profile, 6, default_mc=True)
    assert p.targets == ["ego", "n0", "n1", "n2"] and p.mc is True and p.num_modes == 6
    req = PredictRequest.model_validate(highway_request(mc=False))
    assert prepare(req, Limits(), predictor.profile, 6, default_mc=True).mc is False


def test_prepare_reports_every_error_of_a_kind():
    req = PredictRequest.model_validate(highway_request(targets=["ghost", "ego", "ego"], num_modes=0))
    with pytest.raises(InvalidRequest) as info:
        prepare(req, Limits(), get_profile("highway"), 6, False)
    assert {e.field for e in info.value.errors} == {"num_modes", "targets[0]", "targets[2]"}



def test_predict_sorted_modes_and_metrics(tiny_checkpoint, predictor):
    dp = plane(tiny_checkpoint, predictor)
    resp = dp.predict_sync(parse(highway_request(targets=["ego", "n2"], num_modes=4)))
    assert [p.agent_id for p in resp.predictions] == ["ego", "n2"]
    for p in resp.predictions:
        probs = [m.probability for m in p.modes]
        assert len(probs) == 4 and probs == sorted(probs, reverse=True)
    text = dp.metrics.exposition().decode()
    assert "saml_tail_index_count 2.0" in text
    assert 'saml_inference_duration_seconds_count{backend="torch"} 1.0' in text
    dp.close()


def test_not_ready_until_warmed(tiny_checkpoint, predictor):
    dp = plane(tiny_checkpoint)
    assert not dp.ready and dp.not_ready_reason() == "model not loaded yet"
    with pytest.raises(ModelUnavailable):
        dp.predict_sync(parse(highway_request()))
    dp.set_predictor(predictor)
    assert not dp.ready and dp.not_ready_reason() == "model loaded, warming up"
    dp.warmup()
    assert dp.ready
    dp.draining = True
    assert not dp.ready and dp.not_ready_reason() == "shutting down"
    dp.predict_sync(parse(highway_request()))  # in-flight work is still served while draining
    dp.close()


def test_missing_and_corrupt_model_files(tiny_checkpoint, tmp_path):
    dp = plane(tmp_path / "nope.pt")
    with pytest.raises(ModelLoadError, match="model file not found: .*nope.pt"):
        dp.load()
    assert "not found" in dp.not_ready_reason()
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(tiny_checkpoint.read_bytes()[:5000])
    dp = plane(corrupt)
    with pytest.raises(ModelLoadError, match="cannot load model .*corrupt.pt"):
        dp.load()
    dp = plane(tiny_checkpoint, backend="onnx")
    with pytest.raises(ModelLoadError, match="runs on the torch backend, not onnx"):
        dp.load()


def test_a_failing_network_is_prediction_failed(tiny_checkpoint, predictor):
    """A real predictor whose profile does not match its network raises inside the backend."""
    broken = dataclasses.replace(predictor, profile=dataclasses.replace(predictor.profile, history_steps=40))
    dp = plane(tiny_checkpoint, broken)
    req = highway_request()
    req["agents"][0] = agent("ego", 0.0, 0.0, 20.0, seconds=8.0)
    with pytest.raises(PredictionFailed, match=r"prediction failed .*error id [0-9a-f]{8}") as info:
        dp.predict_sync(parse(req))
    assert "RuntimeError" not in str(info.value)  # the class and text go to the log only (issue 11)
    dp.close()


def test_non_finite_output_is_prediction_failed(tiny_checkpoint):
    nan_model = load_predictor(tiny_checkpoint)
    with torch.no_grad():
        for p in nan_model.backend.net.parameters():
            p.fill_(float("nan"))
    dp = plane(tiny_checkpoint, nan_model)
    with pytest.raises(PredictionFailed, match="non-finite output"):
        dp.predict_sync(parse(highway_request()))
    dp.close()


def test_pending_calls_are_bounded(tiny_checkpoint, predictor):
    dp = plane(tiny_checkpoint, predictor, max_pending=1)

    async def scenario():
        slow = asyncio.ensure_future(dp.submit(time.sleep, 0.5))
        await asyncio.sleep(0.05)
        with pytest.raises(Overloaded, match="server busy"):
            await dp.predict(parse(highway_request()))
        await slow
        return await dp.predict(parse(highway_request()))

    resp = asyncio.run(scenario())
    assert len(resp.predictions) == 1 and np.isfinite(resp.predictions[0].tail_index)
    dp.close()


@pytest.mark.parametrize("backend", ["onnx", "torchscript"])
def test_exported_backends_serve_the_same_numbers(tiny_checkpoint, predictor, exported, backend):
    """The data plane only calls the Predictor: an exported model needs no service change."""
    reference = plane(tiny_checkpoint, predictor).predict_sync(parse(highway_request(targets=["ego", "n1"])))
    dp = DataPlane(make_settings(None, model=exported[backend]), ServiceMetrics())
    dp.load()
    dp.warmup()
    assert dp.model_card().backend == backend
    resp = dp.predict_sync(parse(highway_request(targets=["ego", "n1"])))
    assert resp.model.backend == backend
    for got, ref in zip(resp.predictions, reference.predictions, strict=True):
        assert got.tail_index == pytest.approx(ref.tail_index, abs=1e-4)
        assert [m.probability for m in got.modes] == pytest.approx([m.probability for m in ref.modes], abs=1e-4)
        assert got.modes[0].x == pytest.approx(ref.modes[0].x, abs=1e-3)
        assert got.metrics == pytest.approx(ref.metrics, abs=1e-4)
    dp.close()


def test_max_neighbours_keeps_each_targets_nearest_and_is_checked_at_load(tiny_checkpoint):
    scene = build_scene(PredictRequest.model_validate(highway_request(num_neighbours=6)))
    p = load_predictor(tiny_checkpoint)
    full = p.prepare(scene, ["ego"]).samples[0]
    p.limit_neighbours(2)
    cut = p.prepare(scene, ["ego"]).samples[0]
    assert full.hist_mask.any(-1).sum() == 6 and cut.hist_mask.any(-1).sum() == 3  # one is beyond 80 m
    np.testing.assert_array_equal(cut.hist[:3], full.hist[:3])  # the target, then its 2 nearest
    assert len(p.predict(scene, ["ego"])[0].modes) == p.num_modes
    with pytest.raises(ValueError, match="max_neighbours must be in 1..32"):
        p.limit_neighbours(33)

    dp = plane(tiny_checkpoint, max_neighbours=4)
    dp.load()
    dp.warmup()
    assert dp.model_card().max_neighbours == 4
    assert plane(tiny_checkpoint, predictor=load_predictor(tiny_checkpoint)).model_card().max_neighbours == 32
    with pytest.raises(ModelLoadError, match="max_neighbours must be in 1..32"):
        plane(tiny_checkpoint, max_neighbours=40).load()
