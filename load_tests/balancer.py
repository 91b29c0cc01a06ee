"""nginx in front of several ``saml serve`` processes on loopback: one HTTP and one gRPC
(HTTP/2) front port, round-robin over the servers' ports. A server that refuses connections is
skipped for ``fail_timeout_s`` and the call tried on the next one (connection errors happen
before a request is sent, so POST /predict is retried safely); a call already sent to a server
that dies is not retried (it is not idempotent) and fails with 502 / UNAVAILABLE.

``nginx`` comes from the distribution (Debian: ``apt-get install nginx-light``); it runs as the
calling user with every file under a temporary prefix.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

from load_tests.loopback import require_loopback_host

CONFIG = """\
worker_processes 1;
pid {prefix}/nginx.pid;
error_log {prefix}/error.log warn;
events {{ worker_connections 1024; }}
http {{
    access_log off;
    client_body_temp_path {prefix}/body;
    proxy_temp_path {prefix}/proxy;
    fastcgi_temp_path {prefix}/fastcgi;
    uwsgi_temp_path {prefix}/uwsgi;
    scgi_temp_path {prefix}/scgi;
    client_max_body_size 16m;
    upstream saml_http {{
{http_servers}
        keepalive 16;
    }}
    upstream saml_grpc {{
{grpc_servers}
    }}
    server {{
        listen {host}:{http_port};
        location / {{
            proxy_pass http://saml_http;
            proxy_http_version 1.1;
            proxy_set_header Connection "";
            proxy_next_upstream error timeout;
            proxy_connect_timeout 1s;
        }}
    }}
    server {{
        listen {host}:{grpc_port} http2;
        location / {{
            grpc_pass grpc://saml_grpc;
            grpc_next_upstream error timeout;
            grpc_connect_timeout 1s;
            grpc_read_timeout 60s;
        }}
    }}
}}
"""


def nginx_binary() -> str | None:
    return shutil.which("nginx") or next((p for p in ("/usr/sbin/nginx",) if Path(p).is_file()), None)


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class Nginx:
    """Context manager: nginx balancing ``backends`` (``(http_port, grpc_port)`` pairs)."""

    def __init__(self, backends: list[tuple[int, int]], host: str = "127.0.0.1", fail_timeout_s: int = 10) -> None:
        binary = nginx_binary()
        if binary is None:
            raise RuntimeError("nginx is not installed (Debian: apt-get install nginx-light)")
        self.host = require_loopback_host(host, "balancer address")
        self.http_port, self.grpc_port = free_port(host), free_port(host)
        self.prefix = Path(tempfile.mkdtemp(prefix="saml-nginx-"))

        def servers(ports: list[int]) -> str:
            return "\n".join(f"        server {host}:{p} max_fails=1 fail_timeout={fail_timeout_s}s;" for p in ports)

        conf = CONFIG.format(prefix=self.prefix, host=host, http_port=self.http_port, grpc_port=self.grpc_port,
                             http_servers=servers([h for h, _ in backends]),
                             grpc_servers=servers([g for _, g in backends]))
        (self.prefix / "nginx.conf").write_text(conf)
        self.proc = subprocess.Popen([binary, "-p", str(self.prefix), "-c", str(self.prefix / "nginx.conf"),
                                      "-g", "daemon off;"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self._wait_listening()

    @property
    def http_url(self) -> str:
        return f"http://{self.host}:{self.http_port}"

    @property
    def grpc_target(self) -> str:
        return f"{self.host}:{self.grpc_port}"

    def _wait_listening(self, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"nginx exited with {self.proc.returncode}: {self.error_log()}")
            try:
                socket.create_connection((self.host, self.http_port), 0.2).close()
                socket.create_connection((self.host, self.grpc_port), 0.2).close()
                return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError(f"nginx did not listen in {timeout:.0f} s: {self.error_log()}")

    def error_log(self) -> str:
        path = self.prefix / "error.log"
        return path.read_text() if path.is_file() else ""

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        shutil.rmtree(self.prefix, ignore_errors=True)

    def __enter__(self) -> "Nginx":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
