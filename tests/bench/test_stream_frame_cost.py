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
