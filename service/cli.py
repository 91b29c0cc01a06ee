"""The ``saml`` console script: the model's commands (``model.cli``) plus ``saml serve``.

``saml serve --checkpoint CKPT | --model FILE [--backend onnx|torchscript|torch]
[--host H] [--http-port 8000] [--grpc-port 50051] [--tls-cert F --tls-key F [--tls-client-ca F]]
[--auth-token-file F] [--rate-limit RPS [--rate-burst N]] [limits, threads, ...]``; every flag has an
environment variable ``SAML_<NAME>`` (flags win).

``saml bench model | train | service``: the ``bench`` package's benchmarks (``bench.cli``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import ValidationError

from model.cli import build_parser as build_model_parser
from model.cli import run as run_cli
from model.inference.device import DEVICES
from model.inference.predictor import BACKENDS

if TYPE_CHECKING:
    from service.settings import ServiceSettings

# flag dest -> ServiceSettings field (only flags given on the command line override the env)
SERVE_FLAGS: dict[str, str] = {
    "checkpoint": "checkpoint", "model": "model", "backend": "backend", "export_cache": "export_cache",
    "host": "host",
    "http_port": "http_port", "grpc_port": "grpc_port", "workers": "workers", "processes": "processes", "device": "device", "batch_wait_ms": "batch_wait_ms", "batch_max_targets": "batch_max_targets",
    "intra_op_threads": "intra_op_threads", "max_pending": "max_pending", "retry_after": "retry_after_s",
    "max_body_bytes": "max_body_bytes", "max_agents": "max_agents", "max_lanes": "max_lanes",
    "max_lane_points": "max_lane_points", "max_history_points": "max_history_points",
    "max_targets": "max_targets", "max_coordinate": "max_coordinate",
    "max_speed": "max_speed", "stream_max_agents": "stream_max_agents",
    "stream_evict_after": "stream_evict_after_s", "stream_max_backlog": "stream_max_backlog",
    "stream_batch_max_frames": "stream_batch_max_frames",
    "grace_period": "grace_period_s", "on_model_error": "on_model_error", "mc": "mc",
    "mc_samples": "mc_samples", "max_neighbours": "max_neighbours", "warmup_iterations": "warmup_iterations",
    "latency_budget": "latency_budget_s", "log_level": "log_level",
}

# The hostile-client limits (issue 11): flag, type, ServiceSettings field; the help text and the
# default come from the field itself.
LIMIT_FLAGS: tuple[tuple[str, type, str], ...] = (
    ("--max-total-history-points", int, "max_total_history_points"),
    ("--max-total-lane-points", int, "max_total_lane_points"),
    ("--max-timestamp", float, "max_timestamp_s"),
    ("--request-timeout", float, "request_timeout_s"),
    ("--lane-crop-radius", float, "lane_crop_radius_m"),
    ("--max-lane-length", float, "max_lane_length_m"),
    ("--max-lane-segments", int, "max_lane_segments"),
    ("--lane-cache-bytes", int, "lane_cache_bytes"),
    ("--http-header-timeout", float, "http_header_timeout_s"),
    ("--http-body-timeout", float, "http_body_timeout_s"),
    ("--http-keepalive-timeout", float, "http_keepalive_timeout_s"),
    ("--http-max-connections", int, "http_max_connections"),
    ("--max-buffered-body-bytes", int, "max_buffered_body_bytes"),
    ("--grpc-max-concurrent-streams", int, "grpc_max_concurrent_streams"),
    ("--grpc-max-streams", int, "grpc_max_streams"),
    ("--grpc-max-streams-per-peer", int, "grpc_max_streams_per_peer"),
    ("--grpc-keepalive-time", float, "grpc_keepalive_time_s"),
    ("--grpc-keepalive-timeout", float, "grpc_keepalive_timeout_s"),
    ("--grpc-max-connection-idle", float, "grpc_max_connection_idle_s"),
    ("--grpc-max-connection-age", float, "grpc_max_connection_age_s"),
    ("--grpc-max-connection-age-grace", float, "grpc_max_connection_age_grace_s"),
    ("--stream-idle-timeout", float, "stream_idle_timeout_s"),
)
# TLS, tokens and rate limits (issue 15), the same way: help and default from the field.
SECURITY_FLAGS: tuple[tuple[str, type, str], ...] = (
    ("--tls-cert", Path, "tls_cert"),
    ("--tls-key", Path, "tls_key"),
    ("--tls-client-ca", Path, "tls_client_ca"),
    ("--auth-token-file", Path, "auth_token_file"),
    ("--rate-limit", float, "rate_limit"),
    ("--rate-burst", int, "rate_burst"),
    ("--metrics-open", bool, "metrics_open"),
    ("--docs", bool, "docs"),
)
# The browser views and the tail-event explorer (issue 16).
VIEW_FLAGS: tuple[tuple[str, type, str], ...] = (
    ("--viz", bool, "viz"),
    ("--grafana-url", str, "grafana_url"),
    ("--tail-events-capacity", int, "tail_events_capacity"),
    ("--tail-events-top-categories", int, "tail_events_top_categories"),
)
FIELD_FLAGS = LIMIT_FLAGS + SECURITY_FLAGS + VIEW_FLAGS
SERVE_FLAGS.update({flag[2:].replace("-", "_"): field for flag, _, field in FIELD_FLAGS})


def add_limit_flags(sv: argparse.ArgumentParser) -> None:
    """``FIELD_FLAGS``, each with its setting's description and default as help."""
    from service.settings import ServiceSettings

    for flag, kind, field in FIELD_FLAGS:
        info = ServiceSettings.model_fields[field]
        help_text = f"{info.description} (default {info.default}; SAML_{field.upper()})"
        if kind is bool:
            sv.add_argument(flag, action=argparse.BooleanOptionalAction, default=None, help=help_text)
        else:
            sv.add_argument(flag, type=kind, help=help_text)


