import csv
import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from torch.utils.data import Subset

from model.data.sources import open_dataset
from model.inference.checkpoint import CheckpointError, load_checkpoint, read_checkpoint
from model.training.evaluate import evaluate
from model.training.trainer import TrainConfig, WithTailMetrics, train
from model.transforms import SampleBlock, collate
from tests.synthetic import SMALL_MODEL, write_synthetic_shards



@pytest.fixture(scope="module")
def run(shards, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(out), epochs=2, batch_size=16, warmup_steps=2,
                     progress=False, model_overrides=SMALL_MODEL)
    return out, train(tc)


def test_training_writes_logs_and_checkpoints(run):
    out, summary = run
    assert summary["epochs_done"] == 2 and summary["steps"] == 2 * (84 // 16)
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert len(rows) == summary["steps"]
    for term in ("total", "task", "reg", "cls", "ti", "meta", "sep", "maml", "kl"):
        assert np.isfinite(float(rows[-1][term]))
    assert (out / "last.pt").is_file() and (out / "best.pt").is_file()
    raw = read_checkpoint(out / "best.pt")
    for key in ("state_dict", "config", "profile", "data", "metrics", "normalization", "percentiles",
                "code_version", "manifest"):
        assert key in raw
    assert raw["data"]["num_train"] == 84 and len(raw["percentiles"]) == raw["config"]["num_categories"] - 1
    assert json.loads((out / "train_summary.json").read_text())["steps"] == summary["steps"]


def test_loss_falls(run):
    out, _ = run
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    first = np.mean([float(r["reg"]) for r in rows[:3]])
    last = np.mean([float(r["reg"]) for r in rows[-3:]])
    assert last < first


def test_checkpoint_refuses_tampering_and_wrong_profile(run, tmp_path):
    out, _ = run
    raw = torch.load(out / "best.pt", weights_only=False)
    key = next(k for k in raw["state_dict"] if k.endswith("weight"))
    raw["state_dict"][key] = raw["state_dict"][key] + 1e-3
    torch.save(raw, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match="sha256"):
        load_checkpoint(tmp_path / "bad.pt")
    (tmp_path / "trunc.pt").write_bytes((out / "best.pt").read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="cannot be read"):
        load_checkpoint(tmp_path / "trunc.pt")
    with pytest.raises(CheckpointError, match="profile"):
        load_checkpoint(out / "best.pt", profile="urban")


def test_resume_continues_from_last(shards, run, tmp_path):
    out, summary = run
    import shutil
    shutil.copytree(out, tmp_path / "r")
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "r"), epochs=3, batch_size=16,
                     warmup_steps=2, progress=False, resume=True, model_overrides=SMALL_MODEL)
    s2 = train(tc)
    assert s2["steps"] == summary["steps"] + 84 // 16 and s2["epochs_done"] == 3


def test_freeze_keeps_the_named_modules_as_loaded_and_trains_the_rest(shards, run, tmp_path):
    out, _ = run
    start = load_checkpoint(out / "best.pt").model.state_dict()
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "ft"), epochs=1, batch_size=16,
                     warmup_steps=1, progress=False, init_from=str(out / "best.pt"),
                     freeze=("encoder", "perceiver"))
    train(tc)
    tuned = load_checkpoint(tmp_path / "ft" / "last.pt").model.state_dict()
    frozen = [k for k in start if k.startswith(("encoder.", "perceiver.")) and start[k].is_floating_point()]
    assert frozen and all(torch.equal(start[k], tuned[k]) for k in frozen)
    decoder = [k for k in start if k.startswith("decoder.") and start[k].is_floating_point()]
    assert any(not torch.equal(start[k], tuned[k]) for k in decoder)


def test_freeze_names_the_prefix_that_matches_nothing(shards, run, tmp_path):
    out, _ = run
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "ft"), epochs=1, batch_size=16,
                     progress=False, init_from=str(out / "best.pt"), freeze=("encodr",))
    with pytest.raises(ValueError, match="'encodr' names no parameter.*encoder"):
        train(tc)


def test_pooled_kl_windows_count_the_start_and_the_split(shards, run, tmp_path):
    out, _ = run
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "ft"), epochs=1, batch_size=16,
                     warmup_steps=1, progress=False, init_from=str(out / "best.pt"), kl_windows="pooled")
    train(tc)
    tuned = load_checkpoint(tmp_path / "ft" / "best.pt")
    assert tuned.cfg.kl_num_train == 84 + 84  # the start's 84 training windows, then the split's
    rows = list(csv.DictReader(open(tmp_path / "ft" / "metrics.csv")))
    kl_raw = load_checkpoint(out / "best.pt").model.perceiver.fusion_weights()[1].item()
    assert float(rows[0]["kl"]) == pytest.approx(kl_raw / 168, rel=0.05)
    with pytest.raises(ValueError, match="needs --init-from"):
        train(TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "x"), epochs=1, progress=False,
                          kl_windows="pooled", model_overrides=SMALL_MODEL))


def test_val_data_validates_on_another_source(shards, tmp_path):
    other = write_synthetic_shards(tmp_path / "other", n=60, seed=1)  # 9 val windows, not 18
    tc = TrainConfig(data=[f"sim:{shards}"], val_data=[f"sim:{other}"], out=str(tmp_path / "r"), epochs=1,
                     batch_size=16, warmup_steps=1, progress=False, model_overrides=SMALL_MODEL)
    summary = train(tc)
    raw = read_checkpoint(tmp_path / "r" / "best.pt")
    assert raw["data"]["num_train"] == 84 and raw["data"]["num_val"] == 9
    assert raw["data"]["val_sources"] == [f"sim:{other}"] and summary["data"]["num_val"] == 9
    no_val = write_synthetic_shards(tmp_path / "no_val", n=10)  # every window in the train split
    with pytest.raises(ValueError, match=r"--val-data sim:.*no_val.*no 'val' windows"):
        train(replace(tc, val_data=[f"sim:{no_val}"], out=str(tmp_path / "r2")))


