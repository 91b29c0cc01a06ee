"""Who may call the service and how often: bearer tokens and per-client rate limits, shared by
the REST middleware and the gRPC interceptor (one policy, two thin adapters).

Tokens come from ``auth_token_file`` (one a line; blank lines and ``#`` comments ignored) and
``SAML_AUTH_TOKENS`` (comma-separated). The file is re-read when its modification time changes,
so a token removed from it (revoked) is refused from the next call on, without a restart, and
a new one can be added before the old one is removed (rotation). A presented token is compared
with every known token through ``hmac.compare_digest`` of their SHA-256 digests: the time taken
does not depend on where a wrong token first differs, nor on which token matched.

A client is its token (named by a digest prefix, never the token itself) or, without
authentication, its peer address; each client has a token bucket of ``rate_limit`` calls per
second and ``rate_burst`` calls of credit.
"""

from __future__ import annotations

import contextvars
import hashlib
import hmac
import os
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

TOKENS_ENV = "SAML_AUTH_TOKENS"
MAX_TRACKED_CLIENTS = 10_000  # token buckets kept (least recently used dropped first)

# Routes that answer without a token: liveness/readiness probes of orchestrators and balancers.
OPEN_HTTP_PATHS = frozenset({"/healthz", "/readyz", "/v2/health/live", "/v2/health/ready"})
OPEN_GRPC_SERVICES = ("/grpc.health.v1.Health/", "/inference.GRPCInferenceService/ServerLive",
                      "/inference.GRPCInferenceService/ServerReady", "/inference.GRPCInferenceService/ModelReady")


# The authenticated client of the call being served (the token's name; None without tokens):
# set by AccessPolicy.check in the call's own task, read by the data plane (tail events).
CURRENT_CLIENT: contextvars.ContextVar[str | None] = contextvars.ContextVar("saml_client", default=None)


class TokenFileError(ValueError):
    """The token file cannot be read or holds no token."""


def _digest(token: str) -> bytes:
    return hashlib.sha256(token.encode()).digest()


def _parse_tokens(text: str) -> list[str]:
    lines = (line.strip() for line in text.splitlines())
    return [line for line in lines if line and not line.startswith("#")]


class TokenStore:
    """The accepted bearer tokens (see the module docstring)."""

    def __init__(self, token_file: Path | None = None, env_tokens: str | None = None) -> None:
        self.token_file = token_file
        self._env = [t.strip() for t in (env_tokens or "").split(",") if t.strip()]
        self._mtime: float | None = None
        self._digests: list[bytes] = []
        self._lock = threading.Lock()
        self._reload(force=True)

    @classmethod
    def from_settings(cls, token_file: Path | None) -> "TokenStore | None":
        """The store of ``token_file`` and ``$SAML_AUTH_TOKENS``; None when neither is given."""
        env = os.environ.get(TOKENS_ENV)
        if token_file is None and not (env or "").strip():
            return None
        return cls(token_file, env)

    def _reload(self, force: bool = False) -> None:
        tokens = list(self._env)
        if self.token_file is not None:
            try:
                mtime = self.token_file.stat().st_mtime_ns
                if not force and mtime == self._mtime:
                    return
                tokens += _parse_tokens(self.token_file.read_text())
            except OSError as e:
                if force:
                    raise TokenFileError(f"auth_token_file {self.token_file}: {e.strerror}") from e
                return  # a file being rewritten: keep the tokens read last
            self._mtime = mtime
        if force and not tokens:
            raise TokenFileError("authentication is on but no token is configured "
                                 f"(auth_token_file, {TOKENS_ENV})")
        self._digests = [_digest(t) for t in tokens]

    def client_of(self, presented: str | None) -> str | None:
        """The client name (``token:<8 hex>``) of a valid ``presented`` token, else None."""
        if not presented:
            return None
        with self._lock:
            self._reload()
            digests = self._digests
        want = _digest(presented)
        match = False
        for d in digests:  # every digest compared: no early exit on a match
            match |= hmac.compare_digest(d, want)
        return f"token:{want.hex()[:8]}" if match else None


