"""Faults under load: a client that dies or cancels mid-stream (its stream state is freed), and
SIGTERM while REST requests and streams are running (in-flight calls finish, new ones are
refused, the process exits within the grace period)."""

from __future__ import annotations

import asyncio
import signal
import subprocess
import sys
import textwrap
import threading
import time
from dataclasses import dataclass, field

import grpc
import httpx
import pytest

from load_tests.grpc_stream_client import frame_message
from load_tests.scenes import SceneBank, StreamScript
from load_tests.server_metrics import MetricsSnapshot
from load_tests.server_process import REPO, ServerProcess
from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from tests.service.conftest import GRPC_OPTIONS
from tests.service.scenes import highway_request
from tests.service.test_grpc_server import request_message


def stream_gauges(svc) -> tuple[float, float]:
    snap = MetricsSnapshot.parse(svc.metrics_text())
    return snap.value("saml_active_streams"), snap.value("saml_stream_tracked_agents")


def wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


CLIENT = textwrap.dedent("""
    import sys, time, grpc
    from service._proto import forecaster_pb2 as pb, forecaster_pb2_grpc as pb_grpc

    def frames():
        for i in range(40):
            t = 0.1 * i
            yield pb.Frame(frame_id=i, timestamp=t, agents=[
                pb.AgentState(id=n, type="vehicle", x=x0 + 20.0 * t, y=y) for n, x0, y in
                (("ego", 0.0, 0.0), ("a", 20.0, 3.5), ("b", -15.0, -3.5))])
        time.sleep(600)  # keep the stream open until killed

    channel = grpc.insecure_channel(sys.argv[1], options=[("grpc.enable_http_proxy", 0)])
    for answer in pb_grpc.MotionForecasterStub(channel).StreamPredict(frames(), timeout=600):
        if answer.frame_id == 39:
            print("ANSWERED", answer.tracked_agents, len(answer.predictions), flush=True)
""")


def test_a_client_killed_mid_stream_frees_its_state(service):
    assert stream_gauges(service) == (0.0, 0.0)
    client = subprocess.Popen([sys.executable, "-c", CLIENT, service.grpc_target], cwd=REPO,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = client.stdout.readline()
        assert line.split() == ["ANSWERED", "3", "3"], (line, client.stderr.read() if client.poll() else "")
        assert stream_gauges(service) == (1.0, 3.0)  # the stream is open and tracks its 3 agents
        client.send_signal(signal.SIGKILL)
        client.wait(10)
        wait_for(lambda: stream_gauges(service) == (0.0, 0.0), 15, "the stream state to be freed")
    finally:
        if client.poll() is None:
            client.kill()
            client.wait(10)
    assert service.http.post("/predict", json=highway_request()).status_code == 200


def test_a_cancelled_stream_frees_its_state(service):
    async def scenario():
        async with grpc.aio.insecure_channel(service.grpc_target, options=GRPC_OPTIONS) as ch:
            call = pb_grpc.MotionForecasterStub(ch).StreamPredict(timeout=60)
            for i in range(5):
                await call.write(pb.Frame(frame_id=i, timestamp=0.1 * i,
                                          agents=[pb.AgentState(id="ego", type="vehicle", x=2.0 * i),
                                                  pb.AgentState(id="b", type="cyclist", x=5.0 + i)]))
                await call.read()
            open_gauges = await asyncio.get_running_loop().run_in_executor(None, stream_gauges, service)
            call.cancel()
            return open_gauges

    assert asyncio.run(scenario()) == (1.0, 2.0)
    wait_for(lambda: stream_gauges(service) == (0.0, 0.0), 15, "the cancelled stream to be freed")


# ---- SIGTERM under load ----------------------------------------------------------------------------
GRACE_S = 3.0


@dataclass
class CallLog:
    """(start, end, outcome) per call, perf_counter seconds."""

    calls: list[tuple[float, float, str]] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, start: float, outcome: str) -> None:
        with self.lock:
            self.calls.append((start, time.perf_counter(), outcome))


