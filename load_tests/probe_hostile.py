"""Hostile-client probe of ``saml serve`` (issue 11): what one small request, a few slow
connections or an abandoned stream cost the server.

Starts ``saml serve`` on free loopback ports (a child process, so its RSS is its own), runs each
probe with a bounded number of requests and a bounded wait, and prints one row per probe:
status codes, seconds, the server's RSS growth and the load average (``os.getloadavg``) when
the row was taken. Loopback only; every probe ends after its own timeout.

    python -m load_tests.probe_hostile --model out/hostile/highway.onnx \\
        --json out/hostile/probe.json --markdown out/hostile/probe.md

The findings (issue 11): 1 lane-length bomb, 2 parsing before limits, 3 no timeouts or connection
caps, 4 client hang-ups counted as server errors, 5 loose edges; ``latency`` is the benchmark
figure: a valid request's latency while 50 slow clients and 4 huge bodies hit the server,
against its unloaded p99.

``--skip-diagonal-bomb`` leaves out the (9e6, 9e6) -> (-9e6, -9e6) lane (on an unhardened server
it took 52.8 s and 16 GB in the issue's run); ``--lane-lengths`` picks the straight-lane sizes.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import re
import socket
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Awaitable, Callable

import grpc
import httpx
import numpy as np

from load_tests.grpc_stream_client import CHANNEL_OPTIONS, _proto
from load_tests.server_process import REPO, ServerProcess, rss_bytes

EXAMPLE = REPO / "examples" / "predict_highway.json"
MIB = 1024 * 1024


# ---- records ------------------------------------------------------------------------------------
@dataclass
class Row:
    """One probe's outcome."""

    finding: str
    probe: str
    result: str
    seconds: float | None = None
    rss_growth_mb: float | None = None
    load_average: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def load_average() -> str:
    """The 1/5/15-minute load averages, as ``uptime`` prints them."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


@dataclass
class ProbeContext:
    """The server under probe and the rows collected so far."""

    server: ServerProcess
    rows: list[Row] = field(default_factory=list)

    @property
    def host_port(self) -> tuple[str, int]:
        assert self.server.http_port is not None
        return "127.0.0.1", self.server.http_port

    def rss_mb(self) -> float:
        return rss_bytes(self.server.pid) / MIB

    def add(self, row: Row) -> None:
        row.load_average = load_average()
        self.rows.append(row)
        growth = "" if row.rss_growth_mb is None else f", RSS +{row.rss_growth_mb:.0f} MB"
        secs = "" if row.seconds is None else f", {row.seconds:.3f} s"
        print(f"[{row.finding}] {row.probe}: {row.result}{secs}{growth} (load {row.load_average})", flush=True)


# ---- request builders -----------------------------------------------------------------------------
def valid_request() -> dict[str, Any]:
    """``examples/predict_highway.json``: two vehicles, 3 s at 10 Hz, two lanes."""
    return json.loads(EXAMPLE.read_text())


def with_lanes(lanes: list[list[list[float]]]) -> dict[str, Any]:
    """The valid request with its lanes replaced by ``lanes`` (lists of points)."""
    req = valid_request()
    req["lanes"] = [{"id": f"bomb{i}", "points": pts} for i, pts in enumerate(lanes)]
    return req


def straight_lane(length_m: float) -> list[list[float]]:
    """Two points, ``length_m`` apart along y = 0, centred on the target."""
    return [[-length_m / 2, 0.0], [length_m / 2, 0.0]]


DIAGONAL_BOMB = [[9e6, 9e6], [-9e6, -9e6]]


def minimal_agents_body(count: int) -> bytes:
    """``count`` one-point agents (each a minimal valid agent), as JSON bytes."""
    agents = ",".join(f'{{"id":"{i}","type":"vehicle","t":[0],"x":[0],"y":[0]}}' for i in range(count))
    return f'{{"agents":[{agents}]}}'.encode()


def shifted_times(offset_s: float, step_s: float) -> dict[str, Any]:
    """The valid request with every agent's history at ``offset_s + k * step_s``, 3 points."""
    req = valid_request()
    for a in req["agents"]:
        n = 3
        a["t"] = [offset_s + k * step_s for k in range(n)]
        a["x"], a["y"] = a["x"][:n], a["y"][:n]
        for key in ("vx", "vy", "heading"):
            a.pop(key, None)
    return req


