"""The tail-event explorer's memory: the last N forecasts whose Tail-Index category is among the
model's top categories, for ``GET /v1/tail-events``.

A bounded ring buffer (``collections.deque(maxlen=N)`` under a lock): it never holds more than
``capacity`` entries, whatever the load, and an entry is at most its request (kept only when
its JSON is within ``max_request_bytes``, so a page can show the scene again) plus a few numbers.
With authentication on, each entry remembers its client (the token's name) and a client lists
only its own: one tenant never sees another's inputs.
"""

from __future__ import annotations

import json
import math
import threading
from collections import deque
from dataclasses import asdict, dataclass
from typing import Any, Sequence

TOP_METRICS = 3


@dataclass(frozen=True)
class TailEvent:
    """One forecast target in a top tail category."""

    time: float  # unix seconds, when the answer was ready
    scene_id: str | None
    agent_id: str
    tail_index: float
    tail_index_std: float | None
    tail_category: int
    top_metrics: list[dict[str, float | str]]  # the metrics furthest above their training mean
    latency_ms: float
    client: str | None
    request_json: str | None  # the v1 request as JSON, when small enough to keep (decoded when read)

    def public(self, with_request: bool = False) -> dict[str, Any]:
        out = asdict(self)
        out.pop("client")
        text = out.pop("request_json")
        if with_request:
            out["request"] = None if text is None else json.loads(text)
        else:
            out["has_request"] = text is not None
        return out


def top_metrics(metrics: dict[str, float], mean: Sequence[float], std: Sequence[float],
                names: Sequence[str], k: int = TOP_METRICS) -> list[dict[str, float | str]]:
    """The ``k`` metrics with the largest z-score ``(log1p(m) - mean) / std`` (the statistics
    the model normalises its Tail-Perceiver input with)."""
    scored = []
    for name, mu, sd in zip(names, mean, std, strict=True):
        value = metrics[name]
        scored.append((name, value, (math.log1p(max(value, 0.0)) - mu) / max(sd, 1e-9)))
    scored.sort(key=lambda x: -x[2])
    return [{"name": n, "value": v, "z": round(z, 3)} for n, v, z in scored[:k]]


class TailEventBuffer:
    """The last ``capacity`` tail events (thread-safe; ``capacity`` 0 keeps nothing)."""

    def __init__(self, capacity: int, min_category: int) -> None:
        self.capacity, self.min_category = capacity, min_category
        self._entries: deque[tuple[int, TailEvent]] = deque(maxlen=max(capacity, 1))  # (id, event)
        self._lock = threading.Lock()
        self._next_id = 0

    @property
    def enabled(self) -> bool:
        return self.capacity > 0

    def wants(self, tail_category: int) -> bool:
        return self.enabled and tail_category >= self.min_category

    def add(self, event: TailEvent) -> int:
        """Keep ``event`` (the oldest goes when full); returns its id."""
        with self._lock:
            self._next_id += 1
            self._entries.append((self._next_id, event))
            return self._next_id

    def __len__(self) -> int:
        with self._lock:
            return len(self._entries)

    def _visible(self, client: str | None, auth: bool) -> list[tuple[int, TailEvent]]:
        """The entries ``client`` may see (all without ``auth``), oldest first."""
        with self._lock:
            entries = list(self._entries)
        return [(i, e) for i, e in entries if not auth or e.client == client]

    def listing(self, client: str | None, auth: bool) -> list[dict[str, Any]]:
        """Newest first; with ``auth`` only ``client``'s own events."""
        return [{"id": i, **e.public()} for i, e in reversed(self._visible(client, auth))]

    def get(self, event_id: int, client: str | None, auth: bool) -> dict[str, Any] | None:
        return next(({"id": i, **e.public(with_request=True)} for i, e in self._visible(client, auth)
                     if i == event_id), None)
