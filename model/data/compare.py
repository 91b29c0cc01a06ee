"""How far apart two data sets' traffic is: per-quantity Wasserstein-1 and two-sample KS.

``saml data compare A B`` reads both sources with one profile and measures, on every window's
target (history + future at the profile's step, the kinematics of :mod:`model.data.stats`) and
on its neighbours at the current frame (the target frame: target at the origin heading +x):

=====================  =====================================================================
``speed``              m/s, per step (centred 3-step mean of position differences)
``accel_lon``          m/s^2, per step, d speed / dt
``accel_lat``          m/s^2, per step, speed x yaw rate
``jerk``               m/s^3, per step, d accel_lon / dt
``yaw_rate``           rad/s, per step, while moving faster than 1 m/s
``time_headway``       s, per window: bumper-to-bumper gap to the leader (the nearest agent
                       ahead within half a lane width of the target's line, at most
                       ``LEADER_RANGE_M`` away) over the target's speed; windows following at
                       under ``MAX_HEADWAY_S``
``gap_acceptance``     m, per lane-changing window (``stats.LANE_CHANGE_M``): bumper-to-bumper
                       distance to the nearest agent, ahead or behind, in the lane the target
                       moves into, at the current frame (neighbours' futures are not recorded)
``ttc``                s, per window closing on its leader: gap / closing speed, at most
                       ``MAX_TTC_S``
``lane_change_rate``   per window: lane changes per vehicle-km (flag / km the target drove);
                       the data set's figure is sum(flags) / sum(km)
``stop_and_go``        per window: 0/1 (``stats`` definition); the data set's figure is the share
=====================  =====================================================================

Each quantity gets ``w1`` (scipy's ``wasserstein_distance``, in the quantity's unit), ``ks``
(``ks_2samp`` statistic, 0..1) with its p-value, ``w1_per_std`` (``w1`` over the pooled std:
comparable across quantities), the sample counts and the two means. Overlapping windows weigh
every step the same in both sets, so a different window stride changes nothing on average.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from torch.utils.data import Dataset

from model.data.stats import LANE_CHANGE_M, _iter_chunks, window_kinematics

LANE_HALF_WIDTH_M = 1.75
LEADER_RANGE_M = 100.0
MAX_HEADWAY_S = 10.0
MAX_TTC_S = 30.0
MIN_SPEED_MPS = 1.0


@dataclass(frozen=True)
class Quantity:
    name: str
    unit: str
    label: str


QUANTITIES = (
    Quantity("speed", "m/s", "speed"),
    Quantity("accel_lon", "m/s²", "longitudinal acceleration"),
    Quantity("accel_lat", "m/s²", "lateral acceleration"),
    Quantity("jerk", "m/s³", "jerk"),
    Quantity("yaw_rate", "rad/s", "yaw rate"),
    Quantity("time_headway", "s", "time headway to the leader"),
    Quantity("gap_acceptance", "m", "gap accepted at lane changes"),
    Quantity("ttc", "s", "time-to-collision with the leader"),
    Quantity("lane_change_rate", "1/km", "lane changes per vehicle-km"),
    Quantity("stop_and_go", "share", "stop-and-go windows"),
)


def _current_neighbours(a: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Neighbours at the current frame, target frame: x, y, vx ``[N, A-1]`` (NaN where absent),
    half lengths ``[N, A-1]``, the target's half length and speed ``[N]``."""
    hist, mask, size = a["hist"], a["hist_mask"], a["agent_size"]
    present = mask[:, 1:, -1].astype(bool)
    nan = lambda v: np.where(present, v, np.nan)  # noqa: E731
    return {
        "x": nan(hist[:, 1:, -1, 0]), "y": nan(hist[:, 1:, -1, 1]), "vx": nan(hist[:, 1:, -1, 2]),
        "half_len": size[:, 1:, 0] / 2.0,
        "target_half_len": size[:, 0, 0] / 2.0,
        "target_speed": np.linalg.norm(hist[:, 0, -1, 2:4], axis=-1),
    }


