"""The data card of a simulated data set: what is in it, how it was made, how long-tailed it is.

Counts, kinematic percentiles of the target windows (measured from the windows' positions as
``model.data.stats`` measures them), the fraction of windows with each label, the injected and
realised events, and the settings that made it. Timing lives only under ``generation`` (and in
``datacard.*``, never in the manifest), so the shards and the manifest are byte-identical for
the same seed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from model.data.sim.events import EVENT_KINDS
from model.data.sources import SPLITS

PERCENTILES = (1, 5, 50, 95, 99)
SERIES_UNITS = {"speed": "speed_mps", "accel": "accel_mps2", "jerk": "jerk_mps3",
                "yaw_rate": "yaw_rate_radps"}
TIMING_KEY = "generation"


@dataclass
class RunSummary:
    """What one run contributed (filled by the worker, truncated by the writer)."""

    run: int
    seed: int
    split: int
    network: str
    regime: str
    veh_per_hour: float
    vehicles: int
    windows: int
    candidates: int
    collisions: int
    teleports: int
    events: dict[str, dict[str, int]] = field(default_factory=dict)
    target_ids: list[str] = field(default_factory=list)


class CardBuilder:
    """Accumulates runs' windows and summaries, then writes ``datacard.json`` / ``.md``."""

    def __init__(self) -> None:
        self.runs: list[RunSummary] = []
        self.series: dict[str, list[np.ndarray]] = {k: [] for k in SERIES_UNITS}
        self.labels: dict[str, list[np.ndarray]] = {}

    def add(self, summary: RunSummary, arrays: dict[str, np.ndarray],
            kinematics: dict[str, np.ndarray]) -> None:
        self.runs.append(summary)
        if not summary.windows:
            return
        for k in SERIES_UNITS:
            v = kinematics[k]
            self.series[k].append(v[np.isfinite(v)])
        for k, v in arrays.items():
            if k.startswith("label_"):
                self.labels.setdefault(k[len("label_"):], []).append(v)

    def card(self, profile: str, seed: int, meta: dict[str, Any]) -> dict[str, Any]:
        windows = sum(r.windows for r in self.runs)
        labels = {k: np.concatenate(v) for k, v in self.labels.items()}
        split_col = labels.get("split", np.zeros(0, np.int8))
        per_split = {}
        for name, code in SPLITS.items():
            runs = [r for r in self.runs if r.split == code and r.windows > 0]
            per_split[name] = {"windows": int((split_col == code).sum()), "runs": len(runs),
                               "vehicles": sum(r.vehicles for r in runs),
                               "targets": len({t for r in runs for t in r.target_ids})}
        frac = {k: round(float((v > 0).mean()), 4) if v.size else 0.0
                for k, v in sorted(labels.items()) if k != "split"}
        events = {kind: {what: sum(r.events.get(kind, {}).get(what, 0) for r in self.runs)
                         for what in ("injected", "realised")}
                  for kind in EVENT_KINDS}
        return {
            "source": "sim",
            "profile": profile,
            "seed": int(seed),
            "counts": {
                "windows": int(windows),
                "runs": len([r for r in self.runs if r.windows > 0]),
                "vehicles": sum(r.vehicles for r in self.runs if r.windows > 0),
                "targets": len({t for r in self.runs for t in r.target_ids}),
                "per_split": per_split,
            },
            "percentiles": {unit: _percentiles(self.series[k]) for k, unit in SERIES_UNITS.items()},
            "fraction_of_windows": frac,
            "events": events,
            "congested_runs": sum(r.regime == "congested" for r in self.runs if r.windows > 0),
            "networks": _count(r.network for r in self.runs if r.windows > 0),
            "collisions": sum(r.collisions for r in self.runs if r.windows > 0),
            "teleports": sum(r.teleports for r in self.runs if r.windows > 0),
            "runs": [{"run": r.run, "seed": r.seed, "split": r.split, "network": r.network,
                      "regime": r.regime, "veh_per_hour": round(r.veh_per_hour, 1),
                      "vehicles": r.vehicles, "windows": r.windows, "candidates": r.candidates}
                     for r in self.runs if r.windows > 0],
            **meta,
        }


def _count(items) -> dict[str, int]:
    out: dict[str, int] = {}
    for it in items:
        out[it] = out.get(it, 0) + 1
    return dict(sorted(out.items()))


def _percentiles(parts: list[np.ndarray]) -> dict[str, float]:
    v = np.concatenate(parts) if parts else np.zeros(0)
    if v.size == 0:
        return {f"p{p}": float("nan") for p in PERCENTILES}
    return {f"p{p}": round(float(np.percentile(v, p)), 4) for p in PERCENTILES}


def without_timing(card: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in card.items() if k != TIMING_KEY}


def write_card(out: Path, card: dict[str, Any]) -> None:
    (out / "datacard.json").write_text(json.dumps(card, indent=2, sort_keys=True) + "\n")
    (out / "datacard.md").write_text(card_markdown(card))


def card_markdown(card: dict[str, Any]) -> str:
    c = card["counts"]
    lines = [f"# Data card: simulated {card['profile']} windows (SUMO)", "",
             f"- simulator: {card.get('simulator', '?')}; seed {card['seed']}; "
             f"{c['runs']} runs, {c['vehicles']} vehicles, {c['windows']} windows, "
             f"{c['targets']} distinct targets",
             f"- networks: {card['networks']}; congested runs: {card['congested_runs']}; "
             f"collisions {card['collisions']}, teleports {card['teleports']} (their vehicles' "
             f"recordings end before them)", "",
             "| split | windows | runs | vehicles |", "|---|---|---|---|"]
    for name, s in c["per_split"].items():
        lines.append(f"| {name} | {s['windows']} | {s['runs']} | {s['vehicles']} |")
    lines += ["", "| quantity | " + " | ".join(f"p{p}" for p in PERCENTILES) + " |",
              "|---|" + "---|" * len(PERCENTILES)]
    for unit, p in card["percentiles"].items():
        lines.append(f"| {unit} | " + " | ".join(f"{v:.3f}" for v in p.values()) + " |")
    lines += ["", "| label | fraction of windows |", "|---|---|"]
    for k, v in card["fraction_of_windows"].items():
        lines.append(f"| {k} | {100 * v:.1f} % |")
    lines += ["", "| event | injected | realised |", "|---|---|---|"]
    for k, v in card["events"].items():
        lines.append(f"| {k} | {v['injected']} | {v['realised']} |")
    gen = card.get(TIMING_KEY)
    if gen:
        lines += ["", f"Generated in {gen['seconds']:.1f} s with {gen['workers']} workers "
                      f"({gen['samples_per_s']:.0f} windows/s)."]
    return "\n".join(lines) + "\n"
