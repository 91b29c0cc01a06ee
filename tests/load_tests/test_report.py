"""Latency statistics and the JSON / Markdown / CSV reports of a load run."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from load_tests.report import RunRecord, latency_quantiles, markdown_table, summarize, write_raw_csv, write_reports


def record(latency_ms, outcome=None, scheduled=None, duration=10.0, warmup=0.0, tool="rest") -> RunRecord:
    n = len(latency_ms)
    scheduled = np.linspace(0, duration, n, endpoint=False) if scheduled is None else np.asarray(scheduled)
    return RunRecord(tool, scheduled,
                     np.zeros(n), np.asarray(latency_ms, dtype=float) / 1e3,
                     np.asarray(outcome if outcome is not None else ["ok"] * n), np.full(n, -1), duration, warmup)


def test_quantiles_of_a_known_sample():
    q = latency_quantiles(np.arange(1, 1001) / 1e3)  # 1 ... 1000 ms
    assert q["p50_ms"] == pytest.approx(500.5)
    assert q["p95_ms"] == pytest.approx(950.05)
    assert q["p99_ms"] == pytest.approx(990.01)
    assert q["p99.9_ms"] == pytest.approx(999.001)
    assert q["max_ms"] == 1000.0 and q["mean_ms"] == pytest.approx(500.5)
    assert latency_quantiles(np.zeros(0))["p99_ms"] is None


def test_warmup_is_excluded_from_latency_errors_and_throughput():
    # 20 calls over 10 s; the first 4 (scheduled before 2 s) are slow or failed
    lat = [900.0, 800.0, 700.0, 600.0] + [5.0] * 16
    out = ["ok", "http_503", "timeout", "ok"] + ["ok"] * 16
    s = summarize(record(lat, out, duration=10.0, warmup=2.0))
    assert s["calls"] == 16 and s["served"] == 16 and s["errors"] == 0
    assert s["max_ms"] == 5.0 and s["p99_ms"] == 5.0
    assert s["throughput_per_s"] == pytest.approx(16 / 8.0)
    with_warmup = summarize(record(lat, out, duration=10.0, warmup=0.0))
    assert with_warmup["errors"] == 2 and with_warmup["errors_by_kind"] == {"http_503": 1, "timeout": 1}
    assert with_warmup["max_ms"] == 900.0


def test_failed_calls_do_not_enter_the_latency_and_skipped_frames_are_served():
    lat = [10.0, 20.0, 30.0, 5000.0, float("nan")]
    out = ["predicted", "skipped", "predicted", "RESOURCE_EXHAUSTED", "no_answer"]
    s = summarize(record(lat, out, tool="grpc_stream"))
    assert s["served"] == 3 and s["errors"] == 2
    assert s["errors_by_kind"] == {"RESOURCE_EXHAUSTED": 1, "no_answer": 1}
    assert s["max_ms"] == 30.0
    assert s["predicted"]["max_ms"] == 30.0 and s["predicted"]["p50_ms"] == 20.0  # predicted frames only: 10, 30
    assert s["outcomes"] == {"RESOURCE_EXHAUSTED": 1, "no_answer": 1, "predicted": 2, "skipped": 1}


def test_client_lag_is_reported():
    r = record([1.0] * 100)
    r.send_lag[:] = np.linspace(0, 0.010, 100)
    assert summarize(r)["client_lag_p99_ms"] == pytest.approx(9.9, abs=0.01)


def test_record_validation_names_the_field():
    with pytest.raises(ValueError, match="RunRecord.latency has 2 entries, scheduled has 3"):
        RunRecord("rest", np.zeros(3), np.zeros(3), np.zeros(2), np.array(["ok"] * 3), np.zeros(3), 1.0, 0.0)
    with pytest.raises(ValueError, match="warmup_s 5.0 must be in"):
        record([1.0], duration=5.0, warmup=5.0)


def test_reports_json_markdown_and_raw_csv(tmp_path):
    r = record([1.0, 2.0, 3.0, 4.0], ["ok", "ok", "http_503", "ok"], duration=4.0, warmup=1.0)
    s = summarize(r)
    md = write_reports([s], tmp_path / "r.json", tmp_path / "r.md", title="T")
    assert json.loads((tmp_path / "r.json").read_text())[0]["errors_by_kind"] == {"http_503": 1}
    lines = (tmp_path / "r.md").read_text().splitlines()
    assert lines[0] == "# T" and md.count("\n| rest |") == 1
    assert "rest errors: http_503: 1" in md
    rows = list(csv.DictReader(open(write_raw_csv(r, tmp_path / "raw.csv"))))
    assert len(rows) == 4 and [row["warmup"] for row in rows] == ["1", "0", "0", "0"]
    assert float(rows[3]["latency_ms"]) == pytest.approx(4.0)


def test_markdown_table_shows_missing_values_as_a_dash():
    text = markdown_table([{"a": 1.23456, "b": None}], [("a", "A"), ("b", "B"), ("c", "C")])
    assert text.splitlines() == ["| A | B | C |", "|---|---|---|", "| 1.23 | – | – |"]
