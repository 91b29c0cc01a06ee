"""What a load run recorded (every call, full resolution) and its summary: p50/p95/p99/p99.9/max,
throughput and error counts with the warm-up excluded, as JSON and Markdown.

Latency is open-loop: ``answer time - scheduled send time``, so a slow answer that delays later
sends still shows in their latency (no coordinated omission). ``send_lag`` (actual - scheduled
send time) tells whether the client kept its schedule; a large lag means the client, not the
server, was the limit, and the run says so (``client_lag_p99_ms``).
"""

from __future__ import annotations

import csv
import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

QUANTILES: tuple[tuple[str, float], ...] = (("p50_ms", 50.0), ("p95_ms", 95.0), ("p99_ms", 99.0),
                                            ("p99.9_ms", 99.9))
# Answers that count as served (a stream frame whose target lacks history is answered 'skipped').
SERVED = frozenset({"ok", "predicted", "skipped"})


@dataclass
class RunRecord:
    """One load run, one entry per call (REST request or stream frame), times in seconds from the
    run's start.

    Attributes:
        tool: ``rest`` or ``grpc_stream``.
        scheduled: ``[N]`` when each call was due to be sent.
        send_lag: ``[N]`` actual send time - ``scheduled`` (NaN: never sent).
        latency: ``[N]`` answer time - ``scheduled`` (NaN: no answer).
        outcome: ``[N]`` ``ok`` / ``predicted`` / ``skipped`` or an error kind (``http_503``,
            ``RESOURCE_EXHAUSTED``, ``timeout``, ``no_answer``, ...).
        stream: ``[N]`` stream index (gRPC) or -1.
        duration_s: the schedule's length; warmup_s: calls scheduled before it are not summarised.
    """

    tool: str
    scheduled: np.ndarray
    send_lag: np.ndarray
    latency: np.ndarray
    outcome: np.ndarray
    stream: np.ndarray
    duration_s: float
    warmup_s: float
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.scheduled)
        for name in ("send_lag", "latency", "outcome", "stream"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"RunRecord.{name} has {len(getattr(self, name))} entries, scheduled has {n}")
        if not 0 <= self.warmup_s < self.duration_s:
            raise ValueError(f"warmup_s {self.warmup_s} must be in [0, duration_s={self.duration_s})")

    @property
    def measured(self) -> np.ndarray:
        """``[N]`` bool: scheduled after the warm-up."""
        return self.scheduled >= self.warmup_s


def latency_quantiles(latency_s: np.ndarray) -> dict[str, float | None]:
    """p50/p95/p99/p99.9/max/mean in milliseconds (None for no samples)."""
    keys = [k for k, _ in QUANTILES] + ["max_ms", "mean_ms"]
    if latency_s.size == 0:
        return dict.fromkeys(keys)
    ms = np.asarray(latency_s, dtype=np.float64) * 1e3
    out = {k: float(np.percentile(ms, q)) for k, q in QUANTILES}
    out["max_ms"], out["mean_ms"] = float(ms.max()), float(ms.mean())
    return {k: round(v, 3) for k, v in out.items()}


def summarize(record: RunRecord) -> dict[str, Any]:
    """The run's figures over the calls scheduled after the warm-up."""
    m = record.measured
    outcome = record.outcome[m]
    served = np.isin(outcome, list(SERVED))
    window = record.duration_s - record.warmup_s
    lat = record.latency[m][served]
    errors = Counter(str(o) for o in outcome[~served])
    lag = record.send_lag[m]
    lag = lag[np.isfinite(lag)]
    out: dict[str, Any] = {
        "tool": record.tool,
        "calls": int(m.sum()),
        "served": int(served.sum()),
        "offered_per_s": round(float(m.sum()) / window, 3),
        "throughput_per_s": round(float(served.sum()) / window, 3),
        "errors": int(sum(errors.values())),
        "errors_by_kind": dict(sorted(errors.items())),
        "outcomes": dict(sorted(Counter(str(o) for o in outcome).items())),
        **latency_quantiles(lat),
        "client_lag_p99_ms": round(float(np.percentile(lag, 99)) * 1e3, 3) if lag.size else None,
        "window_s": round(window, 3),
        "warmup_s": record.warmup_s,
        **record.params,
    }
    if "predicted" in out["outcomes"]:
        predicted = record.latency[m][outcome == "predicted"]
        out["predicted"] = latency_quantiles(predicted)
    return out


# ---- writing ---------------------------------------------------------------------------------------
def emit(record: RunRecord, summary: dict[str, Any], json_path: str | None, raw_path: str | None) -> int:
    """Print ``summary``, write it (and the raw latencies) where asked; exit code 1 on errors."""
    print(json.dumps(summary, indent=2))
    if json_path:
        Path(json_path).write_text(json.dumps(summary, indent=2))
    if raw_path:
        write_raw_csv(record, raw_path)
    return 0 if summary["errors"] == 0 else 1


def write_raw_csv(record: RunRecord, path: str | Path) -> Path:
    """Every call of ``record`` (warm-up included, marked) as CSV, latencies in ms."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["tool", "stream", "scheduled_s", "send_lag_ms", "latency_ms", "outcome", "warmup"])
        for i in range(len(record.scheduled)):
            w.writerow([record.tool, int(record.stream[i]), f"{record.scheduled[i]:.6f}",
                        f"{record.send_lag[i] * 1e3:.4f}", f"{record.latency[i] * 1e3:.4f}",
                        record.outcome[i], int(not record.measured[i])])
    return path


def _cell(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.2f}" if abs(v) < 1000 else f"{v:.0f}"
    if isinstance(v, dict):
        return ", ".join(f"{k}: {n}" for k, n in v.items()) or "0"
    return str(v)


def markdown_table(rows: Iterable[dict[str, Any]], columns: list[tuple[str, str]]) -> str:
    """``columns``: (key, header) pairs; missing keys show as an en dash."""
    rows = list(rows)
    lines = ["| " + " | ".join(h for _, h in columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r.get(k)) for k, _ in columns) + " |")
    return "\n".join(lines)


CLIENT_COLUMNS = [("tool", "tool"), ("offered_per_s", "offered/s"), ("throughput_per_s", "served/s"),
                  ("p50_ms", "p50 ms"), ("p95_ms", "p95 ms"), ("p99_ms", "p99 ms"), ("p99.9_ms", "p99.9 ms"),
                  ("max_ms", "max ms"), ("errors", "errors"), ("client_lag_p99_ms", "client lag p99 ms")]


def write_reports(summaries: list[dict[str, Any]], json_path: str | Path | None = None,
                  md_path: str | Path | None = None, title: str = "Load test") -> str:
    """Write the summaries as JSON and/or Markdown; returns the Markdown."""
    md = f"# {title}\n\n" + markdown_table(summaries, CLIENT_COLUMNS) + "\n"
    errors = [s for s in summaries if s["errors"]]
    for s in errors:
        md += f"\n{s['tool']} errors: {_cell(s['errors_by_kind'])}\n"
    if json_path:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps(summaries, indent=2) + "\n")
    if md_path:
        Path(md_path).parent.mkdir(parents=True, exist_ok=True)
        Path(md_path).write_text(md)
    return md