def add_serve_command(sub: argparse._SubParsersAction) -> None:
    sv = sub.add_parser("serve", help="run the REST and gRPC prediction service",
                        description="REST (FastAPI) and gRPC servers over one model. Flags override "
                                    "the SAML_* environment variables.")
    src = sv.add_mutually_exclusive_group()
    src.add_argument("--checkpoint", help="training checkpoint (.pt; torch backend)")
    src.add_argument("--model", help="exported model (.onnx, .ts) or checkpoint")
    sv.add_argument("--backend", choices=BACKENDS,
                    help="default: from the file's suffix; onnx or torchscript with a checkpoint "
                         "exports it once into --export-cache and serves the export")
    sv.add_argument("--export-cache", type=Path,
                    help="folder of the exports of checkpoints (default ~/.cache/saml/exports; "
                         "SAML_EXPORT_CACHE)")
    sv.add_argument("--host", help="bind address (default 127.0.0.1; 0.0.0.0 in the container)")
    sv.add_argument("--http-port", type=int, help="default 8000; 0 picks a free port (logged)")
    sv.add_argument("--grpc-port", type=int, help="default 50051; 0 picks a free port (logged)")
    sv.add_argument("--workers", type=int, help="inference threads (default 1); 0: on the event loop's "
                                                  "thread, no hand-off (one core)")
    sv.add_argument("--device", choices=DEVICES,
                    help="where the model runs (default cpu); cuda: ONNX Runtime's CUDA provider, TensorRT's "
                         "where installed, or TorchScript / eager PyTorch on the GPU")
    sv.add_argument("--processes", type=int,
                    help="server processes sharing both ports (SO_REUSEPORT; a port 0 is chosen once "
                         "for all), each with its own --workers; crashed ones are restarted and /metrics "
                         "sums them (default 1)")
    sv.add_argument("--intra-op-threads", type=int, help="torch/ORT threads (default cores // (workers x processes))")
    sv.add_argument("--batch-wait-ms", type=float,
                    help="micro-batching: calls reaching the forward within this many ms share it "
                         "(default 0: off; needs --workers >= 2)")
    sv.add_argument("--batch-max-targets", type=int, help="targets of one shared forward at most (default 64)")
    sv.add_argument("--max-pending", type=int, help="queued + running predictions before 503 (default 64)")
    sv.add_argument("--retry-after", type=int, help="seconds a refused call is told to wait: REST Retry-After, "
                                                    "gRPC retry-after metadata (default 1)")
    sv.add_argument("--max-body-bytes", type=int, help="request size limit (default: the largest request the other "
                                                       "limits allow, 9.7 MiB with the defaults)")
    sv.add_argument("--max-agents", type=int, help="agents per request (default 256)")
    sv.add_argument("--max-lanes", type=int, help="lanes per request (default 512)")
    sv.add_argument("--max-lane-points", type=int, help="points per lane (default 1000)")
    sv.add_argument("--max-history-points", type=int, help="timestamps per agent (default 400)")
    sv.add_argument("--max-targets", type=int, help="targets per request (default 64)")
    sv.add_argument("--max-coordinate", type=float, help="|x|, |y| limit in metres (default 1e7)")
    sv.add_argument("--max-speed", type=float, help="|vx|, |vy| limit in m/s (default 200)")
    sv.add_argument("--stream-max-agents", type=int, help="agents tracked per stream (default 128)")
    sv.add_argument("--stream-evict-after", type=float, help="seconds unseen before eviction (default 1)")
    sv.add_argument("--stream-max-backlog", type=int,
                    help="frames of one stream that may wait; past it the oldest is answered RESOURCE_EXHAUSTED "
                         "unprocessed (default unset: all frames are answered in order; live 10 Hz feeds: 2)")
    sv.add_argument("--stream-batch-max-frames", type=int,
                    help="frames of different streams waiting at the same moment go to the inference pool as "
                         "one job of at most this many, sharing forwards (default 32; 1: one frame a job)")
    sv.add_argument("--grace-period", type=float, help="drain seconds on SIGTERM (default 10)")
    sv.add_argument("--on-model-error", choices=["exit", "not_ready"],
                    help="missing/corrupt model: exit non-zero (default) or stay up, not ready")
    sv.add_argument("--mc", action=argparse.BooleanOptionalAction, default=None,
                    help="Monte-Carlo Tail-Index std by default (requests may override)")
    sv.add_argument("--mc-samples", type=int, help="Monte-Carlo samples (default: the checkpoint's)")
    sv.add_argument("--max-neighbours", type=int, metavar="N",
                    help="neighbours each target's forecast sees, nearest first (default: the model "
                         "profile's); fewer makes a planner's frame of many targets faster")
    sv.add_argument("--warmup-iterations", type=int, help="warm-up passes before ready (default 3)")
    sv.add_argument("--latency-budget", type=float, help="seconds; slower requests count as budget misses")
    sv.add_argument("--log-level", choices=["critical", "error", "warning", "info", "debug"])
    add_limit_flags(sv)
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
    from service.security import AccessPolicy, TokenFileError

    try:
        AccessPolicy.from_settings(settings)
    except TokenFileError as e:
        print(f"saml serve: error: {e}", file=sys.stderr)
        return 2
    try:
        settings = with_exported_checkpoint(settings)
    except Exception as e:  # noqa: BLE001 - the export's own message says what is wrong
        print(f"saml serve: error: cannot export {settings.model_path()}: {e}", file=sys.stderr)
        return 2
    if settings.processes > 1:
        from service.supervisor import run_processes

        return run_processes(settings)
    from service.server import run

    return run(settings)


