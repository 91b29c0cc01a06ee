"""Refit a checkpoint's Tail-Index category thresholds to the percentiles of its own TI.

The categories (appendix C) partition the samples by percentiles of their Tail Index. Training
now keeps the thresholds on the moving TI (``MetaMemory.momentum_update``); checkpoints trained
before that kept the thresholds of the untrained TI, so the categories they report (the
service's ``tail_category`` and ``saml_predictions_total{tail_category}``) crowd into the first
and the last. This sets the thresholds to the quantiles ``1/C .. (C-1)/C`` of the checkpoint's
own TI (posterior-mean Tail Perceiver, as served) on its training windows. Only the category
changes: the forecasts, the TI and the prototypes do not depend on the thresholds.

    python -m model.training.tail_thresholds --checkpoint models/highway/model.pt \\
        --data sim:data/sim-highway-60k [--max-windows 20000] [--out PATH]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import torch

from model.data.sources import open_dataset
from model.inference.checkpoint import load_checkpoint, save_checkpoint, state_manifest
from model.saml.saml import SAML
from model.training.card import write_card_files
from model.training.trainer import seeded_subset, tail_metrics_of


def category_shares(net: SAML, ti: torch.Tensor) -> list[float]:
    """Share of the samples in each tail category ``0 .. C-1``."""
    counts = torch.bincount(net.memory.categories(ti), minlength=net.memory.num_categories)
    return [round(float(c) / max(len(ti), 1), 4) for c in counts]


def refit_tail_thresholds(checkpoint: str, data: str, out: str | None = None,
                          max_windows: int | None = 20000, seed: int = 0) -> dict[str, Any]:
    """Rewrite ``checkpoint`` (or write ``out``) with thresholds at its TI's quantiles on the
    training split of ``data``; returns the thresholds and category shares before and after."""
    loaded = load_checkpoint(checkpoint)
    net = loaded.model
    if not isinstance(net, SAML):
        raise TypeError(f"{checkpoint}: not a SAML checkpoint")
    ds = seeded_subset(open_dataset(data, loaded.cfg.profile, "train"), max_windows, seed)
    metrics, _ = tail_metrics_of(net, ds, progress=True)
    if len(metrics) == 0:
        raise ValueError(f"{data}: no training windows")
    net.eval()  # the posterior-mean perceiver, as served
    with torch.no_grad():
        ti = net.tail_index(torch.from_numpy(metrics))
    before = {"thresholds": net.memory.percentiles.tolist(), "shares": category_shares(net, ti)}
    net.memory.percentiles.copy_(net.memory.quantile_thresholds(ti))
    after = {"thresholds": net.memory.percentiles.tolist(), "shares": category_shares(net, ti)}
    result = {"data": data, "windows": int(len(ti)), "before": before, "after": after}
    raw = loaded.raw
    extra = {}
    if raw.get("card") is not None:  # its figures hold (the forecasts are unchanged), its sha not
        sha = state_manifest(net.state_dict(), loaded.cfg.to_dict())["weights_sha256"]
        extra["card"] = {**raw["card"], "weights_sha256": sha, "tail_thresholds_refit": result}
    target = Path(out or checkpoint)
    save_checkpoint(target, net, loaded.cfg, data=raw.get("data", {}),
                    metrics={**raw.get("metrics", {}), "tail_thresholds_refit": result}, extra=extra)
    if "card" in extra and (target.parent / "card.json").is_file():
        write_card_files(target.parent, extra["card"])
    return result


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="SOURCE:PATH the checkpoint trained on")
    ap.add_argument("--max-windows", type=int, default=20000,
                    help="training windows to take the TI quantiles on (a seeded subset)")
    ap.add_argument("--out", help="write here instead of rewriting --checkpoint")
    args = ap.parse_args(argv)
    result = refit_tail_thresholds(args.checkpoint, args.data, args.out, args.max_windows)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
