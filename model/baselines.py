"""Physics baselines in the target frame: constant velocity (CV), constant acceleration (CA) and
constant turn rate and velocity (CTRV). Each returns one mode with probability 1.

Rates are estimated over the last ``FIT_SECONDS`` of observed history (finite differences of the
recorded velocity and heading features, averaged), which is less noisy than the last step alone.
"""

from __future__ import annotations

import numpy as np
import torch

from model.scene import Batch

FIT_SECONDS = 1.0
BASELINES = ("cv", "ca", "ctrv")


def _last_rates(batch: Batch, dt: float) -> tuple[np.ndarray, ...]:
    """Current velocity ``[B, 2]``, mean acceleration ``[B, 2]``, speed ``[B]`` and yaw rate ``[B]``."""
    h = batch.hist[:, 0].double().numpy()          # [B, T, 6]
    m = batch.hist_mask[:, 0].numpy().astype(bool)  # [B, T]
    T = h.shape[1]
    n = max(2, min(T, round(FIT_SECONDS / dt) + 1))
    v = h[:, -n:, 2:4]
    ok = m[:, -n:]
    pair = ok[:, 1:] & ok[:, :-1]
    cnt = np.maximum(pair.sum(1), 1)
    acc = (np.where(pair[..., None], np.diff(v, axis=1), 0).sum(1) / cnt[:, None]) / dt
    yaw = np.arctan2(h[:, -n:, 5], h[:, -n:, 4])
    dyaw = (np.diff(yaw, axis=1) + np.pi) % (2 * np.pi) - np.pi
    omega = np.where(pair, dyaw, 0).sum(1) / cnt / dt
    v0 = h[:, -1, 2:4]
    return v0, acc, np.linalg.norm(v0, axis=1), omega


def predict_baseline(name: str, batch: Batch, dt: float, future_steps: int) -> tuple[torch.Tensor, torch.Tensor]:
    """``(loc [B, 1, Tf, 2], prob [B, 1])`` of baseline ``name`` in the target frame."""
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; choose one of {BASELINES}")
    v0, acc, speed, omega = _last_rates(batch, dt)
    t = dt * np.arange(1, future_steps + 1)  # [Tf]
    if name == "cv":
        xy = v0[:, None, :] * t[None, :, None]
    elif name == "ca":
        xy = v0[:, None, :] * t[None, :, None] + 0.5 * acc[:, None, :] * t[None, :, None] ** 2
    else:
        # heading at t_now is the frame's x axis; integrate the arc exactly (straight if omega ~ 0)
        psi0 = np.arctan2(batch.hist[:, 0, -1, 5].double().numpy(), batch.hist[:, 0, -1, 4].double().numpy())
        w = omega[:, None]
        psi = psi0[:, None] + w * t[None]
        small = np.abs(w) < 1e-4
        ws = np.where(small, 1.0, w)
        x = np.where(small, speed[:, None] * t * np.cos(psi0[:, None]),
                     speed[:, None] / ws * (np.sin(psi) - np.sin(psi0[:, None])))
        y = np.where(small, speed[:, None] * t * np.sin(psi0[:, None]),
                     speed[:, None] / ws * (np.cos(psi0[:, None]) - np.cos(psi)))
        xy = np.stack([x, y], -1)
    loc = torch.from_numpy(xy[:, None].astype(np.float32))
    return loc, torch.ones(loc.shape[0], 1)