def test_evaluate_checkpoint_and_baseline_have_spec_keys(run, shards):
    out, _ = run
    m, preds, ds = evaluate(f"sim:{shards}", "test", checkpoint=str(out / "best.pt"))
    b, _, _ = evaluate(f"sim:{shards}", "test", baseline="cv", profile="highway")
    for res in (m, b):
        for k in ("minADE_1", "minADE_5", "minADE_10", "minFDE_1", "minFDE_5", "minFDE_10", "MR_5",
                  "RMSE_1s", "RMSE_2s", "RMSE_3s", "RMSE_4s", "RMSE_5s", "num_samples"):
            assert np.isfinite(res[k]), k
        for p in range(1, 6):
            assert set(res[f"worst_top{p}"]) == {"minADE_5", "minFDE_5"}
    assert m["num_samples"] == b["num_samples"] == 18
    assert preds["loc"].shape == (18, 6, 25, 2)


def test_evaluate_reports_mode_calibration(run, shards):
    out, _ = run
    m, _, _ = evaluate(f"sim:{shards}", "test", checkpoint=str(out / "best.pt"))
    cal = m["mode_calibration"]
    assert len(cal["top_mode_share"]) == 6 and abs(sum(cal["top_mode_share"]) - 1) < 1e-3
    assert cal["log_prob_std_windows"] >= 0 and cal["log_prob_std_modes"] > 0
    assert cal["oracle_RMSE_5s"] <= cal["top1_RMSE_5s"] + 1e-9  # the oracle reads the answer
    cv, _, _ = evaluate(f"sim:{shards}", "test", baseline="cv", profile="highway")
    assert cv["mode_calibration"]["top_mode_share"] == [1.0]
    assert cv["mode_calibration"]["log_prob_std_windows"] == 0.0


def test_learning_curve_rows_every_n_samples(shards, tmp_path):
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path), epochs=2, batch_size=16,
                     warmup_steps=2, progress=False, model_overrides=SMALL_MODEL, eval_every_samples=64)
    summary = train(tc)
    rows = list(csv.DictReader(open(tmp_path / "val.csv")))
    steps_per_epoch = summary["data"]["num_train"] // 16
    assert [int(r["samples"]) for r in rows] == list(range(64, 16 * 2 * steps_per_epoch + 1, 64))
    for r in rows:
        assert float(r["minADE_5"]) <= float(r["minADE_1"]) + 1e-6
        ratio = float(r["minADE_1"]) / summary["cv_val"]["minADE_1"]
        assert abs(float(r["minADE_1/cv"]) - ratio) < 1e-3
    assert summary["samples_seen"] == 16 * summary["steps"]


def test_validate_leaves_a_training_model_in_training_mode(run, shards):
    from model.training.trainer import validate
    from model.data.sources import open_dataset

    out, _ = run
    net = load_checkpoint(str(out / "best.pt")).model
    net.train()
    validate(net, open_dataset(f"sim:{shards}", "highway", "val"), 0.2)
    assert net.training  # a curve point mid-epoch must not switch the rest of the epoch to eval
    net.eval()
    validate(net, open_dataset(f"sim:{shards}", "highway", "val"), 0.2)
    assert not net.training


def test_tail_metrics_attached_to_a_batch_read_at_once_equal_the_row_by_row_ones(shards):
    ds = open_dataset(f"sim:{shards}", "highway", "train")
    values = np.arange(len(ds) * 14, dtype=np.float32).reshape(len(ds), 14)
    with_metrics = WithTailMetrics(Subset(ds, list(range(1, len(ds)))), values[1:])
    items = [5, 0, 40, 3]
    block = with_metrics.__getitems__(items)
    assert isinstance(block, SampleBlock)  # Subset passes the batch read through
    rows = collate([with_metrics[i] for i in items])
    assert torch.equal(collate(block).tail_metrics, rows.tail_metrics)
    assert torch.equal(collate(block).tail_metrics, torch.from_numpy(values[[6, 1, 41, 4]]))
    assert torch.equal(collate(block).hist, rows.hist)


def test_stride_sets_the_training_windows_of_a_raw_source_not_the_validation_ones(tmp_path):
    """``train_stride_s`` (``saml train --stride``): 0.2 s cuts the fixture's 8 s scenario at
    t_now = 1.0, 1.2, ... 3.0 (11 windows of its 2 vehicles) instead of 1, 2, 3; validation keeps 1 s."""
    from model.training.trainer import build_training
    from tests.model.data.test_convert import CR_FILE

    folder = tmp_path / "commonroad"
    folder.mkdir()
    for g in (3, 13):  # group 3 trains, group 13 validates
        (folder / f"USA_US101-{g}_1_T-1.xml").write_text(CR_FILE.read_text().replace(
            "USA_US101-3_1_T-1", f"USA_US101-{g}_1_T-1"))
    spec = f"commonroad:{folder}?train=3&val=13&test=15"
    sizes = {}
    for stride in (1.0, 0.2):
        run = build_training(TrainConfig(data=[spec], profile="highway", train_stride_s=stride, batch_size=2,
                                         progress=False, setup_batches=1, model_overrides=SMALL_MODEL))
        sizes[stride] = (len(run.train_ds), len(run.val_ds))
    assert sizes == {1.0: (6, 6), 0.2: (22, 6)}
