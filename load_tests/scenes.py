"""Load-test scenes from simulation windows: v1 ``POST /predict`` bodies in three sizes and
10 Hz frame streams for ``StreamPredict``.

A window of a shard folder (``saml simulate --out DIR``) holds each agent's history in the
target's frame (``Sample.hist``: x, y, vx, vy, cos h, sin h at the profile's step), the lane
segments near the target and the target's future. ``window_scene`` puts it back in the world
frame (``origin``, ``theta``), so a request looks like what a client on the road would send.

Sizes (agents in the window, target included), chosen from what the simulation produces:

=========  ==========  =====================================================
size       agents      targets
=========  ==========  =====================================================
small      1 - 3       the window's target
typical    5 - 12      the window's target
dense      14 or more  every vehicle with the whole history (at most 16)
=========  ==========  =====================================================

Streams (``StreamScript``): one window replayed as a sensor feed. Inside the window's history
each agent's state is interpolated to the stream's rate; after it the target follows its
recorded future and then, like every neighbour, keeps its last velocity (dead reckoning). The
lanes are sent with the first frame and, every ``lane_refresh_s``, again shifted with the target
(a client sending its local map tile as it drives), so the target keeps a map around it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from model.config import Profile, get_profile
from model.data.shards import ShardDataset
from model.scene import AGENT_TYPES
from model.transforms import Sample, from_target_frame

COORD_DECIMALS = 3  # millimetres: what a tracker would send


@dataclass(frozen=True)
class SceneSize:
    """Which windows make a request of this size, and what it asks for."""

    name: str
    min_agents: int
    max_agents: int | None
    all_targets: bool
    max_targets: int = 16

    def admits(self, num_agents: int) -> bool:
        return num_agents >= self.min_agents and (self.max_agents is None or num_agents <= self.max_agents)


SIZES: dict[str, SceneSize] = {
    "small": SceneSize("small", 1, 3, all_targets=False),
    "typical": SceneSize("typical", 5, 12, all_targets=False),
    "dense": SceneSize("dense", 14, None, all_targets=True),
    # a planner's frame: every vehicle around the ego vehicle is a target (issue 14)
    "planner": SceneSize("planner", 20, None, all_targets=True, max_targets=64),
}


@dataclass
class AgentHistory:
    """One agent of a window in the world frame; arrays ``[T_a]`` over its valid steps."""

    id: str
    type: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    heading: np.ndarray
    length: float
    width: float


@dataclass
class WindowScene:
    """A simulation window in the world frame.

    Attributes:
        agents: target first.
        lanes: ``(id, [P, 2] points)`` world frame.
        future_t, future_xy: the target's recorded future ``[Tf]``, ``[Tf, 2]`` (valid steps only).
        full_history: ids of the vehicles observed at every history step.
    """

    scene_id: str
    t_now: float
    dt: float
    agents: list[AgentHistory]
    lanes: list[tuple[str, np.ndarray]]
    future_t: np.ndarray
    future_xy: np.ndarray
    full_history: list[str] = field(default_factory=list)

    @property
    def target(self) -> AgentHistory:
        return self.agents[0]


def _agent_id(sample: Sample, row: int) -> str:
    return sample.target_id.rsplit("/", 1)[-1] if row == 0 else f"nb{row}"


def window_scene(sample: Sample, profile: Profile) -> WindowScene:
    """``sample`` (target frame) as a world-frame scene."""
    steps = sample.hist.shape[1]
    times = sample.t_now - profile.dt * np.arange(steps - 1, -1, -1)
    origin = np.asarray(sample.origin, dtype=np.float64)[None]
    theta = np.asarray([sample.theta], dtype=np.float64)
    zero = np.zeros_like(origin)
    agents, full = [], []
    for row in range(sample.hist.shape[0]):
        valid = np.asarray(sample.hist_mask[row], dtype=bool)
        if not valid.any():
            continue
        h = np.asarray(sample.hist[row][valid], dtype=np.float64)
        xy = from_target_frame(h[None, :, 0:2], origin, theta)[0]
        v = from_target_frame(h[None, :, 2:4], zero, theta)[0]
        heading = np.arctan2(h[:, 5], h[:, 4]) + sample.theta
        agent_type = AGENT_TYPES[int(sample.agent_type[row])]
        length, width = (float(s) for s in sample.agent_size[row])
        agent = AgentHistory(_agent_id(sample, row), agent_type, times[valid], xy[:, 0], xy[:, 1], v[:, 0], v[:, 1],
                             np.arctan2(np.sin(heading), np.cos(heading)), max(length, 0.1), max(width, 0.1))
        agents.append(agent)
        if valid.all() and agent_type == "vehicle":
            full.append(agent.id)
    if not agents or not sample.hist_mask[0].any():
        raise ValueError(f"window {sample.scene_id!r}: the target has no observed state")
    lanes = []
    for j in range(sample.lanes.shape[0]):
        m = np.asarray(sample.lane_mask[j], dtype=bool)
        if m.sum() >= 2:
            pts = from_target_frame(np.asarray(sample.lanes[j][m], dtype=np.float64)[None], origin, theta)[0]
            lanes.append((f"l{j}", pts))
    fut_valid = np.asarray(sample.fut_mask, dtype=bool)
    fut_t = sample.t_now + profile.dt * np.arange(1, sample.fut.shape[0] + 1)
    fut_xy = from_target_frame(np.asarray(sample.fut, dtype=np.float64)[None], origin, theta)[0]
    return WindowScene(sample.scene_id, float(sample.t_now), profile.dt, agents, lanes,
                       fut_t[fut_valid], fut_xy[fut_valid], full)


def _r(values: np.ndarray) -> list[float]:
    return np.round(values, COORD_DECIMALS).tolist()


def request_of(scene: WindowScene, size: SceneSize, num_modes: int | None = None) -> dict[str, Any]:
    """The v1 JSON request of ``scene`` for ``size`` (every column the tracker has)."""
    if size.all_targets:
        targets = [scene.target.id] + [a for a in scene.full_history if a != scene.target.id]
        targets = targets[:size.max_targets]
    else:
        targets = [scene.target.id]
    req: dict[str, Any] = {
        "scene_id": scene.scene_id,
        "agents": [{"id": a.id, "type": a.type, "t": np.round(a.t, 6).tolist(), "x": _r(a.x), "y": _r(a.y),
                    "vx": _r(a.vx), "vy": _r(a.vy), "heading": np.round(a.heading, 5).tolist(),
                    "length": round(a.length, 2), "width": round(a.width, 2)} for a in scene.agents],
        "lanes": [{"id": lane_id, "points": np.round(pts, COORD_DECIMALS).tolist()} for lane_id, pts in scene.lanes],
        "targets": targets,
    }
    if num_modes is not None:
        req["num_modes"] = num_modes
    return req


# ---- a bank of windows -------------------------------------------------------------------------
@dataclass
class SizeStats:
    """What the requests of one size carry (for the report)."""

    windows: int
    agents_mean: float
    agents_max: int
    lanes_mean: float
    targets_mean: float
    body_bytes_mean: float

    def to_dict(self) -> dict[str, float]:
        return {k: round(v, 2) if isinstance(v, float) else v for k, v in self.__dict__.items()}


class SceneBank:
    """Windows of a shard folder, grouped by size, with their request bodies pre-encoded.

    Args:
        path: shard folder (``saml simulate --out DIR``).
        max_windows: windows read (from the first shards on) to choose from.
        per_size: requests kept per size.
    """

    def __init__(self, path: str | Path, max_windows: int = 4096, per_size: int = 64) -> None:
        self.path = Path(path)
        ds = ShardDataset(self.path)
        self.profile = get_profile(ds.profile)
        counts = self._agent_counts(ds, max_windows)
        self.scenes: dict[str, list[WindowScene]] = {}
        for name, size in SIZES.items():
            rows = [i for i, n in enumerate(counts) if size.admits(int(n))]
            chosen = [window_scene(ds[i], self.profile) for i in _spread(rows, per_size)]
            self.scenes[name] = [s for s in chosen if len(s.target.t) == self.profile.history_steps]
        self._bodies: dict[str, list[bytes]] = {}
        self._histogram = np.bincount(np.asarray(counts, dtype=np.int64))

    @staticmethod
    def _agent_counts(ds: ShardDataset, max_windows: int) -> list[int]:
        counts: list[int] = []
        for arrays in ds.iter_arrays():
            counts += arrays["hist_mask"].any(axis=2).sum(axis=1).tolist()
            if len(counts) >= max_windows:
                break
        return counts[:max_windows]

    def windows(self, size: str) -> list[WindowScene]:
        """The windows of ``size``.

        Raises:
            ValueError: an unknown size, or none of the windows read has that many agents.
        """
        if size not in SIZES:
            raise ValueError(f"unknown scene size {size!r}; choose one of {sorted(SIZES)}")
        if not self.scenes[size]:
            have = {n: int(c) for n, c in enumerate(self._histogram) if c}
            s = SIZES[size]
            raise ValueError(f"{self.path}: no window with {s.min_agents}..{s.max_agents or 'any'} agents and a "
                             f"whole target history for size {size!r}; agents per window: {have}")
        return self.scenes[size]

    def requests(self, size: str, num_modes: int | None = None) -> list[dict[str, Any]]:
        return [request_of(s, SIZES[size], num_modes) for s in self.windows(size)]

    def bodies(self, size: str) -> list[bytes]:
        """Pre-encoded JSON bodies of ``size`` (encoding is not part of what is measured)."""
        if size not in self._bodies:
            self._bodies[size] = [json.dumps(r, separators=(",", ":")).encode() for r in self.requests(size)]
        return self._bodies[size]

    def stats(self, size: str) -> SizeStats:
        reqs, bodies = self.requests(size), self.bodies(size)
        return SizeStats(len(reqs), float(np.mean([len(r["agents"]) for r in reqs])),
                         max(len(r["agents"]) for r in reqs), float(np.mean([len(r["lanes"]) for r in reqs])),
                         float(np.mean([len(r["targets"]) for r in reqs])), float(np.mean([len(b) for b in bodies])))


def _spread(rows: list[int], k: int) -> list[int]:
    """``k`` of ``rows`` spread evenly over the list (deterministic)."""
    if len(rows) <= k:
        return rows
    return [rows[int(i)] for i in np.linspace(0, len(rows) - 1, k).round()]


# ---- streams -------------------------------------------------------------------------------------
@dataclass
class AgentMotion:
    """An agent's world-frame motion: interpolated over ``t``, dead reckoning after it until
    ``until`` (an agent that left the window before its end stays gone)."""

    id: str
    type: str
    t: np.ndarray
    xy: np.ndarray  # [T, 2]
    v: np.ndarray  # [T, 2]
    heading: np.ndarray  # [T] unwrapped
    length: float
    width: float
    until: float = math.inf

    def state(self, t: float) -> tuple[float, float, float, float, float] | None:
        """(x, y, vx, vy, heading) at ``t``, or None where the agent is not seen."""
        if t < self.t[0] - 1e-9 or t > self.until + 1e-9:
            return None
        if t <= self.t[-1] + 1e-9:
            x, y = np.interp(t, self.t, self.xy[:, 0]), np.interp(t, self.t, self.xy[:, 1])
            vx, vy = np.interp(t, self.t, self.v[:, 0]), np.interp(t, self.t, self.v[:, 1])
            h = float(np.interp(t, self.t, self.heading))
            return float(x), float(y), float(vx), float(vy), math.atan2(math.sin(h), math.cos(h))
        dt = t - self.t[-1]
        (x, y), (vx, vy) = self.xy[-1], self.v[-1]
        h = float(self.heading[-1])
        return float(x + vx * dt), float(y + vy * dt), float(vx), float(vy), math.atan2(math.sin(h), math.cos(h))


def _motions(scene: WindowScene) -> list[AgentMotion]:
    out = []
    for i, a in enumerate(scene.agents):
        t, xy = a.t, np.stack([a.x, a.y], -1)
        v, heading, until = np.stack([a.vx, a.vy], -1), a.heading, math.inf
        if i == 0 and scene.future_t.size:  # the target follows its recorded future
            ft, fxy = scene.future_t, scene.future_xy
            t_all = np.concatenate([t, ft])
            xy = np.concatenate([xy, fxy])
            vel = np.gradient(xy, t_all, axis=0) if t_all.size > 1 else np.zeros_like(xy)
            v = np.concatenate([v, vel[t.size:]])
            speed_heading = np.arctan2(vel[t.size:, 1], vel[t.size:, 0])
            heading = np.concatenate([heading, speed_heading])
            t = t_all
        elif a.t[-1] < scene.t_now - 1e-6:
            until = float(a.t[-1])
        out.append(AgentMotion(a.id, a.type, t, xy, v, np.unwrap(heading), a.length, a.width, until))
    return out


class StreamScript:
    """The frames one stream sends: ``frame(k)`` is the FrameIn-shaped dict of frame ``k``.

    Args:
        scene: the window replayed.
        hz: frames per second.
        lane_refresh_s: the lanes are resent (shifted with the target) this often; 0: first frame only.
        every_target: frames name no target, so the server forecasts every vehicle of the frame
            (a planner's frame); otherwise the window's target only.
    """

    def __init__(self, scene: WindowScene, hz: float = 10.0, lane_refresh_s: float = 2.0,
                 every_target: bool = False) -> None:
        if hz <= 0:
            raise ValueError(f"hz must be positive, got {hz}")
        self.scene = scene
        self.hz = hz
        self.every_target = every_target
        self.t0 = float(scene.target.t[0])
        self.lane_refresh_frames = int(round(lane_refresh_s * hz)) if lane_refresh_s > 0 else 0
        self.motions = _motions(scene)
        self._anchor = np.array(self.motions[0].state(scene.t_now)[:2])

    def timestamp(self, k: int) -> float:
        return round(self.t0 + k / self.hz, 6)

    def _lanes(self, t: float) -> list[dict[str, Any]]:
        shift = np.array(self.motions[0].state(max(t, self.scene.t_now))[:2]) - self._anchor
        return [{"id": lane_id, "points": np.round(pts + shift, COORD_DECIMALS).tolist()}
                for lane_id, pts in self.scene.lanes]

    def frame(self, k: int) -> dict[str, Any]:
        t = self.timestamp(k)
        agents = []
        for m in self.motions:
            s = m.state(t)
            if s is None:
                continue
            x, y, vx, vy, h = s
            agents.append({"id": m.id, "type": m.type, "x": round(x, COORD_DECIMALS), "y": round(y, COORD_DECIMALS),
                           "vx": round(vx, COORD_DECIMALS), "vy": round(vy, COORD_DECIMALS), "heading": round(h, 5),
                           "length": round(m.length, 2), "width": round(m.width, 2)})
        frame: dict[str, Any] = {"frame_id": k, "timestamp": t, "agents": agents,
                                 "targets": [] if self.every_target else [self.scene.target.id]}
        send_lanes = k == 0 or (self.lane_refresh_frames and k % self.lane_refresh_frames == 0)
        frame["lanes"] = self._lanes(t) if send_lanes else []
        return frame

    def history_frames(self, profile: Profile) -> int:
        """Frames before the target has the profile's whole history (answered 'skipped')."""
        return int(math.ceil(profile.history_seconds * self.hz - 1e-6))
