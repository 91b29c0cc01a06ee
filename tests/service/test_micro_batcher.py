"""The micro-batcher over the tiny real model: shared forwards give each call its own answer."""

from __future__ import annotations

import asyncio
import threading
import time

import numpy as np
import pytest

from model.inference.predictor import load_predictor
from service.dataplane import DataPlane, build_scene
from service.micro_batcher import MicroBatcher
from service.observability import ServiceMetrics
from service.schemas import PredictRequest
from tests.service.conftest import make_settings
from tests.service.scenes import highway_request


@pytest.fixture(scope="module")
def predictor(tiny_checkpoint):
    return load_predictor(tiny_checkpoint)


def scene(i: int):
    """Scenes of different sizes (1 + i neighbours), all targets forecast."""
    req = highway_request(num_neighbours=1 + i, targets=["ego", "n0"], scene_id=f"s{i}")
    return build_scene(PredictRequest.model_validate(req))


def modes(preds) -> np.ndarray:
    return np.stack([np.stack([np.stack([m.x, m.y]) for m in p.modes]) for p in preds])


def run_together(batcher: MicroBatcher, predictor, calls: list[tuple]) -> list:
    """Each call on its own thread, all started at once; their (predictions, shared) or error."""
    out: list = [None] * len(calls)
    start = threading.Barrier(len(calls))

    def one(k: int) -> None:
        start.wait()
        try:
            out[k] = batcher.run(predictor, *calls[k])
        except Exception as e:  # noqa: BLE001 - returned to the test
            out[k] = e

    threads = [threading.Thread(target=one, args=(k,)) for k in range(len(calls))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    return out


def test_calls_that_arrive_together_share_one_forward_and_get_their_own_answers(predictor):
    calls = [(scene(i), ["ego", "n0"], 3, False) for i in range(4)]
    batcher = MicroBatcher(wait_s=5.0, max_targets=64, running=lambda: len(calls))
    results = run_together(batcher, predictor, calls)
    assert [shared for _, shared in results] == [8, 8, 8, 8]  # one forward over every target
    for (preds, _), (sc, targets, k, mc) in zip(results, calls):
        alone = predictor.predict(sc, targets, k, mc)
        assert [p.agent_id for p in preds] == targets and all(len(p.modes) == 3 for p in preds)
        np.testing.assert_allclose(modes(preds), modes(alone), rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose([p.tail_index for p in preds], [p.tail_index for p in alone], atol=1e-5)


def test_a_lone_call_does_not_wait_for_company(predictor):
    batcher = MicroBatcher(wait_s=10.0, max_targets=64, running=lambda: 1)
    t0 = time.perf_counter()
    preds, shared = batcher.run(predictor, scene(0), ["ego"], None, False)
    assert time.perf_counter() - t0 < 5.0 and shared == 1 and len(preds) == 1


def test_a_batch_stops_gathering_at_max_targets(predictor):
    calls = [(scene(i), ["ego", "n0"], None, False) for i in range(3)]
    # the others never come (running says 5): the first two targets fill the batch at once
    batcher = MicroBatcher(wait_s=10.0, max_targets=2, running=lambda: 5)
    t0 = time.perf_counter()
    results = run_together(batcher, predictor, calls)
    assert time.perf_counter() - t0 < 9.0  # no call waited the whole 10 s
    assert all(not isinstance(r, Exception) for r in results)
    assert sorted(shared for _, shared in results) in ([2, 2, 2], [2, 2, 4], [2, 4, 4])


def test_monte_carlo_calls_run_in_their_own_forward(predictor):
    calls = [(scene(0), ["ego"], None, True), (scene(1), ["ego", "n0"], None, False)]
    batcher = MicroBatcher(wait_s=5.0, max_targets=64, running=lambda: 2)
    (mc_preds, mc_shared), (preds, shared) = run_together(batcher, predictor, calls)
    assert (mc_shared, shared) == (1, 2)
    assert mc_preds[0].tail_index_std is not None and preds[0].tail_index_std is None


def test_a_failed_forward_fails_each_call_of_its_batch_and_the_next_batch_runs(predictor, monkeypatch):
    calls = [(scene(i), ["ego"], None, False) for i in range(2)]
    batcher = MicroBatcher(wait_s=5.0, max_targets=64, running=lambda: 2)
    real = predictor.run_prepared
    monkeypatch.setattr(predictor, "run_prepared", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("boom")))
    failed = run_together(batcher, predictor, calls)
    assert all(isinstance(r, RuntimeError) and str(r) == "boom" for r in failed)
    monkeypatch.setattr(predictor, "run_prepared", real)
    preds, shared = batcher.run(predictor, scene(0), ["ego"], None, False)
    assert shared == 1 and preds[0].agent_id == "ego"


def test_the_data_plane_batches_concurrent_requests_and_counts_the_shared_targets(tiny_checkpoint):
    metrics = ServiceMetrics()
    plane = DataPlane(make_settings(tiny_checkpoint, workers=4, batch_wait_ms=50.0), metrics)
    plane.load()
    plane.warmup()
    requests = [highway_request(num_neighbours=1 + i, targets=["ego", "n0"], scene_id=f"s{i}") for i in range(8)]

    async def all_at_once():
        return await asyncio.gather(*(plane.predict(lambda r=r: PredictRequest.model_validate(r)) for r in requests))

    try:
        responses = asyncio.run(all_at_once())
        alone = [plane.predict_sync(lambda r=r: PredictRequest.model_validate(r)) for r in requests]
    finally:
        plane.close()
    for resp, ref in zip(responses, alone):
        assert resp.scene_id == ref.scene_id
        for p, q in zip(resp.predictions, ref.predictions):
            assert p.agent_id == q.agent_id
            np.testing.assert_allclose([m.x for m in p.modes], [m.x for m in q.modes], rtol=1e-4, atol=1e-4)
    text = metrics.exposition().decode()
    count = float(next(line.split()[-1] for line in text.splitlines() if line.startswith("saml_batch_targets_count")))
    total = float(next(line.split()[-1] for line in text.splitlines() if line.startswith("saml_batch_targets_sum")))
    assert count == 16  # 8 concurrent calls + 8 one by one
    assert total > 16 + 8 * 2  # the concurrent calls shared forwards (alone each call's is 2 targets)
