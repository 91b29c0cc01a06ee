"""Long-tail events injected into a running SUMO simulation through libsumo, and their log.

Each kind has a rate in ``EventRates``; every injected event is logged as an ``Event`` with the
time span during which it acts and whether it *happened* (a forced lane change may be refused,
a light may turn green before the runner arrives). Window labels come from realised events only.

- ``hard_brake``: ``setDecel`` + ``slowDown`` to 20-60 % of the current speed at 4.5-7.5 m/s^2.
- ``cut_in``: a vehicle with a follower 3-15 m behind it in the neighbouring lane (that follower
  at least as fast) is forced over with ``setLaneChangeMode(v, 256)`` (no autonomous changes,
  only "avoid immediate collisions") + ``changeLane``; the follower is the event's ``other``.
- ``stopped_vehicle``: ``setStop`` on the vehicle's own lane, 10-30 s (a breakdown).
- ``red_light``: a vehicle 12-45 m before a red signal with a free road ahead gets
  ``setSpeedMode(v, 7)`` (ignores the signal and right of way; still keeps a safe gap to its
  leader). It counts only if it enters the junction while its link shows red.
- ``wave``: stop-and-go waves. ``EventRates.stop_and_go`` is the fraction of highway runs whose
  demand exceeds the merge capacity (see ``demand.py``); that alone gives slow, dense traffic
  but rarely the near-stops of real waves, which start from a perturbation. So in those runs a
  vehicle in dense traffic (a leader within 50 m, 5-22 m/s) now and then slows to 0.5-2 m/s at
  2.5-3.5 m/s^2 (``slowDown``) and drives on; its followers stop and go behind it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

EVENT_KINDS: tuple[str, ...] = ("hard_brake", "cut_in", "stopped_vehicle", "red_light", "wave")
LC_MODE_FORCED = 256
SPEED_MODE_RUNNER = 7  # safe speed, max accel and max decel only: no signals, no right of way
SPEED_MODE_DEFAULT = 31


@dataclass(frozen=True)
class EventRates:
    """How often each long-tail event is injected.

    Attributes:
        hard_brake: injected hard-braking manoeuvres per vehicle-hour of eligible driving.
        cut_in: forced cut-ins per vehicle-hour (only where a real cut-in gap exists).
        stopped_vehicle: breakdowns (a vehicle stops in its lane) per vehicle-hour.
        red_light: probability that a vehicle approaching a red light runs it (urban nets).
        stop_and_go: fraction of highway runs with demand above the merge capacity.
        wave: stop-and-go wave triggers per vehicle-hour of dense driving, in those runs only.
    """

    hard_brake: float = 20.0
    cut_in: float = 30.0
    stopped_vehicle: float = 0.6
    red_light: float = 0.15
    stop_and_go: float = 0.3
    wave: float = 40.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"EventRates.{name} must be a finite number >= 0, got {value!r}")
        for name in ("red_light", "stop_and_go"):
            if getattr(self, name) > 1:
                raise ValueError(f"EventRates.{name} is a probability, got {getattr(self, name)}")

    def scaled(self, factor: float) -> "EventRates":
        """Per-vehicle rates multiplied by ``factor``; probabilities capped at 1."""
        return replace(self, hard_brake=self.hard_brake * factor, cut_in=self.cut_in * factor,
                       stopped_vehicle=self.stopped_vehicle * factor,
                       red_light=min(1.0, self.red_light * factor),
                       stop_and_go=min(1.0, self.stop_and_go * factor),
                       wave=self.wave * factor)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class Event:
    """One injected event.

    Attributes:
        kind: one of ``EVENT_KINDS``.
        vehicle: SUMO id of the vehicle acted on.
        t_start, t_end: seconds; the span during which the event acts (``t_end`` grows while
            it is still going on).
        other: the cut-off follower of a cut-in, else None.
        x, y: where it started (front bumper, SUMO frame), metres.
        realised: the event happened as intended (see the module docstring).
    """

    kind: str
    vehicle: str
    t_start: float
    t_end: float
    other: str | None = None
    x: float = float("nan")
    y: float = float("nan")
    realised: bool = False
    state: dict[str, Any] = field(default_factory=dict, repr=False)

    def involves(self, vid: str) -> bool:
        return self.vehicle == vid or self.other == vid


@dataclass(frozen=True)
class Eligibility:
    """Which vehicles may be picked: past the insertion transient, moving, on a normal lane."""

    min_age_s: float
    min_odometer_m: float
    min_speed: float = 5.0
