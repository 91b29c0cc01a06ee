"""bench.batch_dependence on real (small) checkpoints: the batch task moves with its batch, the
per-sample task does not."""

import json

from bench.batch_dependence import batch_dependence, main
from model.training.trainer import TrainConfig, train
from tests.synthetic import SMALL_MODEL, write_synthetic_shards


def test_batch_task_moves_with_its_batch_and_the_sample_task_does_not(tmp_path, capsys):
    shards = write_synthetic_shards(tmp_path / "sim", n=60)
    data = f"sim:{shards}"
    results = {}
    for task in ("batch", "sample"):
        run = tmp_path / task
        train(TrainConfig(data=[data], out=str(run), epochs=1, batch_size=16, max_steps=1, progress=False,
                          model_overrides={**SMALL_MODEL, "maml_task": task, "inner_lr": 5.0}))
        results[task] = batch_dependence(str(run / "best.pt"), data, windows=8)
    assert results["batch"]["maml_task"] == "batch" and results["sample"]["maml_task"] == "sample"
    assert results["sample"]["max_cm"] < 0.01
    assert results["batch"]["max_cm"] > 10 * max(results["sample"]["max_cm"], 1e-4)
    assert results["batch"]["max_cm_without_inner_step"] < 0.01
    main(["--checkpoint", str(tmp_path / "sample" / "best.pt"), "--data", data, "--windows", "8",
          "--json", str(tmp_path / "out.json")])
    assert "in one batch against each alone" in capsys.readouterr().out
    assert json.loads((tmp_path / "out.json").read_text())["windows"] == 8
