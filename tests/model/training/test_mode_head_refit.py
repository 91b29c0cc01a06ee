import pytest
import torch

from model.data.sources import open_dataset
from model.inference.checkpoint import load_checkpoint, read_checkpoint
from model.training.mode_head_refit import RefitConfig, decoder_inputs, refit_mode_head, top1_ade
from model.training.trainer import TrainConfig, train
from tests.synthetic import SMALL_MODEL



@pytest.fixture(scope="module")
def trained(shards, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(out), epochs=2, batch_size=16, warmup_steps=2,
                     progress=False, model_overrides=SMALL_MODEL)
    train(tc)
    return out


def test_refit_changes_only_the_mode_head_and_never_makes_top1_worse(trained, shards):
    net = load_checkpoint(str(trained / "best.pt")).model
    before = {k: v.clone() for k, v in net.state_dict().items()}
    train_ds = open_dataset(f"sim:{shards}", "highway", "train")
    val_ds = open_dataset(f"sim:{shards}", "highway", "val")
    result = refit_mode_head(net, train_ds, val_ds, RefitConfig(epochs=40, batch_size=32))
    after = net.state_dict()
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    assert changed <= {k for k in before if k.startswith("decoder.mode_head.")}
    assert result["val_minADE_1_after"] <= result["val_minADE_1_before"] or not result["kept"]
    assert bool(changed) == result["kept"]
    # what the result says is what the model now does on the validation split
    f_val, ade_val = decoder_inputs(net, val_ds, 10_000)
    with torch.no_grad():
        now = top1_ade(net.decoder.mode_head(f_val)[..., 0], ade_val)
    expected = result["val_minADE_1_after"] if result["kept"] else result["val_minADE_1_before"]
    assert now == pytest.approx(expected, abs=1e-3)


def test_the_refit_learns_the_winner_takes_all_label_on_its_own_features(trained, shards):
    net = load_checkpoint(str(trained / "best.pt")).model
    train_ds = open_dataset(f"sim:{shards}", "highway", "train")
    feats, ade = decoder_inputs(net, train_ds, 10_000)
    # 200 epochs leave the fit short of convergence (0.37-0.42 against a base rate of 0.33-0.35,
    # depending on the features); 400 reach 0.46-0.48 on the same models
    refit_mode_head(net, train_ds, train_ds, RefitConfig(epochs=400, batch_size=64))
    with torch.no_grad():
        logits = net.decoder.mode_head(feats)[..., 0]
    # scored on the windows it was fitted on: the classifier must beat always naming the most
    # frequent winner (what an input-independent head does)
    best = ade.argmin(1)
    base_rate = float(torch.bincount(best).max()) / len(best)
    assert float((logits.argmax(1) == best).float().mean()) > base_rate + 0.05


def test_the_refit_with_the_expected_ade_term_lowers_the_expected_error_of_the_top_mode(trained, shards):
    """The refit follows the model's classification objective: with ``cls_expected_ade`` the
    probabilities move towards the modes with the lowest ADE (on the windows it fits)."""
    train_ds = open_dataset(f"sim:{shards}", "highway", "train")

    def expected_ade_after_refit(weight: float) -> float:
        net = load_checkpoint(str(trained / "best.pt")).model
        net.cfg = net.cfg.replace(cls_expected_ade=weight)
        with torch.no_grad():  # modes metres apart (two training steps leave them almost equal)
            head = net.decoder.offset_head[-1].weight
            head.copy_(torch.randn(head.shape, generator=torch.Generator().manual_seed(0)))
        feats, ade = decoder_inputs(net, train_ds, 10_000)
        refit_mode_head(net, train_ds, train_ds, RefitConfig(epochs=100, batch_size=64))
        with torch.no_grad():
            p = torch.softmax(net.decoder.mode_head(feats)[..., 0], -1)
        return float((p * ade).sum(1).mean())

    # seeded: 8.653 against 8.682 m, the probability moving from the runner-up to the best mode
    assert expected_ade_after_refit(10.0) < expected_ade_after_refit(0.0) - 0.01


def test_train_refits_best_pt_and_records_it(shards, tmp_path):
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path), epochs=2, batch_size=16,
                     warmup_steps=2, progress=False, model_overrides=SMALL_MODEL, refit_mode_head_epochs=20)
    summary = train(tc)
    refit = summary["mode_head_refit"]
    assert refit["epochs"] == 20 and refit["train_windows"] == summary["data"]["num_train"]
    stored = read_checkpoint(tmp_path / "best.pt")["metrics"]
    assert ("mode_head_refit" in stored) == refit["kept"]