# ---- raw HTTP --------------------------------------------------------------------------------------
def request_head(content_length: int, content_type: str = "application/json") -> bytes:
    return (f"POST /predict HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: {content_type}\r\n"
            f"Content-Length: {content_length}\r\n\r\n").encode()


async def open_raw(host: str, port: int, first_bytes: bytes = b"") -> tuple[asyncio.StreamReader,
                                                                          asyncio.StreamWriter, float] | None:
    """A TCP connection with ``first_bytes`` sent, and when it opened; None when it could not be
    opened."""
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection(host, port), 10)
        opened = time.monotonic()
        if first_bytes:
            writer.write(first_bytes)
            await asyncio.wait_for(writer.drain(), 30)
        return reader, writer, opened
    except (OSError, asyncio.TimeoutError):
        return None


@dataclass
class Closed:
    """How the server ended one held connection: seconds after it opened (None: still open at
    the end of the wait) and the status it answered first (None: closed without a word)."""

    seconds: float | None
    status: str | None


async def watch_connection(reader: asyncio.StreamReader, opened: float, limit_s: float) -> Closed:
    """Read what the server sends until it closes the connection, at most ``limit_s`` after
    ``opened``."""
    data = b""

    async def drain() -> float:
        nonlocal data
        try:
            while chunk := await reader.read(65536):
                data += chunk[:64] if len(data) < 64 else b""
        except (ConnectionError, OSError):
            pass
        return time.monotonic() - opened
    try:
        seconds: float | None = await asyncio.wait_for(drain(), max(limit_s - (time.monotonic() - opened), 0.01))
    except asyncio.TimeoutError:
        seconds = None
    status = data.split(b" ", 2)[1].decode() if data.startswith(b"HTTP/1.1 ") else None
    return Closed(seconds, status)


async def hold_connections(ctx: ProbeContext, count: int, first_bytes: bytes, hold_s: float
                           ) -> tuple[int, list[Closed], float]:
    """Open ``count`` connections each sending ``first_bytes`` and then nothing; returns (not
    opened at all, how each opened one ended, RSS growth MB half a second after they opened)."""
    host, port = ctx.host_port
    rss0 = ctx.rss_mb()
    conns = await asyncio.gather(*(open_raw(host, port, first_bytes) for _ in range(count)))
    opened = [c for c in conns if c is not None]
    watchers = [asyncio.create_task(watch_connection(r, t, hold_s)) for r, _, t in opened]
    await asyncio.sleep(0.5)
    peak = ctx.rss_mb() - rss0
    closes = await asyncio.gather(*watchers)
    for _, w, _ in opened:
        w.close()
    return count - len(opened), list(closes), peak


AT_ONCE_S = 0.5  # a connection closed this soon after opening, without an answer, was refused


def close_figures(not_opened: int, closes: list[Closed]) -> dict[str, Any]:
    """Refused (not opened, answered 503, or closed within ``AT_ONCE_S`` without an answer),
    closed later by the server (by a timeout), still open; the latest and median close."""
    def was_refused(c: Closed) -> bool:
        return c.status == "503" or (c.status is None and c.seconds is not None and c.seconds < AT_ONCE_S)
    refused = [c for c in closes if was_refused(c)]
    later = [c for c in closes if not was_refused(c) and c.seconds is not None]
    seconds = [c.seconds for c in closes if c.seconds is not None]
    return {"refused": not_opened + len(refused), "closed_later": len(later),
            "still_open": sum(c.seconds is None for c in closes), "max_close_s": max(seconds) if seconds else None,
            "median_close_s": float(np.median([c.seconds for c in later])) if later else None,
            "statuses": _count([c.status for c in closes])}


def describe_closes(not_opened: int, closes: list[Closed], hold_s: float) -> tuple[str, float | None]:
    f = close_figures(not_opened, closes)
    later = (f"{f['closed_later']} closed by the server after {f['median_close_s']:.1f} s (median)"
             if f["closed_later"] else "0 closed later")
    statuses = ", ".join(f"{n} x {k}" for k, n in sorted(f["statuses"].items(), key=str) if k is not None)
    return (f"{f['refused']} refused at once, {later}, {f['still_open']} still open after {hold_s:.0f} s"
            + (f"; answers {statuses}" if statuses else "")), f["median_close_s"]


# ---- metrics ---------------------------------------------------------------------------------------
async def scrape(http: httpx.AsyncClient) -> str:
    return (await http.get("/metrics")).text


