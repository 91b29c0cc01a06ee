"""Both servers (uvicorn REST and grpc.aio) in one process and one event loop, over one data
plane, with graceful shutdown.

Start-up: load the model (a missing/corrupt file exits non-zero, or with
``on_model_error=not_ready`` keeps the servers up and never ready) -> bind both ports (health
NOT_SERVING, /readyz 503) -> warm up in the inference pool -> ready (health SERVING).

Shutdown on SIGTERM/SIGINT: not ready (/readyz 503, health NOT_SERVING) -> both servers stop
accepting -> in-flight calls drain for up to ``grace_period_s`` -> exit 0.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import signal
import socket
import sys
import threading
from typing import TYPE_CHECKING, Any, Iterator

import uvicorn

from service.codegen import CodegenError, ensure_generated
from service.connections import guarded_protocol
from service.dataplane import DataPlane, ModelLoadError, configure_threads
from service.observability import ServiceMetrics
from service.rest import create_app
from service.settings import ServiceSettings

if TYPE_CHECKING:
    from service.grpc_server import GrpcService

log = logging.getLogger("saml.service")

EXIT_MODEL_ERROR = 3
EXIT_CODEGEN_ERROR = 4
EXIT_BIND_ERROR = 5


class _EmbeddedUvicorn(uvicorn.Server):
    """uvicorn without its own signal handlers (the runtime owns SIGTERM/SIGINT)."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        yield


