"""The ``saml`` console script: the model's commands (``model.cli``) plus ``saml serve``.

``saml serve --checkpoint CKPT | --model FILE [--backend onnx|torchscript|torch]
[--host H] [--http-port 8000] [--grpc-port 50051] [limits, threads, ...]``; every flag has an
environment variable ``SAML_<NAME>`` (flags win).
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from pydantic import ValidationError

from model.cli import build_parser as build_model_parser
from model.export.predictor import BACKENDS

if TYPE_CHECKING:
    from service.settings import ServiceSettings

# flag dest -> ServiceSettings field (only flags given on the command line override the env)
SERVE_FLAGS: dict[str, str] = {
    "checkpoint": "checkpoint", "model": "model", "backend": "backend", "host": "host",
    "http_port": "http_port", "grpc_port": "grpc_port", "workers": "workers",
    "intra_op_threads": "intra_op_threads", "max_pending": "max_pending",
    "max_body_bytes": "max_body_bytes", "max_agents": "max_agents", "max_lanes": "max_lanes",
    "max_lane_points": "max_lane_points", "max_history_points": "max_history_points",
    "max_targets": "max_targets", "max_coordinate": "max_coordinate",
    "stream_max_agents": "stream_max_agents", "stream_evict_after": "stream_evict_after_s",
    "grace_period": "grace_period_s", "on_model_error": "on_model_error", "mc": "mc",
    "mc_samples": "mc_samples", "warmup_iterations": "warmup_iterations",
    "latency_budget": "latency_budget_s", "log_level": "log_level",
}


def add_serve_command(sub: argparse._SubParsersAction) -> None:
    sv = sub.add_parser("serve", help="run the REST and gRPC prediction service",
                        description="REST (FastAPI) and gRPC servers over one model. Flags override "
                                    "the SAML_* environment variables.")
    src = sv.add_mutually_exclusive_group()
    src.add_argument("--checkpoint", help="training checkpoint (.pt; torch backend)")
    src.add_argument("--model", help="exported model (.onnx, .ts) or checkpoint")
    sv.add_argument("--backend", choices=BACKENDS, help="default: from the file's suffix")
    sv.add_argument("--host", help="bind address (default 127.0.0.1; 0.0.0.0 in the container)")
    sv.add_argument("--http-port", type=int, help="default 8000; 0 picks a free port (logged)")
    sv.add_argument("--grpc-port", type=int, help="default 50051; 0 picks a free port (logged)")
    sv.add_argument("--workers", type=int, help="inference threads (default 1)")
    sv.add_argument("--intra-op-threads", type=int, help="torch/ORT threads (default cores // workers)")
    sv.add_argument("--max-pending", type=int, help="queued + running predictions before 503 (default 64)")
    sv.add_argument("--max-body-bytes", type=int, help="request size limit (default 8 MiB)")
    sv.add_argument("--max-agents", type=int, help="agents per request (default 256)")
    sv.add_argument("--max-lanes", type=int, help="lanes per request (default 512)")
    sv.add_argument("--max-lane-points", type=int, help="points per lane (default 1000)")
    sv.add_argument("--max-history-points", type=int, help="timestamps per agent (default 400)")
    sv.add_argument("--max-targets", type=int, help="targets per request (default 64)")
    sv.add_argument("--max-coordinate", type=float, help="|x|, |y| limit in metres (default 1e7)")
    sv.add_argument("--stream-max-agents", type=int, help="agents tracked per stream (default 128)")
    sv.add_argument("--stream-evict-after", type=float, help="seconds unseen before eviction (default 1)")
    sv.add_argument("--grace-period", type=float, help="drain seconds on SIGTERM (default 10)")
    sv.add_argument("--on-model-error", choices=["exit", "not_ready"],
                    help="missing/corrupt model: exit non-zero (default) or stay up, not ready")
    sv.add_argument("--mc", action=argparse.BooleanOptionalAction, default=None,
                    help="Monte-Carlo Tail-Index std by default (requests may override)")
    sv.add_argument("--mc-samples", type=int, help="Monte-Carlo samples (default: the checkpoint's)")
    sv.add_argument("--warmup-iterations", type=int, help="warm-up passes before ready (default 3)")
    sv.add_argument("--latency-budget", type=float, help="seconds; slower requests count as budget misses")
    sv.add_argument("--log-level", choices=["critical", "error", "warning", "info", "debug"])
    sv.set_defaults(func=cmd_serve)


def serve_settings(args: argparse.Namespace) -> "ServiceSettings":
    """``ServiceSettings`` from the environment, overridden by the flags that were given."""
    from service.settings import ServiceSettings

    overrides = {field: getattr(args, dest) for dest, field in SERVE_FLAGS.items()
                 if getattr(args, dest, None) is not None}
    # a model file named on the command line replaces one named in the environment
    if "model" in overrides:
        overrides["checkpoint"] = None
    elif "checkpoint" in overrides:
        overrides["model"] = None
    return ServiceSettings(**overrides)


def cmd_serve(args: argparse.Namespace) -> int:
    try:
        settings = serve_settings(args)
    except ValidationError as e:
        for err in e.errors(include_url=False):
            where = ".".join(str(p) for p in err["loc"]) or "settings"
            print(f"saml serve: error: {where}: {err['msg']}", file=sys.stderr)
        return 2
    from service.server import run

    return run(settings)


def build_parser() -> argparse.ArgumentParser:
    """``model.cli.build_parser()`` plus ``serve``."""
    parser = build_model_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    add_serve_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"saml {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
