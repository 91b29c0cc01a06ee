from types import SimpleNamespace

import numpy as np
import pytest
import torch

from model.config import SAMLConfig, get_profile
from model.lane_sharing import share_lane_segments, world_lane_points
from model.saml import SAML
from model.training.mirror import mirror_rows, mirrored
from model.training.trainer import BatchCollator, TrainConfig, train
from model.transforms import build_sample, collate
from tests.synthetic import SMALL_MODEL, synthetic_scene


def _samples(n=12):
    rng = np.random.default_rng(5)
    hw = get_profile("highway")
    return [build_sample(synthetic_scene(rng, i), "tgt", hw) for i in range(n)]


def _every_other(n):
    return torch.arange(n) % 2 == 0


def test_mirrored_rows_negate_the_lateral_quantities_and_the_others_are_untouched():
    b = collate(_samples())
    rows = _every_other(b.hist.shape[0])
    m = mirrored(b, rows)
    for lateral in (1, 3, 5):
        assert torch.equal(m.hist[rows][..., lateral], -b.hist[rows][..., lateral])
    for longitudinal in (0, 2, 4):
        assert torch.equal(m.hist[..., longitudinal], b.hist[..., longitudinal])
    assert torch.equal(m.lanes[rows][..., 1], -b.lanes[rows][..., 1])
    assert torch.equal(m.fut[rows][..., 1], -b.fut[rows][..., 1])
    for name in ("hist", "lanes", "fut"):
        assert torch.equal(getattr(m, name)[~rows], getattr(b, name)[~rows])
    twice = mirrored(m, rows)
    for name in ("hist", "lanes", "fut"):
        assert torch.equal(getattr(twice, name), getattr(b, name))
    assert b.hist[rows][..., 1].abs().max() > 0.5  # the synthetic scenes have lateral motion


def test_mirrored_lanes_are_the_world_map_reflected_across_the_target_heading_line():
    b = collate(_samples())
    rows = torch.ones(b.hist.shape[0], dtype=torch.bool)
    world, world_m = world_lane_points(b), world_lane_points(mirrored(b, rows))
    c, s = torch.cos(b.theta), torch.sin(b.theta)
    # reflection across the line through the origin with direction (c, s): 2 (d . u) u - d
    d = world - b.origin[:, None, None]
    along = (d[..., 0] * c[:, None, None] + d[..., 1] * s[:, None, None])[..., None]
    u = torch.stack([c, s], -1)[:, None, None]
    expected = (2 * along * u - d + b.origin[:, None, None]) * b.lane_mask[..., None]
    assert (world_m - expected).abs().max() < 1e-4


def test_the_tail_metrics_do_not_change_under_the_mirror():
    """The precomputed metrics of a row stay valid for its mirror image (on jittered tracks, so
    that every metric, signed ones included, is far from zero)."""
    b = collate(_samples())
    torch.manual_seed(1)
    b.hist[..., :4] += 0.3 * torch.randn_like(b.hist[..., :4]) * b.hist_mask[..., None]
    net = SAML(SAMLConfig.for_profile("highway", **SMALL_MODEL))
    m = mirrored(b, torch.ones(b.hist.shape[0], dtype=torch.bool))
    before = net.tail_metrics(b.hist, b.hist_mask, b.agent_type, b.agent_size)
    after = net.tail_metrics(m.hist, m.hist_mask, m.agent_type, m.agent_size)
    assert (before.abs() > 1e-3).sum() > before.numel() // 2
    torch.testing.assert_close(after, before, atol=1e-5, rtol=1e-5)


def test_shared_lane_shapes_of_a_mirrored_batch_give_the_dense_forecast():
    torch.manual_seed(0)
    samples = _samples()
    net = SAML(SAMLConfig.for_profile("highway", **SMALL_MODEL))
    net.setup_from_data([collate(samples)])
    net.eval()
    collator = BatchCollator(mirror_prob=0.5, mirror_salt="0:0")
    shared = collator(samples)
    assert shared.lane_shape_points is not None
    dense = mirrored(collate(samples), mirror_rows(collate(samples), 0.5, "0:0"))
    torch.testing.assert_close(net(shared).loc, net(dense).loc, atol=1e-4, rtol=1e-4)
    with pytest.raises(ValueError, match="before share_lane_segments"):
        mirrored(share_lane_segments(collate(samples)), _every_other(len(samples)))


def _id_batch(n, offset=0):
    return SimpleNamespace(scene_ids=[f"s{i // 3}" for i in range(offset, offset + n)],
                           target_ids=[f"t{i}" for i in range(offset, offset + n)],
                           t_now=torch.arange(offset, offset + n, dtype=torch.float64) * 0.1,
                           hist=torch.zeros(n, 1, 1, 6))


def test_mirror_draws_are_keyed_by_the_row_and_the_salt_not_by_the_batch():
    whole = mirror_rows(_id_batch(2000), 0.5, "0:0")
    assert 0.45 < whole.double().mean() < 0.55
    assert torch.equal(mirror_rows(_id_batch(100, offset=700), 0.5, "0:0"), whole[700:800])
    assert not torch.equal(mirror_rows(_id_batch(2000), 0.5, "0:1"), whole)
    assert not mirror_rows(_id_batch(50), 0.0, "0:0").any()
    assert mirror_rows(_id_batch(50), 1.0, "0:0").all()
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        mirror_rows(_id_batch(5), 1.5, "0:0")


def test_training_with_the_mirror_runs_and_rejects_a_bad_probability(shards, tmp_path):
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "m"), epochs=1, batch_size=16,
                     warmup_steps=2, progress=False, model_overrides=SMALL_MODEL, mirror_prob=0.5)
    summary = train(tc)
    assert summary["steps"] == 84 // 16 and np.isfinite(summary["best_val_minADE_5"])
    with pytest.raises(ValueError, match="--mirror 1.5"):
        train(TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "bad"), mirror_prob=1.5,
                          progress=False, model_overrides=SMALL_MODEL))