def bind_socket(host: str, port: int, reuse_port: bool = False) -> socket.socket:
    """A listening TCP socket on ``host:port`` (0: any free port); with ``reuse_port`` other
    processes may listen on the same port and the kernel spreads the connections over them."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if reuse_port:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    # accepted sockets inherit it: a response written in two parts is not held back by Nagle
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    try:
        sock.bind((host, port))
    except OSError as e:
        sock.close()
        raise OSError(f"cannot bind the HTTP port {host}:{port}: {e}") from e
    sock.listen(2048)
    sock.setblocking(False)
    return sock


def tls_options(s: ServiceSettings) -> dict[str, Any]:
    """uvicorn's HTTPS options. The client CA is gRPC's alone: HTTP probes (kubelet, balancers)
    cannot present a client certificate, so HTTPS verifies the server only."""
    if s.tls_cert is None:
        return {}
    return {"ssl_certfile": str(s.tls_cert), "ssl_keyfile": str(s.tls_key)}


class ServiceRuntime:
    """The REST and gRPC servers over one ``DataPlane``."""

    def __init__(self, settings: ServiceSettings, dataplane: DataPlane | None = None) -> None:
        self.settings = settings
        self.metrics = dataplane.metrics if dataplane else ServiceMetrics(settings.latency_budget_s,
                                                                          settings.tail_thresholds)
        self.dataplane = dataplane or DataPlane(settings, self.metrics)
        self.app = create_app(self.dataplane)
        self.grpc: GrpcService | None = None  # grpc.aio objects belong to the serving loop
        self.http_port: int | None = None
        self.grpc_port: int | None = None
        self.exit_code = 0
        self._uvicorn: _EmbeddedUvicorn | None = None
        self._uvicorn_task: asyncio.Task | None = None
        self._stop: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.bound = threading.Event()  # both ports bound (set from the serving loop)

    # ---- lifecycle --------------------------------------------------------------------------
    async def start(self) -> None:
        """Bind both servers (not ready yet).

        Raises:
            OSError: a port cannot be bound (nothing is left running).
        """
        s = self.settings
        sock = bind_socket(s.host, s.http_port, s.reuse_port)
        self.http_port = sock.getsockname()[1]
        from service.grpc_server import GrpcService  # imported after ensure_generated()

        self.grpc = GrpcService(self.dataplane)
        try:
            self.grpc_port = await self.grpc.start(s.host, s.grpc_port)
        except Exception:
            sock.close()
            raise
        protocol = guarded_protocol(s.http_max_connections, s.http_header_timeout_s, s.http_body_timeout_s,
                                    s.retry_after_s, self.metrics)
        config = uvicorn.Config(self.app, log_config=None, log_level=s.log_level, access_log=False,
                                # uvicorn takes float seconds; its annotations say int
                                timeout_graceful_shutdown=max(s.grace_period_s, 0.1),  # type: ignore[arg-type]
                                lifespan="off", http=protocol,
                                timeout_keep_alive=s.http_keepalive_timeout_s,  # type: ignore[arg-type]
                                server_header=False, **tls_options(s))
        self._uvicorn = _EmbeddedUvicorn(config)
        self._uvicorn_task = asyncio.create_task(self._uvicorn.serve(sockets=[sock]))
        while not self._uvicorn.started:
            if self._uvicorn_task.done():
                await self.grpc.stop(0)
                raise OSError(f"the HTTP server failed to start: {self._uvicorn_task.exception()}")
            await asyncio.sleep(0.01)
        self.bound.set()
        log.info("listening http=%s:%d grpc=%s:%d", s.host, self.http_port, s.host, self.grpc_port)

    async def warmup(self) -> None:
        """Warm the model up in the inference pool (once), then report SERVING if bound."""
        dp = self.dataplane
        if dp.predictor is None:
            log.error("not ready: %s", dp.not_ready_reason())
            return
        try:
            if not dp.warmed:  # a slow first forward is no request's deadline
                await dp.submit(dp.warmup, deadline=False)
                if self.settings.gc_freeze:
                    freeze_heap()
        except ModelLoadError as e:
            log.error("%s", e)
            if self.settings.on_model_error == "exit":
                self.exit_code = EXIT_MODEL_ERROR
                self.request_stop()
            return
        if not dp.draining and self.grpc is not None:
            await self.grpc.set_serving(True)
            log.info("ready: %s", dp.model_info().model_dump())

    def request_stop(self) -> None:
        """Begin the graceful shutdown (safe from signal handlers and other threads)."""
        if self._loop is None or self._stop is None:
            return
        self._loop.call_soon_threadsafe(self._stop.set)

    async def stop(self) -> None:
        """Not ready, stop accepting, drain in-flight calls within the grace period."""
        grace = self.settings.grace_period_s
        self.dataplane.draining = True
        self.metrics.model_ready.set(0)
        log.info("shutting down: draining in-flight calls for up to %.1f s", grace)
        if self._uvicorn is not None:
            self._uvicorn.should_exit = True
        if self.grpc is not None:
            await self.grpc.stop(grace)
        if self._uvicorn_task is not None:
            await self._uvicorn_task
        await asyncio.get_running_loop().run_in_executor(None, self.dataplane.close)
        log.info("stopped")

    async def serve(self, install_signal_handlers: bool = True) -> int:
        """Start, warm up, serve until ``request_stop`` (or SIGTERM/SIGINT), stop. Returns the
        exit code."""
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        if install_signal_handlers:
            for sig in (signal.SIGTERM, signal.SIGINT):
                self._loop.add_signal_handler(sig, self.request_stop)
        if self.settings.reuse_port:
            # a process sharing its ports (--processes) takes connections only once warm, so a
            # restarted one does not answer 503 in its siblings' place
            await self.warmup()
        await self.start()
        warm = asyncio.create_task(self.warmup())
        await self._stop.wait()
        if not warm.done():
            warm.cancel()
        await self.stop()
        return self.exit_code


def freeze_heap() -> None:
    """Collect once, then move every object alive (torch, the model, the libraries, the warmed
    caches) to the collector's permanent generation. A full collection walks every tracked
    object: with the service's heap that was a pause of about 100 ms every few seconds under
    load, which a call arriving then waits out. Frozen objects are never walked again."""
    gc.collect()
    gc.freeze()


def configure_logging(level: str) -> None:
    logging.basicConfig(level=level.upper(), stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("saml").setLevel(level.upper())


def run(settings: ServiceSettings) -> int:
    """``saml serve``: returns the process exit code (0 after a graceful shutdown)."""
    configure_logging(settings.log_level)
    try:
        ensure_generated()
    except CodegenError as e:
        log.error("%s", e)
        return EXIT_CODEGEN_ERROR
    configure_threads(settings.resolved_intra_op_threads())
    runtime = ServiceRuntime(settings)
    try:
        runtime.dataplane.load()
    except ModelLoadError as e:
        if settings.on_model_error == "exit":
            log.error("%s", e)
            return EXIT_MODEL_ERROR
        log.error("%s; serving without a model (never ready)", e)
    try:
        return asyncio.run(runtime.serve())
    except OSError as e:
        log.error("%s", e)
        return EXIT_BIND_ERROR
