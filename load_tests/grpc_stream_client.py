"""Open-loop gRPC streaming load: N concurrent ``StreamPredict`` streams, each sending one frame
per 1/hz seconds on a schedule fixed in advance (asyncio, ``grpc.aio``).

Stream ``i`` sends frame ``k`` at ``offset_i + k / hz`` from the start, whatever the answers do
(a writer task per stream; a reader task matches answers to frames by ``frame_id``), so a slow
answer cannot hide the latency of the frames behind it: latency = answer time - scheduled send
time, recorded for every frame. Phases: ``staggered`` (offsets spread over one period, as
unsynchronised sensors), ``aligned`` (all at once, the worst case) or ``random`` (seeded).
Each stream replays a simulation window (``scenes.StreamScript``) on its own channel.

    python -m load_tests.grpc_stream_client --target 127.0.0.1:50051 --data data/sim-highway \\
        --streams 32 --hz 10 --duration 20 --json grpc.json
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any, Callable, Literal

import grpc
import numpy as np

from load_tests.loopback import require_loopback_target
from load_tests.report import RunRecord, emit, summarize
from load_tests.scenes import StreamScript, WindowScene

CHANNEL_OPTIONS = [("grpc.enable_http_proxy", 0), ("grpc.max_receive_message_length", 64 * 1024 * 1024)]


def _proto():
    from service.codegen import ensure_generated

    ensure_generated()
    from service._proto import forecaster_pb2 as pb
    from service._proto import forecaster_pb2_grpc as pb_grpc

    return pb, pb_grpc


def frame_message(frame: dict[str, Any]):
    """A ``FrameIn``-shaped dict (``StreamScript.frame``) as a ``saml.v1.Frame``."""
    pb, _ = _proto()
    msg = pb.Frame(frame_id=frame["frame_id"], timestamp=frame["timestamp"], targets=frame.get("targets") or [])
    for a in frame["agents"]:
        state = msg.agents.add(id=a["id"], type=a["type"], x=a["x"], y=a["y"])
        for key in ("vx", "vy", "heading", "length", "width"):
            if a.get(key) is not None:
                setattr(state, key, a[key])
    for lane in frame.get("lanes") or []:
        msg.lanes.add(id=lane["id"], points=[pb.Point(x=x, y=y) for x, y in lane["points"]])
    if frame.get("num_modes") is not None:
        msg.num_modes = frame["num_modes"]
    return msg


@dataclass(frozen=True)
class StreamLoadConfig:
    """One open-loop streaming run (bounded: ``streams * hz * duration_s`` frames)."""

    target: str
    streams: int = 32
    hz: float = 10.0
    duration_s: float = 20.0
    warmup_s: float = 3.0
    phase: Literal["staggered", "aligned", "random"] = "staggered"
    lane_refresh_s: float = 2.0
    answer_timeout_s: float = 5.0
    seed: int = 0
    every_target: bool = False  # frames name no target: every vehicle is forecast (planner)

    def __post_init__(self) -> None:
        require_loopback_target(self.target)
        if self.streams < 1 or self.hz <= 0 or self.duration_s <= 0:
            raise ValueError(f"streams ({self.streams}), hz ({self.hz}) and duration_s ({self.duration_s}) "
                             f"must be positive")
        if self.phase not in ("staggered", "aligned", "random"):
            raise ValueError(f"phase must be staggered, aligned or random, got {self.phase!r}")

    def offsets(self) -> np.ndarray:
        """``[streams]`` each stream's first send time, within one period."""
        period = 1.0 / self.hz
        if self.phase == "aligned":
            return np.zeros(self.streams)
        if self.phase == "random":
            return np.random.default_rng(self.seed).uniform(0, period, self.streams)
        return np.arange(self.streams) * period / self.streams

    def schedule(self, stream: int) -> np.ndarray:
        """``[F]`` send times of ``stream``'s frames, all before ``duration_s``."""
        off = self.offsets()[stream]
        n = int(np.floor((self.duration_s - off) * self.hz + 1e-9))
        return off + np.arange(max(n, 0)) / self.hz


@dataclass
class _StreamLog:
    scheduled: np.ndarray
    send_lag: np.ndarray
    latency: np.ndarray
    outcome: np.ndarray
    targets: np.ndarray  # predictions in each answer (0: none or no answer)


def _outcome(result) -> str:
    if result.HasField("error") and result.error.code:
        return result.error.code
    return "predicted" if len(result.predictions) else "skipped"


async def _open_channel(cfg: StreamLoadConfig) -> grpc.aio.Channel:
    """A channel connected before the clock starts (connecting blocks the first write otherwise,
    which would show as send lag). A server that is down shows in the recorded frames instead."""
    channel = grpc.aio.insecure_channel(cfg.target, options=CHANNEL_OPTIONS)
    try:
        await asyncio.wait_for(channel.channel_ready(), min(cfg.answer_timeout_s, 2.0))
    except asyncio.TimeoutError:
        pass
    return channel


