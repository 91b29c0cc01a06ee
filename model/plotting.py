"""Scene and forecast figures in the style of the paper's: lanes in grey, agents as oriented
boxes with their histories, the target's history in black and ground truth in green, the most
likely mode in red and the other modes in pink. Drawn in the target's frame (x along heading).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from model.scene import AGENT_TYPES  # noqa: E402
from model.transforms import Sample  # noqa: E402


def _box(x: float, y: float, cos_h: float, sin_h: float, length: float, width: float) -> np.ndarray:
    half_l, half_w = length / 2, width / 2
    corners = np.array([[half_l, half_w], [-half_l, half_w], [-half_l, -half_w], [half_l, -half_w]])
    rot = np.array([[cos_h, -sin_h], [sin_h, cos_h]])
    return corners @ rot.T + [x, y]


def draw_sample(ax, s: Sample, modes: np.ndarray | None = None, probs: np.ndarray | None = None) -> None:
    """Draw one sample (and optional forecast ``modes [K, Tf, 2]`` with ``probs [K]``) on ``ax``."""
    for seg, m in zip(s.lanes, s.lane_mask):
        if m.any():
            ax.plot(seg[m, 0], seg[m, 1], color="0.8", lw=1.0, zorder=1)
    for i in range(s.hist.shape[0]):
        m = s.hist_mask[i].astype(bool)
        if not m.any():
            continue
        h = s.hist[i][m]
        target = i == 0
        ax.plot(h[:, 0], h[:, 1], color="k" if target else "tab:blue", lw=2 if target else 1, zorder=3)
        last = h[-1]
        length, width = (float(v) for v in s.agent_size[i])
        poly = _box(last[0], last[1], last[4], last[5], max(length, 0.3), max(width, 0.3))
        kind = AGENT_TYPES[int(s.agent_type[i])]
        face = "k" if target else ("tab:orange" if kind == "pedestrian" else "tab:blue")
        ax.add_patch(Polygon(poly, closed=True, fc=face, ec="k", alpha=0.6, zorder=4))
    fm = s.fut_mask.astype(bool)
    if fm.any():
        ax.plot(s.fut[fm, 0], s.fut[fm, 1], color="tab:green", lw=2, ls="--", zorder=5, label="ground truth")
    if modes is not None:
        order = np.argsort(-probs) if probs is not None else np.arange(len(modes))
        for rank, k in enumerate(order[::-1]):
            best = k == order[0]
            ax.plot(modes[k, :, 0], modes[k, :, 1], color="red" if best else "pink",
                    lw=2.2 if best else 1.2, zorder=7 if best else 6,
                    label="most likely" if best else None)
    ax.set_aspect("equal")
    ax.set_xlabel("x along heading [m]")
    ax.set_ylabel("y [m]")


def plot_sample(s: Sample, out: str | Path, title: str | None = None,
                modes: np.ndarray | None = None, probs: np.ndarray | None = None,
                extent: float | None = None) -> Path:
    """Write one sample's figure to ``out`` (PNG) and return the path."""
    fig, ax = plt.subplots(figsize=(9, 5), dpi=110)
    draw_sample(ax, s, modes, probs)
    pts = [s.hist[0][s.hist_mask[0].astype(bool), :2], s.fut[s.fut_mask.astype(bool)]]
    if modes is not None:
        pts.append(modes.reshape(-1, 2))
    p = np.concatenate([q for q in pts if len(q)]) if any(len(q) for q in pts) else np.zeros((1, 2))
    lo, hi = p.min(0) - 15, p.max(0) + 15
    if extent is not None:
        lo, hi = np.minimum(lo, -extent), np.maximum(hi, extent)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(min(lo[1], -12), max(hi[1], 12))
    ax.set_title(title or f"{s.scene_id}  target {s.target_id}")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize=8)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out
