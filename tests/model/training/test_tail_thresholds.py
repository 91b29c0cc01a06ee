import json

import torch
from torch.utils.data import DataLoader

from model.data.sources import open_dataset
from model.inference.checkpoint import load_checkpoint, read_checkpoint, save_checkpoint
from model.training.card import write_card
from model.training.tail_thresholds import refit_tail_thresholds
from model.training.trainer import TrainConfig, train
from model.transforms import collate
from tests.synthetic import SMALL_MODEL, write_synthetic_shards


def _forecast(path, data):
    net = load_checkpoint(path).model.eval()
    batch = next(iter(DataLoader(open_dataset(data, "highway", "train"), batch_size=32, collate_fn=collate)))
    with torch.no_grad():
        out = net(batch)
    return out.loc, out.ti, out.category


def test_refit_spreads_stale_categories_evenly_and_leaves_the_forecasts(tmp_path):
    shards = write_synthetic_shards(tmp_path / "sim", n=100)
    data = f"sim:{shards}"
    run = tmp_path / "run"
    train(TrainConfig(data=[data], out=str(run), epochs=1, batch_size=16, warmup_steps=2,
                      progress=False, model_overrides=SMALL_MODEL))
    ckpt = run / "best.pt"
    write_card(ckpt, data, str(run / "train_summary.json"), None, "make x")
    stale = load_checkpoint(ckpt)  # thresholds above every TI, as an untrained TI would leave them
    stale.model.memory.percentiles.copy_(torch.tensor([50.0, 51.0, 52.0, 53.0]))
    save_checkpoint(ckpt, stale.model, stale.cfg, data=stale.raw["data"], metrics=stale.raw["metrics"],
                    extra={"card": stale.raw["card"]})
    loc0, ti0, cat0 = _forecast(ckpt, data)
    assert bool((cat0 == 0).all())

    result = refit_tail_thresholds(str(ckpt), data, max_windows=None)

    assert result["before"]["shares"][0] == 1.0
    shares = result["after"]["shares"]  # quintiles, up to ties between the synthetic windows' TIs
    assert min(shares) > 0.1 and max(shares) < 0.3, shares
    loc1, ti1, cat1 = _forecast(ckpt, data)
    torch.testing.assert_close(loc1, loc0, rtol=0, atol=0)
    torch.testing.assert_close(ti1, ti0, rtol=0, atol=0)
    assert len(set(cat1.tolist())) >= 3
    raw = read_checkpoint(ckpt)  # the manifest matches the new thresholds
    card = json.loads((run / "card.json").read_text())
    assert card == raw["card"] and card["weights_sha256"] == raw["manifest"]["weights_sha256"]
    assert "tail-category thresholds refit" in (run / "card.md").read_text()
