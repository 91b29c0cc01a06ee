"""``load_tests.probe_hostile`` against a real ``saml serve`` child process (the tiny model, the
default limits but shorter timeouts): issue 11's findings, each with the numbers the issue asks
for, measured the way the probe measures them (the server's own RSS, its log, its metrics).

One probe run (about a minute on a loaded 2-core machine, every probe bounded) feeds the tests;
each test reads its rows."""

from __future__ import annotations

from pathlib import Path

import pytest

from load_tests.probe_hostile import ProbeConfig, Row, run

HOLD_S = 6.0  # how long a probe waits for the server to close slow connections
SERVE_ARGS = ["--warmup-iterations", "1", "--http-header-timeout", "1", "--http-body-timeout", "2",
              "--stream-idle-timeout", "0.5"]


@pytest.fixture(scope="module")
def rows(tiny_checkpoint: Path) -> dict[str, list[Row]]:
    cfg = ProbeConfig(model=tiny_checkpoint, lane_lengths=[1e6], stream_lane_m=3e6, bomb_repeats=100,
                      hold_s=HOLD_S, stream_hold_s=2.0, unloaded_calls=50, idle_connections=300,
                      abandoned_streams=100, one_connection_streams=300, serve_args=SERVE_ARGS)
    out: dict[str, list[Row]] = {}
    for row in run(cfg, None, None):
        out.setdefault(row.finding, []).append(row)
    return out


def one(rows: dict[str, list[Row]], finding: str, probe_starts: str) -> Row:
    [row] = [r for r in rows[finding] if r.probe.startswith(probe_starts)]
    return row


def test_the_server_survived_every_probe(rows):
    assert "server" not in rows, rows.get("server")


def test_lane_bombs_are_cheap(rows):
    """100 requests with the issue's (9e6, 9e6) -> (-9e6, -9e6) lane: all answered with a cropped
    lane, RSS growth under 50 MB (16 GB before); a 1e6 m lane and a 3e6 m lane in a stream frame
    likewise (584 MB and 1.8 GB before)."""
    bomb = one(rows, "1 lane bomb", "REST lane (9e6")
    assert bomb.extra["statuses"] == [200] * 100
    assert bomb.rss_growth_mb < 50
    assert sorted(bomb.extra["times_s"])[50] < 0.5  # the median (the probe's figure on ONNX: see the docs)
    straight = one(rows, "1 lane bomb", "REST one 2-point lane")
    assert straight.extra["status"] == 200 and straight.rss_growth_mb < 50
    stream = one(rows, "1 lane bomb", "gRPC StreamPredict frame")
    assert stream.extra["result"] == "1 prediction(s)" and stream.rss_growth_mb < 50


def test_a_huge_body_is_refused_on_its_count(rows):
    huge = one(rows, "2 parse before limits", "REST 147000 minimal agents")
    assert huge.extra["status"] == 422 and huge.extra["fields"] == ["agents"]
    assert huge.seconds < 3.0  # 5.0 s of parsing before


def test_a_valid_request_is_barely_slowed_by_slow_clients_and_huge_bodies(rows):
    """Loose bound here (the 2 x p99 goal is the probe's benchmark figure, see the docs): before,
    the valid requests waited behind the huge bodies' parsing (p99 in seconds)."""
    loaded = one(rows, "latency", "the same during")
    quiet = one(rows, "latency", "valid request open loop")
    assert loaded.extra["huge_status"] == ["422"] * 4
    assert all(t == t for t in loaded.extra["loaded_s"])  # every valid request answered 200
    assert loaded.seconds <= max(5 * quiet.seconds, 0.5)


@pytest.mark.parametrize("probe", ["connections stalled mid-headers", "connections stalled mid-body",
                                   "idle TCP connections", "connections holding an unfinished"])
def test_slow_and_idle_connections_are_closed_or_refused(rows, probe):
    row = [r for r in rows["3 timeouts/caps"] if probe in r.probe][0]
    assert row.extra["still_open"] == 0, row.result  # all held for the whole 35 s before
    assert row.extra["max_close_s"] <= HOLD_S


def test_connections_past_the_cap_and_unfinished_bodies_past_the_budget_are_refused(rows):
    idle = one(rows, "3 timeouts/caps", "300 idle TCP connections")
    assert idle.extra["refused"] >= 300 - 256
    bodies = one(rows, "3 timeouts/caps", "30 connections holding an unfinished")
    assert bodies.extra["refused"] >= 30 - 8  # 64 MiB of bodies held at most: 8 of 8 MB
    assert bodies.rss_growth_mb < 120  # 242 MB before


def test_stream_caps_and_idle_streams(rows):
    abandoned = one(rows, "3 timeouts/caps", "gRPC 100 abandoned streams")
    assert abandoned.extra["outcomes"].get("answered", 0) <= 64  # the per-peer cap
    assert abandoned.extra["active_later"] == 0  # 200 stayed active before
    many = one(rows, "3 timeouts/caps", "gRPC 300 concurrent streams on one connection")
    outcomes = dict(many.extra["outcomes"])
    assert outcomes.pop("answered", 0) <= 64  # all 1000 were served before
    # the rest refused: by the stream cap (RESOURCE_EXHAUSTED), past max_concurrent_streams by
    # HTTP/2 REFUSED_STREAM (the client reports UNAVAILABLE, or INTERNAL for a write on it), or,
    # admitted but with no frame read within stream_idle_timeout_s on a starved loop, closed by
    # the idle limit (DEADLINE_EXCEEDED); never left hanging ("no answer")
    assert set(outcomes) <= {"RESOURCE_EXHAUSTED", "UNAVAILABLE", "INTERNAL", "DEADLINE_EXCEEDED"}, outcomes


def test_a_client_hanging_up_is_not_a_server_error(rows):
    hangup = one(rows, "4 hang-ups", "REST client closes mid-upload")
    assert hangup.extra["five_xx"] == 0 and hangup.extra["disconnects"] == 1
    assert hangup.extra["tracebacks"] == 0 and hangup.extra["lines"] == 1  # 110 lines, 2 tracebacks before


def test_loose_edges_are_closed(rows):
    statuses = {r.probe.rsplit(" ", 1)[-1]: r.extra["status"] for r in rows["5 loose edges"]
                if r.probe.startswith("REST valid JSON")}
    assert statuses == {"application/json": 200, "text/plain": 415, "application/x-www-form-urlencoded": 415,
                        "boundary=x": 415}
    assert one(rows, "5 loose edges", "REST history at t = 1e16").extra["status"] == 422
    assert one(rows, "5 loose edges", "docker-compose.yml").extra["open_ports"] == []
