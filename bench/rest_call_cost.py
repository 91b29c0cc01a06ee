"""The server's CPU per ``POST /predict`` call, offline: no sockets, no HTTP, one thread.

``python -m bench.rest_call_cost --model data/export/highway.onnx --data data/sim-highway``
sends the bodies the REST load client would send (``SceneBank.bodies``) through what the
``/predict`` route does after reading the body: parse and validate (``PredictRequest``), the data
plane's checks, scene, forecast and tail-event bookkeeping (``DataPlane.predict``, here without the
pool: ``workers=0``), and the response JSON. Every body is sent once untimed, then all of them
``--rounds`` times; the figure is the minimum over rounds, the one least disturbed by a noisy
machine. What this leaves out (uvicorn, the ASGI middleware, the pool hand-off) is the
difference to the ``server p50`` of ``saml bench service --only rest``. ``--profile SORT`` adds a
cProfile of one more round (e.g. ``tottime``).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from pathlib import Path
from typing import Any

from bench.profile_summary import print_cprofile
from load_tests.scenes import SceneBank


class CallReplay:
    """REST bodies of ``size`` scenes through one data plane, on a private event loop."""

    def __init__(self, model: str, data: str, size: str = "typical") -> None:
        from service.dataplane import DataPlane
        from service.observability import ServiceMetrics
        from service.settings import ServiceSettings

        settings = ServiceSettings(model=model, intra_op_threads=1, http_port=0, grpc_port=0, workers=0)
        self.dataplane = DataPlane(settings, ServiceMetrics())
        self.dataplane.load()
        self.dataplane.warmup()
        self.bodies = SceneBank(data).bodies(size)
        if not self.bodies:
            raise ValueError(f"{data}: no {size!r} windows to send")
        self.loop = asyncio.new_event_loop()

    def call(self, body: bytes) -> bytes:
        from service.schemas import PredictRequest

        resp = self.loop.run_until_complete(self.dataplane.predict(lambda: PredictRequest.model_validate_json(body)))
        return resp.model_dump_json().encode()

    def round(self) -> float:
        """Every body once; ms per call."""
        t = time.perf_counter()
        for body in self.bodies:
            self.call(body)
        return 1e3 * (time.perf_counter() - t) / len(self.bodies)

    def close(self) -> None:
        self.loop.close()
        self.dataplane.close()


def measure(replay: CallReplay, rounds: int) -> dict[str, Any]:
    replay.round()  # untimed: first calls of each map fill the lane cache
    per_round = [replay.round() for _ in range(rounds)]
    return {"calls_per_round": len(replay.bodies), "ms_per_call": per_round, "min_ms_per_call": min(per_round)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="exported model (.onnx / .ts) or checkpoint")
    ap.add_argument("--data", required=True, help="shard folder of simulation windows (saml simulate --out)")
    ap.add_argument("--size", default="typical", help="scene size sent (default typical)")
    ap.add_argument("--rounds", type=int, default=5, help="timed rounds over every body (default 5)")
    ap.add_argument("--profile", metavar="SORT", help="cProfile one more round, sorted by SORT")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be positive")
    replay = CallReplay(args.model, args.data, args.size)
    try:
        figures = measure(replay, args.rounds)
        print(f"{figures['calls_per_round']} calls per round: "
              + " ".join(f"{v:.3f}" for v in figures["ms_per_call"])
              + f" ms/call; min {figures['min_ms_per_call']:.3f} ms")
        if args.json:
            Path(args.json).write_text(json.dumps(figures, indent=2))
        if args.profile:
            print_cprofile(replay.round, args.profile)
    finally:
        replay.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
