"""A latency floor found by the load tests: without TCP_NODELAY on the HTTP listening socket each
REST answer (uvicorn writes the headers and the body separately) waited for the client's delayed
ACK: every request, even ``GET /healthz``, took 44 ms on loopback (0.9 ms with the option set).
Linux copies the option from the listening socket to the accepted ones."""

from __future__ import annotations

import socket

from service.server import bind_socket


def test_the_http_socket_sends_without_nagle_delays():
    listener = bind_socket("127.0.0.1", 0)
    listener.setblocking(True)
    try:
        client = socket.create_connection(listener.getsockname()[:2], timeout=5)
        accepted, _ = listener.accept()
        assert accepted.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY) == 1
        accepted.close()
        client.close()
    finally:
        listener.close()