def metric_sum(text: str, name: str, label_filter: str = "") -> float:
    """The sum of ``name{...}`` samples whose label text matches ``label_filter`` (a regex)."""
    total = 0.0
    for m in re.finditer(rf"^{name}(\{{[^}}]*\}})? ([0-9.eE+-]+)$", text, re.M):
        if re.search(label_filter, m.group(1) or ""):
            total += float(m.group(2))
    return total


# ---- finding 1: lane-length bomb -------------------------------------------------------------------
async def timed_post(http: httpx.AsyncClient, body: dict[str, Any] | bytes, timeout: float = 120.0,
                     content_type: str = "application/json") -> tuple[int | str, float, httpx.Response | None]:
    content = body if isinstance(body, bytes) else json.dumps(body).encode()
    t0 = time.perf_counter()
    try:
        resp = await http.post("/predict", content=content, headers={"content-type": content_type},
                               timeout=timeout)
    except httpx.HTTPError as e:
        return type(e).__name__, time.perf_counter() - t0, None
    return resp.status_code, time.perf_counter() - t0, resp


async def probe_lane_lengths(ctx: ProbeContext, http: httpx.AsyncClient, lengths: list[float]) -> None:
    for length in lengths:
        rss0 = ctx.rss_mb()
        status, secs, _ = await timed_post(http, with_lanes([straight_lane(length)]))
        ctx.add(Row("1 lane bomb", f"REST one 2-point lane of {length:.0e} m", f"{status}", secs,
                    ctx.rss_mb() - rss0, extra={"status": status}))


async def probe_diagonal_bomb(ctx: ProbeContext, http: httpx.AsyncClient, repeats: int) -> None:
    """The issue's lane, (9e6, 9e6) -> (-9e6, -9e6), ``repeats`` times: max latency, RSS growth."""
    rss0 = ctx.rss_mb()
    statuses, times = [], []
    for _ in range(repeats):
        status, secs, _ = await timed_post(http, with_lanes([DIAGONAL_BOMB]))
        statuses.append(status)
        times.append(secs)
    codes = ", ".join(f"{n} x {s}" for s, n in sorted(_count(statuses).items(), key=str))
    ctx.add(Row("1 lane bomb", f"REST lane (9e6, 9e6) -> (-9e6, -9e6), {repeats} requests",
                f"{codes}; max {max(times):.3f} s, median {float(np.median(times)):.3f} s", max(times),
                ctx.rss_mb() - rss0, extra={"times_s": times, "statuses": statuses}))


def _count(values: list[Any]) -> dict[Any, int]:
    out: dict[Any, int] = {}
    for v in values:
        out[v] = out.get(v, 0) + 1
    return out


def stream_frame(pb: Any, frame_id: int = 0, timestamp: float = 0.0, lane_m: float | None = None) -> Any:
    """A one-vehicle frame (at 20 m/s along x), with one 2-point lane of ``lane_m`` metres when given."""
    frame = pb.Frame(frame_id=frame_id, timestamp=timestamp)
    frame.agents.add(id="a", type="vehicle", x=20.0 * timestamp, y=0.0)
    if lane_m is not None:
        frame.lanes.add(id="bomb", points=[pb.Point(x=-lane_m / 2, y=0.0), pb.Point(x=lane_m / 2, y=0.0)])
    return frame


HISTORY_FRAMES = 15  # 2.8 s at 0.2 s: the highway profile's whole history


async def probe_stream_lane(ctx: ProbeContext, lane_m: float) -> None:
    """A stream that builds a target's history, then sends one frame carrying a ``lane_m`` lane."""
    pb, pb_grpc = _proto()
    async with grpc.aio.insecure_channel(ctx.server.grpc_target, options=CHANNEL_OPTIONS) as channel:
        call = pb_grpc.MotionForecasterStub(channel).StreamPredict()
        for k in range(HISTORY_FRAMES):
            await call.write(stream_frame(pb, k, 0.2 * k))
            await asyncio.wait_for(call.read(), 30)
        frame = stream_frame(pb, HISTORY_FRAMES, 0.2 * HISTORY_FRAMES, lane_m)
        rss0 = ctx.rss_mb()
        t0 = time.perf_counter()
        await call.write(frame)
        try:
            answer = await asyncio.wait_for(call.read(), 120)
            result = answer.error.code or f"{len(answer.predictions)} prediction(s)"
        except (asyncio.TimeoutError, grpc.RpcError) as e:
            result = type(e).__name__
        secs = time.perf_counter() - t0
        call.cancel()
    ctx.add(Row("1 lane bomb", f"gRPC StreamPredict frame ({frame.ByteSize()} bytes) with a {lane_m:.0e} m lane",
                result, secs, ctx.rss_mb() - rss0, extra={"result": result}))


