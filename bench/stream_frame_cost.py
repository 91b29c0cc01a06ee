"""The server's CPU per stream frame, offline: no sockets, no event loop, one thread.

``python -m bench.stream_frame_cost --model data/export/highway.onnx --data data/sim-highway [--batch N]``
(``--streams 1 --size planner --every-target``: a planner's frames, every vehicle a target)
replays the frames the gRPC stream client would send (``StreamScript``, encoded as
``saml.v1.Frame``) through what ``StreamPredict`` does with each one: parse the bytes, ingest and
forecast (``process_frame``, over a real ``DataPlane``), build and encode the ``FrameResult``.
Every stream first fills its history; then the frames are timed in blocks (one block = one frame
of every stream, ``--block`` times), and the minimum block is the figure least disturbed by a
noisy machine. ``--profile SORT`` adds a cProfile of one more block (e.g. ``cumulative``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from load_tests.grpc_stream_client import _proto, frame_message
from bench.profile_summary import print_cprofile
from load_tests.scenes import SceneBank, StreamScript


class FrameReplay:
    """``streams`` streams of encoded frames through one data plane."""

    def __init__(self, model: str, data: str, streams: int = 32, hz: float = 10.0, timed_frames: int = 50,
                 size: str = "typical", every_target: bool = False, max_neighbours: int | None = None) -> None:
        pb, _ = _proto()  # generated first where the checkout has no stubs yet
        from service.dataplane import DataPlane
        from service.grpc_server import lenient_parser
        from service.observability import ServiceMetrics
        from service.settings import ServiceSettings
        from service.streaming import StreamState

        settings = ServiceSettings(model=model, intra_op_threads=1, http_port=0, grpc_port=0,
                                   max_neighbours=max_neighbours)
        self.dataplane = DataPlane(settings, ServiceMetrics())
        self.dataplane.load()
        self.dataplane.warmup()
        scenes = SceneBank(data).windows(size)
        if not scenes:
            raise ValueError(f"{data}: no {size!r} windows to replay")
        scripts = [StreamScript(scenes[i % len(scenes)], hz, every_target=every_target) for i in range(streams)]
        self.history_frames = max(s.history_frames(self.dataplane.profile) for s in scripts)
        self.frames = [[frame_message(s.frame(k)).SerializeToString()
                        for k in range(self.history_frames + timed_frames)] for s in scripts]
        self.states = [StreamState(self.dataplane.profile, settings) for _ in range(streams)]
        self.parse = lenient_parser(pb.Frame)
        self.targets_forecast = 0

    def run(self, first: int, last: int, batch: int = 1) -> int:
        """Frames ``first..last-1`` of every stream, ``batch`` streams' frames of one moment per
        ``process_frames`` call (1: one frame a call, as ``process_frame``); returns how many
        were answered with forecasts."""
        from service.grpc_server import frame_result_message, parse_frame
        from service.streaming import FrameJob, process_frames

        forecast = 0
        streams = list(zip(self.states, self.frames))
        for k in range(first, last):
            for g in range(0, len(streams), batch):
                jobs = []
                for state, frames in streams[g:g + batch]:
                    msg = self.parse(frames[k])
                    jobs.append(FrameJob(state, lambda msg=msg, state=state: parse_frame(msg, state),
                                         msg.frame_id, msg.timestamp))
                for answer in process_frames(jobs, self.dataplane):
                    frame_result_message(answer, None).SerializeToString()
                    forecast += bool(answer.predictions)
                    self.targets_forecast += len(answer.predictions)
        return forecast

    def close(self) -> None:
        self.dataplane.close()


def measure(replay: FrameReplay, block: int, blocks: int, batch: int = 1) -> dict[str, Any]:
    """ms per frame of each timed block, after every stream's history is full."""
    start = replay.history_frames
    replay.run(0, start)
    replay.targets_forecast = 0
    per_block, forecast = [], 0
    for b in range(blocks):
        k = start + b * block
        t = time.perf_counter()
        forecast += replay.run(k, k + block, batch)
        per_block.append(1e3 * (time.perf_counter() - t) / (block * len(replay.states)))
    return {"streams": len(replay.states), "frames_per_call": batch, "frames_per_block": block * len(replay.states),
            "ms_per_frame": per_block, "min_ms_per_frame": min(per_block),
            "forecast_share": forecast / (blocks * block * len(replay.states)),
            "targets_per_frame": replay.targets_forecast / (blocks * block * len(replay.states))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="exported model (.onnx / .ts) or checkpoint")
    ap.add_argument("--data", required=True, help="shard folder of simulation windows (saml simulate --out)")
    ap.add_argument("--streams", type=int, default=32)
    ap.add_argument("--hz", type=float, default=10.0)
    ap.add_argument("--size", default="typical", help="window size replayed (default typical)")
    ap.add_argument("--every-target", action="store_true",
                    help="frames name no target, so every vehicle is forecast (a planner's frame)")
    ap.add_argument("--block", type=int, default=10, help="frames per stream in a timed block (default 10)")
    ap.add_argument("--blocks", type=int, default=5)
    ap.add_argument("--batch", type=int, default=1,
                    help="frames of that many streams per process_frames call, one forward (default 1: "
                         "one frame a call)")
    ap.add_argument("--max-neighbours", type=int, metavar="N",
                    help="neighbours each target sees (saml serve --max-neighbours; default the profile's)")
    ap.add_argument("--profile", metavar="SORT", help="cProfile one more block, sorted by SORT")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    if args.streams < 1 or args.block < 1 or args.blocks < 1 or args.batch < 1:
        ap.error("--streams, --block, --blocks and --batch must be positive")
    replay = FrameReplay(args.model, args.data, args.streams, args.hz,
                         timed_frames=args.block * (args.blocks + (1 if args.profile else 0)), size=args.size,
                         every_target=args.every_target, max_neighbours=args.max_neighbours)
    try:
        figures = measure(replay, args.block, args.blocks, args.batch)
        print(f"{figures['frames_per_block']} frames per block: "
              + " ".join(f"{v:.3f}" for v in figures["ms_per_frame"])
              + f" ms/frame; min {figures['min_ms_per_frame']:.3f} ms "
              f"({100 * figures['forecast_share']:.0f} % of the frames forecast, "
              f"{figures['targets_per_frame']:.1f} targets a frame)")
        if args.json:
            Path(args.json).write_text(json.dumps(figures, indent=2))
        if args.profile:
            k = replay.history_frames + args.block * args.blocks
            print_cprofile(lambda: replay.run(k, k + args.block, args.batch), args.profile)
    finally:
        replay.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
