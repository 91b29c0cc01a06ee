"""Open-loop REST load: ``POST /predict`` at a fixed rate for a fixed time (asyncio + httpx).

Send times are fixed before the run (``i / rate``, or Poisson arrivals with a seed) and each
request goes out at its time whatever the earlier ones are doing, on as many connections as
needed (up to ``max_connections``). Latency is ``answer time - scheduled send time``.

    python -m load_tests.rest_client --url http://127.0.0.1:8000 --data data/sim-highway \\
        --rate 100 --duration 20 --size typical --json rest.json
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from dataclasses import asdict, dataclass
from typing import Callable, Literal

import httpx
import numpy as np

from load_tests.loopback import require_loopback_url
from load_tests.report import RunRecord, emit, summarize


@dataclass(frozen=True)
class RestLoadConfig:
    """One open-loop REST run (bounded: ``rate * duration_s`` requests, each ``timeout_s``)."""

    url: str
    rate: float = 100.0
    duration_s: float = 20.0
    warmup_s: float = 3.0
    timeout_s: float = 5.0
    max_connections: int = 256
    arrival: Literal["uniform", "poisson"] = "uniform"
    seed: int = 0

    def __post_init__(self) -> None:
        require_loopback_url(self.url)
        if self.rate <= 0 or self.duration_s <= 0:
            raise ValueError(f"rate ({self.rate}) and duration_s ({self.duration_s}) must be positive")
        if self.arrival not in ("uniform", "poisson"):
            raise ValueError(f"arrival must be uniform or poisson, got {self.arrival!r}")

    def schedule(self) -> np.ndarray:
        """``[N]`` send times in seconds from the start, all before ``duration_s``."""
        n = int(np.floor(self.rate * self.duration_s + 1e-9))
        if self.arrival == "uniform":
            return np.arange(n) / self.rate
        gaps = np.random.default_rng(self.seed).exponential(1.0 / self.rate, size=2 * n + 16)
        times = np.concatenate([[0.0], np.cumsum(gaps)])
        return times[times < self.duration_s]


async def run_rest_load(bodies: list[bytes], cfg: RestLoadConfig, path: str = "/predict",
                        on_start: Callable[[float], None] | None = None) -> RunRecord:
    """Send ``bodies`` (cycled in order) on ``cfg``'s schedule; one record entry per request.
    ``on_start`` gets the schedule's zero (``time.perf_counter`` seconds)."""
    if not bodies:
        raise ValueError("no request bodies to send")
    schedule = cfg.schedule()
    n = len(schedule)
    send_lag = np.full(n, np.nan)
    latency = np.full(n, np.nan)
    outcome = np.array(["no_answer"] * n, dtype=object)
    limits = httpx.Limits(max_connections=cfg.max_connections, max_keepalive_connections=cfg.max_connections)
    headers = {"content-type": "application/json"}
    async with httpx.AsyncClient(base_url=cfg.url, limits=limits, timeout=cfg.timeout_s, trust_env=False) as client:
        await _prime(client, cfg.timeout_s)
        start = time.perf_counter() + 0.05
        if on_start is not None:
            on_start(start)

        async def one(i: int) -> None:
            due = start + schedule[i]
            send_lag[i] = time.perf_counter() - due
            try:
                r = await client.post(path, content=bodies[i % len(bodies)], headers=headers)
                await r.aread()
                outcome[i] = "ok" if r.status_code == 200 else f"http_{r.status_code}"
            except httpx.TimeoutException:
                outcome[i] = "timeout"
            except httpx.HTTPError as e:
                outcome[i] = f"transport_{type(e).__name__}"
            latency[i] = time.perf_counter() - due

        tasks = []
        for i in range(n):
            delay = start + schedule[i] - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)
            tasks.append(asyncio.create_task(one(i)))
        await asyncio.wait(tasks, timeout=cfg.timeout_s + 5.0)
        for t in tasks:
            t.cancel()
    unanswered = outcome == "no_answer"
    latency[unanswered] = np.nan
    return RunRecord("rest", schedule, send_lag, latency, outcome.astype(str), np.full(n, -1),
                     cfg.duration_s, cfg.warmup_s,
                     params={"rate": cfg.rate, "arrival": cfg.arrival, "requests": n})


async def _prime(client: httpx.AsyncClient, timeout_s: float) -> None:
    """One unrecorded ``GET /healthz`` before the schedule starts: httpx imports its async backend
    and opens its first connection on the first call, which blocks the event loop (measured up to
    0.4 s on a cold CI machine) and would show as send lag on the first requests. Its outcome is
    ignored: a server that is down shows in the recorded requests."""
    try:
        await client.get("/healthz", timeout=min(timeout_s, 2.0))
    except httpx.HTTPError:
        pass


def main(argv: list[str] | None = None) -> int:
    from load_tests.scenes import SIZES, SceneBank

    p = argparse.ArgumentParser(prog="python -m load_tests.rest_client", description=__doc__.split("\n\n")[0])
    p.add_argument("--url", default="http://127.0.0.1:8000")
    p.add_argument("--data", required=True, help="shard folder of simulation windows (saml simulate --out)")
    p.add_argument("--size", choices=sorted(SIZES), default="typical")
    p.add_argument("--rate", type=float, default=100.0, help="requests per second (default 100)")
    p.add_argument("--duration", type=float, default=20.0, help="seconds of load (default 20)")
    p.add_argument("--warmup", type=float, default=3.0, help="seconds not summarised (default 3)")
    p.add_argument("--arrival", choices=["uniform", "poisson"], default="uniform")
    p.add_argument("--json", help="write the summary here")
    p.add_argument("--raw", help="write every request (CSV) here")
    args = p.parse_args(argv)
    cfg = RestLoadConfig(args.url, args.rate, args.duration, args.warmup, arrival=args.arrival)
    record = asyncio.run(run_rest_load(SceneBank(args.data).bodies(args.size), cfg))
    summary = {**summarize(record), "size": args.size, "config": asdict(cfg)}
    return emit(record, summary, args.json, args.raw)


if __name__ == "__main__":
    sys.exit(main())
