"""How far a checkpoint's forecast moves with the windows batched beside it.

With the paper's MAML task (``maml_task = "batch"``) the inner step adapts one memory ``M'`` on
the whole batch, so the forecast for a window depends on the other windows of its forward: the
service batches a frame's targets and a micro-batch of requests together. This scores that
dependence: the same ``--windows`` test windows forecast in one batch and each alone, and again
without the inner step (what padding and float summation order alone give).

    python -m bench.batch_dependence --checkpoint models/highway/model.pt \
        --data sim:data/sim-highway [--windows 64] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from model.data.sources import open_dataset
from model.inference.checkpoint import load_checkpoint
from model.saml import SAML
from model.transforms import collate


@torch.no_grad()
def _batched_minus_alone(net: SAML, items: list) -> np.ndarray:
    """``[W]`` largest displacement (m) over modes and steps, batch of all vs each alone."""
    batched = net(collate(items)).loc
    alone = torch.cat([net(collate([item])).loc for item in items])
    return (batched - alone).norm(dim=-1).amax(dim=(1, 2)).numpy()


def batch_dependence(checkpoint: str, data: str, windows: int = 64) -> dict:
    loaded = load_checkpoint(checkpoint)
    net = loaded.model.eval()
    ds = open_dataset(data, loaded.cfg.profile, "test")
    stride = max(1, len(ds) // windows)
    items = [ds[i] for i in range(0, len(ds), stride)][:windows]
    with_step = _batched_minus_alone(net, items)
    steps = net.memory.inner_steps
    net.memory.inner_steps = 0
    without_step = _batched_minus_alone(net, items)
    net.memory.inner_steps = steps
    return {"checkpoint": checkpoint, "data": data, "windows": len(items),
            "maml_task": loaded.cfg.maml_task,
            "median_cm": float(np.median(with_step) * 100), "max_cm": float(with_step.max() * 100),
            "max_cm_without_inner_step": float(without_step.max() * 100)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.batch_dependence", description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="SOURCE:PATH; its test split is used")
    ap.add_argument("--windows", type=int, default=64)
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    result = batch_dependence(args.checkpoint, args.data, args.windows)
    print(f"{result['checkpoint']} ({result['maml_task']} task), {result['windows']} windows in one batch "
          f"against each alone: median {result['median_cm']:.3f} cm, max {result['max_cm']:.3f} cm "
          f"(without the inner step: max {result['max_cm_without_inner_step']:.4f} cm)")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
