"""How well a checkpoint chooses among its own modes (a diagnostic beside ``saml evaluate``).

The RMSE protocol scores the most likely mode only. This compares it with an oracle that picks,
per window and horizon step, the mode closest to the ground truth (it reads the answer, so it is
a bound on what a better mode classifier could give on the same forecasts, not a result), and
shows whether the classifier's ranking depends on the window at all:

    python -m model.training.mode_choice --checkpoint runs/ngsim/none/best.pt \\
        --data commonroad:../shared/data/ngsim-us101-commonroad [--json OUT]

Output keys: ``RMSE_{s}s`` (most likely) and ``oracle_RMSE_{s}s``; ``top_mode_share`` (``[K]``,
how often each mode index is ranked first), ``best_mode_share`` (``[K]``, how often it has the
smallest ADE); ``log_prob_std_windows`` / ``log_prob_std_modes`` (mean spread of ``log p`` over
windows for a fixed mode, and over modes for a fixed window).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from model.config import get_profile
from model.training.evaluate import evaluate


def mode_choice(loc: np.ndarray, prob: np.ndarray, fut: np.ndarray, fut_mask: np.ndarray,
                dt: float) -> dict[str, Any]:
    """``loc [N, K, Tf, 2]``, ``prob [N, K]``, ``fut [N, Tf, 2]``, ``fut_mask [N, Tf]`` -> the
    diagnostic dictionary (module docstring). RMSE at second ``s`` pools the windows observed at
    that step."""
    n, k, tf, _ = loc.shape
    dist = np.linalg.norm(loc.astype(np.float64) - fut[:, None].astype(np.float64), axis=-1)  # [N, K, Tf]
    mask = np.asarray(fut_mask, bool)
    top = prob.argmax(1)
    out: dict[str, Any] = {"num_samples": int(n), "num_modes": int(k)}
    for s in range(1, int(tf * dt + 1e-9) + 1):
        step = round(s / dt) - 1
        if abs((step + 1) * dt - s) > 1e-6 or not mask[:, step].any():
            continue
        seen = mask[:, step]
        chosen = dist[np.arange(n), top, step][seen]
        out[f"RMSE_{s}s"] = float(np.sqrt(np.mean(chosen ** 2)))
        out[f"oracle_RMSE_{s}s"] = float(np.sqrt(np.mean(dist[seen, :, step].min(1) ** 2)))
    ade = (dist * mask[:, None]).sum(-1) / np.maximum(mask.sum(-1), 1)[:, None]
    out["top_mode_share"] = (np.bincount(top, minlength=k) / n).round(4).tolist()
    out["best_mode_share"] = (np.bincount(ade.argmin(1), minlength=k) / n).round(4).tolist()
    log_p = np.log(np.clip(prob.astype(np.float64), 1e-12, None))
    out["log_prob_std_windows"] = float(log_p.std(0).mean())
    out["log_prob_std_modes"] = float(log_p.std(1).mean())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="SOURCE:PATH")
    ap.add_argument("--split", default="test")
    ap.add_argument("--json", help="write the figures here too")
    args = ap.parse_args(argv)
    metrics, pred, _ = evaluate(args.data, args.split, checkpoint=args.checkpoint)
    profile = get_profile(metrics["model"]["profile"])
    out = mode_choice(pred["loc"], pred["prob"], pred["fut"], pred["fut_mask"], profile.dt)
    out.update(checkpoint=args.checkpoint, data=args.data, split=args.split)
    text = json.dumps(out, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