# ---- finding 2: parsing before limits ---------------------------------------------------------------
async def probe_huge_body(ctx: ProbeContext, http: httpx.AsyncClient, agents: int) -> None:
    body = minimal_agents_body(agents)
    rss0 = ctx.rss_mb()
    status, secs, resp = await timed_post(http, body)
    fields = [d["field"] for d in resp.json().get("detail", [])] if resp is not None and status != 200 else []
    ctx.add(Row("2 parse before limits", f"REST {agents} minimal agents ({len(body) / 1e6:.1f} MB)",
                f"{status} {fields[:3]}", secs, ctx.rss_mb() - rss0, extra={"status": status, "fields": fields}))


async def open_loop(http: httpx.AsyncClient, body: dict[str, Any], calls: int, spacing_s: float) -> list[float]:
    """``calls`` requests sent at ``k * spacing_s`` whatever the earlier ones do; each one's
    latency from its scheduled send (NaN when not answered 200)."""
    t0 = time.perf_counter()

    async def one(k: int) -> float:
        scheduled = t0 + k * spacing_s
        await asyncio.sleep(max(0.0, scheduled - time.perf_counter()))
        status, _, _ = await timed_post(http, body)
        return time.perf_counter() - scheduled if status == 200 else float("nan")
    return list(await asyncio.gather(*(one(k) for k in range(calls))))


def p99_ms(latencies: list[float]) -> float:
    ok = [x for x in latencies if x == x]
    return float(np.percentile(ok, 99)) * 1e3 if ok else float("nan")


def send_huge_bodies(host: str, port: int, agents: int, count: int, ready: Any, go: Any, finish: Any,
                     out: Any) -> None:
    """In a process of its own (so the client measuring the valid requests does not share its
    event loop or its GIL): ``count`` bodies of ``agents`` minimal agents sent at once over raw
    sockets when ``go`` is set; their status codes to ``out``; the process stays idle until
    ``finish`` (its start-up and exit cost CPU, which must not fall into the measurement)."""
    body = minimal_agents_body(agents)
    data = request_head(len(body)) + body

    def one(_: int) -> str:
        try:
            with socket.create_connection((host, port), timeout=60) as sock:
                sock.sendall(data)
                answer = sock.recv(64)
            return answer.split(b" ", 2)[1].decode() if answer.startswith(b"HTTP/1.1 ") else "no answer"
        except OSError as e:
            return type(e).__name__

    ready.set()
    go.wait(120)
    with ThreadPoolExecutor(count) as pool:
        out.put(list(pool.map(one, range(count))))
    finish.wait(120)


