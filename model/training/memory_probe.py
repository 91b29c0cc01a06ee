"""How much the Meta-Memory does in a trained checkpoint: the cognitive-set gate and the memory's
share of the augmented feature, on a data set's windows.

* ``lam`` quantiles: the vigilance gate ``sigmoid(gamma (max_c s - rho))``. At 0 for every token,
  ``g' = b_tail`` for every window: the allocation no longer depends on the input.
* ``max_s`` quantiles beside ``rho``: why the gate is where it is.
* ``augmentation_share``: ``|F_v - F_m| / |F_m|`` per mode token, what the memory adds.
* ``inner_step_share_max``: the largest ``|M' - M| / |M|`` of a prototype, what the MAML step
  moves.

    python -m model.training.memory_probe --checkpoint models/highway/model.pt \
        --data sim:data/sim-highway [--split test] [--windows 256] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import torch

from model.data.sources import open_dataset
from model.inference.checkpoint import load_checkpoint
from model.transforms import collate

QUANTILES = (0.05, 0.5, 0.95)


def _quantiles(x: torch.Tensor) -> list[float]:
    return [round(float(v), 4) for v in torch.quantile(x.flatten().double(), torch.tensor(QUANTILES,
                                                                                      dtype=torch.float64))]


@torch.no_grad()
def memory_probe(checkpoint: str, data: str, split: str = "test", windows: int = 256) -> dict[str, Any]:
    loaded = load_checkpoint(checkpoint)
    net = loaded.model.eval()
    ds = open_dataset(data, loaded.cfg.profile, split)
    stride = max(1, len(ds) // windows)
    out = net(collate([ds[i] for i in range(0, len(ds), stride)][:windows]))
    mem = out.memory
    bank_norm = out.memory_bank.norm(dim=-1)  # [C]
    moved = (mem.memory_adapted - out.memory_bank).norm(dim=-1) / bank_norm.clamp_min(1e-12)
    return {
        "checkpoint": checkpoint, "data": data, "split": split, "windows": int(out.loc.shape[0]),
        "csm_rho": loaded.cfg.csm_rho, "maml_task": loaded.cfg.maml_task, "quantiles": list(QUANTILES),
        "rho": float(net.memory.vigilance_threshold()),
        "max_s": _quantiles(mem.s.amax(dim=-1)),
        "lam": _quantiles(mem.lam),
        "prototype_norms": [round(float(v), 4) for v in bank_norm],
        "augmentation_share": _quantiles((mem.f_v - out.f_m).norm(dim=-1) / out.f_m.norm(dim=-1)),
        "inner_step_share_max": float(moved.max()),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m model.training.memory_probe",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="SOURCE:PATH")
    ap.add_argument("--split", default="test", choices=["train", "val", "test"])
    ap.add_argument("--windows", type=int, default=256, help="evenly spaced windows of the split")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    r = memory_probe(args.checkpoint, args.data, args.split, args.windows)
    print(f"{r['checkpoint']} on {r['windows']} {r['split']} windows (quantiles 5/50/95 %):\n"
          f"  vigilance gate lam {r['lam']}; max_c s {r['max_s']} against rho {r['rho']:.3f} "
          f"({r['csm_rho']})\n"
          f"  memory's share of F_v |F_v - F_m| / |F_m| {r['augmentation_share']}; "
          f"prototype norms {r['prototype_norms']}; MAML step |M' - M| / |M| at most "
          f"{r['inner_step_share_max']:.2e} ({r['maml_task']} task)")
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")


if __name__ == "__main__":
    main()