def rest_worker(url: str, bodies: list[bytes], log: CallLog, stop: threading.Event) -> None:
    with httpx.Client(base_url=url, trust_env=False, timeout=30) as http:
        i = 0
        while not stop.is_set():
            t0 = time.perf_counter()
            try:
                r = http.post("/predict", content=bodies[i % len(bodies)], headers={"content-type": "application/json"})
                log.add(t0, str(r.status_code))
            except httpx.HTTPError as e:
                log.add(t0, f"refused:{type(e).__name__}")
                time.sleep(0.05)
            i += 1


def stream_worker(target: str, script: StreamScript, answers: list, result: dict, stop: threading.Event) -> None:
    def frames():
        k = 0
        while not stop.is_set():
            yield frame_message(script.frame(k))
            k += 1
            time.sleep(0.1)

    with grpc.insecure_channel(target, options=GRPC_OPTIONS) as ch:
        try:
            for a in pb_grpc.MotionForecasterStub(ch).StreamPredict(frames(), timeout=60):
                answers.append((time.perf_counter(), a.error.code))
            result["code"] = "OK"
        except grpc.RpcError as e:
            result["code"] = e.code().name
        result["ended"] = time.perf_counter()


def test_sigterm_under_load_drains_refuses_and_exits_within_the_grace_period(tiny_checkpoint, scene_shards):
    bank = SceneBank(scene_shards)
    bodies = bank.bodies("dense")  # 15 targets each: requests are in flight most of the time
    args = ["--checkpoint", str(tiny_checkpoint), "--intra-op-threads", "1", "--grace-period", str(GRACE_S),
            "--warmup-iterations", "1", "--log-level", "info"]
    with ServerProcess(args) as server:
        server.wait_ready()
        stop = threading.Event()
        log = CallLog()
        streams = [([], {}) for _ in range(2)]
        threads = [threading.Thread(target=rest_worker, args=(server.http_url, bodies, log, stop)) for _ in range(4)]
        threads += [threading.Thread(target=stream_worker, args=(server.grpc_target, StreamScript(w), a, r, stop))
                    for w, (a, r) in zip(bank.windows("small"), streams)]
        for t in threads:
            t.start()
        time.sleep(3.5)  # streams have 2.8 s of history: frames are being forecast
        t_sig = time.perf_counter()
        server.terminate()
        time.sleep(0.5)
        with grpc.insecure_channel(server.grpc_target, options=GRPC_OPTIONS) as ch:  # a new call while draining
            with pytest.raises(grpc.RpcError) as refused:
                pb_grpc.MotionForecasterStub(ch).Predict(request_message(highway_request()), timeout=5)
        draining = server.proc.poll() is None
        rc = server.wait(GRACE_S + 10)
        t_exit = time.perf_counter()
        time.sleep(0.3)
        stop.set()
        for t in threads:
            t.join(30)
    assert rc == 0, server.log
    assert t_exit - t_sig <= GRACE_S + 3.0, server.log  # in-flight streams are cut at the grace period
    assert "shutting down" in server.log and "stopped" in server.log
    assert draining and refused.value.code() == grpc.StatusCode.UNAVAILABLE

    calls = log.calls
    answered = [c for c in calls if not c[2].startswith("refused")]
    assert answered and all(outcome == "200" for _, _, outcome in answered), {o for _, _, o in answered}
    in_flight = [c for c in answered if c[0] < t_sig < c[1]]
    assert in_flight, "no request was in flight at SIGTERM"  # ... and each of them finished with 200
    late = [c for c in calls if c[0] > t_sig + 0.5]
    assert late and all(outcome.startswith("refused") for _, _, outcome in late)
    for answers, result in streams:
        assert any(t < t_sig for t, _ in answers) and any(t > t_sig for t, _ in answers)  # served while draining
        assert all(code == "" for _, code in answers)  # no frame failed
        assert result["code"] in ("OK", "UNAVAILABLE", "CANCELLED")
        assert result["ended"] - t_sig <= GRACE_S + 3.0
