"""Cut a run's recording into labelled training windows (one target per window).

Window rule (profile ``p``, simulation step 0.1 s, ``s = p.dt / 0.1`` steps per profile step):

- the current frame ``t_now`` lies on the stride grid (``stride_s``, default 1 s) and the whole
  window ``[t_now - p.history_seconds, t_now + p.future_seconds]`` lies after ``warmup_s``;
- the target is recorded over the whole window, never collided or teleported, and its history
  starts past its insertion transient: at least ``crop_s`` after insertion *and* ``crop_m``
  driven (SUMO inserts vehicles at the safe speed for the gap it finds, and the first seconds
  and metres hold most of a run's hard decelerations);
- neighbours are the other vehicles recorded at some history step near the target; every
  track is sampled at the profile's step and trimmed to the window;
- lanes are the lane pieces (internal junction lanes included) near the target.

Ids: agents ``f"run{r:04d}/{sumo_id}"`` (unique in a data set), scenes
``f"sim/run{r:04d}/{t_now:.2f}/{sumo_id}"``.

Labels per window (ints): ``lane_change`` (the target's lane index changes on one edge),
``hard_brake`` and ``stop_and_go`` (measured from the window's positions, as
``model.data.stats`` measures them), ``event_hard_brake`` (an injected hard brake acts on the
target), ``cut_in`` (the target cuts in or is cut off), ``stopped_vehicle`` (the target is
stopped by a breakdown, or drives within the profile radius of one), ``red_light`` (the target
runs a red light), ``split``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.config import Profile
from model.data.shards import samples_to_arrays
from model.data.sim.events import Event
from model.data.sim.maps import lane_pieces
from model.data.sim.runner import STEP_S, RunRecording, VehicleTrack
from model.data.stats import window_kinematics
from model.scene import AgentTrack, Scene
from model.transforms import build_sample

DIST_TOLERANCE_M = 1e-3  # neighbours are pre-selected as build_sample selects them, with slack
EVENT_LABELS: dict[str, str] = {"hard_brake": "event_hard_brake", "cut_in": "cut_in",
                                "stopped_vehicle": "stopped_vehicle", "red_light": "red_light"}
LABEL_DEFINITIONS: dict[str, str] = {
    "hard_brake": "target's d(speed)/dt below -4 m/s^2 somewhere in the window (from positions, "
                  "as model.data.stats)",
    "lane_change": "target's lane index changes on one edge within the window",
    "stop_and_go": "target's speed spans >= 5 m/s with a minimum <= 3 m/s (as model.data.stats)",
    "cut_in": "target cuts in (forced) or is the follower cut off, within the window",
    "stopped_vehicle": "target is stopped by a breakdown, or passes within the profile radius "
                       "of one",
    "red_light": "target runs a red light within the window",
    "event_hard_brake": "an injected hard brake acts on the target within the window",
    "split": "0 train, 1 val, 2 test (by run)",
}
LABEL_NAMES: tuple[str, ...] = tuple(LABEL_DEFINITIONS)


@dataclass(frozen=True)
class WindowConfig:
    """How windows are cut from a run (see the module docstring)."""

    stride_s: float = 1.0
    warmup_s: float = 30.0
    crop_s: float = 5.0
    crop_m: float = 100.0
    max_windows: int = 1000


@dataclass
class RunWindows:
    """The windows of one run, ready for ``ShardWriter.add_arrays``.

    Attributes:
        arrays: shard arrays (``samples_to_arrays``) with ``label_*``; N rows.
        kinematics: the target's ``speed``, ``accel``, ``jerk``, ``yaw_rate`` ``[N, S]``
            (float32, NaN where undefined; see ``target_kinematics``).
        target_age_s: ``[N]`` seconds from the target's insertion to its first history frame.
        target_odometer_m: ``[N]`` metres it had driven by then.
        candidates: windows the run offered before sub-sampling to ``max_windows``.
    """

    arrays: dict[str, np.ndarray]
    kinematics: dict[str, np.ndarray]
    target_age_s: np.ndarray
    target_odometer_m: np.ndarray
    candidates: int

    def __len__(self) -> int:
        return int(self.arrays["hist"].shape[0]) if self.arrays else 0

    def head(self, n: int) -> "RunWindows":
        """The first ``n`` windows."""
        return RunWindows({k: v[:n] for k, v in self.arrays.items()},
                          {k: v[:n] for k, v in self.kinematics.items()},
                          self.target_age_s[:n], self.target_odometer_m[:n], self.candidates)


def steps_per_frame(profile: Profile) -> int:
    s = profile.dt / STEP_S
    if abs(s - round(s)) > 1e-9 or round(s) < 1:
        raise ValueError(f"profile {profile.name!r}: dt={profile.dt} is not a multiple of the "
                         f"simulation step {STEP_S}")
    return int(round(s))


def piece_length(profile: Profile) -> float:
    """Lane piece length that ``build_sample`` keeps as one segment."""
    return 0.999 * (profile.lane_points - 1) * profile.lane_spacing


class WindowCutter:
    """Windows of one ``RunRecording`` for ``profile``."""

    def __init__(self, rec: RunRecording, profile: Profile, config: WindowConfig,
                 split: int) -> None:
        self.rec, self.p, self.cfg, self.split = rec, profile, config, split
        self.s = steps_per_frame(profile)
        self.hist_steps = (profile.history_steps - 1) * self.s
        self.fut_steps = profile.future_steps * self.s
        self.ids = sorted(rec.vehicles)
        self._col = {v: j for j, v in enumerate(self.ids)}
        self.tracks: list[VehicleTrack] = [rec.vehicles[v] for v in self.ids]
        self.edge_of_lane, self.index_of_lane = rec.lane_edge_and_index()
        self.pieces = lane_pieces(rec.network, piece_length(profile))
        self._grid_positions()
        self._events_by_vehicle()

    # -- setup ------------------------------------------------------------------------------
    def _grid_positions(self) -> None:
        """``X, Y`` ``[G, V]``: centre of every vehicle at every profile-step grid row."""
        n_rows = self.rec.n_steps // self.s + 1
        self.X = np.full((n_rows, len(self.tracks)), np.nan)
        self.Y = np.full_like(self.X, np.nan)
        for j, tr in enumerate(self.tracks):
            on_grid = tr.k % self.s == 0
            g = tr.k[on_grid] // self.s
            self.X[g, j], self.Y[g, j] = tr.x[on_grid], tr.y[on_grid]

    def _events_by_vehicle(self) -> None:
        self.events: dict[str, list[Event]] = {}
        self.stops: list[tuple[Event, np.ndarray]] = []
        for ev in self.rec.events:
            if not ev.realised:
                continue
            self.events.setdefault(ev.vehicle, []).append(ev)
            if ev.other is not None:
                self.events.setdefault(ev.other, []).append(ev)
            if ev.kind == "stopped_vehicle" and ev.vehicle in self.rec.vehicles:
                tr = self.rec.vehicles[ev.vehicle]
                i = int(np.clip(round(ev.t_end / STEP_S) - tr.k[0], 0, len(tr.k) - 1))
                self.stops.append((ev, np.array([tr.x[i], tr.y[i]])))

    # -- candidates -------------------------------------------------------------------------
    def candidates(self) -> list[tuple[int, str]]:
        """All ``(k_now, vehicle id)`` windows of the run, sorted."""
        stride = max(int(round(self.cfg.stride_s / STEP_S)), 1)
        stride = int(np.lcm(stride, self.s))  # t_now must lie on the profile grid too
        warm_k = int(np.ceil(self.cfg.warmup_s / STEP_S))
        out = []
        for tr in self.tracks:
            if tr.tainted_s is not None:
                continue
            past = (tr.t - tr.depart_s >= self.cfg.crop_s - 1e-9) & (tr.odometer >= self.cfg.crop_m)
            if not past.any():
                continue
            first = int(tr.k[int(np.argmax(past))])
            lo = max(first, warm_k) + self.hist_steps
            hi = int(tr.k[-1]) - self.fut_steps
            start = -(-lo // stride) * stride
            out.extend((k, tr.id) for k in range(start, hi + 1, stride))
        out.sort()
        return out

    def select(self, rng: np.random.Generator) -> tuple[list[tuple[int, str]], int]:
        cands = self.candidates()
        if len(cands) <= self.cfg.max_windows:
            return cands, len(cands)
        pick = np.sort(rng.choice(len(cands), size=self.cfg.max_windows, replace=False))
        return [cands[i] for i in pick], len(cands)

    # -- one window -------------------------------------------------------------------------
    def _slice(self, tr: VehicleTrack, k0: int, k1: int) -> np.ndarray:
        """Indices into ``tr`` of its grid steps within ``[k0, k1]``."""
        lo = max(k0, int(tr.k[0]))
        lo = -(-lo // self.s) * self.s
        hi = min(k1, int(tr.k[-1]))
        return np.arange(lo, hi + 1, self.s) - int(tr.k[0])

    def _agent(self, tr: VehicleTrack, k0: int, k1: int) -> AgentTrack | None:
        idx = self._slice(tr, k0, k1)
        if idx.size == 0:
            return None
        return AgentTrack(f"{self.rec.spec.name}/{tr.id}", "vehicle", tr.k[idx] * STEP_S,
                          tr.x[idx], tr.y[idx], tr.vx[idx], tr.vy[idx], tr.heading[idx],
                          tr.length, tr.width)

    def _neighbours(self, k_now: int, j: int, xy: np.ndarray) -> np.ndarray:
        """Columns of the vehicles ``build_sample`` keeps as neighbours of target column ``j``:
        observed at some history step and, at the last of them, within the profile radius;
        nearest first, at most ``max_agents`` (ties at the cut kept)."""
        g_now, g0 = k_now // self.s, (k_now - self.hist_steps) // self.s
        X, Y = self.X[g0:g_now + 1], self.Y[g0:g_now + 1]  # [H, V]
        seen = ~np.isnan(X)
        last = X.shape[0] - 1 - np.argmax(seen[::-1], axis=0)
        cols = np.arange(X.shape[1])
        d = np.hypot(X[last, cols] - xy[0], Y[last, cols] - xy[1])
        d[~seen.any(axis=0)] = np.inf
        d[j] = np.inf
        near = np.flatnonzero(d <= self.p.radius + DIST_TOLERANCE_M)
        near = near[np.argsort(d[near], kind="stable")]
        if near.size > self.p.max_agents:
            cut = d[near[self.p.max_agents - 1]] + DIST_TOLERANCE_M
            near = near[d[near] <= cut]
        return near

    def scene(self, k_now: int, vid: str) -> tuple[Scene, dict[str, int]]:
        k0, k1 = k_now - self.hist_steps, k_now + self.fut_steps
        j = self._col[vid]
        xy = np.array([self.X[k_now // self.s, j], self.Y[k_now // self.s, j]])
        target = self.tracks[j]
        agents = [self._agent(target, k0, k1)]
        agents += [a for i in self._neighbours(k_now, j, xy)
                   if (a := self._agent(self.tracks[i], k0, k1))]
        lanes = self.pieces.near_merged(xy, self.p.radius)
        t_now = k_now * STEP_S
        name = self.rec.spec.name
        scene = Scene(f"sim/{name}/{t_now:.2f}/{vid}", agents, lanes, [agents[0].id], t_now,
                      source="sim")
        return scene, self._labels(target, k0, k1)

    def _labels(self, tr: VehicleTrack, k0: int, k1: int) -> dict[str, int]:
        i0, i1 = k0 - int(tr.k[0]), k1 - int(tr.k[0])
        lanes = tr.lane[i0:i1 + 1]
        edge, index = self.edge_of_lane[lanes], self.index_of_lane[lanes]
        changed = (edge[1:] == edge[:-1]) & (index[1:] != index[:-1])
        t0, t1 = k0 * STEP_S, k1 * STEP_S
        labels = {name: 0 for name in LABEL_NAMES}
        labels["lane_change"] = int(changed.any())
        labels["split"] = self.split
        for ev in self.events.get(tr.id, ()):
            if ev.kind in EVENT_LABELS and ev.t_start <= t1 and ev.t_end >= t0:
                labels[EVENT_LABELS[ev.kind]] = 1
        if not labels["stopped_vehicle"]:
            labels["stopped_vehicle"] = int(self._near_stop(tr, i0, i1, t0, t1))
        return labels

    def _near_stop(self, tr: VehicleTrack, i0: int, i1: int, t0: float, t1: float) -> bool:
        for ev, where in self.stops:
            a, b = max(t0, ev.t_start), min(t1, ev.t_end)
            if a > b or ev.vehicle == tr.id:
                continue
            ia = i0 + int(round((a - t0) / STEP_S))
            ib = i0 + int(round((b - t0) / STEP_S))
            d = np.hypot(tr.x[ia:ib + 1] - where[0], tr.y[ia:ib + 1] - where[1])
            if d.size and d.min() <= self.p.radius:
                return True
        return False

    # -- all windows --------------------------------------------------------------------------
    def cut(self, rng: np.random.Generator) -> RunWindows:
        chosen, n_candidates = self.select(rng)
        samples, labels, age, odo = [], [], [], []
        for k_now, vid in chosen:
            scene, lab = self.scene(k_now, vid)
            samples.append(build_sample(scene, scene.target_ids[0], self.p))
            labels.append(lab)
            tr = self.rec.vehicles[vid]
            i0 = k_now - self.hist_steps - int(tr.k[0])
            age.append(tr.t[i0] - tr.depart_s)
            odo.append(tr.odometer[i0])
        if not samples:
            return RunWindows({}, {}, np.zeros(0), np.zeros(0), n_candidates)
        arrays = samples_to_arrays(samples, labels)
        kin = target_kinematics(arrays, self.p.dt)
        arrays["label_hard_brake"] = kin.pop("hard_brake").astype(np.int8)
        arrays["label_stop_and_go"] = kin.pop("stop_and_go").astype(np.int8)
        return RunWindows(arrays, kin, np.asarray(age), np.asarray(odo), n_candidates)


def target_kinematics(arrays: dict[str, np.ndarray], dt: float) -> dict[str, np.ndarray]:
    """The target's kinematics exactly as ``model.data.stats.window_kinematics`` measures them.

    Lanes are left out (all masked): the lateral displacement, the only quantity that needs
    them, is not used here, and the nearest-lane search is most of that function's cost.

    Returns:
        ``hard_brake``, ``stop_and_go`` ``[N]`` bool; ``speed``, ``accel``, ``jerk``,
        ``yaw_rate`` ``[N, S]`` float32 (NaN where undefined).
    """
    n, p = arrays["hist"].shape[0], arrays["lanes"].shape[2]
    no_lanes = {**arrays, "lanes": np.zeros((n, 1, p, 2), np.float32),
                "lane_mask": np.zeros((n, 1, p), bool)}
    kin = window_kinematics(no_lanes, dt)
    out = {k: kin[k].astype(np.float32) for k in ("speed", "accel", "jerk", "yaw_rate")}
    out["hard_brake"], out["stop_and_go"] = kin["hard_brake"], kin["stop_and_go"]
    return out
