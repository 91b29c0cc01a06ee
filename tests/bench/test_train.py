import json
from dataclasses import replace

import torch

from bench.train import run_bench_train
from model.training.trainer import TrainConfig, build_training, collate_trimmed
from model.saml.losses import saml_loss
from model.transforms import collate
from tests.synthetic import SMALL_MODEL, write_synthetic_shards



def test_bench_train_reports_the_spec_keys(tmp_path):
    shards = write_synthetic_shards(tmp_path / "sim", n=80)
    out = tmp_path / "bench.json"
    res = run_bench_train([f"sim:{shards}"], "highway", batch_size=8, steps=3, warmup=1,
                          threads=1, json_out=str(out), model_overrides=SMALL_MODEL)
    assert json.loads(out.read_text()) == res
    assert set(res["stages"]) == {"data_ms", "forward_ms", "loss_ms", "backward_ms", "optimizer_ms"}
    assert res["batch_size"] == 8 and res["threads"] == 1 and res["steps"] == 3
    assert res["samples_per_s"] > 0 and res["step_ms_p50"] >= res["stages"]["forward_ms"]


def test_training_batches_give_the_same_loss_and_gradients_as_padded_ones(tmp_path):
    """The throughput levers (tail metrics computed ahead, padding trimmed to the batch, padded
    rows skipped by the GRUs, shared lane segments) change the work, not the numbers."""
    shards = write_synthetic_shards(tmp_path / "sim", n=64)
    run = build_training(TrainConfig(data=[f"sim:{shards}"], batch_size=16, progress=False,
                                     val_max_samples=0, model_overrides=SMALL_MODEL))
    samples = [run.train_ds[i] for i in range(16)]
    run.net.eval()  # posterior means: no sampling noise between the two passes

    def loss_and_grads(batch):
        run.net.zero_grad()
        terms = saml_loss(run.net(batch), batch.fut, batch.fut_mask, run.cfg, num_train=64)
        terms.total.backward()
        return terms.total.detach(), [p.grad.clone() for p in run.net.parameters() if p.grad is not None]

    assert all(s.tail_metrics is not None for s in samples)
    padded = collate([replace(s, tail_metrics=None) for s in samples])  # metrics in the forward
    fast = collate_trimmed(samples)
    assert fast.hist.shape[1] < padded.hist.shape[1] and fast.lanes.shape[1] < padded.lanes.shape[1]
    assert fast.lane_shape_points.shape[0] < int(fast.lane_mask.any(-1).sum())
    (l1, g1), (l2, g2) = loss_and_grads(padded), loss_and_grads(fast)
    torch.testing.assert_close(l2, l1, rtol=1e-5, atol=1e-5)
    assert len(g1) == len(g2)
    for a, b in zip(g1, g2):
        torch.testing.assert_close(b, a, rtol=1e-3, atol=1e-4)


def test_size_grouped_batches_visit_every_row_once_and_pad_less(tmp_path):
    import numpy as np

    from model.data.shards import ShardBlockSampler, SizeGroupedSampler

    shards = write_synthetic_shards(tmp_path / "sim", n=96)
    run = build_training(TrainConfig(data=[f"sim:{shards}"], batch_size=8, progress=False,
                                     val_max_samples=0, model_overrides=SMALL_MODEL, group_by_size=True))
    assert isinstance(run.sampler, SizeGroupedSampler)
    rows = list(run.sampler)
    assert sorted(rows) == list(range(len(run.train_ds)))
    sizes = run.sampler.sizes

    def mean_batch_spread(order):
        return np.mean([np.ptp(sizes[order[i:i + 8]]) for i in range(0, len(order) - 7, 8)])

    plain = list(ShardBlockSampler(run.train_ds.ds, seed=0))
    assert mean_batch_spread(rows) < mean_batch_spread(plain)


def test_ab_alternates_a_module_lever_and_reports_both_medians(tmp_path):
    from bench.train import run_ab

    shards = write_synthetic_shards(tmp_path / "sim", n=80)
    res = run_ab([f"sim:{shards}"], "highway", "best_mode_decoding", pairs=3, batch_size=8, threads=1,
                 json_out=str(tmp_path / "ab.json"), model_overrides=SMALL_MODEL, distinct_batches=2, warmup_pairs=1)
    assert json.loads((tmp_path / "ab.json").read_text()) == res
    assert res["lever"] == "best_mode_decoding" and res["pairs"] == 3 and res["batch_size"] == 8
    assert res["step_ms_on"] > 0 and res["step_ms_off"] > 0
    assert abs(res["speedup"] - res["step_ms_off"] / res["step_ms_on"]) < 0.01  # from unrounded medians
