"""Calibratable traffic parameters: multipliers on the built-in demand and driver types.

The defaults (every factor 1) reproduce the simulation as it is without a preset. A preset
(:mod:`model.data.sim.presets`) stores one ``TrafficParams`` fitted to recorded traffic by
:mod:`model.data.sim.calibrate`.

=======================  ===================================================================
``demand_scale``         main-line and ramp veh/h of every regime; urban entry flows
``green_scale``          green phases of the urban traffic lights (yellow and all-red kept)
``congested_share``      share of highway runs in the congested regime (None: the event
                         rates' ``stop_and_go``)
``free_share``           share of the free regime among the other runs (default 0.45)
``speed_factor_mean``    every driver type's desired-speed factor (mean and bounds)
``speed_factor_spread``  the std of those factors
``tau_scale``            IDM desired time headway
``accel_scale``          IDM maximum acceleration
``decel_scale``          IDM comfortable deceleration
``lc_speed_gain_scale``  eagerness to change lane for speed (SUMO ``lcSpeedGain``)
``lc_keep_right_scale``  eagerness to return right (``lcKeepRight``)
``lc_assertive_scale``   accepted gap size (``lcAssertive``: larger accepts smaller gaps)
=======================  ===================================================================
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from model.data.sim.drivers import DRIVER_TYPES, DriverType

SCALES = ("demand_scale", "green_scale", "speed_factor_mean", "speed_factor_spread", "tau_scale", "accel_scale",
          "decel_scale", "lc_speed_gain_scale", "lc_keep_right_scale", "lc_assertive_scale")


@dataclass(frozen=True)
class TrafficParams:
    demand_scale: float = 1.0
    green_scale: float = 1.0
    congested_share: float | None = None
    free_share: float = 0.45
    speed_factor_mean: float = 1.0
    speed_factor_spread: float = 1.0
    tau_scale: float = 1.0
    accel_scale: float = 1.0
    decel_scale: float = 1.0
    lc_speed_gain_scale: float = 1.0
    lc_keep_right_scale: float = 1.0
    lc_assertive_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in SCALES:
            value = getattr(self, name)
            if not 0 < value < 100:
                raise ValueError(f"TrafficParams.{name} must be a positive factor, got {value!r}")
        for name in ("congested_share", "free_share"):
            value = getattr(self, name)
            if value is not None and not 0 <= value <= 1:
                raise ValueError(f"TrafficParams.{name} is a share in [0, 1], got {value!r}")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "TrafficParams":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown traffic parameter(s) {unknown}; known: {sorted(known)}")
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def driver_type(self, d: DriverType) -> DriverType:
        """``d`` with this calibration's factors applied."""
        mean, std, lo, hi = d.speed_factor
        m = self.speed_factor_mean
        return replace(
            d, accel=d.accel * self.accel_scale, decel=d.decel * self.decel_scale,
            emergency_decel=max(d.emergency_decel, d.decel * self.decel_scale),
            tau=d.tau * self.tau_scale,
            speed_factor=(mean * m, std * self.speed_factor_spread, lo * m, hi * m),
            lc_speed_gain=d.lc_speed_gain * self.lc_speed_gain_scale,
            lc_keep_right=d.lc_keep_right * self.lc_keep_right_scale,
            lc_assertive=d.lc_assertive * self.lc_assertive_scale)

    def driver_types(self) -> tuple[DriverType, ...]:
        return tuple(self.driver_type(d) for d in DRIVER_TYPES)
