"""Counts and long-tail statistics of a data set, measured from the windows' kinematics.

Per window, on the target's whole trajectory (history + future) at the profile's step:

- speed from position differences, smoothed by a centred 3-step mean (positions of real data
  carry measurement noise that a raw second difference turns into spurious decelerations);
- ``hard_brake``: longitudinal acceleration (d speed / dt) below -4 m/s^2 at some step;
- ``lane_change``: lateral displacement relative to the local lane direction, accumulated over
  the window, of at least ``LANE_CHANGE_M`` (2 m, a bit over half a 3.5 m lane). The lane
  direction is the tangent of the nearest lane point within ``LANE_SNAP_M``; past the mapped
  area the last snapped direction is kept, and with no lane at all the target frame's x axis
  (its heading at the current frame) stands in;
- ``stop_and_go``: speed range of at least 5 m/s with a minimum of at most 3 m/s.

Injected/recorded event labels (``label_*`` in shards) are reported beside these, not instead.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
from torch.utils.data import ConcatDataset, Dataset

from model.data.shards import ARRAY_FIELDS, LABEL_PREFIX, ShardDataset

HARD_BRAKE = -4.0
LANE_CHANGE_M = 2.0
LANE_SNAP_M = 6.0
STOP_MAX_SPEED, STOP_GO_RANGE = 3.0, 5.0
PERCENTILES = (1, 5, 50, 95, 99)


def _iter_chunks(ds: Dataset, chunk: int = 1024) -> Iterator[dict[str, np.ndarray]]:
    if isinstance(ds, ShardDataset):
        yield from ds.iter_arrays()
        return
    if isinstance(ds, ConcatDataset):
        for part in ds.datasets:
            yield from _iter_chunks(part, chunk)
        return
    for start in range(0, len(ds), chunk):
        items = [ds[i] for i in range(start, min(start + chunk, len(ds)))]
        out = {n: np.stack([np.asarray(getattr(s, n)) for s in items]) for n in ARRAY_FIELDS}
        out["target_id"] = np.array([s.target_id for s in items])
        for k in sorted({k for s in items for k in s.labels}):
            out[LABEL_PREFIX + k] = np.array([s.labels.get(k, 0) for s in items])
        yield out


def _smooth3(v: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Centred 3-step mean over valid entries along the last axis (NaN where invalid)."""
    x = np.where(valid, v, 0.0)
    w = valid.astype(np.float64)
    pad = lambda a: np.pad(a, [(0, 0)] * (a.ndim - 1) + [(1, 1)])  # noqa: E731
    xs, ws = pad(x), pad(w)
    num = xs[..., :-2] + xs[..., 1:-1] + xs[..., 2:]
    den = ws[..., :-2] + ws[..., 1:-1] + ws[..., 2:]
    return np.where(valid, num / np.maximum(den, 1), np.nan)


def _lane_tangents(points: np.ndarray, lanes: np.ndarray, lane_mask: np.ndarray) -> np.ndarray:
    """Unit tangent of the nearest lane point for each query point.

    Args:
        points: ``[N, S, 2]`` query points; lanes ``[N, L, P, 2]``; lane_mask ``[N, L, P]``.
    Returns:
        ``[N, S, 2]`` tangents; (1, 0) where no lane point lies within ``LANE_SNAP_M``.
    """
    N, L, P, _ = lanes.shape
    nxt = np.concatenate([lanes[:, :, 1:], lanes[:, :, -1:]], axis=2)
    prv = np.concatenate([lanes[:, :, :1], lanes[:, :, :-1]], axis=2)
    nxt_ok = np.concatenate([lane_mask[:, :, 1:], np.zeros_like(lane_mask[:, :, :1])], axis=2)
    tang = np.where(nxt_ok[..., None], nxt - lanes, lanes - prv)
    tang /= np.maximum(np.linalg.norm(tang, axis=-1, keepdims=True), 1e-9)
    flat = lanes.reshape(N, 1, L * P, 2)
    d2 = ((points[:, :, None, :] - flat) ** 2).sum(-1)
    d2 = np.where(lane_mask.reshape(N, 1, L * P), d2, np.inf)
    j = np.argmin(d2, axis=-1)
    near = np.take_along_axis(d2, j[..., None], -1)[..., 0] <= LANE_SNAP_M ** 2
    t = np.take_along_axis(tang.reshape(N, L * P, 2), j.reshape(N, -1, 1), axis=1).reshape(points.shape)
    # beyond the mapped area, keep the last snapped direction (the road rarely bends abruptly)
    idx = np.where(near, np.arange(points.shape[1]), -1)
    idx = np.maximum.accumulate(idx, axis=1)
    t = np.take_along_axis(t, np.maximum(idx, 0)[..., None], axis=1)
    return np.where((idx >= 0)[..., None], t, np.array([1.0, 0.0]))


