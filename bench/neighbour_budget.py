"""What ``saml serve --max-neighbours N`` costs in accuracy: a checkpoint's metrics on a split
with each target's neighbours cut to its ``N`` nearest (what the server's samples then hold),
beside the same windows with every neighbour the profile keeps, and how far the Tail Index and
its category move.

    python -m bench.neighbour_budget --checkpoint models/highway/model.pt \\
        --data sim:data/sim-highway-60k [--split test] [--max-samples 2000] [--neighbours 32,16,12,8] [--json OUT]

The first count is the reference (the profile's ``max_agents`` for the shipped models). The
speed side is ``python -m bench.stream_frame_cost ... --max-neighbours N``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Subset

from model.config import get_profile
from model.data.sources import open_dataset
from model.inference.checkpoint import load_checkpoint
from model.metrics import compute_metrics, mode_errors
from model.saml import SAML
from model.scene import Batch
from model.training.trainer import predict
from model.transforms import collate


def nearest_neighbours(batch: Batch, n: int) -> Batch:
    """``batch`` with the agent axis cut to the target and its ``n`` nearest neighbours (rows
    are nearest first), then trimmed to the slots used."""
    kw = {f.name: getattr(batch, f.name) for f in fields(batch)}
    for name in ("hist", "hist_mask", "agent_type", "agent_size"):
        kw[name] = kw[name][:, :1 + n]
    return Batch(**kw).trimmed()


def forecasts(net: SAML, ds: Any, n: int) -> dict[str, np.ndarray]:
    """``trainer.predict`` over ``ds`` with every batch cut to ``n`` neighbours."""
    return predict(net, ds, collate_fn=lambda samples: nearest_neighbours(collate(samples), n))


def row(p: dict[str, np.ndarray], ref: dict[str, np.ndarray], dt: float) -> dict[str, float]:
    m = compute_metrics(mode_errors(p["loc"], p["prob"], p["fut"], p["fut_mask"]), dt)
    ti_shift = np.abs(p["ti"] - ref["ti"])
    return {"minADE_1": m["minADE_1"], "minADE_5": m["minADE_5"], "RMSE_5s": m["RMSE_5s"],
            "worst_top1_minADE_5": m["worst_top1"]["minADE_5"],
            "tail_index_shift_p99": float(np.quantile(ti_shift, 0.99)),
            "tail_index_shift_max": float(ti_shift.max()),
            "category_changed_share": float((p["category"] != ref["category"]).mean())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="SOURCE:PATH")
    ap.add_argument("--split", default="test", choices=["train", "val", "test"])
    ap.add_argument("--max-samples", type=int, default=2000)
    ap.add_argument("--neighbours", default="32,16,12,8", help="counts, the reference first (default 32,16,12,8)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    counts = [int(x) for x in args.neighbours.split(",")]
    if any(n < 1 for n in counts):
        ap.error("--neighbours: counts of at least 1")
    torch.set_num_threads(1)
    ck = load_checkpoint(args.checkpoint)
    net = ck.model.eval()
    ds = open_dataset(args.data, ck.cfg.profile, args.split)
    ds = Subset(ds, range(min(args.max_samples, len(ds))))
    dt = get_profile(ck.cfg.profile).dt
    ref = forecasts(net, ds, counts[0])
    result: dict[str, Any] = {"checkpoint": args.checkpoint, "data": args.data, "split": args.split,
                              "windows": len(ds), "rows": {}}
    print(f"{len(ds)} windows of {args.data} ({args.split}); reference: {counts[0]} neighbours")
    for n in counts:
        r = row(ref if n == counts[0] else forecasts(net, ds, n), ref, dt)
        result["rows"][str(n)] = r
        print(f"{n:3d} neighbours: " + "  ".join(f"{k} {v:.4f}" for k, v in r.items()), flush=True)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