async def _run_stream(channel: grpc.aio.Channel, frames: list, schedule: np.ndarray, start: float,
                      cfg: StreamLoadConfig) -> _StreamLog:
    _, pb_grpc = _proto()
    n = len(schedule)
    log = _StreamLog(schedule, np.full(n, np.nan), np.full(n, np.nan), np.array(["no_answer"] * n, dtype=object),
                     np.zeros(n, dtype=np.int64))
    async with channel:
        call = pb_grpc.MotionForecasterStub(channel).StreamPredict(
            timeout=cfg.duration_s + cfg.answer_timeout_s + 10.0)

        async def read() -> None:
            try:
                async for result in call:
                    k = int(result.frame_id)
                    if 0 <= k < n and log.outcome[k] == "no_answer":
                        log.latency[k] = time.perf_counter() - (start + schedule[k])
                        log.outcome[k] = _outcome(result)
                        log.targets[k] = len(result.predictions)
            except grpc.aio.AioRpcError as e:
                log.outcome[log.outcome == "no_answer"] = f"stream_{e.code().name}"

        reader = asyncio.create_task(read())
        try:
            for k in range(n):
                delay = start + schedule[k] - time.perf_counter()
                if delay > 0:
                    await asyncio.sleep(delay)
                log.send_lag[k] = time.perf_counter() - (start + schedule[k])
                if reader.done():
                    break
                await call.write(frames[k])
            if not reader.done():
                await call.done_writing()
        except grpc.aio.AioRpcError as e:  # the stream ended under the writer
            log.outcome[log.outcome == "no_answer"] = f"stream_{e.code().name}"
        except asyncio.InvalidStateError:  # writing to a stream the server already ended
            pass
        try:
            await asyncio.wait_for(reader, cfg.answer_timeout_s)
        except asyncio.TimeoutError:
            call.cancel()
    return log


async def run_stream_load(scenes: list[WindowScene], cfg: StreamLoadConfig,
                          on_start: Callable[[float], None] | None = None) -> RunRecord:
    """``cfg.streams`` streams, stream ``i`` replaying ``scenes[i % len(scenes)]``. ``on_start``
    gets the schedule's zero (``time.perf_counter`` seconds)."""
    if not scenes:
        raise ValueError("no scenes to stream")
    schedules = [cfg.schedule(i) for i in range(cfg.streams)]
    frames = []
    for i, schedule in enumerate(schedules):  # built (and encoded) before the clock starts
        script = StreamScript(scenes[i % len(scenes)], cfg.hz, cfg.lane_refresh_s, cfg.every_target)
        frames.append([frame_message(script.frame(k)) for k in range(len(schedule))])
    channels = await asyncio.gather(*(_open_channel(cfg) for _ in range(cfg.streams)))
    start = time.perf_counter() + 0.1
    if on_start is not None:
        on_start(start)
    logs = await asyncio.gather(*(_run_stream(channels[i], frames[i], schedules[i], start, cfg)
                                  for i in range(cfg.streams)))
    cat = lambda name: np.concatenate([getattr(lg, name) for lg in logs])  # noqa: E731
    stream = np.concatenate([np.full(len(lg.scheduled), i) for i, lg in enumerate(logs)])
    outcome = cat("outcome").astype(str)
    latency = cat("latency")
    latency[outcome == "no_answer"] = np.nan
    scheduled, targets = cat("scheduled"), cat("targets")
    answered = (outcome == "predicted") & (scheduled >= cfg.warmup_s)
    return RunRecord("grpc_stream", scheduled, cat("send_lag"), latency, outcome, stream,
                     cfg.duration_s, cfg.warmup_s,
                     params={"streams": cfg.streams, "hz": cfg.hz, "phase": cfg.phase,
                             "every_target": cfg.every_target,
                             "targets_per_frame": round(float(targets[answered].mean()), 2)
                             if answered.any() else 0.0})


def main(argv: list[str] | None = None) -> int:
    from load_tests.scenes import SceneBank

    p = argparse.ArgumentParser(prog="python -m load_tests.grpc_stream_client",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--target", default="127.0.0.1:50051")
    p.add_argument("--data", required=True, help="shard folder of simulation windows (saml simulate --out)")
    p.add_argument("--size", default="typical", help="window size replayed (default typical)")
    p.add_argument("--streams", type=int, default=32)
    p.add_argument("--hz", type=float, default=10.0)
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--warmup", type=float, default=3.0, help="seconds not summarised (default 3: the "
                                                              "highway profile needs 2.8 s of history)")
    p.add_argument("--phase", choices=["staggered", "aligned", "random"], default="staggered")
    p.add_argument("--json", help="write the summary here")
    p.add_argument("--raw", help="write every frame (CSV) here")
    args = p.parse_args(argv)
    cfg = StreamLoadConfig(args.target, args.streams, args.hz, args.duration, args.warmup, args.phase)
    record = asyncio.run(run_stream_load(SceneBank(args.data).windows(args.size), cfg))
    summary = {**summarize(record), "config": asdict(cfg)}
    return emit(record, summary, args.json, args.raw)


if __name__ == "__main__":
    sys.exit(main())
