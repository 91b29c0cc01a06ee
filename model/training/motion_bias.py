"""Where a data set's motion departs from the kinematic prior, and a model's most likely mode
from the truth, per speed band.

Two questions a sim-to-real gap raises, answered on the same windows:

- **Does the recent acceleration persist?** ``c*`` is the least-squares scale of the decoder's
  damped acceleration prior on the future: the future ``x(t) - v0 t`` regressed on
  ``a0 t gain(t)`` (``a0`` as the decoder measures it, ``recent_acceleration``; ``gain`` the
  1 s-decay one, ``damped_acceleration_gain``). 1: accelerations carry on as the prior assumes;
  0: they say nothing about the next seconds.
- **Which way is the most likely mode wrong?** The mean longitudinal error (target frame, x
  along the heading) at the last horizon of constant velocity and, with a checkpoint, of the
  top-1 mode: a model that learned a simulation's speed recovery overshoots at every speed.

``python -m model.training.motion_bias --data SOURCE:PATH [--split test] [--checkpoint C]
[--json OUT]`` prints one row per speed band and one for all windows.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import torch
from torch.utils.data import DataLoader

from model.config import get_profile
from model.data.sources import open_dataset
from model.saml.decoder import damped_acceleration_gain, recent_acceleration
from model.scene import Batch
from model.transforms import collate

SPEED_BANDS = ((0.0, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, 20.0), (20.0, 40.0))
MIN_WINDOWS = 10  # bands with fewer windows are left out


def prior_terms(batch: Batch, dt: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``residual [B, Tf, 2]`` (future minus constant velocity), ``basis [B, Tf, 2]`` (the damped
    acceleration prior's term) and ``v0 [B, 2]``, all in the target frame."""
    hist = batch.hist.double()
    steps = batch.fut.shape[1]
    t = torch.arange(1, steps + 1, dtype=torch.float64) * dt
    v0 = hist[:, 0, -1, 2:4]
    a0 = recent_acceleration(hist, batch.hist_mask, dt)
    gain = damped_acceleration_gain(steps, dt).double()
    residual = batch.fut.double() - v0[:, None] * t[None, :, None]
    return residual, a0[:, None] * (t * gain)[None, :, None], v0


def persistence(residual: torch.Tensor, basis: torch.Tensor, mask: torch.Tensor) -> float | None:
    """``c*``: the least-squares scale of ``basis`` on ``residual`` over valid steps ``mask
    [B, Tf]``; None when every window has zero acceleration."""
    m = mask[..., None].double()
    den = float((basis * basis * m).sum())
    return None if den == 0.0 else float((residual * basis * m).sum()) / den


def _mean_last_error_x(pred: torch.Tensor, fut: torch.Tensor, fut_mask: torch.Tensor) -> float:
    """Mean ``pred - fut`` along x at the last horizon, over windows observed there."""
    last = fut_mask[:, -1]
    return float((pred[last, -1, 0].double() - fut[last, -1, 0].double()).mean())


@torch.no_grad()
def _top1(model: torch.nn.Module, ds, batch_size: int = 256) -> torch.Tensor:
    out = []
    for b in DataLoader(ds, batch_size=batch_size, collate_fn=collate):
        o = model(b)
        out.append(o.loc[torch.arange(o.loc.shape[0]), o.prob.argmax(-1)])
    return torch.cat(out)


def motion_bias(data: str, profile: str = "highway", split: str | None = "test",
                checkpoint: str | None = None) -> dict[str, Any]:
    """Per speed band (and ``all``): windows, ``c_star``, ``cv_bias_x_m`` and, with a
    checkpoint, ``top1_bias_x_m`` (mean error at the last horizon, metres; + is ahead)."""
    prof = get_profile(profile)
    ds = open_dataset(data, profile, split)
    if len(ds) == 0:
        raise ValueError(f"{data}: no {split or 'any'} windows")
    batch = collate([ds[i] for i in range(len(ds))])
    residual, basis, v0 = prior_terms(batch, prof.dt)
    horizon = prof.future_steps * prof.dt
    cv = v0[:, None] * (torch.arange(1, prof.future_steps + 1, dtype=torch.float64) * prof.dt)[None, :, None]
    top1 = None
    if checkpoint:
        from model.inference.checkpoint import load_checkpoint
        top1 = _top1(load_checkpoint(checkpoint, profile=profile).model.eval(), ds)
    speed = v0.norm(dim=-1)
    rows = []
    for name, sel in [(f"{lo:g}-{hi:g} m/s", (speed >= lo) & (speed < hi)) for lo, hi in SPEED_BANDS] + \
                     [("all", torch.ones_like(speed, dtype=torch.bool))]:
        if int(sel.sum()) < MIN_WINDOWS:
            continue
        fut, fut_mask = batch.fut[sel], batch.fut_mask[sel]
        row = {"band": name, "windows": int(sel.sum()),
               "c_star": persistence(residual[sel], basis[sel], fut_mask),
               "cv_bias_x_m": _mean_last_error_x(cv[sel], fut, fut_mask)}
        if top1 is not None:
            row["top1_bias_x_m"] = _mean_last_error_x(top1[sel], fut, fut_mask)
        rows.append(row)
    return {"data": data, "split": split, "checkpoint": checkpoint, "horizon_s": horizon, "bands": rows}


def format_table(report: dict[str, Any]) -> str:
    top1 = any("top1_bias_x_m" in r for r in report["bands"])
    head = f"| speed | windows | c* | CV error x at {report['horizon_s']:g} s (m)" + \
        (" | top-1 error x (m) |" if top1 else " |")
    lines = [head, "|---" * (5 if top1 else 4) + "|"]
    for r in report["bands"]:
        c = "—" if r["c_star"] is None else f"{r['c_star']:.2f}"
        line = f"| {r['band']} | {r['windows']} | {c} | {r['cv_bias_x_m']:+.2f} |"
        if top1:
            line += f" {r['top1_bias_x_m']:+.2f} |"
        lines.append(line)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m model.training.motion_bias", description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True, help="SOURCE:PATH")
    p.add_argument("--profile", default="highway")
    p.add_argument("--split", default="test", help="train, val, test or all (default test)")
    p.add_argument("--checkpoint", help="also the top-1 mode's error of this model")
    p.add_argument("--json", help="write the figures here")
    args = p.parse_args(argv)
    report = motion_bias(args.data, args.profile, None if args.split == "all" else args.split, args.checkpoint)
    print(format_table(report))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