async def probe_latency_under_attack(ctx: ProbeContext, http: httpx.AsyncClient, agents: int,
                                     slow_clients: int, unloaded_n: int, calls: int = 60,
                                     spacing_s: float = 0.02) -> None:
    """A valid request's latency: one at a time alone; then open loop (``calls`` at ``spacing_s``)
    alone, and open loop again starting with 4 huge bodies sent at once (by another process)
    while ``slow_clients`` connections stall (half mid-headers, half mid-body). The figure is the
    loaded open-loop p99 over the unloaded open-loop p99."""
    valid = valid_request()
    for _ in range(5):
        await timed_post(http, valid)
    alone = [(await timed_post(http, valid))[1] for _ in range(unloaded_n)]
    ctx.add(Row("latency", f"valid request alone, one at a time ({unloaded_n} calls)",
                f"p50 {np.median(alone) * 1e3:.1f} ms, p99 {p99_ms(alone):.1f} ms", p99_ms(alone) / 1e3,
                extra={"alone_s": alone}))
    host, port = ctx.host_port
    spawn = multiprocessing.get_context("spawn")
    ready, go, finish, out = spawn.Event(), spawn.Event(), spawn.Event(), spawn.Queue()
    sender = spawn.Process(target=send_huge_bodies, args=(host, port, agents, 4, ready, go, finish, out), daemon=True)
    sender.start()
    if not await asyncio.get_running_loop().run_in_executor(None, ready.wait, 60):
        sender.kill()
        raise RuntimeError(f"the huge-body sender did not start (exit code {sender.exitcode})")
    quiet = await open_loop(http, valid, calls, spacing_s)  # the same background, the sender idle
    half = slow_clients // 2  # stalled mid-headers, the others mid-body
    stalls = [request_head(1000)[:40]] * half + [request_head(1000) + b"{"] * (slow_clients - half)
    slow = [c for c in await asyncio.gather(*(open_raw(host, port, b) for b in stalls)) if c is not None]
    go.set()
    loaded = await open_loop(http, valid, calls, spacing_s)
    huge_status = await asyncio.get_running_loop().run_in_executor(None, out.get, True, 120)
    finish.set()
    sender.join(10)
    for _, w, _ in slow:
        w.close()
    ratio = p99_ms(loaded) / p99_ms(quiet)
    ctx.add(Row("latency", f"valid request open loop, {calls} calls every {spacing_s * 1e3:.0f} ms, alone",
                f"p50 {np.nanmedian(quiet) * 1e3:.1f} ms, p99 {p99_ms(quiet):.1f} ms", p99_ms(quiet) / 1e3,
                extra={"quiet_s": quiet}))
    ctx.add(Row("latency", f"the same during {len(slow)} slow clients + 4 huge bodies sent at its start",
                f"p50 {np.nanmedian(loaded) * 1e3:.1f} ms, p99 {p99_ms(loaded):.1f} ms, "
                f"max {np.nanmax(loaded) * 1e3:.1f} ms, {sum(x != x for x in loaded)} not 200; "
                f"p99 / unloaded p99 = {ratio:.2f} (goal <= 2); huge bodies: {huge_status}", p99_ms(loaded) / 1e3,
                extra={"loaded_s": loaded, "ratio": ratio, "huge_status": huge_status}))


# ---- finding 3: timeouts and caps -------------------------------------------------------------------
async def probe_slow_headers(ctx: ProbeContext, count: int, hold_s: float) -> None:
    refused, closes, _ = await hold_connections(ctx, count, request_head(1000)[:40], hold_s)
    text, median = describe_closes(refused, closes, hold_s)
    ctx.add(Row("3 timeouts/caps", f"{count} connections stalled mid-headers", text, median,
                extra=close_figures(refused, closes)))


async def probe_slow_bodies(ctx: ProbeContext, count: int, hold_s: float) -> None:
    refused, closes, _ = await hold_connections(ctx, count, request_head(1000) + b'{"agents": [', hold_s)
    text, median = describe_closes(refused, closes, hold_s)
    ctx.add(Row("3 timeouts/caps", f"{count} connections stalled mid-body", text, median,
                extra=close_figures(refused, closes)))


async def probe_idle_connections(ctx: ProbeContext, count: int, hold_s: float) -> None:
    refused, closes, _ = await hold_connections(ctx, count, b"", hold_s)
    text, median = describe_closes(refused, closes, hold_s)
    ctx.add(Row("3 timeouts/caps", f"{count} idle TCP connections", text, median,
                extra=close_figures(refused, closes)))


async def probe_unfinished_big_bodies(ctx: ProbeContext, count: int, body_bytes: int, hold_s: float) -> None:
    """``count`` connections each sending all but 1 KB of a ``body_bytes`` body, then stalling."""
    first = request_head(body_bytes) + b"[" + b" " * (body_bytes - 1024 - 1)
    refused, closes, peak = await hold_connections(ctx, count, first, hold_s)
    text, median = describe_closes(refused, closes, hold_s)
    ctx.add(Row("3 timeouts/caps", f"{count} connections holding an unfinished {body_bytes / 1e6:.0f} MB body",
                text, median, peak, extra=close_figures(refused, closes)))


async def open_stream(stub: Any, pb: Any, timeout_s: float) -> str:
    """Open a stream, send one frame, read its answer and leave the stream open: the outcome."""
    call = stub.StreamPredict()
    try:
        await asyncio.wait_for(call.write(stream_frame(pb)), timeout_s)
        answer = await asyncio.wait_for(call.read(), timeout_s)
        return "answered" if answer is not grpc.aio.EOF else "ended"
    except asyncio.TimeoutError:
        return "no answer"
    except grpc.RpcError as e:
        return e.code().name
    finally:
        _ABANDONED.append(call)


_ABANDONED: list[Any] = []


