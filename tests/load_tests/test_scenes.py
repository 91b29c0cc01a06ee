"""Simulation windows as load-test requests and streams."""

from __future__ import annotations

import numpy as np
import pytest

from bench.service_args import SIZE_NAMES
from load_tests.scenes import SIZES, SceneBank, StreamScript, request_of, window_scene
from model.config import get_profile
from model.data.shards import ShardDataset
from model.transforms import build_sample
from service.dataplane import Limits, build_scene, prepare
from service.schemas import FrameIn, PredictRequest

HIGHWAY = get_profile("highway")


@pytest.fixture(scope="module")
def bank(scene_shards):
    return SceneBank(scene_shards)


def test_size_names_match_the_cli_choices():
    assert tuple(SIZES) == SIZE_NAMES


def test_a_request_reproduces_its_window(scene_shards):
    """World frame out, target frame back in: the service sees the window the simulation wrote."""
    ds = ShardDataset(scene_shards)
    for i in (0, 9, 20):
        sample = ds[i]
        req = PredictRequest.model_validate(request_of(window_scene(sample, HIGHWAY), SIZES["small"]))
        scene = build_scene(req)
        again = build_sample(scene, req.targets[0], HIGHWAY)
        valid = sample.hist_mask
        assert np.array_equal(again.hist_mask[:valid.shape[0]].any(1), valid.any(1))
        np.testing.assert_allclose(again.hist[valid], sample.hist[valid], atol=2e-3)
        assert again.lane_mask.any(1).sum() == sample.lane_mask.any(1).sum()


def test_sizes_pick_windows_by_agent_count_and_are_valid_requests(bank):
    limits = Limits()
    for name, size in SIZES.items():
        reqs = bank.requests(name)
        assert reqs, name
        for r in reqs:
            assert size.admits(len(r["agents"]))
            prepared = prepare(PredictRequest.model_validate(r), limits, HIGHWAY, 6, False)
            assert prepared.targets == r["targets"]
        if size.all_targets:
            # every vehicle has the whole history here, up to the size's cap
            assert all(len(r["targets"]) == min(len(r["agents"]), size.max_targets) for r in reqs)
        else:
            assert all(len(r["targets"]) == 1 for r in reqs)
    stats = bank.stats("dense")
    assert stats.agents_mean >= 15 and stats.targets_mean >= 15 and stats.body_bytes_mean > 5000


def test_bodies_are_compact_json_of_the_requests(bank):
    import json

    assert [json.loads(b) for b in bank.bodies("typical")] == bank.requests("typical")


def test_a_size_without_windows_is_a_clear_error(tmp_path):
    from tests.load_tests.conftest import write_scene_shards

    only_small = SceneBank(write_scene_shards(tmp_path / "s", sizes=(2,), per_size=2))
    with pytest.raises(ValueError, match=r"no window with 14\.\.any agents .* 'dense'.*\{2: 2\}"):
        only_small.windows("dense")
    with pytest.raises(ValueError, match="unknown scene size 'huge'"):
        only_small.windows("huge")


def test_stream_replays_the_window_then_dead_reckons(bank):
    scene = bank.windows("typical")[0]
    script = StreamScript(scene, hz=10.0, lane_refresh_s=2.0)
    frames = [script.frame(k) for k in range(80)]
    for f in frames:
        FrameIn.model_validate(f)
    assert [f["timestamp"] for f in frames[:3]] == pytest.approx([scene.target.t[0] + 0.1 * k for k in range(3)])
    target = scene.target
    # inside the history: the recorded states (every 2nd frame is a recorded step at 5 Hz)
    for k in (0, 10, 28):
        got = next(a for a in frames[k]["agents"] if a["id"] == target.id)
        j = k // 2
        assert (got["x"], got["y"]) == pytest.approx((target.x[j], target.y[j]), abs=2e-3)
    # after t_now: the recorded future (5 Hz steps 0.2 s apart)
    k = 28 + 10  # t_now + 1.0 s = future step 5
    got = next(a for a in frames[k]["agents"] if a["id"] == target.id)
    assert (got["x"], got["y"]) == pytest.approx(tuple(scene.future_xy[4]), abs=2e-3)
    # lanes: first frame and every 2 s, shifted with the target once it moves past t_now
    sent = [k for k, f in enumerate(frames) if f["lanes"]]
    assert sent == [0, 20, 40, 60]
    shift = np.array(frames[60]["lanes"][0]["points"][0]) - np.array(frames[0]["lanes"][0]["points"][0])
    t60 = next(a for a in frames[60]["agents"] if a["id"] == target.id)
    assert shift == pytest.approx([t60["x"] - target.x[-1], t60["y"] - target.y[-1]], abs=5e-3)
    assert script.history_frames(HIGHWAY) == 28


def test_neighbours_keep_their_velocity_after_the_window(bank):
    scene = bank.windows("typical")[0]
    script = StreamScript(scene, hz=10.0)
    a, b = script.frame(100), script.frame(110)
    nb_a = {x["id"]: x for x in a["agents"] if x["id"] != scene.target.id}
    nb_b = {x["id"]: x for x in b["agents"] if x["id"] != scene.target.id}
    assert nb_a and nb_a.keys() == nb_b.keys()
    for i, s in nb_a.items():
        assert nb_b[i]["x"] - s["x"] == pytest.approx(s["vx"] * 1.0, abs=2e-3)
        assert nb_b[i]["y"] - s["y"] == pytest.approx(s["vy"] * 1.0, abs=2e-3)
