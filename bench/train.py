"""``saml bench train``: training throughput of the real training step, stage by stage.

Builds the training split, loader and model exactly as ``saml train`` does (same sampler, same
collate, the same ``trainer.train_step``), fits the data-driven parts on a few batches, runs
``--warmup`` untimed steps and then times ``--steps`` steps. Each step is split into
``data_ms`` (waiting for the next batch from the loader), ``forward_ms``, ``loss_ms``,
``backward_ms`` and ``optimizer_ms`` (gradient clipping, Adam, scheduler).

Printed and written as JSON::

    {"samples_per_s", "step_ms_p50", "batch_size", "threads", "steps",
     "stages": {"data_ms", "forward_ms", "loss_ms", "backward_ms", "optimizer_ms"}, ...}

``samples_per_s`` is ``processes * batch_size * steps`` over the wall time of the timed steps
(data included; under ``torchrun`` every process runs a batch of its own per step, as in
``saml train``); the stage figures are rank 0's medians over the timed steps. ``--without LEVER`` turns one
of the training-speed levers off (``LEVERS``; each changes the work, not the numbers), so
each one's share can be measured with the same command.

``--ab LEVER`` measures one lever of the model's modules (``AB_LEVERS``) in a single process
instead: the lever is switched on and off at every step over the same few batches, so both
medians see the same data and the same moment of a machine whose speed drifts between runs
(on the 2-core VM, runs of one command spread by 20-40 %)::

    {"lever", "step_ms_on", "step_ms_off", "speedup", "pairs", "batch_size", "threads", "load_average"}
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bench.train_args import AB_LEVERS, LEVERS
from model.training.trainer import STAGES, TrainConfig, build_training




def run_bench_train(data: list[str], profile: str, batch_size: int | None = None, steps: int = 10,
                    warmup: int = 2, threads: int | None = None, seed: int = 0,
                    json_out: str | None = None, model_overrides: dict[str, Any] | None = None,
                    without: tuple[str, ...] = (), workers: int = 0,
                    group_by_size: bool = False) -> dict[str, Any]:
    """Time ``steps`` training steps (after ``warmup``); returns the figures (see module doc).
    ``without`` turns training-speed levers (``LEVERS``) off, to measure each one."""
    unknown = set(without) - set(LEVERS)
    if unknown:
        raise ValueError(f"unknown lever(s) {sorted(unknown)}; choose from {LEVERS}")
    if threads is not None:
        torch.set_num_threads(threads)
    tc = TrainConfig(data=data, profile=profile, batch_size=batch_size, seed=seed, progress=False,
                     setup_batches=4, val_max_samples=0, model_overrides=model_overrides or {},
                     num_workers=workers, group_by_size=group_by_size,
                     **{lever: False for lever in without})
    run = build_training(tc)
    batches = iter(run.loader(epoch=0))
    per_stage: dict[str, list[float]] = {k: [] for k in ("data", *STAGES)}
    step_s: list[float] = []
    t_start = None
    for i in range(warmup + steps):
        if i == warmup:
            t_start = time.perf_counter()
        t0 = time.perf_counter()
        try:
            batch = next(batches)
        except StopIteration:  # a small data set: start another epoch
            batches = iter(run.loader(epoch=i))
            batch = next(batches)
        t_data = time.perf_counter() - t0
        _, stages = run.step(batch)
        if i >= warmup:
            per_stage["data"].append(t_data)
            for k, v in stages.items():
                per_stage[k].append(v)
            step_s.append(time.perf_counter() - t0)
    wall = time.perf_counter() - t_start
    result = {
        "samples_per_s": round(run.world * run.batch_size * steps / wall, 2),
        "step_ms_p50": round(float(np.median(step_s)) * 1e3, 1),
        "batch_size": run.batch_size,
        "threads": torch.get_num_threads(),
        "processes": run.world,
        "steps": steps,
        "levers_off": sorted(without),
        "workers": workers,
        "group_by_size": group_by_size,
        "stages": {f"{k}_ms": round(float(np.median(v)) * 1e3, 1) for k, v in per_stage.items()},
        "data": data,
        "profile": profile,
        "machine": f"{platform.machine()}, {os.cpu_count()} cpus",
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    if run.rank != 0:
        return result
    print(json.dumps(result, indent=2))
    if json_out:
        Path(json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(json_out).write_text(json.dumps(result, indent=2) + "\n")
    return result




def run_ab(data: list[str], profile: str, lever: str, pairs: int = 30, batch_size: int | None = None,
           threads: int | None = None, seed: int = 0, json_out: str | None = None,
           model_overrides: dict[str, Any] | None = None, distinct_batches: int = 6,
           warmup_pairs: int = 2) -> dict[str, Any]:
    """Median step time with ``lever`` on and off, alternating step by step on the same batches
    (see the module docstring)."""
    if lever not in AB_LEVERS:
        raise ValueError(f"--ab takes one of {sorted(AB_LEVERS)}, got {lever!r}")
    if threads is not None:
        torch.set_num_threads(threads)
    run = build_training(TrainConfig(data=data, profile=profile, batch_size=batch_size, seed=seed, progress=False,
                                     setup_batches=4, val_max_samples=0, model_overrides=model_overrides or {}))
    module = getattr(run.net, AB_LEVERS[lever])
    loader = iter(run.loader(epoch=0))
    batches = [next(loader) for _ in range(distinct_batches)]
    times: dict[bool, list[float]] = {True: [], False: []}
    for i in range(2 * (pairs + warmup_pairs)):
        on = i % 2 == 0
        setattr(module, lever, on)
        t0 = time.perf_counter()
        run.step(batches[(i // 2) % distinct_batches])
        if i >= 2 * warmup_pairs:
            times[on].append(time.perf_counter() - t0)
    setattr(module, lever, True)
    on_ms, off_ms = (float(np.median(times[k])) * 1e3 for k in (True, False))
    result = {"lever": lever, "step_ms_on": round(on_ms, 1), "step_ms_off": round(off_ms, 1),
              "speedup": round(off_ms / on_ms, 3), "pairs": pairs, "batch_size": run.batch_size,
              "threads": torch.get_num_threads(), "data": data, "profile": profile,
              "machine": f"{platform.machine()}, {os.cpu_count()} cpus",
              "load_average": [round(x, 2) for x in os.getloadavg()]}
    print(json.dumps(result, indent=2))
    if json_out:
        Path(json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(json_out).write_text(json.dumps(result, indent=2) + "\n")
    return result