async def probe_abandoned_streams(ctx: ProbeContext, http: httpx.AsyncClient, count: int, hold_s: float) -> None:
    """``count`` streams that send one frame and then go silent without closing."""
    pb, pb_grpc = _proto()
    async with grpc.aio.insecure_channel(ctx.server.grpc_target, options=CHANNEL_OPTIONS) as channel:
        stub = pb_grpc.MotionForecasterStub(channel)
        outcomes = await asyncio.gather(*(open_stream(stub, pb, 20) for _ in range(count)))
        active_now = metric_sum(await scrape(http), "saml_active_streams")
        await asyncio.sleep(hold_s)
        active_later = metric_sum(await scrape(http), "saml_active_streams")
        for call in _ABANDONED:
            call.cancel()
        _ABANDONED.clear()
    ctx.add(Row("3 timeouts/caps", f"gRPC {count} abandoned streams (one frame, then silent)",
                f"{_summary(outcomes)}; saml_active_streams {active_now:.0f} at once, {active_later:.0f} after "
                f"{hold_s:.0f} s", extra={"outcomes": _count(outcomes), "active_now": active_now,
                                          "active_later": active_later}))


async def probe_streams_one_connection(ctx: ProbeContext, count: int) -> None:
    """``count`` concurrent streams on one channel (one HTTP/2 connection)."""
    pb, pb_grpc = _proto()
    async with grpc.aio.insecure_channel(ctx.server.grpc_target, options=CHANNEL_OPTIONS) as channel:
        stub = pb_grpc.MotionForecasterStub(channel)
        outcomes = await asyncio.gather(*(open_stream(stub, pb, 20) for _ in range(count)))
        for call in _ABANDONED:
            call.cancel()
        _ABANDONED.clear()
    ctx.add(Row("3 timeouts/caps", f"gRPC {count} concurrent streams on one connection", _summary(outcomes),
                extra={"outcomes": _count(outcomes)}))


def _summary(outcomes: list[str]) -> str:
    return ", ".join(f"{n} {k}" for k, n in sorted(_count(outcomes).items()))


# ---- finding 4: client hang-ups ----------------------------------------------------------------------
async def _log_quiet(server, quiet_s: float = 1.0, max_s: float = 15.0) -> None:
    """Wait until the server has logged nothing for ``quiet_s`` (at most ``max_s``): the earlier
    probes' connections and streams close seconds later (idle limits), and their lines must not
    be counted as the next probe's."""
    deadline = time.monotonic() + max_s
    count, since = len(server.lines), time.monotonic()
    while time.monotonic() < deadline and time.monotonic() - since < quiet_s:
        await asyncio.sleep(0.1)
        if len(server.lines) != count:
            count, since = len(server.lines), time.monotonic()


async def probe_hangup(ctx: ProbeContext, http: httpx.AsyncClient) -> None:
    """A client that sends half of a 100 kB body and closes the connection."""
    await _log_quiet(ctx.server)
    before = await scrape(http)
    lines0 = len(ctx.server.lines)
    host, port = ctx.host_port
    conn = await open_raw(host, port, request_head(100_000) + b"{" + b" " * 49_999)
    if conn is not None:
        conn[1].close()
    await asyncio.sleep(1.5)
    after = await scrape(http)
    new_log = ctx.server.lines[lines0:]
    five_xx = (metric_sum(after, "saml_errors_total", r'code="5\d\d"')
               - metric_sum(before, "saml_errors_total", r'code="5\d\d"'))
    disconnects = (metric_sum(after, "saml_client_disconnects_total")
                   - metric_sum(before, "saml_client_disconnects_total"))
    tracebacks = sum("Traceback" in line for line in new_log)
    ctx.add(Row("4 hang-ups", "REST client closes mid-upload (50 of 100 kB sent)",
                f"saml_errors_total 5xx +{five_xx:.0f}, saml_client_disconnects_total +{disconnects:.0f}; "
                f"{len(new_log)} log lines, {tracebacks} tracebacks",
                extra={"log": new_log[:20], "five_xx": five_xx, "disconnects": disconnects, "lines": len(new_log),
                       "tracebacks": tracebacks}))


