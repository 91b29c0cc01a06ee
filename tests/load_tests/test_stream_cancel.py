"""Streams cut while frames are in flight on several inference threads: the server process
(a real ``saml serve`` subprocess: a crash here would take pytest down with it in-thread) goes
on serving, and every stream's end is counted once."""

from __future__ import annotations

import asyncio
import time

import httpx

from load_tests.grpc_stream_client import StreamLoadConfig, run_stream_load
from load_tests.scenes import SceneBank
from load_tests.server_metrics import MetricsSnapshot
from load_tests.server_process import ServerProcess
from tests.service.scenes import highway_request

STREAMS = 64


def ended_streams(server: ServerProcess) -> float:
    text = httpx.get(f"{server.http_url}/metrics", trust_env=False, timeout=10).text
    snap = MetricsSnapshot.parse(text)
    return sum(snap.value("saml_streams_ended_total", reason=r) for r in ("client_closed", "cancelled", "idle"))


def test_streams_cancelled_with_frames_in_flight_leave_the_server_up(tiny_checkpoint, scene_shards):
    """The stream handler read ``context.peer()`` after the client's cancel, when grpc core has
    freed the peer string: with four inference threads busy that was a SIGSEGV at the first
    stream's end (before the fix: -11 on every run)."""
    args = ["--checkpoint", str(tiny_checkpoint), "--workers", "4", "--intra-op-threads", "1",
            "--warmup-iterations", "1", "--log-level", "info"]
    scenes = SceneBank(scene_shards).windows("small")
    with ServerProcess(args, cpus=(0,)) as server:
        server.wait_ready()
        # 64 x 100 Hz overloads one core: streams end with frames queued and in flight
        cfg = StreamLoadConfig(server.grpc_target, STREAMS, 100.0, duration_s=3.0, warmup_s=0.5,
                               answer_timeout_s=2.0)
        asyncio.run(run_stream_load(scenes, cfg))
        assert server.proc.poll() is None, server.log[-3000:]
        r = httpx.post(f"{server.http_url}/predict", json=highway_request(), trust_env=False, timeout=30)
        assert r.status_code == 200
        deadline = time.monotonic() + 10
        while ended_streams(server) < STREAMS:
            assert time.monotonic() < deadline, ended_streams(server)
            time.sleep(0.05)
        assert ended_streams(server) == STREAMS
