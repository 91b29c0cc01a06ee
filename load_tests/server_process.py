"""``saml serve`` as a child process on loopback with free ports, for the benchmark, the soak and
the fault tests: start, wait until ready, read its ports from its log, stop with SIGTERM."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
LISTENING = re.compile(r"listening http=([\d.]+):(\d+) grpc=([\d.]+):(\d+)")


class ServerProcess:
    """``python -m service.cli serve ARGS --host 127.0.0.1 --http-port 0 --grpc-port 0``.

    Its stderr is collected in a thread (``log``). Use as a context manager: the process is
    stopped (SIGTERM, then SIGKILL after ``stop_timeout_s``) on exit.
    """

    def __init__(self, serve_args: list[str], env: dict[str, str] | None = None,
                 stop_timeout_s: float = 30.0, cpus: tuple[int, ...] | None = None) -> None:
        args = [*serve_args, "--host", "127.0.0.1", "--http-port", "0", "--grpc-port", "0"]
        cmd = [sys.executable, "-m", "service.cli", "serve", *args]
        full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        pin = (lambda: os.sched_setaffinity(0, cpus)) if cpus else None  # noqa: E731
        self.proc = subprocess.Popen(cmd, cwd=REPO, env=full_env, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True, preexec_fn=pin)
        self.stop_timeout_s = stop_timeout_s
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True, name="serve-log")
        self._reader.start()
        self.http_port: int | None = None
        self.grpc_port: int | None = None

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line)

    @property
    def log(self) -> str:
        return "".join(self.lines)

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def http_url(self) -> str:
        return f"http://127.0.0.1:{self.http_port}"

    @property
    def grpc_target(self) -> str:
        return f"127.0.0.1:{self.grpc_port}"

    def wait_listening(self, timeout: float = 120.0) -> tuple[int, int]:
        """The (HTTP, gRPC) ports once both are bound.

        Raises:
            RuntimeError: the process exited or did not bind in ``timeout`` s (its log attached).
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = LISTENING.search(self.log)
            if m:
                self.http_port, self.grpc_port = int(m.group(2)), int(m.group(4))
                return self.http_port, self.grpc_port
            if self.proc.poll() is not None:
                raise RuntimeError(f"saml serve exited with code {self.proc.returncode}:\n{self.log}")
            time.sleep(0.05)
        raise RuntimeError(f"saml serve did not bind its ports in {timeout:.0f} s:\n{self.log}")

    def wait_ready(self, timeout: float = 180.0) -> None:
        """Block until ``GET /readyz`` answers 200."""
        deadline = time.monotonic() + timeout
        if self.http_port is None:
            self.wait_listening(timeout)
        with httpx.Client(base_url=self.http_url, trust_env=False, timeout=5) as http:
            while time.monotonic() < deadline:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"saml serve exited with code {self.proc.returncode}:\n{self.log}")
                try:
                    if http.get("/readyz").status_code == 200:
                        return
                except httpx.HTTPError:
                    pass
                time.sleep(0.1)
        raise RuntimeError(f"saml serve was not ready in {timeout:.0f} s:\n{self.log}")

    def terminate(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)

    def wait(self, timeout: float) -> int:
        rc = self.proc.wait(timeout)
        self._reader.join(5)
        return rc

    def stop(self) -> int:
        """SIGTERM and wait (SIGKILL past ``stop_timeout_s``); the exit code."""
        self.terminate()
        try:
            return self.wait(self.stop_timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.wait(10)

    def __enter__(self) -> "ServerProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.stop()


def rss_bytes(pid: int) -> int:
    """Resident set size of ``pid`` (Linux ``/proc/PID/status``).

    Raises:
        FileNotFoundError: no such process.
    """
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise ValueError(f"/proc/{pid}/status has no VmRSS line")
