"""``saml evaluate``: a checkpoint, or a physics baseline, on the same windows and metrics.

The JSON holds every SPEC §4 key (``minADE_1/5/10``, ``minFDE_1/5/10``, ``MR_5``,
``RMSE_1s``... for the profile's horizon, ``worst_top1``...``worst_top5`` each with
``minADE_5``/``minFDE_5``, ``num_samples``) plus ``MR_k_maxdist`` (the nuScenes devkit's
variant), ``k_clipped`` (top-k larger than K), the ranking rule of the worst-case protocol, and
what was evaluated on what.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from model.baselines import predict_baseline
from model.config import get_profile
from model.data.sources import open_dataset
from model.metrics import compute_metrics, mode_errors
from model.inference.checkpoint import load_checkpoint
from model.training.trainer import predict
from model.transforms import collate


@torch.no_grad()
def predict_with_baseline(name: str, ds: Dataset, profile: str) -> dict[str, np.ndarray]:
    p = get_profile(profile)
    out: dict[str, list[np.ndarray]] = {"loc": [], "prob": [], "fut": [], "fut_mask": []}
    for b in DataLoader(ds, batch_size=512, collate_fn=collate):
        loc, prob = predict_baseline(name, b, p.dt, p.future_steps)
        out["loc"].append(loc.numpy())
        out["prob"].append(prob.numpy())
        out["fut"].append(b.fut.numpy())
        out["fut_mask"].append(b.fut_mask.numpy())
    return {k: np.concatenate(v) for k, v in out.items()}


def evaluate(data: str, split: str | None = "test", checkpoint: str | None = None,
             baseline: str | None = None, profile: str | None = None, rank_by: str = "minFDE_5",
             max_samples: int | None = None) -> tuple[dict[str, Any], dict[str, np.ndarray], Dataset]:
    """Evaluate a checkpoint or a baseline on ``data``'s ``split``.

    Returns ``(metrics, predictions, dataset)``; predictions hold ``loc``, ``prob``, ``fut``,
    ``fut_mask`` (and the model's ``ti``, ``category``, ``metrics`` for a checkpoint).
    """
    if (checkpoint is None) == (baseline is None):
        raise ValueError("give exactly one of --checkpoint or --baseline")
    info: dict[str, Any] = {"data": data, "split": split or "all"}
    if checkpoint is not None:
        loaded = load_checkpoint(checkpoint, profile=profile)
        profile = loaded.cfg.profile
        info["model"] = {"checkpoint": str(checkpoint), "sha256": loaded.sha256,
                         "ablation": loaded.cfg.ablation, "profile": profile}
    else:
        profile = profile or "highway"
        info["model"] = {"baseline": baseline, "profile": profile}
    ds = open_dataset(data, profile, split)
    if max_samples is not None and len(ds) > max_samples:
        ds = torch.utils.data.Subset(ds, list(range(max_samples)))
    if len(ds) == 0:
        raise ValueError(f"{data} has no {split!r} windows")
    preds = predict(loaded.model, ds) if checkpoint is not None else predict_with_baseline(baseline, ds, profile)
    err = mode_errors(preds["loc"], preds["prob"], preds["fut"], preds["fut_mask"])
    metrics = compute_metrics(err, get_profile(profile).dt, rank_by)
    metrics["mode_calibration"] = mode_calibration(preds, get_profile(profile).dt)
    preds["minFDE_5"] = err.fde[:, :5].min(1)
    preds["minADE_5"] = err.ade[:, :5].min(1)
    return {**metrics, **info}, preds, ds


def mode_calibration(preds: dict[str, np.ndarray], dt: float) -> dict[str, Any]:
    """How much the mode probabilities depend on the input (the ``mode_calibration`` key):
    ``log_prob_std_windows`` (spread of ``log p`` over windows for a fixed mode, averaged over
    modes; 0 = an input-independent classifier), ``log_prob_std_modes`` (over modes for a fixed
    window), ``top_mode_share`` (``[K]``, how often each mode ranks first), and the
    mode-choice diagnostic's most-likely vs oracle ``RMSE_{s}s`` at the last whole second."""
    from model.training.mode_choice import mode_choice

    mc = mode_choice(preds["loc"], preds["prob"], preds["fut"], preds["fut_mask"], dt)
    last = max((k for k in mc if k.startswith("RMSE_")), key=lambda k: int(k[5:-1]), default=None)
    out = {k: mc[k] for k in ("log_prob_std_windows", "log_prob_std_modes", "top_mode_share",
                              "best_mode_share")}
    if last is not None:
        out.update({f"top1_{last}": mc[last], f"oracle_{last}": mc[f"oracle_{last}"]})
    return out


def format_metrics(m: dict[str, Any]) -> str:
    keys = ["num_samples", "minADE_1", "minADE_5", "minADE_10", "minFDE_1", "minFDE_5", "minFDE_10", "MR_5"]
    keys += sorted((k for k in m if k.startswith("RMSE_")), key=lambda k: int(k[5:-1]))
    lines = [f"{k:<12}{m[k]:.3f}" if isinstance(m[k], float) else f"{k:<12}{m[k]}" for k in keys if k in m]
    for p in range(1, 6):
        w = m[f"worst_top{p}"]
        lines.append(f"worst_top{p:<3}minADE_5={w['minADE_5']:.3f} minFDE_5={w['minFDE_5']:.3f}")
    return "\n".join(lines)


def plot_forecasts(checkpoint: str, data: str, out: str | Path | None, split: str | None = "test",
                   indices: list[int] | None = None, worst: int = 5, max_samples: int | None = None,
                   html: str | Path | None = None) -> list[Path]:
    """PNG per chosen sample and per worst-case sample (ranked by the model's own minFDE_5) into
    the folder ``out``, and/or all of them in one self-contained page ``html``."""
    metrics, preds, ds = evaluate(data, split, checkpoint=checkpoint, max_samples=max_samples)
    chosen = [("sample", i) for i in (indices or [0])]
    chosen += [("worst", int(i)) for i in np.argsort(-preds["minFDE_5"], kind="stable")[:worst]]
    for _, i in chosen:
        if not 0 <= i < len(ds):
            raise ValueError(f"sample index {i} out of range ({len(ds)} windows)")

    def title(kind: str, i: int) -> str:
        return (f"{kind} #{i}: minADE5={preds['minADE_5'][i]:.2f} m  minFDE5={preds['minFDE_5'][i]:.2f} m  "
                f"TI={preds['ti'][i]:.2f}")

    paths = []
    if out is not None:
        from model.plotting import plot_sample

        for kind, i in chosen:
            paths.append(plot_sample(ds[i], Path(out) / f"{kind}_{i:05d}.png", title=title(kind, i),
                                     modes=preds["loc"][i], probs=preds["prob"][i]))
    if html is not None:
        from model.forecast_html import window_view, write_forecast_html

        loaded = load_checkpoint(checkpoint)
        dt = get_profile(loaded.cfg.profile).dt
        views = [window_view(title(kind, i), ds[i], preds["loc"][i], preds["prob"][i], preds["ti"][i],
                             preds["category"][i], preds["metrics"][i], dt) for kind, i in chosen]
        norm = loaded.model.normalizer
        card = {"metric_normalization": {"mean": norm.mean.tolist(), "std": norm.std.tolist()}}
        paths.append(write_forecast_html(views, html, card, title=f"SAML forecasts: {data} ({split})"))
    return paths
