"""Soak (optional, not part of ``make test``): REST and gRPC streaming load together for N minutes
against a ``saml serve`` child process, sampling the server's resident memory; the report shows
how much it grew after the warm-up (a leak shows as a steady slope), in MiB and as a percentage of
the post-warm-up RSS, against a goal (``--max-growth-pct``, default under 5 %).

    python -m bench.soak --minutes 10 --checkpoint models/highway/model.pt --data data/sim-highway \\
        --json soak.json --markdown soak.md

The load runs in segments of ``--segment`` seconds; streams are reopened every segment (as
clients reconnect), so stream state that is not freed would also show up as growth.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.service import BenchConfig
from load_tests.grpc_stream_client import StreamLoadConfig, run_stream_load
from load_tests.report import markdown_table, summarize
from load_tests.rest_client import RestLoadConfig, run_rest_load
from load_tests.scenes import SIZES, SceneBank
from load_tests.server_process import ServerProcess, rss_bytes

MAX_MINUTES = 240.0
MAX_GROWTH_PCT = 5.0  # the goal: RSS grows less than this after the warm-up


async def _sample_rss(pid: int, every_s: float, t0: float, out: list[tuple[float, int]], stop: asyncio.Event) -> None:
    while not stop.is_set():
        try:
            out.append((time.perf_counter() - t0, rss_bytes(pid)))
        except (FileNotFoundError, ProcessLookupError):
            return
        try:
            await asyncio.wait_for(stop.wait(), every_s)
        except asyncio.TimeoutError:
            pass


def rss_growth(samples: list[tuple[float, int]], warmup_s: float,
               max_growth_pct: float = MAX_GROWTH_PCT) -> dict[str, Any]:
    """RSS at the end of the warm-up and at the end, the growth between (MiB, and percent of the
    post-warm-up RSS, with whether it is under ``max_growth_pct``), and the least-squares slope
    after the warm-up (MiB per minute)."""
    t = np.array([s[0] for s in samples], dtype=np.float64)
    mib = np.array([s[1] for s in samples], dtype=np.float64) / 2**20
    after = t >= warmup_s
    if after.sum() < 2:
        raise ValueError(f"fewer than 2 RSS samples after the {warmup_s} s warm-up; soak longer")
    ta, ma = t[after], mib[after]
    slope = float(np.polyfit(ta / 60.0, ma, 1)[0])
    growth_pct = 100.0 * float(ma[-1] - ma[0]) / float(ma[0])
    return {"samples": int(len(samples)), "rss_start_mib": round(float(mib[0]), 1),
            "rss_after_warmup_mib": round(float(ma[0]), 1), "rss_end_mib": round(float(ma[-1]), 1),
            "rss_max_mib": round(float(mib.max()), 1), "growth_after_warmup_mib": round(float(ma[-1] - ma[0]), 1),
            "growth_after_warmup_pct": round(growth_pct, 2), "max_growth_pct": max_growth_pct,
            "growth_under_limit": bool(growth_pct < max_growth_pct), "slope_mib_per_min": round(slope, 3)}


def growth_sentence(g: dict[str, Any], warmup_minutes: float) -> str:
    """The report's RSS line: growth in MiB and percent, and whether it meets the goal."""
    verdict = "under" if g["growth_under_limit"] else "NOT under"
    return (f"RSS {g['rss_after_warmup_mib']} MiB after {warmup_minutes:g} min warm-up -> {g['rss_end_mib']} MiB "
            f"at the end: growth {g['growth_after_warmup_mib']} MiB = {g['growth_after_warmup_pct']:g} % of the "
            f"post-warm-up RSS, {verdict} the {g['max_growth_pct']:g} % goal; slope {g['slope_mib_per_min']} "
            f"MiB/min (max {g['rss_max_mib']} MiB).")


