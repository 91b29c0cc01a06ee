import json

from model.training.card import format_card, write_card
from model.inference.checkpoint import read_checkpoint
from model.training.trainer import TrainConfig, train
from tests.synthetic import SMALL_MODEL, write_synthetic_shards



def test_card_scores_test_real_and_heldout_data_beside_cv(tmp_path):
    shards = write_synthetic_shards(tmp_path / "sim", n=80)
    run = tmp_path / "run"
    train(TrainConfig(data=[f"sim:{shards}"], out=str(run), epochs=1, batch_size=16, warmup_steps=2,
                      progress=False, model_overrides=SMALL_MODEL, eval_every_samples=32))
    ckpt = run / "best.pt"
    card = write_card(ckpt, f"sim:{shards}", str(run / "train_summary.json"), None, "make x",
                      real=[f"sim:{shards}@all"], heldout=[f"{ckpt}=sim:{shards}"],
                      compare=[f"last={run / 'last.pt'}"])
    assert json.loads((run / "card.json").read_text()) == card
    assert read_checkpoint(ckpt)["card"] == card
    assert card["training"]["samples_seen"] == 16 * card["training"]["steps"]
    assert [p["samples"] for p in card["training"]["curve"]] == [32.0]
    test = card["test"]
    assert test["ratio"]["minADE_5"] == round(test["saml"]["minADE_5"] / test["cv"]["minADE_5"], 4)
    everything = card["real_data"][f"sim:{shards}@all"]
    assert everything["split"] == "all" and everything["num_samples"] == 80
    held = card["real_data"][f"sim:{shards} (recipe held out: {ckpt})"]
    assert held["saml"] == test["saml"]  # the same checkpoint on the same test split
    beside = card["real_data"][f"sim:{shards} (test split), last: {run / 'last.pt'}"]
    assert beside["num_samples"] == card["data"]["num_test"] and beside["cv"] == test["cv"]
    text = format_card(card)
    assert "SAML / CV" in text and "Mode calibration" in text and f"sim:{shards}@all" in text
