"""Named simulation presets: a profile, event rates and traffic parameters fitted to recorded
traffic, stored as JSON in ``model/data/sim/presets/NAME.json`` (``saml simulate --preset NAME``).

A preset file::

    {"name": "highway-us101", "profile": "highway", "description": "...",
     "event_rates": {...EventRates...}, "traffic": {...TrafficParams...},
     "sensor": {...SensorModel...},  # optional: how the vehicles are observed (default: exactly)
     "calibration": {"target": "SOURCE:PATH", "command": "...", "trials": N, ...}}

``calibration`` records how the parameters were found (:mod:`model.data.sim.calibrate`); it is
provenance only and does not change what is simulated.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from model.data.sim.events import EventRates
from model.data.sim.sensor import SensorModel
from model.data.sim.traffic import TrafficParams

PRESET_DIR = Path(__file__).parent / "presets"


@dataclass(frozen=True)
class Preset:
    name: str
    profile: str
    rates: EventRates
    traffic: TrafficParams
    description: str = ""
    calibration: dict[str, Any] = field(default_factory=dict)
    sensor: SensorModel = field(default_factory=SensorModel)

    def to_dict(self) -> dict[str, Any]:
        out = {"name": self.name, "profile": self.profile, "description": self.description,
               "event_rates": self.rates.to_dict(), "traffic": self.traffic.to_dict()}
        if self.sensor.enabled:
            out["sensor"] = self.sensor.to_dict()
        return {**out, "calibration": self.calibration}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Preset":
        missing = sorted({"name", "profile", "event_rates", "traffic"} - set(d))
        if missing:
            raise ValueError(f"preset {d.get('name', '?')!r}: missing key(s) {missing}")
        return cls(d["name"], d["profile"], EventRates(**d["event_rates"]),
                   TrafficParams.from_dict(d["traffic"]), d.get("description", ""),
                   d.get("calibration", {}), SensorModel.from_dict(d.get("sensor")))

    def write(self, directory: str | Path = PRESET_DIR) -> Path:
        path = Path(directory) / f"{self.name}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path


def available_presets(directory: str | Path = PRESET_DIR) -> list[str]:
    return sorted(p.stem for p in Path(directory).glob("*.json"))


def load_preset(name: str, directory: str | Path = PRESET_DIR) -> Preset:
    """The preset ``name`` (a file stem in ``directory``)."""
    path = Path(directory) / f"{name}.json"
    if not path.is_file():
        raise ValueError(f"unknown simulation preset {name!r}; available: {available_presets(directory)}")
    return Preset.from_dict(json.loads(path.read_text()))
