"""Canonical scene (what every data source produces) and the padded batch (what the model eats).

World frame: any fixed Cartesian frame in metres; headings in radians, counter-clockwise from
+x (the maths convention). A scene may hold only the observed history (the service) or history
and future (training windows): ``t_now`` marks the current frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import torch

AGENT_TYPES: tuple[str, ...] = ("vehicle", "pedestrian", "cyclist", "unknown")
AGENT_TYPE_INDEX: dict[str, int] = {name: i for i, name in enumerate(AGENT_TYPES)}
DEFAULT_SIZE: dict[str, tuple[float, float]] = {
    "vehicle": (4.5, 1.8),
    "pedestrian": (0.5, 0.5),
    "cyclist": (1.8, 0.6),
    "unknown": (1.0, 1.0),
}
FEATURES: tuple[str, ...] = ("x", "y", "vx", "vy", "cos_h", "sin_h")


@dataclass
class AgentTrack:
    """One agent's timestamped states.

    Attributes:
        id: agent id, unique in the scene.
        type: one of ``AGENT_TYPES``.
        t: ``[T]`` seconds, strictly increasing.
        x, y: ``[T]`` centre position, metres.
        vx, vy: ``[T]`` velocity m/s, or ``None`` (derived by finite differences).
        heading: ``[T]`` radians CCW from +x, or ``None`` (derived from smoothed positions).
        length, width: metres.
    """

    id: str
    type: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray | None = None
    vy: np.ndarray | None = None
    heading: np.ndarray | None = None
    length: float = 4.5
    width: float = 1.8

    def __post_init__(self) -> None:
        if self.type not in AGENT_TYPE_INDEX:
            raise ValueError(f"agent {self.id!r}: type {self.type!r} not in {AGENT_TYPES}")
        self.t = np.asarray(self.t, dtype=np.float64)
        self.x = np.asarray(self.x, dtype=np.float64)
        self.y = np.asarray(self.y, dtype=np.float64)
        n = self.t.shape[0]
        for name in ("x", "y", "vx", "vy", "heading"):
            v = getattr(self, name)
            if v is None:
                continue
            v = np.asarray(v, dtype=np.float64)
            setattr(self, name, v)
            if v.shape != (n,):
                raise ValueError(f"agent {self.id!r}: {name} has shape {v.shape}, t has ({n},)")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def xy(self) -> np.ndarray:
        """``[T, 2]`` positions."""
        return np.stack([self.x, self.y], axis=-1)


@dataclass
class Lane:
    """A lane centreline.

    Attributes:
        id: lane id.
        points: ``[P, 2]`` polyline in the world frame, metres, in driving direction.
    """

    id: str
    points: np.ndarray

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=np.float64).reshape(-1, 2)


@dataclass
class Scene:
    """Agents, lanes and the targets to forecast.

    Attributes:
        scene_id: unique id (source, file, window).
        agents: every agent's track.
        lanes: lane centrelines (may be empty).
        target_ids: ids of the agents to forecast.
        t_now: time of the current (last observed) frame, seconds.
        source: data source name (``sim``, ``ngsim``, ...).
        labels: per-scene event labels, e.g. ``{"hard_brake": 1, "cut_in": 0}``.
    """

    scene_id: str
    agents: list[AgentTrack]
    lanes: list[Lane]
    target_ids: list[str]
    t_now: float
    source: str = "unknown"
    labels: dict[str, Any] = field(default_factory=dict)

    def agent(self, agent_id: str) -> AgentTrack:
        for a in self.agents:
            if a.id == agent_id:
                return a
        raise KeyError(f"scene {self.scene_id!r} has no agent {agent_id!r}")


@dataclass
class Batch:
    """A padded batch in each target's frame (origin at its last observed position, x along its
    heading). Agent index 0 is the target, 1..A-1 its neighbours (nearest first).

    Shapes: B targets, A = 1 + max neighbours, T history steps, Tf future steps,
    L lane segments, P points per segment, F = len(FEATURES) = 6.

    Attributes:
        hist: ``[B, A, T, F]`` float32 (x, y, vx, vy, cos h, sin h); zeros where padded.
        hist_mask: ``[B, A, T]`` bool, True where observed.
        agent_type: ``[B, A]`` int64 index into ``AGENT_TYPES``.
        agent_size: ``[B, A, 2]`` float32 length, width.
        lanes: ``[B, L, P, 2]`` float32 lane points.
        lane_mask: ``[B, L, P]`` bool.
        fut: ``[B, Tf, 2]`` float32 ground-truth future (zeros where unknown).
        fut_mask: ``[B, Tf]`` bool.
        origin: ``[B, 2]`` float64 world position of each target frame's origin.
        theta: ``[B]`` float64 world heading of each target frame's x axis.
        t_now: ``[B]`` float64 current time.
        scene_ids, target_ids: per-row identifiers.
        lane_shape_points: optional ``[U, P, 2]`` float32, the batch's distinct lane segments,
            each translated so that its first point is the origin (``model.lane_sharing``).
        lane_shape_mask: optional ``[U, P]`` bool.
        lane_shape_index: optional ``[B, L]`` int64, row of each lane slot in
            ``lane_shape_points`` (-1 where padded). With these three the model encodes each
            distinct segment's shape once (shapes are frame-invariant) instead of once per slot.
        tail_metrics: optional ``[B, 14]`` float32 raw tail metrics of each row's history,
            computed ahead of training (they depend on the inputs only, not on the weights).
    """

    hist: torch.Tensor
    hist_mask: torch.Tensor
    agent_type: torch.Tensor
    agent_size: torch.Tensor
    lanes: torch.Tensor
    lane_mask: torch.Tensor
    fut: torch.Tensor
    fut_mask: torch.Tensor
    origin: torch.Tensor
    theta: torch.Tensor
    t_now: torch.Tensor
    scene_ids: list[str] = field(default_factory=list)
    target_ids: list[str] = field(default_factory=list)
    lane_shape_points: torch.Tensor | None = None
    lane_shape_mask: torch.Tensor | None = None
    lane_shape_index: torch.Tensor | None = None
    tail_metrics: torch.Tensor | None = None

    TENSOR_FIELDS = (
        "hist", "hist_mask", "agent_type", "agent_size", "lanes", "lane_mask",
        "fut", "fut_mask", "origin", "theta", "t_now",
    )
    SHARED_LANE_FIELDS = ("lane_shape_points", "lane_shape_mask")

    @property
    def has_shared_lanes(self) -> bool:
        return self.lane_shape_index is not None

    def __len__(self) -> int:
        return int(self.hist.shape[0])

    def to(self, device: torch.device | str) -> "Batch":
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in self.TENSOR_FIELDS + self.SHARED_LANE_FIELDS + ("lane_shape_index", "tail_metrics"):
            if kw[name] is not None:
                kw[name] = kw[name].to(device)
        return Batch(**kw)

    def index(self, idx: torch.Tensor | slice | list[int]) -> "Batch":
        """Rows ``idx`` of the batch."""
        kw: dict[str, Any] = {name: getattr(self, name)[idx] for name in self.TENSOR_FIELDS}
        rows = range(len(self))[idx] if isinstance(idx, slice) else torch.as_tensor(idx).tolist()
        kw["scene_ids"] = [self.scene_ids[i] for i in rows] if self.scene_ids else []
        kw["target_ids"] = [self.target_ids[i] for i in rows] if self.target_ids else []
        if self.has_shared_lanes:
            kw.update({name: getattr(self, name) for name in self.SHARED_LANE_FIELDS})
            kw["lane_shape_index"] = self.lane_shape_index[idx]
        if self.tail_metrics is not None:
            kw["tail_metrics"] = self.tail_metrics[idx]
        return Batch(**kw)

    def trimmed(self) -> "Batch":
        """The same batch with the agent and lane axes cut to the last slot any row uses (at
        least one neighbour slot and one lane slot are kept, so every axis stays non-empty).

        Padded slots hold zeros and a False mask, so every model output is the same to float
        rounding; a training step on a trimmed batch does less work (the padding of a shard is
        the profile's maximum, a batch's own scenes are usually far smaller)."""
        agents = max(2, _slots_used(self.hist_mask.flatten(2).any(-1)))
        lanes = max(1, _slots_used(self.lane_mask.any(-1)))
        if agents == self.hist.shape[1] and lanes == self.lanes.shape[1]:
            return self
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in ("hist", "hist_mask", "agent_type", "agent_size"):
            kw[name] = kw[name][:, :agents]
        kw["lanes"], kw["lane_mask"] = kw["lanes"][:, :lanes], kw["lane_mask"][:, :lanes]
        if self.has_shared_lanes:
            kw["lane_shape_index"] = kw["lane_shape_index"][:, :lanes]
        return Batch(**kw)


def _slots_used(valid: torch.Tensor) -> int:
    """``valid [B, S]`` -> 1 + the last slot index valid in any row (0 when none is)."""
    used = valid.any(0).nonzero()
    return int(used[-1]) + 1 if used.numel() else 0

