"""``saml bench model | train | service``: the parsers, with every heavy import deferred to the
command that runs, so building the ``saml`` parser stays fast and needs no training extra."""

from __future__ import annotations

import argparse
import json
import sys

from model.inference.device import DEVICES


def cmd_bench_model(args: argparse.Namespace) -> int:
    from bench.model import run_bench
    from model.inference.device import DeviceUnavailable

    try:
        run_bench(args.checkpoint, args.json, runs=args.runs, warmup=args.warmup, threads=args.threads,
                  scene=args.scene, export_dir=args.export_dir, device=args.device)
    except DeviceUnavailable as e:
        print(f"saml bench model: error: {e}", file=sys.stderr)
        return 2
    return 0


def cmd_bench_train(args: argparse.Namespace) -> int:
    from bench.train import run_ab, run_bench_train

    overrides = json.loads(args.model_config) if args.model_config else {}
    if args.ab:
        run_ab(args.data, args.profile, args.ab, args.pairs, args.batch_size, args.threads, json_out=args.json,
               model_overrides=overrides)
        return 0
    run_bench_train(args.data, args.profile, args.batch_size, args.steps, args.warmup, args.threads,
                    json_out=args.json, model_overrides=overrides, without=tuple(args.without),
                    workers=args.workers, group_by_size=args.group_by_size)
    return 0


def cmd_bench_service(args: argparse.Namespace) -> int:
    from bench.service import run_from_args

    try:
        return run_from_args(args)
    except RuntimeError as e:  # the server did not start or get ready (its log is in the message)
        print(f"saml bench service: error: {e}", file=sys.stderr)
        return 2


def _add_model(bsub: argparse._SubParsersAction) -> None:
    bm = bsub.add_parser("model", help="p50/p99 model latency per backend at batch 1, 8, 32")
    bm.add_argument("--checkpoint", default="models/highway/model.pt")
    bm.add_argument("--json", help="write the figures here")
    bm.add_argument("--runs", type=int, default=200)
    bm.add_argument("--warmup", type=int, default=30)
    bm.add_argument("--threads", type=int, default=1, help="intra-op threads per backend (default 1)")
    bm.add_argument("--scene", help="SOURCE:PATH of shards: benchmark its densest test window instead")
    bm.add_argument("--device", choices=DEVICES, default="cpu",
                    help="cuda: ONNX Runtime's CUDA provider (TensorRT's where installed), TorchScript and "
                         "eager PyTorch on the GPU (default cpu)")
    bm.add_argument("--export-dir", help="keep the exported files here and reuse them while the checkpoint "
                                         "and the code commit are the same")
    bm.set_defaults(func=cmd_bench_model)


def _add_train(bsub: argparse._SubParsersAction) -> None:
    from bench.train_args import add_arguments

    bt = bsub.add_parser("train", help="training throughput (samples/s) and per-stage step time")
    add_arguments(bt)
    bt.set_defaults(func=cmd_bench_train)


def _add_service(bsub: argparse._SubParsersAction) -> None:
    from bench.service_args import add_arguments

    bs = bsub.add_parser("service", help="REST and gRPC streaming load against a saml serve started on loopback",
                         description="Starts `saml serve` on free loopback ports, runs the open-loop REST client "
                                     "and the open-loop gRPC streaming client for a fixed time each, and prints "
                                     "the client's latency beside the server's histograms.")
    add_arguments(bs)
    bs.set_defaults(func=cmd_bench_service)


def add_bench_commands(sub: argparse._SubParsersAction) -> None:
    """``saml bench`` and its ``model``, ``train`` and ``service`` subcommands under ``sub``."""
    bench = sub.add_parser("bench", help="latency and throughput figures")
    bsub = bench.add_subparsers(dest="bench_command", required=True)
    _add_model(bsub)
    _add_train(bsub)
    _add_service(bsub)
