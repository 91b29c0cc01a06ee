"""Forecasting metrics exactly as the paper's appendix E.2, plus the worst-case protocol.

Shapes: N samples, K modes, Tf future steps.

- ``minADE_k`` / ``minFDE_k``: over the top-k modes *by predicted probability* (mode selection
  never sees the ground truth), minimum over those modes of the average / final L2 error.
- ``MR_k``: fraction of samples whose top-k modes all end more than 2 m from the ground truth
  (min FDE over top-k > 2 m, the paper's E.2). ``MR_k_maxdist`` is the nuScenes devkit's
  variant: a miss when every top-k mode's *maximum pointwise* error exceeds 2 m.
- ``RMSE_<s>s``: most likely mode, pooled over samples: sqrt of the mean squared error at the
  step that ends second s of the horizon (only whole seconds that fall on a step).
- Worst case (paper §4.3, Table 3): samples ranked by the model's own ``minFDE_5`` (the table
  caption's rule, the default; ``minADE_5`` as in the text, optional), and ``minADE_5`` /
  ``minFDE_5`` averaged over the worst 1 %, ..., 5 %.

When K < k, top-k is all K modes; ``k_clipped`` in the result records it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MISS_THRESHOLD_M = 2.0
TOP_KS = (1, 5, 10)
WORST_PERCENTS = (1, 2, 3, 4, 5)


@dataclass
class Errors:
    """Per-sample, per-mode errors; modes sorted by descending probability.

    Attributes:
        ade: ``[N, K]`` average displacement error of each mode.
        fde: ``[N, K]`` error at the last valid future step.
        maxdist: ``[N, K]`` maximum pointwise error.
        sq_best: ``[N, Tf]`` squared error of the most likely mode (NaN where not observed).
    """

    ade: np.ndarray
    fde: np.ndarray
    maxdist: np.ndarray
    sq_best: np.ndarray


def mode_errors(loc: np.ndarray, prob: np.ndarray, gt: np.ndarray, mask: np.ndarray) -> Errors:
    """Errors of ``loc [N, K, Tf, 2]`` (with ``prob [N, K]``) against ``gt [N, Tf, 2]``.

    Only steps where ``mask [N, Tf]`` is True count; every sample needs one valid step.
    """
    loc, gt, mask = np.asarray(loc, np.float64), np.asarray(gt, np.float64), np.asarray(mask, bool)
    if not mask.any(axis=1).all():
        raise ValueError("every sample needs at least one observed future step")
    order = np.argsort(-np.asarray(prob), axis=1, kind="stable")
    loc = np.take_along_axis(loc, order[:, :, None, None], axis=1)
    dist = np.linalg.norm(loc - gt[:, None], axis=-1)  # [N, K, Tf]
    m = mask[:, None, :]
    ade = np.where(m, dist, 0).sum(-1) / m.sum(-1)
    last = mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)
    fde = np.take_along_axis(dist, last[:, None, None].repeat(dist.shape[1], 1), axis=2)[..., 0]
    maxdist = np.where(m, dist, -np.inf).max(-1)
    sq_best = np.where(mask, dist[:, 0] ** 2, np.nan)
    return Errors(ade, fde, maxdist, sq_best)


def worst_case(score: np.ndarray, ade5: np.ndarray, fde5: np.ndarray,
               percents=WORST_PERCENTS) -> dict[str, dict[str, float]]:
    """Mean ``minADE_5``/``minFDE_5`` over the top p % of samples ranked by ``score`` (desc)."""
    order = np.argsort(-score, kind="stable")
    out = {}
    for p in percents:
        n = max(1, math.ceil(len(score) * p / 100))
        idx = order[:n]
        out[f"worst_top{p}"] = {"minADE_5": float(ade5[idx].mean()), "minFDE_5": float(fde5[idx].mean())}
    return out


def compute_metrics(err: Errors, dt: float, rank_by: str = "minFDE_5") -> dict:
    """The evaluation dictionary (SPEC §4 keys) from per-mode errors."""
    if rank_by not in ("minFDE_5", "minADE_5"):
        raise ValueError(f"rank_by must be minFDE_5 or minADE_5, got {rank_by!r}")
    N, K = err.ade.shape
    out: dict = {"num_samples": int(N), "num_modes": int(K), "k_clipped": {}}
    top = {}
    for k in TOP_KS:
        kk = min(k, K)
        if kk < k:
            out["k_clipped"][str(k)] = kk
        ade_k, fde_k = err.ade[:, :kk].min(1), err.fde[:, :kk].min(1)
        top[k] = (ade_k, fde_k)
        out[f"minADE_{k}"] = float(ade_k.mean())
        out[f"minFDE_{k}"] = float(fde_k.mean())
        out[f"MR_{k}"] = float((fde_k > MISS_THRESHOLD_M).mean())
        out[f"MR_{k}_maxdist"] = float((err.maxdist[:, :kk] > MISS_THRESHOLD_M).all(1).mean())
    for s in range(1, int(err.sq_best.shape[1] * dt + 1e-9) + 1):
        steps = s / dt
        if abs(steps - round(steps)) > 1e-6:  # second s falls between steps (0.4 s profile)
            continue
        col = err.sq_best[:, round(steps) - 1]
        out[f"RMSE_{s}s"] = float(np.sqrt(np.nanmean(col))) if np.isfinite(col).any() else float("nan")
    ade5, fde5 = top[5]
    out.update(worst_case(fde5 if rank_by == "minFDE_5" else ade5, ade5, fde5))
    out["worst_rank_by"] = rank_by
    return out