async def probe_half_close_body(ctx: ProbeContext) -> None:
    """Half a body, then the client's write side closed: what (if anything) comes back."""
    host, port = ctx.host_port
    conn = await open_raw(host, port, request_head(100_000) + b"{" + b" " * 49_999)
    answer = b""
    if conn is not None:
        reader, writer, _ = conn
        writer.write_eof()
        try:
            answer = await asyncio.wait_for(reader.read(4096), 5)
        except (asyncio.TimeoutError, ConnectionError):
            pass
        writer.close()
    text = answer.decode("latin-1").split("\r\n\r\n", 1)[-1] if answer else "(connection closed, no answer)"
    ctx.add(Row("5 loose edges", "REST half a body then write side closed: error body", text[:120]))


# ---- finding 5: loose edges ---------------------------------------------------------------------------
async def probe_content_types(ctx: ProbeContext, http: httpx.AsyncClient) -> None:
    for ctype in ("application/json", "text/plain", "application/x-www-form-urlencoded",
                  "multipart/form-data; boundary=x"):
        status, _, _ = await timed_post(http, valid_request(), content_type=ctype)
        ctx.add(Row("5 loose edges", f"REST valid JSON sent as Content-Type {ctype}", f"{status}",
                    extra={"status": status}))


async def probe_huge_timestamps(ctx: ProbeContext, http: httpx.AsyncClient) -> None:
    status, _, resp = await timed_post(http, shifted_times(1e16, 2.0))
    result = f"{status}"
    if resp is not None and status == 200:
        t = resp.json()["predictions"][0]["t"]
        result += f"; {len(t)} future times, {len(set(t))} distinct"
    elif resp is not None:
        result += f"; {resp.text[:100]}"
    ctx.add(Row("5 loose edges", "REST history at t = 1e16 + (0, 2, 4) s", result, extra={"status": status}))


def compose_default(value: str) -> str:
    """``${VAR:-default}`` -> ``default`` (compose without that variable set)."""
    return re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", value)


def probe_compose(ctx: ProbeContext) -> None:
    import yaml

    compose = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    ports = [compose_default(str(p)) for svc in compose["services"].values() for p in svc.get("ports", [])]
    open_ports = [p for p in ports if not p.startswith("127.0.0.1:")]
    env = compose["services"]["grafana"].get("environment", {})
    ctx.add(Row("5 loose edges", "docker-compose.yml", f"ports on every interface: {open_ports or 'none'}; "
                f"Grafana anonymous: {env.get('GF_AUTH_ANONYMOUS_ENABLED', 'unset')}, admin password: "
                f"{env.get('GF_SECURITY_ADMIN_PASSWORD', 'unset (Grafana default admin/admin)')}",
                extra={"open_ports": open_ports}))


# ---- the run --------------------------------------------------------------------------------------------
@dataclass
class ProbeConfig:
    model: Path
    lane_lengths: list[float] = field(default_factory=lambda: [1e4, 1e5, 1e6, 2e6])
    stream_lane_m: float = 3e6
    diagonal_bomb: bool = True
    bomb_repeats: int = 100
    huge_agents: int = 147_000
    hold_s: float = 35.0
    stream_hold_s: float = 12.0
    slow_clients: int = 50
    unloaded_calls: int = 200
    idle_connections: int = 500
    abandoned_streams: int = 200
    one_connection_streams: int = 1000
    serve_args: list[str] = field(default_factory=list)
    only: list[str] | None = None


PROBES: dict[str, Callable[[ProbeContext, httpx.AsyncClient, ProbeConfig], Awaitable[None] | None]] = {
    "lanes": lambda c, h, cfg: probe_lane_lengths(c, h, cfg.lane_lengths),
    "diagonal": lambda c, h, cfg: probe_diagonal_bomb(c, h, cfg.bomb_repeats) if cfg.diagonal_bomb else None,
    "stream_lane": lambda c, h, cfg: probe_stream_lane(c, cfg.stream_lane_m),
    "huge_body": lambda c, h, cfg: probe_huge_body(c, h, cfg.huge_agents),
    "latency": lambda c, h, cfg: probe_latency_under_attack(c, h, cfg.huge_agents, cfg.slow_clients,
                                                            cfg.unloaded_calls),
    "slow_headers": lambda c, h, cfg: probe_slow_headers(c, cfg.slow_clients, cfg.hold_s),
    "slow_bodies": lambda c, h, cfg: probe_slow_bodies(c, cfg.slow_clients, cfg.hold_s),
    "idle": lambda c, h, cfg: probe_idle_connections(c, cfg.idle_connections, cfg.hold_s),
    "big_bodies": lambda c, h, cfg: probe_unfinished_big_bodies(c, 30, 8_000_000, cfg.hold_s),
    "abandoned_streams": lambda c, h, cfg: probe_abandoned_streams(c, h, cfg.abandoned_streams, cfg.stream_hold_s),
    "many_streams": lambda c, h, cfg: probe_streams_one_connection(c, cfg.one_connection_streams),
    "hangup": lambda c, h, cfg: probe_hangup(c, h),
    "half_close": lambda c, h, cfg: probe_half_close_body(c),
    "content_types": lambda c, h, cfg: probe_content_types(c, h),
    "timestamps": lambda c, h, cfg: probe_huge_timestamps(c, h),
    "compose": lambda c, h, cfg: probe_compose(c),
}