def _leader(nb: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Bumper-to-bumper gap ``[N]`` (NaN without a leader) and the leader's vx ``[N]``."""
    gap = nb["x"] - nb["half_len"] - nb["target_half_len"][:, None]
    ahead = (nb["x"] > 0) & (np.abs(nb["y"]) < LANE_HALF_WIDTH_M) & (nb["x"] <= LEADER_RANGE_M)
    gap = np.where(ahead, gap, np.inf)
    j = np.argmin(gap, axis=1)
    rows = np.arange(gap.shape[0])
    best = gap[rows, j]
    found = np.isfinite(best)
    return np.where(found, np.maximum(best, 0.0), np.nan), np.where(found, nb["vx"][rows, j], np.nan)


def _accepted_gap(nb: dict[str, np.ndarray], lateral_m: np.ndarray) -> np.ndarray:
    """``[N]`` distance to the nearest agent in the lane the target moves into (NaN when the
    window has no lane change or that lane holds no agent within ``LEADER_RANGE_M``)."""
    side = np.sign(lateral_m)[:, None]
    offset = nb["y"] * side
    in_lane = (offset >= LANE_HALF_WIDTH_M) & (offset <= 3 * LANE_HALF_WIDTH_M)
    gap = np.abs(nb["x"]) - nb["half_len"] - nb["target_half_len"][:, None]
    gap = np.where(in_lane & (np.abs(nb["x"]) <= LEADER_RANGE_M), np.maximum(gap, 0.0), np.inf)
    nearest = gap.min(axis=1) if gap.shape[1] else np.full(gap.shape[0], np.inf)
    changed = np.abs(lateral_m) >= LANE_CHANGE_M
    return np.where(changed & np.isfinite(nearest), nearest, np.nan)


def window_quantities(a: dict[str, np.ndarray], dt: float) -> dict[str, np.ndarray]:
    """Every quantity of the module docstring for one chunk of window arrays, flattened, NaN
    where undefined (dropped by :func:`compare_values`)."""
    k = window_kinematics(a, dt)
    speed, yaw = k["speed"], k["yaw_rate"]
    accel_lat = yaw * 0.5 * (speed[:, 1:] + speed[:, :-1])
    nb = _current_neighbours(a)
    gap, lead_vx = _leader(nb)
    v = nb["target_speed"]
    moving = v > MIN_SPEED_MPS
    headway = np.where(moving, gap / np.maximum(v, MIN_SPEED_MPS), np.nan)
    closing = v - lead_vx
    ttc = np.where(closing > 0.1, gap / np.where(closing > 0.1, closing, 1.0), np.nan)
    km = k["distance_m"] / 1000.0
    return {
        "speed": speed.ravel(),
        "accel_lon": k["accel"].ravel(),
        "accel_lat": accel_lat.ravel(),
        "jerk": k["jerk"].ravel(),
        "yaw_rate": yaw.ravel(),
        "time_headway": np.where(headway <= MAX_HEADWAY_S, headway, np.nan),
        "gap_acceptance": _accepted_gap(nb, k["lateral_m"]),
        "ttc": np.where(ttc <= MAX_TTC_S, ttc, np.nan),
        "lane_change_rate": np.where(km > 0.01, k["lane_change"] / np.maximum(km, 0.01), np.nan),
        "stop_and_go": k["stop_and_go"].astype(np.float64),
        "_km": km,
        "_lane_changes": k["lane_change"].astype(np.float64),
    }


def collect_quantities(ds: Dataset, dt: float, max_windows: int | None = None) -> dict[str, np.ndarray]:
    """The finite values of every quantity over a data set (its first ``max_windows``)."""
    parts: dict[str, list[np.ndarray]] = {}
    seen = 0
    for chunk in _iter_chunks(ds):
        if max_windows is not None:
            if seen >= max_windows:
                break
            chunk = {k: v[: max_windows - seen] for k, v in chunk.items()}
        seen += len(chunk["hist"])
        for name, values in window_quantities(chunk, dt).items():
            parts.setdefault(name, []).append(values)
    out = {name: np.concatenate(v) for name, v in parts.items()}
    out = {name: v[np.isfinite(v)] for name, v in out.items()}
    out["_windows"] = np.array([seen])
    return out


def compare_values(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """W1, KS (statistic and p-value), W1 over the pooled std, counts and means of two samples."""
    from scipy.stats import ks_2samp, wasserstein_distance

    mean = lambda v: round(float(v.mean()), 6) if v.size else float("nan")  # noqa: E731
    counts = {"n_a": int(a.size), "n_b": int(b.size), "mean_a": mean(a), "mean_b": mean(b)}
    if a.size == 0 or b.size == 0:
        nan = float("nan")
        return {"w1": nan, "ks": nan, "ks_pvalue": nan, "w1_per_std": nan, **counts}
    w1 = float(wasserstein_distance(a, b))
    ks = ks_2samp(a, b)
    std = float(np.concatenate([a, b]).std())
    return {"w1": round(w1, 6), "ks": round(float(ks.statistic), 6), "ks_pvalue": float(ks.pvalue),
            "w1_per_std": round(w1 / std, 6) if std > 0 else 0.0, **counts}


def _rate_per_km(q: dict[str, np.ndarray]) -> float:
    km = float(q["_km"].sum())
    return round(float(q["_lane_changes"].sum()) / km, 6) if km > 0 else float("nan")


def compare_datasets(a: Dataset, b: Dataset, dt: float, max_windows: int | None = None) -> dict[str, Any]:
    """``{"windows_a", "windows_b", "quantities": {name: compare_values(...) + unit}, "summary"}``
    for two data sets read with the same profile; the raw values are under ``"_values"`` (for
    :func:`plot_comparison`, not written to JSON)."""
    qa = collect_quantities(a, dt, max_windows)
    qb = collect_quantities(b, dt, max_windows)
    table = {q.name: {"unit": q.unit, **compare_values(qa[q.name], qb[q.name])} for q in QUANTITIES}
    return {
        "windows_a": int(qa["_windows"][0]), "windows_b": int(qb["_windows"][0]),
        "quantities": table,
        "summary": {
            "lane_change_rate_per_vehicle_km": {"a": _rate_per_km(qa), "b": _rate_per_km(qb)},
            "stop_and_go_share": {"a": table["stop_and_go"]["mean_a"], "b": table["stop_and_go"]["mean_b"]},
        },
        "_values": {q.name: (qa[q.name], qb[q.name]) for q in QUANTITIES},
    }


def format_comparison(result: dict[str, Any], name_a: str, name_b: str) -> str:
    """A fixed-width table: quantity, unit, W1, W1/std, KS, the two means and counts."""
    lines = [f"A = {name_a} ({result['windows_a']} windows)", f"B = {name_b} ({result['windows_b']} windows)",
             f"{'quantity':<18}{'unit':>7}{'W1':>10}{'W1/std':>8}{'KS':>7}{'mean A':>10}{'mean B':>10}{'n A':>9}{'n B':>9}"]
    for name, r in result["quantities"].items():
        lines.append(f"{name:<18}{r['unit']:>7}{r['w1']:>10.4f}{r['w1_per_std']:>8.3f}{r['ks']:>7.3f}"
                     f"{r['mean_a']:>10.3f}{r['mean_b']:>10.3f}{r['n_a']:>9}{r['n_b']:>9}")
    s = result["summary"]
    lines.append(f"lane changes per vehicle-km: A {s['lane_change_rate_per_vehicle_km']['a']:.3f}, "
                 f"B {s['lane_change_rate_per_vehicle_km']['b']:.3f}; stop-and-go share: "
                 f"A {100 * s['stop_and_go_share']['a']:.1f} %, B {100 * s['stop_and_go_share']['b']:.1f} %")
    return "\n".join(lines)


def plot_comparison(result: dict[str, Any], name_a: str, name_b: str, out: str | Path) -> Path:
    """Overlaid density histograms of every quantity (shared bins from the pooled 0.5-99.5
    percentiles), W1 and KS in each panel's title, in one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 5, figsize=(20, 7.5))
    for ax, q in zip(axes.ravel(), QUANTITIES):
        va, vb = result["_values"][q.name]
        r = result["quantities"][q.name]
        pooled = np.concatenate([va, vb])
        if pooled.size:
            lo, hi = np.percentile(pooled, [0.5, 99.5])
            bins = (np.array([-0.25, 0.25, 0.75, 1.25]) if q.name == "stop_and_go"
                    else np.linspace(lo, hi if hi > lo else lo + 1.0, 41))
            for values, name, colour in ((va, name_a, "tab:blue"), (vb, name_b, "tab:orange")):
                if values.size:
                    ax.hist(values, bins=bins, density=True, histtype="step", linewidth=1.6,
                            color=colour, label=name)
        ax.set_title(f"{q.label} (n = {r['n_a']} / {r['n_b']})\nW1 {r['w1']:.3g} {q.unit}, KS {r['ks']:.2f}",
                     fontsize=9)
        ax.set_xlabel(q.unit, fontsize=8)
        ax.tick_params(labelsize=7)
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=9)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