def bearer_token(header: str | None) -> str | None:
    """The token of an ``Authorization: Bearer <token>`` header value, else None."""
    if not header:
        return None
    scheme, _, token = header.strip().partition(" ")
    return token.strip() or None if scheme.lower() == "bearer" else None


@dataclass
class _Bucket:
    credit: float
    stamp: float


class RateLimiter:
    """Token buckets of ``rate`` calls/s and ``burst`` calls of credit, one per client."""

    def __init__(self, rate: float, burst: int, clock=time.monotonic,
                 max_clients: int = MAX_TRACKED_CLIENTS) -> None:
        if rate <= 0 or burst < 1:
            raise ValueError(f"rate_limit must be > 0 and rate_burst >= 1, got {rate}, {burst}")
        self.rate, self.burst, self._clock = rate, float(burst), clock
        self._max = max_clients
        self._buckets: OrderedDict[str, _Bucket] = OrderedDict()
        self._lock = threading.Lock()

    def acquire(self, client: str) -> float:
        """Take one call's credit for ``client``: 0.0 when allowed, else the seconds until it
        would be (the ``Retry-After`` hint)."""
        now = self._clock()
        with self._lock:
            bucket = self._buckets.pop(client, None) or _Bucket(self.burst, now)
            bucket.credit = min(self.burst, bucket.credit + (now - bucket.stamp) * self.rate)
            bucket.stamp = now
            self._buckets[client] = bucket
            while len(self._buckets) > self._max:
                self._buckets.popitem(last=False)
            if bucket.credit >= 1.0:
                bucket.credit -= 1.0
                return 0.0
            return (1.0 - bucket.credit) / self.rate


@dataclass(frozen=True)
class Refusal:
    """Why a call is refused: ``reason`` is ``"unauthenticated"`` or ``"rate_limited"``."""

    reason: str
    message: str
    retry_after_s: int = 0


class AccessPolicy:
    """Authentication then rate limit of one call; None = let it through."""

    def __init__(self, tokens: TokenStore | None, limiter: RateLimiter | None,
                 metrics_open: bool = True) -> None:
        self.tokens = tokens
        self.limiter = limiter
        self.metrics_open = metrics_open

    @classmethod
    def from_settings(cls, settings) -> "AccessPolicy":
        """The policy of ``ServiceSettings`` (raises ``TokenFileError`` for an unreadable or
        empty token file)."""
        limiter = (RateLimiter(settings.rate_limit, settings.resolved_rate_burst())
                   if settings.rate_limit is not None else None)
        return cls(TokenStore.from_settings(settings.auth_token_file), limiter, settings.metrics_open)

    def is_open_http(self, path: str) -> bool:
        """Paths answered without a token and without counting against a rate limit: the probes,
        the browser views' static pages (their data calls carry the token), ``/metrics`` unless
        closed."""
        return (path in OPEN_HTTP_PATHS or path == "/viz" or path.startswith("/viz/")
                or (self.metrics_open and path == "/metrics"))

    @property
    def active(self) -> bool:
        return self.tokens is not None or self.limiter is not None

    def check(self, authorization: str | None, peer: str) -> Refusal | None:
        client = peer
        if self.tokens is not None:
            named = self.tokens.client_of(bearer_token(authorization))
            if named is None:
                return Refusal("unauthenticated", "a valid bearer token is required "
                                                  "(header authorization: Bearer <token>)")
            client = named
            CURRENT_CLIENT.set(named)
        if self.limiter is not None:
            wait = self.limiter.acquire(client)
            if wait > 0:
                return Refusal("rate_limited", f"rate limit of {self.limiter.rate:g} calls/s exceeded",
                               max(1, int(wait + 0.999)))
        return None
