"""The offline per-frame cost of the stream path: real frames through the real data plane."""

from __future__ import annotations

import json

import pytest

from bench.stream_frame_cost import main


@pytest.mark.parametrize("batch", [1, 2])
def test_frames_are_forecast_and_timed_per_block(tiny_checkpoint, scene_shards, tmp_path, capsys, batch):
    out = tmp_path / "cost.json"
    assert main(["--model", str(tiny_checkpoint), "--data", str(scene_shards), "--streams", "3",
                 "--block", "2", "--blocks", "3", "--batch", str(batch), "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["streams"] == 3 and figures["frames_per_block"] == 6 and figures["frames_per_call"] == batch
    assert len(figures["ms_per_frame"]) == 3 and all(v > 0 for v in figures["ms_per_frame"])
    assert figures["min_ms_per_frame"] == min(figures["ms_per_frame"])
    assert figures["forecast_share"] == 1.0  # every timed frame comes after the history is full
    assert "ms/frame; min" in capsys.readouterr().out


def test_every_target_frames_forecast_every_vehicle_with_history(tiny_checkpoint, scene_shards, tmp_path):
    figures = {}
    for flag in ([], ["--every-target"]):
        out = tmp_path / f"cost{len(flag)}.json"
        assert main(["--model", str(tiny_checkpoint), "--data", str(scene_shards), "--streams", "2",
                     "--block", "2", "--blocks", "2", "--json", str(out), *flag]) == 0
        figures[bool(flag)] = json.loads(out.read_text())
    assert figures[False]["targets_per_frame"] == 1.0
    assert figures[True]["targets_per_frame"] > 1.0 and figures[True]["forecast_share"] == 1.0
