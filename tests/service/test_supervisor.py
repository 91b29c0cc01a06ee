"""``saml serve --processes 2`` as a user runs it: two real servers on shared ports behind one
supervisor, metrics summed over both, a killed process replaced, SIGTERM a clean stop."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import httpx
import pytest

from load_tests.server_metrics import MetricsSnapshot
from load_tests.server_process import ServerProcess
from service.settings import ServiceSettings
from service.supervisor import process_settings
from tests.service.scenes import highway_request

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="Linux only (SO_REUSEPORT, /proc)")


def children(pid: int) -> list[int]:
    return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


def scrape(server: ServerProcess) -> MetricsSnapshot:
    return MetricsSnapshot.parse(httpx.get(f"{server.http_url}/metrics", trust_env=False, timeout=10).text)


def until(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.1)


def served(server: ServerProcess) -> float:
    return scrape(server).value("saml_request_duration_seconds_count", endpoint="/predict", status="200")


def test_each_process_gets_the_same_fixed_ports_and_a_share_of_the_cores():
    s = process_settings(ServiceSettings(http_port=0, grpc_port=0, processes=2, workers=1))
    assert s.http_port > 0 and s.grpc_port > 0 and s.processes == 1 and s.reuse_port
    assert s.intra_op_threads == max(1, (os.cpu_count() or 1) // 2)
    fixed = process_settings(ServiceSettings(http_port=18080, grpc_port=18081, processes=4, intra_op_threads=3))
    assert (fixed.http_port, fixed.grpc_port, fixed.intra_op_threads) == (18080, 18081, 3)


def test_two_processes_share_the_ports_sum_their_metrics_and_survive_a_kill(tiny_checkpoint):
    args = ["--checkpoint", str(tiny_checkpoint), "--processes", "2", "--intra-op-threads", "1",
            "--warmup-iterations", "1", "--log-level", "info"]
    with ServerProcess(args) as server:
        server.wait_ready()
        until(lambda: server.log.count("saml.service: ready:") == 2, 120, "both processes ready")
        assert scrape(server).value("saml_model_ready") == 1
        pids = children(server.pid)
        assert len(pids) == 2
        for _ in range(12):  # a new connection each: the kernel spreads them over the two
            r = httpx.post(f"{server.http_url}/predict", json=highway_request(), trust_env=False, timeout=30)
            assert r.status_code == 200
        assert served(server) == 12  # whichever process answers the scrape

        os.kill(pids[0], signal.SIGKILL)
        until(lambda: len(children(server.pid)) == 2 and pids[0] not in children(server.pid), 30,
              "the killed process replaced")
        until(lambda: server.log.count("saml.service: ready:") == 3, 120, "the new process ready")
        r = httpx.post(f"{server.http_url}/predict", json=highway_request(), trust_env=False, timeout=30)
        assert r.status_code == 200
        assert served(server) == 13  # the dead process's counts stay in the sum
        assert "ended with code -9 while serving: starting it again" in server.log

        rc = server.stop()
        assert rc == 0, server.log[-4000:]
    assert "SIGTERM: stopping 2 processes" in server.log
