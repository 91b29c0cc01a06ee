"""Heterogeneous drivers: a SUMO ``vTypeDistribution`` of normal, aggressive, calm and truck.

Car following is IDM, not SUMO's default Krauss: Krauss' random dawdling (``sigma``) redrawn
every 0.1 s step makes the acceleration flip sign step after step, which no real driver does.
IDM is deterministic and smooth; heterogeneity comes from each type's ``tau``, ``accel``,
``decel``, ``speedFactor`` distribution and lane-change temperament, and ``sigma`` is kept at 0
(with ``sigmaStep = 1`` should a type ever switch back to Krauss).

Lateral motion: with ``--lanechange.duration 3`` a lane change takes 3 s instead of one step;
``lcMaxSpeedLatStanding = 0`` and ``lcMaxSpeedLatFactor = 0.15`` stop vehicles from sliding
sideways while (nearly) standing, which would give absurd yaw rates.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

DISTRIBUTION_ID = "drivers"
LATERAL = {"lcMaxSpeedLatStanding": "0", "lcMaxSpeedLatFactor": "0.15"}


@dataclass(frozen=True)
class DriverType:
    """One SUMO vType. Accelerations in m/s^2, ``tau`` (desired time headway) in s."""

    id: str
    probability: float
    accel: float
    decel: float
    emergency_decel: float
    tau: float
    speed_factor: tuple[float, float, float, float]  # SUMO normc(mean, std, min, max)
    lc_speed_gain: float
    lc_cooperative: float
    lc_keep_right: float
    lc_assertive: float
    length: float
    width: float
    min_gap: float = 2.5
    max_speed: float | None = None
    vclass: str = "passenger"
    sigma: float = 0.0

    def to_xml(self, probability: float) -> str:
        attrs = {
            "id": self.id, "probability": f"{probability:.4f}", "vClass": self.vclass,
            "carFollowModel": "IDM", "accel": self.accel, "decel": self.decel,
            "emergencyDecel": self.emergency_decel, "tau": self.tau, "sigma": self.sigma,
            "sigmaStep": "1", "speedFactor": "normc({:g},{:g},{:g},{:g})".format(*self.speed_factor),
            "lcSpeedGain": self.lc_speed_gain, "lcCooperative": self.lc_cooperative,
            "lcKeepRight": self.lc_keep_right, "lcAssertive": self.lc_assertive,
            "length": self.length, "width": self.width, "minGap": self.min_gap, **LATERAL,
        }
        if self.max_speed is not None:
            attrs["maxSpeed"] = self.max_speed
        body = " ".join(f"{k}={quoteattr(str(v))}" for k, v in attrs.items())
        return f"        <vType {body}/>"


DRIVER_TYPES: tuple[DriverType, ...] = (
    DriverType("normal", 0.55, accel=2.6, decel=4.5, emergency_decel=9.0, tau=1.4,
               speed_factor=(1.0, 0.08, 0.8, 1.2), lc_speed_gain=1.0, lc_cooperative=1.0,
               lc_keep_right=1.0, lc_assertive=1.0, length=4.6, width=1.8),
    DriverType("aggressive", 0.15, accel=3.5, decel=6.0, emergency_decel=9.0, tau=0.9,
               speed_factor=(1.1, 0.06, 0.95, 1.25), lc_speed_gain=3.0, lc_cooperative=0.3,
               lc_keep_right=0.3, lc_assertive=3.0, length=4.4, width=1.8, min_gap=1.5),
    DriverType("calm", 0.20, accel=1.8, decel=3.5, emergency_decel=9.0, tau=1.8,
               speed_factor=(0.9, 0.06, 0.75, 1.05), lc_speed_gain=0.5, lc_cooperative=1.0,
               lc_keep_right=2.0, lc_assertive=0.7, length=4.8, width=1.85, min_gap=3.0),
    DriverType("truck", 0.10, accel=1.0, decel=3.5, emergency_decel=7.0, tau=1.8,
               speed_factor=(1.0, 0.05, 0.9, 1.1), lc_speed_gain=0.5, lc_cooperative=1.0,
               lc_keep_right=3.0, lc_assertive=1.0, length=12.0, width=2.5, min_gap=3.0,
               max_speed=25.0, vclass="truck"),
)
DRIVER_TYPE_BY_ID: dict[str, DriverType] = {d.id: d for d in DRIVER_TYPES}


def vtype_distribution_xml(truck_share: float | None = None,
                           types: tuple[DriverType, ...] = DRIVER_TYPES) -> str:
    """The ``<vTypeDistribution>`` element of ``types``; ``truck_share`` rescales the truck
    probability."""
    probs = {d.id: d.probability for d in types}
    if truck_share is not None:
        if not 0.0 <= truck_share < 1.0:
            raise ValueError(f"truck_share must be in [0, 1), got {truck_share}")
        others = sum(p for k, p in probs.items() if k != "truck")
        probs = {k: (truck_share if k == "truck" else p * (1 - truck_share) / others)
                 for k, p in probs.items()}
    lines = [f'    <vTypeDistribution id="{DISTRIBUTION_ID}">']
    lines += [d.to_xml(probs[d.id]) for d in types]
    lines.append("    </vTypeDistribution>")
    return "\n".join(lines)
