"""The flags of ``saml bench service`` / ``python -m bench.service`` (no heavy imports,
so building the ``saml`` parser stays fast)."""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_CHECKPOINT = Path("models/highway/model.pt")
DEFAULT_DATA = (Path("data/sim-highway"), Path("data/sim-highway-20k"))
TOOLS = ("rest", "grpc_stream", "planner")
SIZE_NAMES = ("small", "typical", "dense", "planner")  # load_tests.scenes.SIZES
BACKENDS = ("onnx", "torchscript", "torch")


def _cpu_list(text: str) -> tuple[int, ...]:
    """``"0"``, ``"0-1"``, ``"0,2"`` -> CPU numbers."""
    cpus: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.partition("-")
            cpus += range(int(lo), int(hi or lo) + 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a CPU list like 0, 0-1 or 0,2") from None
    if not cpus:
        raise argparse.ArgumentTypeError(f"{text!r} names no CPU")
    return tuple(cpus)


def add_arguments(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--checkpoint", type=Path, help=f"training checkpoint (default {DEFAULT_CHECKPOINT})")
    src.add_argument("--model", type=Path, help="exported model (.onnx / .ts)")
    p.add_argument("--backend", choices=BACKENDS)
    p.add_argument("--data", type=Path, help="shard folder of simulation windows (default data/sim-highway, "
                                             "else data/sim-highway-20k)")
    p.add_argument("--duration", type=float, default=20.0, help="seconds per tool (default 20)")
    p.add_argument("--warmup", type=float, default=3.0, help="seconds per tool not summarised (default 3)")
    p.add_argument("--rest-rate", type=float, default=100.0, help="requests/s (default 100)")
    p.add_argument("--rest-size", choices=SIZE_NAMES, default="typical")
    p.add_argument("--arrival", choices=["uniform", "poisson"], default="uniform")
    p.add_argument("--streams", type=int, default=32)
    p.add_argument("--stream-hz", type=float, default=10.0)
    p.add_argument("--stream-size", choices=SIZE_NAMES, default="typical")
    p.add_argument("--phase", choices=["staggered", "aligned", "random"], default="staggered",
                   help="stream send phases (default staggered over one period)")
    p.add_argument("--planner-hz", type=float, default=10.0,
                   help="frames/s of the planner phase: one stream whose frames carry a dense scene and "
                        "name no target, so every vehicle is forecast (default 10)")
    p.add_argument("--only", choices=TOOLS, help="run one tool only")
    p.add_argument("--server-cpus", type=_cpu_list, metavar="LIST",
                   help="pin the server to these CPUs, e.g. 0 or 0-1 (its intra-op threads default to "
                        "their number)")
    p.add_argument("--client-cpus", type=_cpu_list, metavar="LIST", help="pin the load generator to these CPUs")
    p.add_argument("--workers", type=int, help="server inference threads (saml serve --workers)")
    p.add_argument("--intra-op-threads", type=int,
                   help="server torch/ORT threads (saml serve's default: cores // workers)")
    p.add_argument("--max-pending", type=int, help="server queue bound (saml serve --max-pending)")
    p.add_argument("--stream-max-backlog", type=int,
                   help="server: frames a stream may have waiting before the oldest is dropped "
                        "(SAML_STREAM_MAX_BACKLOG; default unbounded)")
    p.add_argument("--batch-wait-ms", type=float,
                   help="server micro-batching wait (saml serve --batch-wait-ms; needs --workers >= 2)")
    p.add_argument("--stream-batch-max-frames", type=int,
                   help="server: frames of different streams waiting at once share one inference job "
                        "(saml serve --stream-batch-max-frames)")
    p.add_argument("--max-neighbours", type=int, metavar="N",
                   help="server: neighbours each target's forecast sees (saml serve --max-neighbours)")
    p.add_argument("--profile-server", type=Path, metavar="DIR", help="py-spy the server into DIR per phase")
    p.add_argument("--raw-dir", type=Path, help="write every call of each tool as CSV here")
    p.add_argument("--json", type=Path, help="write the results here")
    p.add_argument("--markdown", type=Path, help="write the table here")
