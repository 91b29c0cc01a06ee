"""The offline per-call cost of ``POST /predict``: real bodies through the real data plane."""

from __future__ import annotations

import json

from bench.rest_call_cost import CallReplay, main


def test_calls_are_answered_and_timed_per_round(tiny_checkpoint, scene_shards, tmp_path, capsys):
    out = tmp_path / "cost.json"
    assert main(["--model", str(tiny_checkpoint), "--data", str(scene_shards), "--rounds", "3",
                 "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["calls_per_round"] > 0
    assert len(figures["ms_per_call"]) == 3 and all(v > 0 for v in figures["ms_per_call"])
    assert figures["min_ms_per_call"] == min(figures["ms_per_call"])
    assert "ms/call; min" in capsys.readouterr().out


def test_each_call_answers_every_target_of_its_body(tiny_checkpoint, scene_shards):
    replay = CallReplay(str(tiny_checkpoint), str(scene_shards))
    try:
        for body in replay.bodies[:4]:
            answer = json.loads(replay.call(body))
            assert [p["agent_id"] for p in answer["predictions"]] == json.loads(body)["targets"]
            assert all(len(p["modes"]) >= 1 for p in answer["predictions"])
    finally:
        replay.close()
