"""Eager forward latency and parameter counts of SAML on the typical scene.

Typical scene (SPEC section 6, ``bench.model.typical_scene``, the one ``saml bench model``
times): 1 target, 32 neighbours, 64 lanes x 20 points, highway profile, K = 6, batch 1, padded
with ``build_sample`` / ``collate`` (the real input path). Reports the median and p90 of
``--runs`` timed forwards after ``--warmup`` untimed ones, with the default ``torch`` thread
count unless ``--threads`` is given, with and without a cached lane encoding and with Monte Carlo
TI samples.

    python -m bench.forward [--runs 200] [--warmup 20] [--threads N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Callable

import torch

from model.config import ABLATIONS, SAMLConfig
from bench.model import typical_scene
from model.transforms import build_sample, collate


def _time_ms(fn: Callable[[], object], runs: int, warmup: int) -> tuple[float, float]:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    times.sort()
    return statistics.median(times), times[int(0.9 * (len(times) - 1))]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be >= 1")
    if args.threads is not None:
        torch.set_num_threads(args.threads)

    from model.saml.saml import SAML

    cfg = SAMLConfig()
    profile = cfg.profile_obj
    print(f"profile={profile.name} K={cfg.num_modes} d_model={cfg.d_model} "
          f"torch={torch.__version__} threads={torch.get_num_threads()}")
    print("parameter_count:")
    for ablation in ABLATIONS:
        print(f"  {ablation:8s} {SAML(cfg.replace(ablation=ablation)).parameter_count():,}")

    torch.manual_seed(0)
    model = SAML(cfg).eval()
    batch = collate([build_sample(typical_scene(profile), "target", profile)])
    agents = int(batch.hist_mask.any(-1).sum())
    lanes = int(batch.lane_mask.any(-1).sum())
    print(f"scene: hist {tuple(batch.hist.shape)} ({agents} observed agents), lanes "
          f"{tuple(batch.lanes.shape)} ({lanes} non-empty)")
    model.setup_from_data([batch])
    cache = model.lane_shapes(batch.lanes, batch.lane_mask)
    noise = model.sample_mc_noise(cfg.btp_mc_samples, torch.Generator().manual_seed(0))
    cases = {
        "forward": lambda: model(batch),
        "forward, cached lanes": lambda: model(batch, lane_cache=cache),
        f"forward + MC TI (S={cfg.btp_mc_samples})": lambda: model(batch, mc_noise=noise),
        "lane_shapes only (the cached part)": lambda: model.lane_shapes(batch.lanes, batch.lane_mask),
    }
    print(f"eager latency at batch 1 (median / p90 of {args.runs} runs, {args.warmup} warm-up):")
    with torch.inference_mode():
        for name, fn in cases.items():
            p50, p90 = _time_ms(fn, args.runs, args.warmup)
            print(f"  {name:28s} {p50:7.2f} ms / {p90:7.2f} ms")


if __name__ == "__main__":
    main()
