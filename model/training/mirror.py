"""Mirror augmentation: training rows reflected across their target's heading line.

A row of a ``Batch`` is in its target's frame (x along the target's heading), so the mirror image
of the whole scene is the row with every lateral quantity negated: y, v_y and sin h of every
agent's history, the y of every lane point and of the future. The 14 tail metrics are invariant
under the reflection (``tests/model/training/test_mirror.py`` checks them against the model's own
``tail_metrics``), so a row's precomputed metrics stay valid. The world pose (``origin``,
``theta``) is kept: the mirrored lanes then map to reflected world points, which the lane sharing
(``model.lane_sharing``) treats as segments of their own.

Which rows are mirrored is a pure function of the row's identity (scene, target, time), the run's
seed and the epoch, so it does not depend on the batch a row lands in, on DataLoader workers, or
on a resume. Validation and evaluation never mirror.
"""

from __future__ import annotations

import zlib
from dataclasses import replace

import torch

from model.scene import FEATURES, Batch

HIST_LATERAL_FEATURES = tuple(FEATURES.index(name) for name in ("y", "vy", "sin_h"))


def mirrored(batch: Batch, rows: torch.Tensor) -> Batch:
    """``batch`` with the rows where ``rows [B]`` (bool) is True reflected across their target's
    heading line. Must run before ``share_lane_segments``, whose shared lane shapes come from
    ``lanes``."""
    if batch.lane_shape_points is not None:
        raise ValueError("mirrored: mirror before share_lane_segments (the batch has shared lane shapes)")
    sign = torch.where(rows, -1.0, 1.0)  # [B]
    hist = batch.hist.clone()
    hist[..., list(HIST_LATERAL_FEATURES)] *= sign.to(hist.dtype)[:, None, None, None]
    lanes, fut = batch.lanes.clone(), batch.fut.clone()
    lanes[..., 1] *= sign.to(lanes.dtype)[:, None, None]
    fut[..., 1] *= sign.to(fut.dtype)[:, None]
    return replace(batch, hist=hist, lanes=lanes, fut=fut)


def mirror_rows(batch: Batch, prob: float, salt: str) -> torch.Tensor:
    """``[B]`` bool: the rows to mirror, each with probability ``prob``, drawn from a hash of the
    row's scene, target and time together with ``salt`` (e.g. the run's seed and the epoch)."""
    if not 0.0 <= prob <= 1.0:
        raise ValueError(f"mirror probability must be in [0, 1], got {prob}")
    if len(batch.scene_ids) != batch.hist.shape[0] or len(batch.target_ids) != batch.hist.shape[0]:
        raise ValueError("mirror_rows: the batch needs scene_ids and target_ids for every row")
    keys = [f"{salt}|{s}|{t}|{float(now):.3f}"
            for s, t, now in zip(batch.scene_ids, batch.target_ids, batch.t_now.tolist())]
    draws = torch.tensor([zlib.crc32(k.encode()) / 2 ** 32 for k in keys], dtype=torch.float64)
    return draws < prob
