"""Scene -> padded, target-centric samples, and back.

- ``derive_kinematics``: velocity by a local quadratic fit of the positions (a finite difference
  that averages noise and is one-sided, yet unbiased, at the current frame), heading from the
  direction of that velocity (per-step angles of noisy positions jitter), held while the agent
  stands still.
- ``resample_track``: linear interpolation of a track onto the model's time grid.
- ``to_target_frame`` / ``from_target_frame``: origin at the target's last observed position,
  x along its heading.
- ``build_samples`` (every target of a scene at once; ``build_sample`` of one) and ``collate``:
  padding and masks for a DataLoader.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import torch

from model.config import Profile
from model.scene import AGENT_TYPE_INDEX, AgentTrack, Batch, Lane, Scene

MIN_SPEED_FOR_HEADING = 0.5  # m/s; below it the heading of the previous moving step is held


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angles to (-pi, pi]."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def finite_difference(t: np.ndarray, v: np.ndarray, edge_order: int = 2) -> np.ndarray:
    """dv/dt by central differences, second-order one-sided at the ends (exact for constant
    acceleration, so the current frame's velocity has no half-step lag); zeros for one point."""
    if t.shape[0] < 2:
        return np.zeros_like(v)
    return np.gradient(v, t, axis=0, edge_order=edge_order if t.shape[0] >= 3 else 1)


def _half_window(t: np.ndarray, seconds: float) -> int:
    """Samples on each side that span about ``seconds`` at the track's median step (>= 1)."""
    step = float(np.median(np.diff(t))) if t.shape[0] > 1 else 1.0
    return max(1, int(round(seconds / max(step, 1e-6))))


VELOCITY_HALF_WINDOW_S = 0.2  # 5 samples at 10 Hz, 3 at 5 Hz
HEADING_HALF_WINDOW_S = 0.3  # 7 samples at 10 Hz, 3 at 5 Hz


@lru_cache(maxsize=32)
def _savgol_derivative_rows(width: int) -> np.ndarray:
    """``[width, width]``: row j holds the weights giving the first derivative, at sample j of a
    window of ``width`` unit-spaced samples, of the least-squares quadratic through them."""
    tau = np.arange(width, dtype=np.float64)
    rows = []
    for j in range(width):
        v = np.stack([np.ones(width), tau - j, (tau - j) ** 2], -1)  # [width, 3]
        rows.append(np.linalg.pinv(v)[1])
    return np.stack(rows)


def _derivative_weights(t: np.ndarray, half_window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Window indices ``[n, W]`` and weights ``[n, W]`` whose dot product with the samples in
    each window is the first derivative, at that sample, of the least-squares quadratic."""
    n = t.shape[0]
    half_window = _half_window(t, half_window_s)
    width = min(2 * half_window + 1, n)
    start = np.clip(np.arange(n) - half_window, 0, n - width)  # shifted, not shrunk, at the ends
    idx = start[:, None] + np.arange(width)[None, :]
    steps = np.diff(t)
    if np.allclose(steps, steps[0], rtol=1e-3, atol=1e-6):
        return idx, _savgol_derivative_rows(width)[np.arange(n) - start] / steps[0]
    tau = t[idx] - t[:, None]
    scale = np.maximum(np.abs(tau).max(axis=1, keepdims=True), 1e-9)
    powers = np.stack([np.ones_like(tau), tau / scale, (tau / scale) ** 2], -1)  # [n, W, 3]
    ata = np.einsum("nwi,nwj->nij", powers, powers) + 1e-12 * np.eye(3)
    rows = np.linalg.solve(ata, powers.transpose(0, 2, 1))  # [n, 3, W]
    return idx, rows[:, 1] / scale


def local_quadratic_velocity(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                             half_window_s: float = VELOCITY_HALF_WINDOW_S) -> tuple[np.ndarray, np.ndarray]:
    """Velocity from a least-squares quadratic fitted to the positions in a window of
    ``2 h + 1`` samples centred on each one, ``h`` samples spanning ``half_window_s`` (shifted
    inside the track at the ends, so the last sample's window holds only the past).

    A Savitzky-Golay derivative: noise is averaged over the window, yet the estimate is exact for
    constant acceleration, also at the last sample (a moving average there would lag by half
    its width). ``x``, ``y`` may be ``[n]`` or ``[G, n]`` (G agents sharing the times ``t``).
    """
    n = t.shape[0]
    if n < 3:
        return finite_difference(t, x.T, 1).T, finite_difference(t, y.T, 1).T
    idx, w = _derivative_weights(t, half_window_s)
    return (x[..., idx] * w).sum(-1), (y[..., idx] * w).sum(-1)


def heading_from_positions(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                           half_window_s: float = HEADING_HALF_WINDOW_S,
                           fallback: float = 0.0) -> np.ndarray:
    """Heading (rad) from the direction of motion, via ``local_quadratic_velocity``; ``x``, ``y``
    ``[n]`` or ``[G, n]``.

    Steps slower than ``MIN_SPEED_FOR_HEADING`` hold the last moving heading (or the first
    later one, or ``fallback`` if the agent never moves).
    """
    n = t.shape[0]
    if n < 2:
        return np.full(np.shape(x), fallback, dtype=np.float64)
    vx, vy = local_quadratic_velocity(t, x, y, half_window_s)
    h = np.arctan2(vy, vx)
    moving = np.hypot(vx, vy) >= MIN_SPEED_FOR_HEADING
    idx = np.maximum.accumulate(np.where(moving, np.arange(n), -1), axis=-1)
    first = np.argmax(moving, axis=-1)
    idx = np.where(idx < 0, np.expand_dims(first, -1), idx)
    held = np.take_along_axis(h, idx, axis=-1)
    return np.where(moving.any(axis=-1, keepdims=True), held, fallback)


def derive_kinematics(track: AgentTrack) -> AgentTrack:
    """Fill missing vx, vy and heading. Recorded values are kept as they are."""
    vx, vy, heading = track.vx, track.vy, track.heading
    if vx is None or vy is None:
        vx, vy = local_quadratic_velocity(track.t, track.x, track.y)
    if heading is None:
        heading = heading_from_positions(track.t, track.x, track.y)
    return AgentTrack(track.id, track.type, track.t, track.x, track.y, vx, vy, heading,
                      track.length, track.width)


def resample_track(track: AgentTrack, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interpolate a kinematically complete track onto ``times``.

    Returns:
        states: ``[len(times), 5]`` x, y, vx, vy, heading (NaN outside the track's span).
        valid: ``[len(times)]`` bool, True inside the span (with a 1 ms tolerance).
    """
    assert track.vx is not None and track.vy is not None and track.heading is not None
    t = track.t
    valid = (times >= t[0] - 1e-3) & (times <= t[-1] + 1e-3)
    out = np.full((times.shape[0], 5), np.nan)
    if not valid.any():
        return out, valid
    tv = np.clip(times[valid], t[0], t[-1])
    unwrapped = np.unwrap(track.heading)
    for j, v in enumerate((track.x, track.y, track.vx, track.vy, unwrapped)):
        out[valid, j] = np.interp(tv, t, v) if t.shape[0] > 1 else v[0]
    out[valid, 4] = wrap_angle(out[valid, 4])
    return out, valid


def causal_kinematics(t: np.ndarray, x: np.ndarray, y: np.ndarray, window_s: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity and heading at each ``t`` from positions at or before it.

    ``v(t) = (p(t) - p(t - w)) / w`` with ``p(t - w)`` interpolated (``w = window_s``, shortened
    to what exists near the track start); the first sample, which has no past, takes the
    forward difference to the second. Heading is ``atan2(vy, vx)``, held from the last step
    faster than ``MIN_SPEED_FOR_HEADING`` (before the first such step: that step's heading).

    Args:
        t, x, y: ``[N]`` strictly increasing times and positions.
    Returns:
        vx, vy, heading, each ``[N]``.
    """
    n = t.shape[0]
    if n < 2:
        return np.zeros(n), np.zeros(n), np.zeros(n)
    t_back = np.maximum(t - window_s, t[0])
    x_back, y_back = np.interp(t_back, t, x), np.interp(t_back, t, y)
    span = t - t_back
    span[0] = 1.0  # filled below
    vx, vy = (x - x_back) / span, (y - y_back) / span
    vx[0] = (x[1] - x[0]) / (t[1] - t[0])
    vy[0] = (y[1] - y[0]) / (t[1] - t[0])
    heading = np.arctan2(vy, vx)
    moving = np.hypot(vx, vy) >= MIN_SPEED_FOR_HEADING
    if not moving.any():
        return vx, vy, np.zeros(n)
    idx = np.maximum.accumulate(np.where(moving, np.arange(n), -1))
    idx[idx < 0] = int(np.argmax(moving))
    return vx, vy, heading[idx]


def history_states(agents: list[AgentTrack], t_now: float, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every agent's observed kinematics on ``times``: what ``derive_kinematics`` of its
    ``observed_part`` then ``resample_track`` give one agent at a time, vectorised over the
    agents that share their time stamps (usually all of a scene: one sensor's frames).

    Returns:
        states ``[N, T, 5]`` (x, y, vx, vy, heading; NaN where not observed), valid ``[N, T]``.
    """
    N, T = len(agents), times.shape[0]
    states = np.full((N, T, 5), np.nan)
    valid = np.zeros((N, T), dtype=bool)
    groups: dict[tuple, list[tuple[int, AgentTrack]]] = {}
    for i, a in enumerate(agents):
        past = observed_part(a, t_now)
        if past is not None:
            key = (past.t.tobytes(), past.vx is None or past.vy is None, past.heading is None)
            groups.setdefault(key, []).append((i, past))
    for (_, no_v, no_h), members in groups.items():
        rows = np.array([i for i, _ in members])
        t = members[0][1].t
        ok = (times >= t[0] - 1e-3) & (times <= t[-1] + 1e-3)
        if not ok.any():
            continue
        x = np.stack([p.x for _, p in members])
        y = np.stack([p.y for _, p in members])
        if no_v:
            vx, vy = local_quadratic_velocity(t, x, y)
        else:
            vx, vy = np.stack([p.vx for _, p in members]), np.stack([p.vy for _, p in members])
        h = heading_from_positions(t, x, y) if no_h else np.stack([p.heading for _, p in members])
        channels = np.stack([x, y, vx, vy, np.unwrap(h, axis=-1)], -1)  # [G, n, 5]
        if t.shape[0] == 1:
            sampled = np.repeat(channels, int(ok.sum()), axis=1)
        else:
            tv = np.clip(times[ok], t[0], t[-1])
            j = np.clip(np.searchsorted(t, tv, side="right") - 1, 0, t.shape[0] - 2)
            w = ((tv - t[j]) / (t[j + 1] - t[j]))[None, :, None]
            sampled = channels[:, j] * (1 - w) + channels[:, j + 1] * w
        sampled[..., 4] = wrap_angle(sampled[..., 4])
        cols = np.flatnonzero(ok)
        states[rows[:, None], cols[None, :]] = sampled
        valid[rows[:, None], cols[None, :]] = True
    return states, valid


def to_target_frame(xy: np.ndarray, origin: np.ndarray, theta: float | np.ndarray) -> np.ndarray:
    """World ``[..., 2]`` -> target frame (translate to ``origin``, rotate by ``-theta``; an
    array ``theta`` broadcasts against ``xy[..., 0]``)."""
    c, s = np.cos(theta), np.sin(theta)
    d = np.asarray(xy) - origin
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def from_target_frame(xy: np.ndarray | torch.Tensor, origin, theta):
    """Target frame ``[B, ..., 2]`` -> world. ``origin`` ``[B, 2]``, ``theta`` ``[B]``.

    Works on numpy arrays and torch tensors alike (batched over the leading dimension).
    """
    lib = torch if isinstance(xy, torch.Tensor) else np
    theta = lib.asarray(theta) if lib is np else theta
    extra = xy.ndim - 2
    shape = (-1,) + (1,) * extra
    c, s = lib.cos(theta).reshape(shape), lib.sin(theta).reshape(shape)
    o = origin.reshape((-1,) + (1,) * extra + (2,))
    x = c * xy[..., 0] - s * xy[..., 1] + o[..., 0]
    y = s * xy[..., 0] + c * xy[..., 1] + o[..., 1]
    return lib.stack([x, y], -1)


def rotate_vectors(v: np.ndarray, theta: float | np.ndarray) -> np.ndarray:
    """Rotate vectors ``[..., 2]`` by ``-theta`` (world -> target frame, no translation)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], axis=-1)


def lane_segments(points: np.ndarray, spacing: float, seg_points: int) -> list[np.ndarray]:
    """Resample a polyline every ``spacing`` metres and cut it into segments of at most
    ``seg_points`` points that overlap by one point (so segments stay connected).
    ``LaneSegments.count`` says how many without resampling."""
    if points.shape[0] == 0:
        return []
    points, s = LaneSegments.arclength(points)
    if points.shape[0] == 1:
        return [points]
    n = LaneSegments.resampled_points(float(s[-1]), spacing)
    si = np.linspace(0.0, s[-1], n)
    res = np.stack([np.interp(si, s, points[:, 0]), np.interp(si, s, points[:, 1])], -1)
    step = seg_points - 1
    return [res[i:i + seg_points] for i in range(0, max(n - 1, 1), step)]


@dataclass
class Sample:
    """One target's padded arrays (``Batch`` rows before stacking); shapes as in ``Batch``
    without the leading B."""

    hist: np.ndarray
    hist_mask: np.ndarray
    agent_type: np.ndarray
    agent_size: np.ndarray
    lanes: np.ndarray
    lane_mask: np.ndarray
    fut: np.ndarray
    fut_mask: np.ndarray
    origin: np.ndarray
    theta: float
    t_now: float
    scene_id: str
    target_id: str
    labels: dict[str, int] = field(default_factory=dict)
    lane_index: np.ndarray | None = None  # [L] index into the scene's LaneSegments (-1: padding)
    tail_metrics: np.ndarray | None = None  # [14] raw tail metrics, when computed ahead of training


def stacked_polylines(polylines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Polylines ``[N_i, 2]`` as one ``[sum N_i, 2]`` float64 array and each point's polyline index."""
    sizes = [p.shape[0] for p in polylines]
    if sum(sizes) == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    points = np.concatenate([p.reshape(-1, 2) for p in polylines]).astype(np.float64, copy=False)
    return points, np.repeat(np.arange(len(polylines)), sizes)


def polyline_lengths(polylines: list[np.ndarray], points: np.ndarray | None = None,
                     owner: np.ndarray | None = None) -> np.ndarray:
    """Length in metres of each ``[N_i, 2]`` polyline (0 for fewer than two points), summed left
    to right; ``points``/``owner``: ``stacked_polylines(polylines)`` when the caller has it."""
    if points is None or owner is None:
        points, owner = stacked_polylines(polylines)
    within = owner[1:] == owner[:-1]
    step = np.hypot(*np.diff(points, axis=0).T)[within] if points.shape[0] > 1 else np.zeros(0)
    return np.bincount(owner[1:][within], weights=step, minlength=len(polylines))


@dataclass
class LaneSegments:
    """A scene's lanes cut into fixed-size segments in the world frame, once per map.

    Attributes:
        points: ``[S, P, 2]`` float64 world points (zeros where padded).
        mask: ``[S, P]`` bool.
    """

    points: np.ndarray
    mask: np.ndarray

    @classmethod
    def of(cls, lanes: list[Lane], profile: Profile) -> "LaneSegments":
        P = profile.lane_points
        segs = [seg for lane in lanes for seg in lane_segments(lane.points, profile.lane_spacing, P)]
        pts = np.zeros((len(segs), P, 2))
        mask = np.zeros((len(segs), P), dtype=bool)
        for i, seg in enumerate(segs):
            pts[i, :seg.shape[0]] = seg
            mask[i, :seg.shape[0]] = True
        return cls(pts, mask)

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @staticmethod
    def arclength(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``points`` without repeated points (steps <= 1e-6 m) and the arclength at each."""
        d = np.hypot(*np.diff(points, axis=0).T) if points.shape[0] > 1 else np.zeros(0)
        points = points[np.concatenate([[True], d > 1e-6])]
        return points, np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])

    @staticmethod
    def resampled_points(length: float, spacing: float) -> int:
        """Points ``lane_segments`` resamples a polyline of ``length`` metres to."""
        return max(int(np.ceil(length / spacing)) + 1, 2)

    @staticmethod
    def count(points: np.ndarray, spacing: float, seg_points: int) -> int:
        """``len(lane_segments(points, spacing, seg_points))``, computed without resampling (so a
        caller can refuse a lane before it costs memory: one 2-point lane of 2.5e7 m would
        resample to 1e7 points at 2.5 m)."""
        if points.shape[0] == 0:
            return 0
        points, s = LaneSegments.arclength(points)
        if points.shape[0] == 1:
            return 1
        n = LaneSegments.resampled_points(float(s[-1]), spacing)
        return len(range(0, max(n - 1, 1), seg_points - 1))

    @staticmethod
    def counts(polylines: list[np.ndarray], spacing: float, seg_points: int) -> np.ndarray:
        """``[count(p, spacing, seg_points) for p in polylines]`` as an int array, in a fixed
        number of numpy calls (a request's lanes are checked against the segment budget this way):
        the same repeated-point rule and the same left-to-right arclength sums."""
        n_lanes = len(polylines)
        points, lane = stacked_polylines(polylines)
        if points.shape[0] == 0:
            return np.zeros(n_lanes, dtype=np.int64)
        step = np.hypot(*np.diff(points, axis=0).T)
        keep = np.ones(points.shape[0], dtype=bool)
        keep[1:] = (lane[1:] != lane[:-1]) | (step > 1e-6)  # a lane's first point, or a step over 1e-6 m
        length = polyline_lengths(polylines, points[keep], lane[keep])
        kept = np.bincount(lane[keep], minlength=n_lanes)
        resampled = np.maximum(np.ceil(length / spacing).astype(np.int64) + 1, 2)
        out = -(-np.maximum(resampled - 1, 1) // (seg_points - 1))  # len(range(0, m, seg_points - 1))
        return np.where(kept == 0, 0, np.where(kept == 1, 1, out))


def _agent_features(states: np.ndarray, valid: np.ndarray, origins: np.ndarray,
                    thetas: np.ndarray) -> np.ndarray:
    """``[B, A, T, 5]`` world states -> ``[B, A, T, 6]`` features in target b's frame (x, y,
    vx, vy, cos h, sin h; ``origins [B, 2]``, ``thetas [B]``), zeros where invalid. Only the
    valid entries are transformed, each with its own target's frame."""
    feat = np.zeros((*states.shape[:-1], 6), dtype=np.float64)
    if valid.any():
        s = states[valid]
        target = np.nonzero(valid)[0]
        origin, theta = origins[target], thetas[target]
        feat[valid, 0:2] = to_target_frame(s[:, 0:2], origin, theta)
        feat[valid, 2:4] = rotate_vectors(s[:, 2:4], theta)
        h = s[:, 4] - theta
        feat[valid, 4], feat[valid, 5] = np.cos(h), np.sin(h)
    return feat


def scene_history(scene: Scene, profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """Every agent's observed states on the scene's history grid (``history_states``): what
    ``build_sample`` needs for each target of the scene, computed once for all of them."""
    return history_states(scene.agents, scene.t_now, history_times(scene.t_now, profile))


def history_times(t_now: float, profile: Profile) -> np.ndarray:
    """``[T]`` history time grid ending at ``t_now`` (current frame included)."""
    return t_now - profile.dt * np.arange(profile.history_steps - 1, -1, -1)


def future_times(t_now: float, profile: Profile) -> np.ndarray:
    """``[Tf]`` future time grid, ``t_now + dt ... t_now + Tf dt``."""
    return t_now + profile.dt * np.arange(1, profile.future_steps + 1)


def observed_part(track: AgentTrack, t_now: float) -> AgentTrack | None:
    """The track up to ``t_now`` (None if it starts later). Kinematics derived from it never see
    the future: at ``t_now`` the velocity is a backward difference and the heading smoothing
    window shrinks to past samples. A track that ends by ``t_now`` (every live stream's and
    request's) is returned as it is."""
    if track.t.shape[0] and track.t[-1] <= t_now + 1e-6:  # t increases: nothing to cut
        return track
    keep = track.t <= t_now + 1e-6
    if not keep.any():
        return None
    cut = lambda v: None if v is None else v[keep]  # noqa: E731
    return AgentTrack(track.id, track.type, track.t[keep], track.x[keep], track.y[keep],
                      cut(track.vx), cut(track.vy), cut(track.heading), track.length, track.width)


def _future_positions(track: AgentTrack, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[len(times), 2]`` interpolated positions and their validity (only x, y are used)."""
    t = track.t
    valid = (times >= t[0] - 1e-3) & (times <= t[-1] + 1e-3)
    out = np.zeros((times.shape[0], 2))
    if valid.any() and t.shape[0] > 1:
        tv = np.clip(times[valid], t[0], t[-1])
        out[valid] = np.stack([np.interp(tv, t, track.x), np.interp(tv, t, track.y)], -1)
    elif valid.any():
        out[valid] = [track.x[0], track.y[0]]
    return out, valid


def build_sample(scene: Scene, target_id: str, profile: Profile,
                 max_agents: int | None = None, max_lanes: int | None = None,
                 segments: LaneSegments | None = None,
                 history: tuple[np.ndarray, np.ndarray] | None = None) -> Sample:
    """Target-centric padded sample of ``target_id`` in ``scene`` (``build_samples`` of one)."""
    return build_samples(scene, [target_id], profile, max_agents, max_lanes, segments, history)[0]


def build_samples(scene: Scene, target_ids: list[str], profile: Profile,
                  max_agents: int | None = None, max_lanes: int | None = None,
                  segments: LaneSegments | None = None,
                  history: tuple[np.ndarray, np.ndarray] | None = None) -> list[Sample]:
    """Target-centric padded samples of ``target_ids`` in ``scene``, vectorised over the targets
    (a planner's frame asks for every vehicle of a scene).

    Neighbours are the agents observed at some history step, nearest (at the current frame, or
    their last observed step) first, within ``profile.radius``; lanes are cut into segments
    (``LaneSegments``, which callers may compute once per map and pass in) and the nearest
    ``max_lanes`` segments within the radius kept; ``Sample.lane_index`` says which. ``history``:
    ``scene_history(scene, profile)``, which callers that build samples of a scene in several
    calls compute once. Each target's arrays are those of building it alone: the same float64
    operations, element by element.
    """
    if not target_ids:
        return []
    max_agents = profile.max_agents if max_agents is None else max_agents
    max_lanes = profile.max_lanes if max_lanes is None else max_lanes
    tracks = [scene.agent(tid) for tid in target_ids]
    all_states, all_valid = scene_history(scene, profile) if history is None else history
    row = {a.id: i for i, a in enumerate(scene.agents)}
    ks = np.array([row[tid] for tid in target_ids], dtype=np.int64)
    for tid, k in zip(target_ids, ks):
        if not all_valid[k, -1]:
            raise ValueError(f"scene {scene.scene_id!r}: target {tid!r} is not observed at "
                             f"t_now={scene.t_now:.3f}")
    origins = all_states[ks, -1, 0:2].copy()  # [B, 2]
    thetas = all_states[ks, -1, 4].copy()  # [B]
    order, used = _neighbour_order(all_states, all_valid, ks, origins, profile.radius, max_agents)
    hist, mask = _target_features(all_states, all_valid, order, used, origins, thetas)
    types = np.array([AGENT_TYPE_INDEX[a.type] for a in scene.agents] + [AGENT_TYPE_INDEX["unknown"]])
    sizes = np.array([(a.length, a.width) for a in scene.agents] + [(0.0, 0.0)])
    padded = np.where(used, order, len(scene.agents))  # the padding row of types / sizes
    atype, size = types[padded].astype(np.int64), sizes[padded].astype(np.float32)

    segments = LaneSegments.of(scene.lanes, profile) if segments is None else segments
    lane_index, lanes, lane_mask = _target_lanes(segments, origins, thetas, profile.radius,
                                                 max_lanes, profile.lane_points)
    tf = future_times(scene.t_now, profile)
    samples = []
    for b, (tid, track) in enumerate(zip(target_ids, tracks)):
        origin, theta = origins[b], float(thetas[b])
        fut = np.zeros((profile.future_steps, 2))
        f_xy, f_valid = _future_positions(track, tf)
        if f_valid.any():
            fut[f_valid] = to_target_frame(f_xy[f_valid], origin, theta)
        samples.append(Sample(hist[b], mask[b], atype[b], size[b], lanes[b], lane_mask[b],
                              fut.astype(np.float32), f_valid, origin, theta, scene.t_now,
                              scene.scene_id, tid, lane_index=lane_index[b]))
    return samples


def _neighbour_order(states: np.ndarray, valid: np.ndarray, ks: np.ndarray, origins: np.ndarray,
                     radius: float, max_agents: int) -> tuple[np.ndarray, np.ndarray]:
    """Each target's agent rows, the target first, then its neighbours nearest first: agents
    observed at some history step, within ``radius`` of the target at their last observed step,
    at most ``max_agents``. ``states [N, T, 5]``, ``valid [N, T]``, ``ks [B]`` the targets' rows,
    ``origins [B, 2]`` -> rows ``[B, 1 + max_agents]`` (0 where unused) and their use (bool)."""
    B, N = ks.size, valid.shape[0]
    last = valid.shape[1] - 1 - np.argmax(valid[:, ::-1], axis=1)
    last_xy = states[np.arange(N), last, 0:2]  # [N, 2]
    dist = np.hypot(last_xy[None, :, 0] - origins[:, None, 0], last_xy[None, :, 1] - origins[:, None, 1])
    candidate = np.repeat(valid.any(axis=1)[None], B, axis=0)
    candidate[np.arange(B), ks] = False
    with np.errstate(invalid="ignore"):  # NaN distances of agents never observed: not candidates
        candidate &= dist <= radius
    near = np.argsort(np.where(candidate, dist, np.inf), axis=1, kind="stable")[:, :max_agents]
    count = np.minimum(candidate.sum(axis=1), max_agents)
    order = np.zeros((B, 1 + max_agents), dtype=np.int64)
    order[:, 0], order[:, 1:1 + near.shape[1]] = ks, near
    used = np.arange(1 + max_agents)[None] <= count[:, None]
    return np.where(used, order, 0), used


def _target_features(states: np.ndarray, valid: np.ndarray, order: np.ndarray, used: np.ndarray,
                     origins: np.ndarray, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The agents of ``order [B, A]`` (where ``used``) in each target's frame: ``hist [B, A, T,
    6]`` float32 (``_agent_features``, zeros where unobserved or unused) and ``mask [B, A, T]``."""
    mask = valid[order] & used[..., None]
    n = int(used.sum(axis=1).max())  # the slots some target uses; the rest stay zeros
    hist = np.zeros((*mask.shape, 6), dtype=np.float32)
    hist[:, :n] = _agent_features(states[order[:, :n]], mask[:, :n], origins, thetas)
    return hist, mask


def _target_lanes(segments: LaneSegments, origins: np.ndarray, thetas: np.ndarray, radius: float,
                  max_lanes: int, lane_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each target's ``max_lanes`` nearest segments (by their closest point) within ``radius``,
    nearest first, in its frame: ``lane_index [B, L]`` (-1: padding), points ``[B, L, P, 2]`` float32 and mask
    ``[B, L, P]``."""
    B, P = origins.shape[0], lane_points
    lane_index = np.full((B, max_lanes), -1, dtype=np.int64)
    lanes = np.zeros((B, max_lanes, P, 2), dtype=np.float32)
    lane_mask = np.zeros((B, max_lanes, P), dtype=bool)
    if len(segments) == 0:
        return lane_index, lanes, lane_mask
    pts = segments.points[None]  # [1, S, P, 2]
    o = origins[:, None, None, :]  # [B, 1, 1, 2]
    d = np.hypot(pts[..., 0] - o[..., 0], pts[..., 1] - o[..., 1])  # [B, S, P]
    dist = np.where(segments.mask[None], d, np.inf).min(axis=2)  # [B, S]
    count = np.minimum((dist <= radius).sum(axis=1), max_lanes)
    near = np.argsort(np.where(dist <= radius, dist, np.inf), axis=1, kind="stable")[:, :int(count.max())]
    used = np.arange(near.shape[1])[None] < count[:, None]
    m = segments.mask[near] & used[..., None]  # [B, L', P]
    local = to_target_frame(segments.points[near], o, thetas[:, None, None])
    L = near.shape[1]
    lanes[:, :L] = np.where(m[..., None], local, 0.0)
    lane_mask[:, :L] = m
    lane_index[:, :L] = np.where(used, near, -1)
    return lane_index, lanes, lane_mask


@dataclass
class SampleBlock:
    """Several samples' arrays already stacked (``ShardDataset.__getitems__``): the array
    fields of ``Sample`` with a leading ``[B]`` (``theta`` and ``t_now`` ``[B]``; ``tail_metrics``
    ``[B, 14]`` when computed ahead of training), and the ids."""

    arrays: dict[str, np.ndarray]
    scene_ids: list[str]
    target_ids: list[str]

    def __len__(self) -> int:
        return len(self.scene_ids)


def collate(samples: list[Sample] | SampleBlock) -> Batch:
    """Stack samples into a ``Batch`` (for ``DataLoader(collate_fn=collate)``)."""
    if isinstance(samples, SampleBlock):
        return _collate_block(samples)
    def stack(name: str, dtype=None) -> torch.Tensor:
        arr = np.stack([getattr(s, name) for s in samples])
        t = torch.from_numpy(arr)
        return t.to(dtype) if dtype is not None else t

    return Batch(
        hist=stack("hist", torch.float32), hist_mask=stack("hist_mask", torch.bool),
        agent_type=stack("agent_type", torch.int64), agent_size=stack("agent_size", torch.float32),
        lanes=stack("lanes", torch.float32), lane_mask=stack("lane_mask", torch.bool),
        fut=stack("fut", torch.float32), fut_mask=stack("fut_mask", torch.bool),
        origin=stack("origin", torch.float64),
        theta=torch.tensor([s.theta for s in samples], dtype=torch.float64),
        t_now=torch.tensor([s.t_now for s in samples], dtype=torch.float64),
        scene_ids=[s.scene_id for s in samples], target_ids=[s.target_id for s in samples],
        tail_metrics=(stack("tail_metrics", torch.float32)
                      if all(s.tail_metrics is not None for s in samples) else None),
    )


_BATCH_DTYPES = {"hist": torch.float32, "hist_mask": torch.bool, "agent_type": torch.int64,
                 "agent_size": torch.float32, "lanes": torch.float32, "lane_mask": torch.bool,
                 "fut": torch.float32, "fut_mask": torch.bool, "origin": torch.float64,
                 "theta": torch.float64, "t_now": torch.float64}


def _collate_block(block: SampleBlock) -> Batch:
    a = block.arrays
    fields = {name: torch.from_numpy(np.ascontiguousarray(a[name])).to(dtype)
              for name, dtype in _BATCH_DTYPES.items()}
    metrics = a.get("tail_metrics")
    return Batch(**fields, scene_ids=block.scene_ids, target_ids=block.target_ids,
                 tail_metrics=None if metrics is None else torch.from_numpy(np.ascontiguousarray(metrics)).float())
