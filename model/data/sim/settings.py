"""Run-length and window settings of a simulated data set, per profile."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

from model.data.sim.events import Eligibility
from model.data.sim.windows import WindowConfig


@dataclass(frozen=True)
class SimConfig:
    """How a simulated data set is produced.

    Attributes:
        duration_s: simulated seconds per run.
        windows: window cutting (stride, warm-up, insertion crop, windows per run at most).
        min_runs: a data set is spread over at least this many runs (when it has at least as
            many windows), so that the per-run train/val/test split has every split.
    """

    duration_s: float
    windows: WindowConfig = field(default_factory=WindowConfig)
    min_runs: int = 10

    def __post_init__(self) -> None:
        w = self.windows
        if self.duration_s <= w.warmup_s:
            raise ValueError(f"SimConfig.duration_s={self.duration_s} must exceed "
                             f"windows.warmup_s={w.warmup_s}")
        if w.max_windows < 1 or self.min_runs < 1:
            raise ValueError("SimConfig: windows.max_windows and min_runs must be >= 1")

    @classmethod
    def for_profile(cls, profile: str, **overrides: Any) -> "SimConfig":
        base = DEFAULTS.get(profile)
        if base is None:
            raise ValueError(f"no simulation settings for profile {profile!r}; "
                             f"choose one of {sorted(DEFAULTS)}")
        return replace(base, **overrides) if overrides else base

    def windows_per_run(self, scenes: int) -> int:
        """Windows taken from each run for a data set of ``scenes`` windows."""
        return max(1, min(self.windows.max_windows, -(-scenes // self.min_runs)))

    @property
    def eligibility(self) -> Eligibility:
        """Vehicles that events may pick: the same insertion crop as window targets."""
        return Eligibility(self.windows.crop_s, self.windows.crop_m)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


DEFAULTS: dict[str, SimConfig] = {
    "highway": SimConfig(duration_s=150.0, windows=WindowConfig(stride_s=1.0, warmup_s=30.0,
                                                               crop_s=5.0, crop_m=150.0,
                                                               max_windows=1000)),
    "urban": SimConfig(duration_s=240.0, windows=WindowConfig(stride_s=1.0, warmup_s=45.0,
                                                             crop_s=5.0, crop_m=30.0,
                                                             max_windows=1000)),
}