async def _soak(server: ServerProcess, bank: SceneBank, args: argparse.Namespace) -> dict[str, Any]:
    total_s = args.minutes * 60.0
    segments = max(1, int(np.ceil(total_s / args.segment)))
    rss: list[tuple[float, int]] = []
    stop = asyncio.Event()
    t0 = time.perf_counter()
    sampler = asyncio.create_task(_sample_rss(server.pid, args.sample_every, t0, rss, stop))
    rows = []
    for k in range(segments):
        seg = min(args.segment, total_s - k * args.segment)
        warm = min(3.0, seg / 2)
        rest = RestLoadConfig(server.http_url, args.rest_rate, seg, warm, seed=k)
        streams = StreamLoadConfig(server.grpc_target, args.streams, args.stream_hz, seg, warm, "staggered", seed=k)
        r, g = await asyncio.gather(run_rest_load(bank.bodies(args.rest_size), rest),
                                    run_stream_load(bank.windows("typical"), streams))
        for rec in (r, g):
            s = summarize(rec)
            rows.append({"segment": k, "t_end_s": round(time.perf_counter() - t0, 1), **{
                key: s[key] for key in ("tool", "throughput_per_s", "p50_ms", "p99_ms", "max_ms", "errors",
                                    "errors_by_kind")}})
    stop.set()
    await sampler
    return {"rss": rss_growth(rss, args.warmup_minutes * 60.0, args.max_growth_pct), "segments": rows,
            "rss_samples": [(round(t, 2), b) for t, b in rss]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.soak", description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, required=True, help=f"soak length (at most {MAX_MINUTES:.0f})")
    p.add_argument("--warmup-minutes", type=float, default=1.0, help="RSS growth is measured after this")
    p.add_argument("--segment", type=float, default=60.0, help="seconds per load segment (default 60)")
    p.add_argument("--sample-every", type=float, default=5.0, help="RSS sampling period, s (default 5)")
    p.add_argument("--max-growth-pct", type=float, default=MAX_GROWTH_PCT,
                   help=f"goal: RSS growth after the warm-up under this percent of the post-warm-up RSS "
                        f"(default {MAX_GROWTH_PCT:g}); the exit status is 1 when it is not")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--checkpoint", type=Path)
    src.add_argument("--model", type=Path)
    p.add_argument("--data", type=Path)
    p.add_argument("--rest-rate", type=float, default=20.0)
    p.add_argument("--rest-size", choices=sorted(SIZES), default="typical")
    p.add_argument("--streams", type=int, default=8)
    p.add_argument("--stream-hz", type=float, default=10.0)
    p.add_argument("--intra-op-threads", type=int)
    p.add_argument("--stream-max-backlog", type=int,
                   help="frames a stream may fall behind before its oldest are refused (saml serve's flag; "
                        "default: unset, every frame answered in order)")
    p.add_argument("--json", type=Path)
    p.add_argument("--markdown", type=Path)
    args = p.parse_args(argv)
    if not 0 < args.minutes <= MAX_MINUTES:
        p.error(f"--minutes must be in (0, {MAX_MINUTES:.0f}]")
    if args.warmup_minutes >= args.minutes:
        p.error("--warmup-minutes must be shorter than --minutes")
    cfg = BenchConfig(checkpoint=args.checkpoint, model=args.model, data=args.data,
                      intra_op_threads=args.intra_op_threads, stream_max_backlog=args.stream_max_backlog)
    try:
        bank = SceneBank(cfg.data_path())
        with ServerProcess(cfg.serve_args(), stop_timeout_s=60) as server:
            server.wait_ready()
            result = asyncio.run(_soak(server, bank, args))
            result["exit_code"] = server.stop()
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"soak: error: {e}", file=sys.stderr)
        return 2
    md = (f"# Soak: {args.minutes:g} min, REST {args.rest_rate:g} req/s + {args.streams} streams × "
          f"{args.stream_hz:g} Hz\n\n{growth_sentence(result['rss'], args.warmup_minutes)}\n\n"
          + markdown_table(result["segments"], [("segment", "segment"), ("t_end_s", "t end s"), ("tool", "tool"),
                                                ("throughput_per_s", "served/s"), ("p50_ms", "p50 ms"),
                                                ("p99_ms", "p99 ms"), ("max_ms", "max ms"), ("errors", "errors"),
                                                ("errors_by_kind", "error kinds")])
          + "\n")
    print(md)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    if args.markdown:
        args.markdown.write_text(md)
    errors = sum(r["errors"] for r in result["segments"])
    return 0 if errors == 0 and result["exit_code"] == 0 and result["rss"]["growth_under_limit"] else 1


if __name__ == "__main__":
    sys.exit(main())
