"""HTTP connection limits: uvicorn's h11 protocol with a connection cap and two timers.

uvicorn bounds idle keep-alive connections (``timeout_keep_alive``) but nothing else: a connection
that never finishes its headers, or a client still sending a body the server has answered without
reading, is held for ever. ``GuardedH11Protocol`` adds

- a cap: past ``max_connections`` open connections a new one is answered 503 (``Retry-After``)
  and closed at once, so the server never holds more;
- a header timer: a connection must finish a request's headers within ``header_timeout_s`` of
  opening, or of the first byte of that request (slow-loris clients, idle TCP connections);
- a lingering close: when a response is complete while the client is still sending its body (an
  early 413, 415, 422 or 503), the rest is discarded as raw bytes, not parsed by h11 (four 8.3 MB
  bodies refused on their agent count cost the server 20-30 ms of CPU this way, 50-70 ms parsed
  and dropped by h11); the write side is shut after the answer (the client reads it, then EOF),
  and the connection is closed when the client ends it or ``drain_timeout_s`` later. Such an
  answer carries ``Connection: close`` (``CloseUnreadBodies``), so that a client's connection
  pool never sends its next request on the half-closed connection; uvicorn closes at once after
  a ``Connection: close`` answer, which with body bytes still arriving would reset the
  connection before the client read the answer, so the request cycle sees the transport through
  ``_LingeringTransport``, whose ``close`` lingers instead.

The body of a request being read is the REST adapter's (``http_body_timeout_s``, 408). Closes are
counted in ``saml_connections_closed_total{reason}``.
"""

from __future__ import annotations

import asyncio
from typing import Any, Callable

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from service.observability import ServiceMetrics


def _raw_response(status: str, extra_headers: str = "") -> bytes:
    return (f"HTTP/1.1 {status}\r\n{extra_headers}Connection: close\r\nContent-Length: 0\r\n\r\n").encode()


class _LingeringTransport:
    """The transport as uvicorn's request cycle sees it: ``close()`` while the client is still
    sending the body of the request just answered starts the lingering close; everything else is
    the transport's own."""

    def __init__(self, transport: asyncio.Transport, protocol: "GuardedH11Protocol") -> None:
        self._transport, self._protocol = transport, protocol

    def close(self) -> None:
        p = self._protocol
        if p.conn.their_state is h11.SEND_BODY and not p._discarding and not self._transport.is_closing():
            p._linger()
        else:
            self._transport.close()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._transport, name)


class CloseUnreadBodies:
    """ASGI middleware: an answer that starts before the request's body has been read to its end
    gets ``Connection: close`` (the server will not read the rest; see the module docstring)."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict, receive: Callable, send: Callable) -> None:
        if scope["type"] != "http" or not _has_body(scope):
            await self.app(scope, receive, send)
            return
        body_done = False

        async def receive_tracked() -> dict:
            nonlocal body_done
            message = await receive()
            if message["type"] != "http.request" or not message.get("more_body", False):
                body_done = True
            return message

        async def send_marked(message: dict) -> None:
            if message["type"] == "http.response.start" and not body_done:
                headers = list(message.get("headers", []))
                if not any(name.lower() == b"connection" for name, _ in headers):
                    message = {**message, "headers": [*headers, (b"connection", b"close")]}
            await send(message)

        await self.app(scope, receive_tracked, send_marked)


def _has_body(scope: dict) -> bool:
    for name, value in scope.get("headers", []):
        if name == b"transfer-encoding" or (name == b"content-length" and value.strip() not in (b"", b"0")):
            return True
    return False


class GuardedH11Protocol(H11Protocol):
    """``H11Protocol`` with the limits of the module docstring (class attributes, set by
    ``guarded_protocol``)."""

    max_connections: int = 256
    header_timeout_s: float = 5.0
    drain_timeout_s: float = 10.0
    retry_after_s: int = 1
    metrics: ServiceMetrics | None = None

    _header_timer: asyncio.TimerHandle | None = None
    _drain_timer: asyncio.TimerHandle | None = None
    _refused = False
    _discarding = False

    # ---- asyncio.Protocol ---------------------------------------------------------------------
    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        if len(self.server_state.connections) >= self.max_connections:
            self._refuse(transport)
            return
        super().connection_made(transport)
        self.transport = _LingeringTransport(transport, self)  # type: ignore[assignment]
        self._header_timer = self._later(self.header_timeout_s, self._header_timeout)

    def data_received(self, data: bytes) -> None:
        if self._refused or self._discarding:
            return
        super().data_received(data)
        self._follow_request_state()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_timers()
        super().connection_lost(exc)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if self._discarding:  # lingering since the answer's close(): only the drain timer ends it
            self._unset_keepalive_if_required()
        elif self.conn.their_state is h11.SEND_BODY and not self.transport.is_closing():
            self._linger()

    # ---- the limits -----------------------------------------------------------------------------
    def _refuse(self, transport: asyncio.Transport) -> None:
        """Answer 503 and close without serving (the connection is never counted as open)."""
        self._refused = True
        self.transport = transport
        transport.write(_raw_response("503 Service Unavailable", f"Retry-After: {self.retry_after_s}\r\n"))
        transport.close()
        self._count("connection_limit")

    def _linger(self) -> None:
        """Answered before the body's end: discard the rest unparsed, shut the write side after
        the answer, close at ``drain_timeout_s`` at the latest."""
        if self._discarding:
            return
        self._discarding = True
        self._unset_keepalive_if_required()
        if self.transport.can_write_eof():
            self.transport.write_eof()
        self._drain_timer = self._later(self.drain_timeout_s, self._drain_timeout)

    def _follow_request_state(self) -> None:
        """Arm the header timer while a request's headers are incomplete, drop it once they are."""
        if self.conn.their_state is h11.IDLE:
            if self._header_timer is None:
                self._header_timer = self._later(self.header_timeout_s, self._header_timeout)
        else:
            self._cancel("_header_timer")

    def _header_timeout(self) -> None:
        self._header_timer = None
        if self.conn.their_state is h11.IDLE and not self.transport.is_closing():
            self.transport.write(_raw_response("408 Request Timeout"))
            self.transport.close()
            self._count("header_timeout")

    def _drain_timeout(self) -> None:
        self._drain_timer = None
        if not self.transport.is_closing():
            self.transport.close()
            self._count("body_timeout")

    # ---- helpers ------------------------------------------------------------------------------
    def _later(self, delay: float, callback: Callable[[], None]) -> asyncio.TimerHandle:
        return self.loop.call_later(delay, callback)

    def _cancel(self, name: str) -> None:
        timer = getattr(self, name)
        if timer is not None:
            timer.cancel()
            setattr(self, name, None)

    def _cancel_timers(self) -> None:
        self._cancel("_header_timer")
        self._cancel("_drain_timer")

    def _count(self, reason: str) -> None:
        if self.metrics is not None:
            self.metrics.connections_closed.labels(reason).inc()


def guarded_protocol(max_connections: int, header_timeout_s: float, drain_timeout_s: float,
                     retry_after_s: int, metrics: ServiceMetrics | None) -> type[GuardedH11Protocol]:
    """A ``GuardedH11Protocol`` class with these limits (uvicorn takes a protocol class)."""
    attrs: dict[str, Any] = dict(max_connections=max_connections, header_timeout_s=header_timeout_s,
                                 drain_timeout_s=drain_timeout_s, retry_after_s=retry_after_s, metrics=metrics)
    return type("GuardedH11Protocol", (GuardedH11Protocol,), attrs)
