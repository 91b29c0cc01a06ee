"""``saml serve --processes N``: N server processes on the same two ports.

Each process is a whole server (its own GIL, data plane, inference threads and model), bound with
``SO_REUSEPORT`` so the kernel spreads new connections over them; this process only supervises:

- it fixes the ports first (a port given as 0 is chosen here, once, so all processes share it);
- the processes write their metrics to one fresh ``PROMETHEUS_MULTIPROC_DIR``, so any process's
  ``/metrics`` is the sum over all (``service.observability``);
- a process that dies while serving (a signal, a native crash) is logged and started again;
  one that exits on its own at start (model or port error) stops them all with its exit code,
  since its siblings would fail the same way;
- SIGTERM / SIGINT go to every process, each drains its calls within the grace period, and the
  exit code is 0 when all of them stopped cleanly.

What stays per process: readiness (a load balancer's probe reaches one of them), the stream
limits (``grpc_max_streams`` and the per-peer limit count one process's streams), the tail-event
table of ``/viz/tail`` and the lane cache. A stream stays on the process that accepted its
connection.
"""

from __future__ import annotations

import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

from service.settings import ServiceSettings

log = logging.getLogger("saml.service.supervisor")

# A process that exits within this many seconds of its start, on its own, failed to start.
START_WINDOW_S = 30.0
# Restarts of crashed processes allowed within RESTART_WINDOW_S before the supervisor gives up.
MAX_RESTARTS, RESTART_WINDOW_S = 5, 60.0
POLL_S = 0.2


def free_port(host: str) -> int:
    """A port nothing listens on now (bound and released; the processes bind it next)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def process_settings(settings: ServiceSettings) -> ServiceSettings:
    """The settings of one supervised process: fixed ports, shared with ``SO_REUSEPORT``, and the
    cores shared out (intra-op threads default to cores // (workers x processes))."""
    http_port = settings.http_port or free_port(settings.host)
    grpc_port = settings.grpc_port or free_port(settings.host)
    return settings.model_copy(update={"processes": 1, "reuse_port": True, "http_port": http_port,
                                       "grpc_port": grpc_port,
                                       "intra_op_threads": settings.resolved_intra_op_threads()})


@dataclass
class Child:
    index: int
    proc: subprocess.Popen
    started: float = field(default_factory=time.monotonic)


class Supervisor:
    """Starts ``settings.processes`` servers with ``settings`` and keeps them up until stopped."""

    def __init__(self, settings: ServiceSettings) -> None:
        self.settings = process_settings(settings)
        self.count = settings.processes
        self.metrics_dir = tempfile.mkdtemp(prefix="saml-metrics-")
        self.children: list[Child] = []
        self.restarts: list[float] = []
        self.stopping = False

    def _spawn(self, index: int) -> Child:
        env = {**os.environ, "PROMETHEUS_MULTIPROC_DIR": self.metrics_dir,
               "SAML_SUPERVISED_SETTINGS": self.settings.model_dump_json()}
        proc = subprocess.Popen([sys.executable, "-m", "service.supervisor"], env=env)
        log.info("process %d started (pid %d)", index, proc.pid)
        return Child(index, proc)

    def _request_stop(self, signum: int, _frame: object) -> None:
        if not self.stopping:
            log.info("%s: stopping %d processes", signal.Signals(signum).name, len(self.children))
        self.stopping = True

    def run(self) -> int:
        """Serve until SIGTERM / SIGINT; the exit code (see the module docstring)."""
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, self._request_stop)
        s = self.settings
        log.info("%d processes on http=%s:%d grpc=%s:%d", self.count, s.host, s.http_port, s.host, s.grpc_port)
        try:
            self.children = [self._spawn(i) for i in range(self.count)]
            code = self._watch()
        finally:
            code_on_stop = self._stop_all()
            shutil.rmtree(self.metrics_dir, ignore_errors=True)
        return code if code is not None else code_on_stop

    def _watch(self) -> int | None:
        """Until a stop is asked: restart crashed processes. Returns an exit code when a
        process failed to start (or crashed too often), None on a stop."""
        while not self.stopping:
            time.sleep(POLL_S)
            for k, child in enumerate(self.children):
                rc = child.proc.poll()
                if rc is None or self.stopping:
                    continue
                multiprocess_mark_dead(child.proc.pid, self.metrics_dir)
                now = time.monotonic()
                if rc > 0 and now - child.started < START_WINDOW_S:
                    log.error("process %d exited with code %d at start: stopping all", child.index, rc)
                    return rc
                self.restarts = [t for t in self.restarts if now - t < RESTART_WINDOW_S] + [now]
                if len(self.restarts) > MAX_RESTARTS:
                    log.error("%d restarts within %.0f s: stopping all", len(self.restarts), RESTART_WINDOW_S)
                    return 1
                log.error("process %d (pid %d) ended with code %d while serving: starting it again",
                          child.index, child.proc.pid, rc)
                self.children[k] = self._spawn(child.index)
        return None

    def _stop_all(self) -> int:
        """SIGTERM to every process still running; SIGKILL to those that outlive the grace
        period by 15 s. 0 when every one exited with 0 (or, still starting, of the SIGTERM)."""
        for child in self.children:
            if child.proc.poll() is None:
                child.proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + self.settings.grace_period_s + 15.0
        codes = []
        for child in self.children:
            try:
                codes.append(child.proc.wait(max(0.1, deadline - time.monotonic())))
            except subprocess.TimeoutExpired:
                log.error("process %d did not stop in time: killed", child.index)
                child.proc.kill()
                codes.append(child.proc.wait())
        failed = [c for c in codes if c not in (0, -signal.SIGTERM)]
        return max(failed, key=abs) if failed else 0


def multiprocess_mark_dead(pid: int, folder: str) -> None:
    """Drop a dead process's live gauges (its counters and histograms keep counting in the sum)."""
    from prometheus_client import multiprocess

    multiprocess.mark_process_dead(pid, folder)


def run_processes(settings: ServiceSettings) -> int:
    """``saml serve`` with ``processes`` > 1."""
    from service.server import configure_logging

    configure_logging(settings.log_level)
    return Supervisor(settings).run()


def _process_main() -> int:
    """One supervised server: its settings come from the supervisor, already validated."""
    from service.server import run

    return run(ServiceSettings.model_validate_json(os.environ["SAML_SUPERVISED_SETTINGS"]))


if __name__ == "__main__":
    sys.exit(_process_main())