async def run_probes(ctx: ProbeContext, cfg: ProbeConfig) -> None:
    async with httpx.AsyncClient(base_url=ctx.server.http_url, trust_env=False, timeout=120) as http:
        for name, probe in PROBES.items():
            if cfg.only and name not in cfg.only:
                continue
            pending = probe(ctx, http, cfg)
            if pending is not None:
                await pending
            if ctx.server.proc.poll() is not None:
                ctx.add(Row("server", "after " + name, f"exited with code {ctx.server.proc.returncode}"))
                return


def markdown(rows: list[Row]) -> str:
    out = ["| finding | probe | result | seconds | RSS growth MB | load average |", "|---|---|---|---|---|---|"]
    for r in rows:
        secs = "" if r.seconds is None else f"{r.seconds:.3f}"
        rss = "" if r.rss_growth_mb is None else f"{r.rss_growth_mb:.0f}"
        out.append(f"| {r.finding} | {r.probe} | {r.result.replace('|', '/')} | {secs} | {rss} | {r.load_average} |")
    return "\n".join(out) + "\n"


def run(cfg: ProbeConfig, json_out: Path | None, markdown_out: Path | None) -> list[Row]:
    args = ["--model", str(cfg.model), "--intra-op-threads", "1", "--log-level", "info", *cfg.serve_args]
    with ServerProcess(args, env={"OMP_NUM_THREADS": "1"}) as server:
        server.wait_ready()
        ctx = ProbeContext(server)
        print(f"server pid {server.pid}, RSS {ctx.rss_mb():.0f} MB, load {load_average()}", flush=True)
        asyncio.run(run_probes(ctx, cfg))
    if json_out:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps([asdict(r) for r in ctx.rows], indent=1))
    if markdown_out:
        markdown_out.parent.mkdir(parents=True, exist_ok=True)
        markdown_out.write_text(markdown(ctx.rows))
    return ctx.rows


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m load_tests.probe_hostile", description=__doc__.splitlines()[0])
    p.add_argument("--model", type=Path, required=True, help="exported model (saml export ... --format onnx)")
    p.add_argument("--lane-lengths", default="1e4,1e5,1e6,2e6", help="straight-lane lengths in metres")
    p.add_argument("--stream-lane", type=float, default=3e6, help="lane length of the stream frame probe (m)")
    p.add_argument("--skip-diagonal-bomb", action="store_true", help="leave out the (9e6, 9e6) -> (-9e6, -9e6) lane")
    p.add_argument("--bomb-repeats", type=int, default=100)
    p.add_argument("--huge-agents", type=int, default=147_000)
    p.add_argument("--hold", type=float, default=35.0, help="seconds to wait for slow connections to be closed")
    p.add_argument("--stream-hold", type=float, default=12.0,
                   help="seconds abandoned streams are left open (the default idle timeout is 10 s)")
    p.add_argument("--only", help=f"comma-separated probes: {','.join(PROBES)}")
    p.add_argument("--serve-arg", action="append", default=[], help="extra `saml serve` argument (repeatable)")
    p.add_argument("--json", type=Path)
    p.add_argument("--markdown", type=Path)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    cfg = ProbeConfig(model=args.model, lane_lengths=[float(v) for v in args.lane_lengths.split(",") if v],
                      stream_lane_m=args.stream_lane, diagonal_bomb=not args.skip_diagonal_bomb,
                      bomb_repeats=args.bomb_repeats, huge_agents=args.huge_agents, hold_s=args.hold,
                      stream_hold_s=args.stream_hold, serve_args=args.serve_arg,
                      only=args.only.split(",") if args.only else None)
    rows = run(cfg, args.json, args.markdown)
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
