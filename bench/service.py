"""``saml bench service``: start ``saml serve`` on loopback (free ports, a child process), run the
open-loop REST client and then the open-loop gRPC streaming client for a fixed time each, and
print the client's latency beside the server's own (its Prometheus histograms, scraped at the
end of the warm-up and after the run) with the goals of SPEC §6.

    python -m bench.service --checkpoint models/highway/model.pt --data data/sim-highway \\
        --duration 20 --json bench.json

``--json OUT`` writes ``{"rest": {"rps", "p50_ms", "p99_ms", "errors", ...}, "grpc_stream":
{"streams", "p50_ms", "p99_ms", "errors", ...}, "planner": {"frames_per_s", "targets_per_frame",
"p50_ms", "p99_ms", "errors", ...}, "machine": ..., "server": ...}``. The planner phase is one
stream whose frames carry a dense scene (``planner`` size: 20 agents or more) and name no target,
so every vehicle of the frame is forecast, as a planner asks once per perception frame.
``--server-cpus 0 --client-cpus 1`` pins the server and this load generator to separate cores,
so a figure is the server's and not the load generator's.
``--profile-server DIR`` also samples the server with py-spy during each phase and says which
stage the busy time went to (the sampling costs the server some CPU: profile in a separate run
from the one you quote).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Awaitable, Callable

import httpx

from bench.service_args import DEFAULT_CHECKPOINT, DEFAULT_DATA, TOOLS, add_arguments
from load_tests.grpc_stream_client import StreamLoadConfig, run_stream_load
from bench.profile_summary import start_recording, summarize_raw
from load_tests.report import RunRecord, markdown_table, summarize, write_raw_csv
from load_tests.rest_client import RestLoadConfig, run_rest_load
from load_tests.scenes import SIZES, SceneBank
from load_tests.server_metrics import MetricsSnapshot, server_latency
from load_tests.server_process import REPO, ServerProcess

# SPEC §6 / issue 7: on two CPU cores; the planner's frame budget is the paper's ~21 ms (issue 14).
GOALS = {"rest": {"rate": 100.0, "p99_ms": 10.0, "errors": 0},
         "grpc_stream": {"streams": 32, "hz": 10.0, "p99_ms": 20.0, "errors": 0},
         "planner": {"hz": 10.0, "p99_ms": 21.0, "errors": 0}}


@dataclass
class BenchConfig:
    """One benchmark run (each tool runs ``duration_s``; the first ``warmup_s`` is not summarised)."""

    checkpoint: Path | None = None
    model: Path | None = None
    backend: str | None = None
    data: Path | None = None
    duration_s: float = 20.0
    warmup_s: float = 3.0
    rest_rate: float = 100.0
    rest_size: str = "typical"
    arrival: str = "uniform"
    streams: int = 32
    stream_hz: float = 10.0
    stream_size: str = "typical"
    phase: str = "staggered"
    tools: tuple[str, ...] = TOOLS
    workers: int | None = None
    intra_op_threads: int | None = None
    max_pending: int | None = None
    stream_max_backlog: int | None = None
    batch_wait_ms: float | None = None
    stream_batch_max_frames: int | None = None
    max_neighbours: int | None = None
    planner_hz: float = 10.0
    server_cpus: tuple[int, ...] | None = None
    client_cpus: tuple[int, ...] | None = None
    profile_dir: Path | None = None
    raw_dir: Path | None = None
    extra_serve_args: list[str] = field(default_factory=list)

    def model_args(self) -> list[str]:
        """The ``saml serve`` model flags.

        Raises:
            FileNotFoundError: the model file does not exist (with what to pass instead).
        """
        if self.checkpoint is not None and self.model is not None:
            raise ValueError("give --checkpoint or --model, not both")
        if self.model is not None:
            path, flag = self.model, "--model"
        else:
            path, flag = self.checkpoint or DEFAULT_CHECKPOINT, "--checkpoint"
        if not _resolve(path).is_file():
            raise FileNotFoundError(f"model file {path} not found: pass --checkpoint CKPT (a `saml train` run's "
                                    f"best.pt) or --model FILE (a `saml export` output)")
        args = [flag, str(_resolve(path))]
        if self.backend:
            args += ["--backend", self.backend]
        return args

    def data_path(self) -> Path:
        """The shard folder the scenes come from.

        Raises:
            FileNotFoundError: none given and no default folder exists.
        """
        if self.data is not None:
            if not _resolve(self.data).is_dir():
                raise FileNotFoundError(f"--data {self.data}: no such shard folder")
            return _resolve(self.data)
        for candidate in DEFAULT_DATA:
            if _resolve(candidate).is_dir():
                return _resolve(candidate)
        raise FileNotFoundError("no scene data: pass --data DIR, or create it with `saml simulate --profile highway "
                                "--scenes 200 --seed 0 --out data/sim-highway`")

    def serve_args(self) -> list[str]:
        args = self.model_args()
        threads = self.intra_op_threads
        if threads is None and self.server_cpus:
            threads = len(self.server_cpus)
        for flag, value in (("--workers", self.workers), ("--intra-op-threads", threads),
                            ("--max-pending", self.max_pending), ("--stream-max-backlog", self.stream_max_backlog),
                            ("--batch-wait-ms", self.batch_wait_ms),
                            ("--stream-batch-max-frames", self.stream_batch_max_frames),
                            ("--max-neighbours", self.max_neighbours)):
            if value is not None:
                args += [flag, str(value)]
        return [*args, "--log-level", "info", *self.extra_serve_args]


def _resolve(p: Path) -> Path:
    return p if p.is_absolute() else (Path.cwd() / p if (Path.cwd() / p).exists() else REPO / p)


# ---- one phase ----------------------------------------------------------------------------------
async def _scrape(url: str) -> MetricsSnapshot:
    async with httpx.AsyncClient(trust_env=False, timeout=10) as client:
        r = await client.get(f"{url}/metrics")
        r.raise_for_status()
        return MetricsSnapshot.parse(r.text)


async def _phase(server: ServerProcess, cfg: BenchConfig, tool: str,
                 load: Callable[[Callable[[float], None]], Awaitable[RunRecord]]) -> tuple[RunRecord, dict[str, Any]]:
    """Run ``load`` with scrapes at the end of its warm-up and after it (and py-spy over the
    measured window, if asked)."""
    started: asyncio.Future[float] = asyncio.get_running_loop().create_future()
    profiler = []

    async def after_warmup() -> MetricsSnapshot:
        start = await started
        await asyncio.sleep(max(0.0, start + cfg.warmup_s - time.perf_counter()))
        if cfg.profile_dir is not None:
            profiler.append(start_recording(server.pid, cfg.duration_s - cfg.warmup_s,
                                            cfg.profile_dir / f"{tool}.txt"))
        return await _scrape(server.http_url)

    before_task = asyncio.create_task(after_warmup())
    record = await load(lambda start: started.done() or started.set_result(start))
    before = await before_task
    after = await _scrape(server.http_url)
    transport, endpoint, ok = ("rest", "/predict", "200") if tool == "rest" else ("grpc", "StreamPredict", "OK")
    srv = server_latency(before, after, transport, endpoint, ok)
    if profiler:
        await asyncio.get_running_loop().run_in_executor(None, profiler[0].wait)
        out = cfg.profile_dir / f"{tool}.txt"
        srv["profile"] = summarize_raw(out.read_text()) if out.is_file() else {"error": profiler[0].stderr.read()}
    return record, srv


def _tool_result(tool: str, record: RunRecord, srv: dict[str, Any], cfg: BenchConfig,
                 bank: SceneBank) -> dict[str, Any]:
    s = summarize(record)
    common = {"p50_ms": s["p50_ms"], "p95_ms": s["p95_ms"], "p99_ms": s["p99_ms"], "p99.9_ms": s["p99.9_ms"],
              "max_ms": s["max_ms"], "errors": s["errors"], "errors_by_kind": s["errors_by_kind"],
              "outcomes": s["outcomes"], "client_lag_p99_ms": s["client_lag_p99_ms"], "window_s": s["window_s"],
              "server": srv}
    if tool == "rest":
        goal = GOALS["rest"]
        met = (cfg.rest_rate >= goal["rate"] and s["errors"] == 0 and s["p99_ms"] is not None
               and s["p99_ms"] <= goal["p99_ms"])
        return {"rps": s["throughput_per_s"], "offered_rps": s["offered_per_s"], **common, "size": cfg.rest_size,
                "scenes": bank.stats(cfg.rest_size).to_dict(), "arrival": cfg.arrival, "goal": {**goal, "met": met}}
    if tool == "planner":
        goal = GOALS["planner"]
        met = (cfg.planner_hz >= goal["hz"] and s["errors"] == 0 and s["p99_ms"] is not None
               and s["p99_ms"] <= goal["p99_ms"])
        return {"frames_per_s": s["throughput_per_s"], "offered_frames_per_s": s["offered_per_s"],
                "targets_per_frame": record.params["targets_per_frame"], "hz": cfg.planner_hz, **common,
                "scenes": bank.stats("planner").to_dict(), "goal": {**goal, "met": met}}
    goal = GOALS["grpc_stream"]
    met = (cfg.streams >= goal["streams"] and cfg.stream_hz >= goal["hz"] and s["errors"] == 0
           and s["p99_ms"] is not None and s["p99_ms"] <= goal["p99_ms"])
    return {"streams": cfg.streams, "hz": cfg.stream_hz, "frames_per_s": s["throughput_per_s"],
            "offered_frames_per_s": s["offered_per_s"], **common, "predicted": s.get("predicted"),
            "phase": cfg.phase, "size": cfg.stream_size, "goal": {**goal, "met": met}}


def _load(tool: str, cfg: BenchConfig, bank: SceneBank,
          server: ServerProcess) -> Callable[[Callable[[float], None]], Awaitable[RunRecord]]:
    """The load coroutine of ``tool`` (it gets the ``on_start`` callback)."""
    if tool == "rest":
        rest_cfg = RestLoadConfig(server.http_url, cfg.rest_rate, cfg.duration_s, cfg.warmup_s,
                                  arrival=cfg.arrival)  # type: ignore[arg-type]
        return lambda on_start: run_rest_load(bank.bodies(cfg.rest_size), rest_cfg, on_start=on_start)
    if tool == "planner":
        planner_cfg = StreamLoadConfig(server.grpc_target, 1, cfg.planner_hz, cfg.duration_s, cfg.warmup_s,
                                       every_target=True)
        return lambda on_start: run_stream_load(bank.windows("planner"), planner_cfg, on_start=on_start)
    stream_cfg = StreamLoadConfig(server.grpc_target, cfg.streams, cfg.stream_hz, cfg.duration_s, cfg.warmup_s,
                                  cfg.phase)  # type: ignore[arg-type]
    return lambda on_start: run_stream_load(bank.windows(cfg.stream_size), stream_cfg, on_start=on_start)


def run_bench(cfg: BenchConfig) -> dict[str, Any]:
    """Start the server, run the tools in ``cfg.tools`` one after the other, stop the server."""
    for tool in cfg.tools:
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r}; choose from {TOOLS}")
    for size in (cfg.rest_size, cfg.stream_size):
        if size not in SIZES:
            raise ValueError(f"unknown scene size {size!r}; choose one of {sorted(SIZES)}")
    cfg.model_args()  # a missing model is named first, whatever data there is
    bank = SceneBank(cfg.data_path())
    sizes = {"rest": cfg.rest_size, "grpc_stream": cfg.stream_size, "planner": "planner"}
    for tool in cfg.tools:
        bank.windows(sizes[tool])  # fails (naming the folder) before a server is started
    result: dict[str, Any] = {"machine": {"cpus": os.cpu_count(), "loadavg_before": _loadavg(),
                                          "server_cpus": cfg.server_cpus, "client_cpus": cfg.client_cpus}}
    own_cpus = os.sched_getaffinity(0)
    if cfg.client_cpus:
        os.sched_setaffinity(0, cfg.client_cpus)
    try:
        with ServerProcess(cfg.serve_args(), stop_timeout_s=60, cpus=cfg.server_cpus) as server:
            server.wait_ready()
            info = httpx.get(f"{server.http_url}/v1/model", trust_env=False, timeout=10).json()
            result["server"] = {"model": info, "pid": server.pid, "serve_args": cfg.serve_args()}
            for tool in cfg.tools:
                try:
                    record, srv = asyncio.run(_phase(server, cfg, tool, _load(tool, cfg, bank, server)))
                except Exception as e:
                    if server.proc.poll() is None:
                        raise
                    tail = "".join(server.lines[-40:])
                    raise RuntimeError(f"the server exited with code {server.proc.returncode} during the {tool} "
                                       f"phase; its log ends:\n{tail}") from e
                result[tool] = _tool_result(tool, record, srv, cfg, bank)
                if cfg.raw_dir is not None:
                    write_raw_csv(record, cfg.raw_dir / f"{tool}.csv")
            result["server"]["exit_code"] = server.stop()
    finally:
        os.sched_setaffinity(0, own_cpus)
    result["machine"]["loadavg_after"] = _loadavg()
    return result


def _loadavg() -> list[float]:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return []


# ---- output ---------------------------------------------------------------------------------------
TABLE_COLUMNS = [("tool", "tool"), ("load", "load"), ("served", "served/s"), ("p50_ms", "p50"),
                 ("p95_ms", "p95"), ("p99_ms", "p99"), ("p99.9_ms", "p99.9"), ("max_ms", "max"),
                 ("errors", "errors"), ("server_p50_ms", "server p50 (served)"),
                 ("server_p99_ms", "server p99 (served)"), ("preprocess_mean_ms", "preproc mean"),
                 ("inference_mean_ms", "network mean"),
                 ("client_lag_p99_ms", "client lag p99"), ("goal", "goal (p99, 0 errors)")]


def table(result: dict[str, Any]) -> str:
    """The client's and the server's figures (ms) side by side, one row per tool."""
    rows = []
    for tool in TOOLS:
        r = result.get(tool)
        if r is None:
            continue
        load = (f"{r['offered_rps']:.0f} req/s {r['size']}" if tool == "rest"
                else f"1 × {r['hz']:g} Hz, {r['targets_per_frame']:g} targets/frame" if tool == "planner"
                else f"{r['streams']} × {r['hz']:g} Hz {r['size']}")
        served = r["rps"] if tool == "rest" else r["frames_per_s"]
        rows.append({"tool": tool, "load": load, "served": served, **{k: r.get(k) for k in (
            "p50_ms", "p95_ms", "p99_ms", "p99.9_ms", "max_ms", "errors", "client_lag_p99_ms")},
            **{k: r["server"].get(k) for k in ("server_p50_ms", "server_p99_ms", "preprocess_mean_ms",
                                                "inference_mean_ms")},
            "goal": f"≤ {r['goal']['p99_ms']:g} ms " + ("met" if r["goal"]["met"] else "missed")})
    m = result["machine"]
    text = markdown_table(rows, TABLE_COLUMNS)
    text += (f"\n\nlatencies in ms; client = answer time - scheduled send time (open loop); server = its "
             f"saml_request_duration_seconds histogram (bucket resolution). {m['cpus']} CPUs, load average "
             f"{m['loadavg_before']} before, {m.get('loadavg_after')} after.")
    for tool in TOOLS:
        prof = result.get(tool, {}).get("server", {}).get("profile")
        if prof and "share_percent" in prof:
            text += f"\n{tool} server busy time (%): " + ", ".join(f"{k} {v}" for k, v in prof["share_percent"].items())
    return text


def config_from_args(args: argparse.Namespace) -> BenchConfig:
    return BenchConfig(
        checkpoint=args.checkpoint, model=args.model, backend=args.backend, data=args.data,
        duration_s=args.duration, warmup_s=args.warmup, rest_rate=args.rest_rate, rest_size=args.rest_size,
        arrival=args.arrival, streams=args.streams, stream_hz=args.stream_hz, stream_size=args.stream_size,
        phase=args.phase, tools=(args.only,) if args.only else TOOLS, workers=args.workers,
        intra_op_threads=args.intra_op_threads, max_pending=args.max_pending,
        stream_max_backlog=args.stream_max_backlog, batch_wait_ms=args.batch_wait_ms,
        stream_batch_max_frames=args.stream_batch_max_frames, max_neighbours=args.max_neighbours,
        planner_hz=args.planner_hz,
        server_cpus=args.server_cpus, client_cpus=args.client_cpus, profile_dir=args.profile_server,
        raw_dir=args.raw_dir)


def run_from_args(args: argparse.Namespace) -> int:
    """Run, print the table, write ``--json`` / ``--markdown``; 0 when every call was served."""
    cfg = config_from_args(args)
    result = run_bench(cfg)
    result["config"] = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}
    text = table(result)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2, default=str) + "\n")
        print(f"wrote {args.json}")
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text("# saml bench service\n\n" + text + "\n")
    return 0 if all(result[t]["errors"] == 0 for t in cfg.tools) else 1


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.service", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run_from_args(args)
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"bench service: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