def with_exported_checkpoint(settings: "ServiceSettings") -> "ServiceSettings":
    """``settings`` serving the cached export of its checkpoint when the backend asked for is
    onnx or torchscript (exported now if the cache has none; see ``model.export.cache``)."""
    path = settings.model_path()
    if path is None or path.suffix != ".pt" or settings.backend in (None, "torch") or not path.is_file():
        return settings
    from model.export.cache import cached_export

    exported, fresh = cached_export(path, settings.backend, settings.export_cache)
    print(f"saml serve: {'exported' if fresh else 'cached export of'} {path} -> {exported}",
          file=sys.stderr)
    return settings.model_copy(update={"model": exported, "checkpoint": None})


def _add_bench_commands(sub: argparse._SubParsersAction) -> None:
    """``saml bench ...`` from the ``bench`` package, where it is installed (a source checkout,
    ``pip install -e .``); the serving image has no benchmarks, and says so."""
    try:
        from bench.cli import add_bench_commands
    except ImportError:
        bench = sub.add_parser("bench", help="latency and throughput figures (needs a source checkout)")
        bench.add_argument("arguments", nargs=argparse.REMAINDER)
        bench.set_defaults(func=_bench_missing)
        return
    add_bench_commands(sub)


def _bench_missing(args: argparse.Namespace) -> int:
    print("saml bench: error: the bench package is not installed here (the serving image has no "
          "benchmarks); run it from a source checkout after `pip install -e .`", file=sys.stderr)
    return 2


def build_parser() -> argparse.ArgumentParser:
    """``model.cli.build_parser()`` plus ``serve`` and ``bench``."""
    parser = build_model_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    add_serve_command(sub)
    _add_bench_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