def window_kinematics(a: dict[str, np.ndarray], dt: float) -> dict[str, np.ndarray]:
    """Per-window flags and per-step kinematics of the target.

    Returns a dict with ``hard_brake``, ``lane_change``, ``stop_and_go`` ``[N]`` bool,
    ``lateral_m`` and ``distance_m`` (driven over the window) ``[N]``, and NaN-padded per-step
    arrays ``speed``, ``accel``, ``jerk``, ``yaw_rate`` ``[N, S]``.
    """
    pos = np.concatenate([a["hist"][:, 0, :, 0:2], a["fut"]], axis=1).astype(np.float64)
    valid = np.concatenate([a["hist_mask"][:, 0], a["fut_mask"]], axis=1).astype(bool)
    disp = np.diff(pos, axis=1)
    dvalid = valid[:, 1:] & valid[:, :-1]
    speed = _smooth3(np.linalg.norm(disp, axis=-1) / dt, dvalid)
    accel = np.diff(speed, axis=1) / dt
    jerk = np.diff(accel, axis=1) / dt
    moving = dvalid & (np.linalg.norm(disp, axis=-1) / dt > 1.0)
    hdg = np.arctan2(disp[..., 1], disp[..., 0])
    dh = (np.diff(hdg, axis=1) + np.pi) % (2 * np.pi) - np.pi
    yaw = np.where(moving[:, 1:] & moving[:, :-1], dh / dt, np.nan)

    mid = 0.5 * (pos[:, 1:] + pos[:, :-1])
    lateral = np.zeros(pos.shape[0])
    for s in range(0, pos.shape[0], 256):
        sl = slice(s, s + 256)
        t = _lane_tangents(mid[sl], a["lanes"][sl].astype(np.float64), a["lane_mask"][sl].astype(bool))
        cross = t[..., 0] * disp[sl, :, 1] - t[..., 1] * disp[sl, :, 0]
        lateral[sl] = np.where(dvalid[sl], cross, 0.0).sum(axis=1)

    vmin = np.where(np.isnan(speed), np.inf, speed).min(axis=1)
    vmax = np.where(np.isnan(speed), -np.inf, speed).max(axis=1)
    amin = np.where(np.isnan(accel), np.inf, accel).min(axis=1)
    return {
        "hard_brake": amin < HARD_BRAKE,
        "lane_change": np.abs(lateral) >= LANE_CHANGE_M,
        "stop_and_go": (vmin <= STOP_MAX_SPEED) & (vmax - vmin >= STOP_GO_RANGE),
        "lateral_m": lateral,
        "distance_m": np.where(dvalid, np.linalg.norm(disp, axis=-1), 0.0).sum(axis=1),
        "speed": speed, "accel": accel, "jerk": jerk, "yaw_rate": yaw,
    }


def _percentiles(values: list[np.ndarray]) -> dict[str, float]:
    v = np.concatenate([x.ravel() for x in values]) if values else np.zeros(0)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {f"p{p}": float("nan") for p in PERCENTILES}
    return {f"p{p}": round(float(np.percentile(v, p)), 4) for p in PERCENTILES}


def dataset_stats(ds: Dataset, dt: float) -> dict[str, Any]:
    """Counts and long-tail statistics (see module docstring) of a dataset of samples."""
    n = 0
    flags = {"hard_brake": 0, "lane_change": 0, "stop_and_go": 0}
    labels: dict[str, int] = {}
    targets: set[str] = set()
    agents_per_window = 0
    series: dict[str, list[np.ndarray]] = {"speed": [], "accel": [], "jerk": [], "yaw_rate": []}
    for a in _iter_chunks(ds):
        k = window_kinematics(a, dt)
        n += a["hist"].shape[0]
        for f in flags:
            flags[f] += int(k[f].sum())
        for name in series:
            series[name].append(k[name])
        targets.update(a["target_id"].tolist())
        agents_per_window += int(a["hist_mask"].any(axis=2).sum())
        for key, v in a.items():
            if key.startswith(LABEL_PREFIX) and key != "label_split":
                labels[key[len(LABEL_PREFIX):]] = labels.get(key[len(LABEL_PREFIX):], 0) + int((v > 0).sum())
    frac = (lambda c: round(c / n, 4)) if n else (lambda c: 0.0)
    return {
        "windows": n,
        "agents": len(targets),
        "agents_per_window": round(agents_per_window / n, 2) if n else 0.0,
        "frac_hard_brake": frac(flags["hard_brake"]),
        "frac_lane_change": frac(flags["lane_change"]),
        "frac_stop_and_go": frac(flags["stop_and_go"]),
        "speed_mps": _percentiles(series["speed"]),
        "accel_mps2": _percentiles(series["accel"]),
        "jerk_mps3": _percentiles(series["jerk"]),
        "yaw_rate_radps": _percentiles(series["yaw_rate"]),
        "labels": {k: frac(v) for k, v in sorted(labels.items())},
    }


def format_stats(stats: dict[str, Any]) -> str:
    """Human-readable table of ``dataset_stats`` output."""
    lines = [f"{'windows':<22}{stats['windows']}", f"{'agents (targets)':<22}{stats['agents']}",
             f"{'agents per window':<22}{stats['agents_per_window']}"]
    for k in ("frac_hard_brake", "frac_lane_change", "frac_stop_and_go"):
        lines.append(f"{k:<22}{100 * stats[k]:.1f} %")
    for k in ("speed_mps", "accel_mps2", "jerk_mps3", "yaw_rate_radps"):
        p = stats[k]
        lines.append(f"{k:<22}" + "  ".join(f"{q}={v:.2f}" for q, v in p.items()))
    for k, v in stats.get("labels", {}).items():
        lines.append(f"{'label ' + k:<22}{100 * v:.1f} %")
    return "\n".join(lines)
