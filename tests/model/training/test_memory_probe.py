"""memory_probe: the gate and the memory's share, read off a real (small) trained checkpoint."""

import json

import pytest
import torch

from model.inference.checkpoint import load_checkpoint, save_checkpoint
from model.training.memory_probe import main, memory_probe
from model.training.trainer import TrainConfig, train
from tests.synthetic import SMALL_MODEL, write_synthetic_shards


def test_probe_reports_a_closed_and_an_open_vigilance_gate(tmp_path, capsys):
    shards = write_synthetic_shards(tmp_path / "sim", n=60)
    data = f"sim:{shards}"
    run = tmp_path / "run"
    train(TrainConfig(data=[data], out=str(run), epochs=1, batch_size=16, max_steps=2,
                      progress=False, model_overrides=SMALL_MODEL))
    ckpt = run / "best.pt"
    loaded = load_checkpoint(ckpt)
    for name, rho in (("closed", 10.0), ("open", -10.0)):  # tau = 5 bounds max s to [-5, 5]
        with torch.no_grad():
            loaded.model.memory.rho.fill_(rho)
        save_checkpoint(tmp_path / f"{name}.pt", loaded.model, loaded.cfg, data=loaded.raw["data"],
                        metrics=loaded.raw["metrics"])
    closed = memory_probe(str(tmp_path / "closed.pt"), data, "train", windows=32)
    opened = memory_probe(str(tmp_path / "open.pt"), data, "train", windows=32)
    assert closed["lam"][-1] < 1e-6 and opened["lam"][0] > 1 - 1e-6
    assert closed["rho"] == 10.0 and opened["rho"] == -10.0
    assert closed["max_s"] == opened["max_s"] and -5.0 <= closed["max_s"][0] <= closed["max_s"][2] <= 5.0
    assert closed["windows"] == 32 and closed["csm_rho"] == "learned"
    assert all(share > 0 for share in closed["augmentation_share"])
    assert len(closed["prototype_norms"]) == loaded.cfg.num_categories

    main(["--checkpoint", str(tmp_path / "closed.pt"), "--data", data, "--split", "train",
          "--windows", "32", "--json", str(tmp_path / "probe.json")])
    assert "vigilance gate lam" in capsys.readouterr().out
    assert json.loads((tmp_path / "probe.json").read_text())["lam"] == pytest.approx(closed["lam"])
