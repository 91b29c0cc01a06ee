"""``saml bench service`` end to end on the tiny model (a short, low-rate run: this checks the
tool, not the service's speed) and its errors."""

from __future__ import annotations

import json

import pytest

from bench.service import GOALS, table
from bench.cli import cmd_bench_service
from service.cli import build_parser, main


def test_bench_service_is_a_bench_subcommand():
    args = build_parser().parse_args(["bench", "service", "--duration", "5", "--only", "rest"])
    assert args.func is cmd_bench_service
    assert (args.duration, args.rest_rate, args.streams, args.stream_hz, args.only) == (5.0, 100.0, 32, 10.0, "rest")
    model_args = build_parser().parse_args(["bench", "model"])
    assert model_args.bench_command == "model"  # the model's bench command is still there


def test_a_short_bench_run_writes_the_json_contract(tiny_checkpoint, scene_shards, tmp_path, capsys):
    out, md = tmp_path / "bench.json", tmp_path / "bench.md"
    rc = main(["bench", "service", "--checkpoint", str(tiny_checkpoint), "--data", str(scene_shards),
               "--duration", "4.5", "--warmup", "3", "--rest-rate", "10", "--rest-size", "small",
               "--streams", "2", "--stream-size", "small", "--server-cpus", "0", "--client-cpus", "0",
               "--json", str(out), "--markdown", str(md), "--raw-dir", str(tmp_path / "raw")])
    printed = capsys.readouterr().out
    assert rc == 0, printed
    result = json.loads(out.read_text())
    rest, grpc_stream, planner = result["rest"], result["grpc_stream"], result["planner"]
    assert {"rps", "p50_ms", "p99_ms", "errors"} <= rest.keys()
    assert {"streams", "p50_ms", "p99_ms", "errors"} <= grpc_stream.keys()
    assert {"frames_per_s", "targets_per_frame", "p50_ms", "p99_ms", "errors"} <= planner.keys()
    assert rest["errors"] == 0 and grpc_stream["errors"] == 0 and planner["errors"] == 0
    # one stream at 10 Hz whose frames name no target: every vehicle of the scene is forecast
    assert planner["outcomes"] == {"predicted": 15} and planner["targets_per_frame"] >= 20
    assert planner["scenes"]["agents_mean"] >= 20 and planner["goal"]["p99_ms"] == 21.0
    assert rest["rps"] == pytest.approx(10.0) and rest["offered_rps"] == pytest.approx(10.0)
    # frames scheduled in [3, 4.5) s: stream 0 at 3.0 ... 4.4, stream 1 (50 ms later) at 3.05 ... 4.35
    assert grpc_stream["streams"] == 2 and grpc_stream["outcomes"] == {"predicted": 15 + 14}
    for r in (rest, grpc_stream, planner):
        assert 0 < r["p50_ms"] <= r["p99_ms"] <= r["max_ms"]
        assert r["server"]["server_count"] >= 10 and r["server"]["server_p50_ms"] > 0
        assert r["server"]["inference_mean_ms"] > 0
    assert not rest["goal"]["met"] and not grpc_stream["goal"]["met"]  # below the goals' load
    assert rest["goal"]["rate"] == GOALS["rest"]["rate"] and result["server"]["exit_code"] == 0
    assert result["server"]["model"]["profile"] == "highway" and len(result["machine"]["loadavg_before"]) == 3
    # pinned to one CPU, the server gets one intra-op thread unless told otherwise
    assert result["machine"]["server_cpus"] == [0] and result["machine"]["client_cpus"] == [0]
    serve_args = result["server"]["serve_args"]
    assert serve_args[serve_args.index("--intra-op-threads") + 1] == "1"
    text = md.read_text()
    assert "| rest | 10 req/s small |" in text and "| grpc_stream | 2 × 10 Hz small |" in text
    assert f"| planner | 1 × 10 Hz, {planner['targets_per_frame']:g} targets/frame |" in text
    assert table(result) in printed
    assert (tmp_path / "raw" / "rest.csv").read_text().count("\n") == 1 + 45


def test_missing_model_or_data_is_a_clear_error(tiny_checkpoint, tmp_path, capsys):
    assert main(["bench", "service", "--checkpoint", str(tmp_path / "none.pt")]) == 2
    assert "none.pt not found: pass --checkpoint" in capsys.readouterr().err
    assert main(["bench", "service", "--checkpoint", str(tiny_checkpoint), "--data", str(tmp_path / "nodata")]) == 2
    assert "nodata: no such shard folder" in capsys.readouterr().err
