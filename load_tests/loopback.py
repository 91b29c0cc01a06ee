"""Every load tool targets this machine's loopback only."""

from __future__ import annotations

import ipaddress
from urllib.parse import urlsplit

LOOPBACK_NAMES = frozenset({"localhost"})


def require_loopback_host(host: str, what: str = "target") -> str:
    """``host`` if it is a loopback name or address.

    Raises:
        ValueError: any other host (load tools never leave the machine).
    """
    bare = host.strip("[]")
    try:
        ok = ipaddress.ip_address(bare).is_loopback
    except ValueError:
        ok = bare.lower() in LOOPBACK_NAMES
    if not ok:
        raise ValueError(f"{what} {host!r} is not a loopback address: load tests run against "
                         f"127.0.0.1 / ::1 / localhost only")
    return host


def require_loopback_url(url: str) -> str:
    """``url`` (``http://127.0.0.1:8000``) if its host is loopback."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ValueError(f"URL {url!r} must look like http://127.0.0.1:PORT")
    require_loopback_host(parts.hostname, "URL host")
    return url.rstrip("/")


def require_loopback_target(target: str) -> str:
    """A gRPC ``host:port`` target on loopback."""
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"gRPC target {target!r} must be HOST:PORT, e.g. 127.0.0.1:50051")
    require_loopback_host(host, "gRPC target host")
    return target
