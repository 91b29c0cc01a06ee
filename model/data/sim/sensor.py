"""How the simulated vehicles are observed: position noise and recorded-data kinematics.

SUMO's trajectories are exact: a vehicle's acceleration changes smoothly, its yaw rate is zero
between lane changes. Recorded traffic is tracked from video or sensors, and its positions carry
errors that are correlated over fractions of a second; the loaders of recorded data then derive
velocity and heading from those positions (``transforms.causal_kinematics``). The jerk, lateral
acceleration and yaw rate of recorded traffic are largely that error (the figures for NGSIM
US-101 are in ``docs/results/sim_to_real/README.md``), so a simulation calibrated to recorded
traffic has to be observed the same way.

``SensorModel.observe`` replaces each vehicle's centre ``x, y`` by ``x + e_x, y + e_y``, with
``e`` a stationary first-order autoregressive (Ornstein-Uhlenbeck) process per axis: standard
deviation ``position_std_m``, correlation time ``correlation_s``, drawn on the run's step grid so
that every window of a vehicle sees the same errors.

With ``fix_interval_s`` the tracker fixes a vehicle only now and then: each step of a track is a
fix with probability ``STEP_S / fix_interval_s`` (the first and last always are), and between two
fixes the recorded centre is the straight line between their observed positions. A track is then
stretches of constant velocity joined by kinks, which is what NGSIM's video-extracted positions
look like (a quarter of their 0.1 s second differences are under 0.4 mm, with heavy tails): a
spike at zero in the acceleration, jerk and yaw rate, and wide tails. An error process alone
widens the centre of those distributions instead.

With ``derive_kinematics`` the velocity and heading are then derived from the observed positions
exactly as the recorded-data loaders do (backward difference over ``window_s``). The default
model observes nothing: the simulation as it was.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from model.transforms import causal_kinematics
from model.data.sim.runner import STEP_S, RunRecording


@dataclass(frozen=True)
class SensorModel:
    position_std_m: float = 0.0
    correlation_s: float = 0.5
    derive_kinematics: bool = False
    fix_interval_s: float = 0.0  # mean seconds between tracker fixes; 0: every step is one

    def __post_init__(self) -> None:
        if self.position_std_m < 0 or self.correlation_s <= 0:
            raise ValueError(f"SensorModel: position_std_m must be >= 0 and correlation_s > 0, got "
                             f"{self.position_std_m} and {self.correlation_s}")
        if self.fix_interval_s < 0:
            raise ValueError(f"SensorModel: fix_interval_s must be >= 0, got {self.fix_interval_s}")

    @property
    def enabled(self) -> bool:
        return self.position_std_m > 0 or self.derive_kinematics or self.fix_interval_s > STEP_S

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> "SensorModel":
        return cls(**(d or {}))

    def errors(self, n_steps: int, n_tracks: int, rng: np.random.Generator) -> np.ndarray:
        """``[n_steps, n_tracks, 2]`` position errors on the step grid (stationary from step 0)."""
        phi = float(np.exp(-STEP_S / self.correlation_s))
        shocks = rng.standard_normal((n_steps, n_tracks, 2)) * self.position_std_m
        out = np.empty_like(shocks)
        out[0] = shocks[0]
        innovation = np.sqrt(1.0 - phi * phi)
        for k in range(1, n_steps):
            out[k] = phi * out[k - 1] + innovation * shocks[k]
        return out

    def fixes(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``[n]`` bool: which of a track's ``n`` steps the tracker fixes (first and last always)."""
        fixed = rng.random(n) < min(1.0, STEP_S / self.fix_interval_s) if self.fix_interval_s > 0 \
            else np.ones(n, dtype=bool)
        fixed[0] = fixed[-1] = True
        return fixed

    def observe(self, rec: RunRecording, rng: np.random.Generator, window_s: float) -> RunRecording:
        """``rec`` with every vehicle's centre, velocity and heading as this sensor sees them
        (changed in place; also returned). ``window_s``: the kinematics' differencing window."""
        if not self.enabled or not rec.vehicles:
            return rec
        tracks = [rec.vehicles[v] for v in sorted(rec.vehicles)]
        if self.position_std_m > 0:
            steps = max(int(tr.k[-1]) for tr in tracks) + 1
            e = self.errors(steps, len(tracks), rng)
            for j, tr in enumerate(tracks):
                tr.x = tr.x + e[tr.k, j, 0]
                tr.y = tr.y + e[tr.k, j, 1]
        if self.fix_interval_s > STEP_S:
            for tr in tracks:
                fixed = self.fixes(len(tr.k), rng)
                tr.x = np.interp(tr.k, tr.k[fixed], tr.x[fixed])
                tr.y = np.interp(tr.k, tr.k[fixed], tr.y[fixed])
        if self.derive_kinematics:
            for tr in tracks:
                tr.vx, tr.vy, tr.heading = causal_kinematics(tr.t, tr.x, tr.y, window_s)
        return rec
