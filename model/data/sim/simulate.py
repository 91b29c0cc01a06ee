"""``simulate``: seeded SUMO runs in parallel processes -> shards, manifest and data card.

Run ``r`` of a data set with seed ``S`` is simulated with seed ``derive_seed(S, r)``; its split
is fixed by ``r`` (``split_of_run``), so windows of one run never straddle splits. Runs go to a
process pool (libsumo holds one simulation per process) and their windows are written strictly
in run order, the last run truncated to the requested count, so the output depends only on
``(profile, scenes, seed, rates, config)`` and never on the number of workers or their timing.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from model.config import get_profile
from model.data.shards import MANIFEST, ShardWriter
from model.data.sim.datacard import TIMING_KEY, CardBuilder, RunSummary, without_timing, write_card
from model.data.sim.events import EVENT_KINDS, EventRates
from model.data.sim.maps import PROFILE_NETWORKS
from model.data.sim.runner import RunSpec, derive_seed, load_libsumo, run_simulation
from model.data.sim.sensor import SensorModel
from model.data.sim.settings import SimConfig
from model.data.sim.traffic import TrafficParams
from model.data.sim.windows import LABEL_DEFINITIONS, RunWindows, WindowCutter

MAX_EMPTY_RUNS = 3
SPLIT_OF_RUN_MOD10 = {1: 1, 2: 2}  # runs 1, 11, 21, ... -> val; 2, 12, 22, ... -> test


def split_of_run(run: int) -> int:
    """0 train, 1 val, 2 test: 8 / 1 / 1 of every 10 consecutive runs (val and test early, so
    that even a small data set has all three)."""
    return SPLIT_OF_RUN_MOD10.get(run % 10, 0)


@dataclass(frozen=True)
class RunJob:
    """What a worker needs to produce one run's windows."""

    spec: RunSpec
    config: SimConfig
    windows_per_run: int
    sensor: SensorModel = field(default_factory=SensorModel)

    @property
    def split(self) -> int:
        return split_of_run(self.spec.run)


@dataclass
class RunResult:
    summary: RunSummary
    windows: RunWindows


def run_job(job: RunJob) -> RunResult:
    """Simulate one run and cut its windows (executed in a worker process)."""
    rec = run_simulation(job.spec)
    profile = get_profile(job.spec.profile)
    job.sensor.observe(rec, np.random.default_rng([job.spec.seed, 3]), window_s=profile.dt)
    wcfg = replace(job.config.windows, max_windows=job.windows_per_run)
    cutter = WindowCutter(rec, profile, wcfg, job.split)
    windows = cutter.cut(np.random.default_rng([job.spec.seed, 2]))
    events = {k: {"injected": 0, "realised": 0} for k in EVENT_KINDS}
    for ev in rec.events:
        events[ev.kind]["injected"] += 1
        events[ev.kind]["realised"] += int(ev.realised)
    ids = windows.arrays.get("target_id", np.zeros(0, dtype=np.str_))
    summary = RunSummary(job.spec.run, job.spec.seed, job.split, rec.network, rec.demand.regime,
                         rec.demand.veh_per_hour, int(rec.info["vehicles"]), len(windows),
                         windows.candidates, rec.collisions, rec.teleports, events,
                         sorted(set(ids.tolist())))
    return RunResult(summary, windows)


def _pool_context() -> mp.context.BaseContext:
    # libsumo and torch must not be forked from a parent that may hold threads or a simulation
    methods = mp.get_all_start_methods()
    ctx = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
    if "forkserver" in methods:
        ctx.set_forkserver_preload(["model.data.sim.simulate"])
    return ctx


def _clear_previous(out: Path) -> None:
    """Remove an earlier simulation's files from ``out`` (only the files this writes)."""
    if not (out / MANIFEST).is_file():
        return
    for p in list(out.glob("shard-*.npz")) + [out / MANIFEST, out / "datacard.json",
                                               out / "datacard.md"]:
        p.unlink(missing_ok=True)


def simulate(profile: str, scenes: int, seed: int, out: str | Path, workers: int = 2,
             progress: bool = True, rates: EventRates | None = None,
             config: SimConfig | None = None, traffic: TrafficParams | None = None,
             preset: str | None = None, sensor: SensorModel | None = None) -> dict[str, Any]:
    """Simulate ``scenes`` target windows of ``profile`` into the shard folder ``out``.

    Args:
        profile: ``highway`` or ``urban``.
        scenes: number of windows to write.
        seed: data-set seed.
        out: output folder (shards, ``manifest.json``, ``datacard.json``, ``datacard.md``).
        workers: processes running SUMO in parallel (1: in this process).
        progress: show a progress bar and print the throughput.
        rates: long-tail event rates (defaults: ``EventRates()``).
        config: run and window settings (defaults: ``SimConfig.for_profile(profile)``).
        traffic: demand and driver calibration (defaults: the built-in traffic).
        preset: the name of the preset ``rates`` and ``traffic`` come from (recorded only).
        sensor: how the vehicles are observed (default: exactly, as SUMO moves them).
    Returns:
        The data card (also written to ``out/datacard.json``).
    """
    if profile not in PROFILE_NETWORKS:
        raise ValueError(f"profile {profile!r} has no simulation network; choose one of "
                         f"{sorted(PROFILE_NETWORKS)}")
    if scenes < 1:
        raise ValueError(f"scenes must be >= 1, got {scenes}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    rates = rates or EventRates()
    traffic = traffic or TrafficParams()
    sensor = sensor or SensorModel()
    config = config or SimConfig.for_profile(profile)
    per_run = config.windows_per_run(scenes)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _clear_previous(out)

    def job(r: int) -> RunJob:
        spec = RunSpec(r, derive_seed(seed, r), profile, config.duration_s, rates,
                       config.eligibility, traffic)
        return RunJob(spec, config, per_run, sensor)

    load_libsumo()  # fail here, not in a worker, when the 'sim' extra is missing

    start = time.perf_counter()
    writer = ShardWriter(out, profile, source="sim")
    card = CardBuilder()
    bar = _progress(scenes, progress, profile)
    results = _results_in_order(job, workers, scenes, per_run)
    try:
        collected = _write_in_order(results, scenes, writer, card, bar)
    finally:
        results.close()
    bar.close()
    seconds = time.perf_counter() - start
    meta = {"simulator": _sumo_version(), "event_rates": rates.to_dict(),
            "config": config.to_dict(), "windows_per_run": per_run,
            "preset": preset, "traffic": traffic.to_dict(), "sensor": sensor.to_dict(),
            "label_definitions": LABEL_DEFINITIONS}
    data_card = card.card(profile, seed, meta)
    writer.meta.update(without_timing(data_card))
    writer.close()
    data_card[TIMING_KEY] = {"seconds": round(seconds, 2), "workers": workers,
                             "samples_per_s": round(collected / max(seconds, 1e-9), 1)}
    write_card(out, data_card)
    if progress:
        print(f"simulated {collected} {profile} windows from {data_card['counts']['runs']} runs "
              f"in {seconds:.1f} s ({collected / max(seconds, 1e-9):.0f} samples/s) -> {out}")
    return data_card


def _write_in_order(results, scenes: int, writer: ShardWriter, card: CardBuilder, bar) -> int:
    """Write runs' windows in run order (one shard per run) until ``scenes`` are written."""
    collected, empty_in_a_row = 0, 0
    for result in results:
        take = min(len(result.windows), scenes - collected)
        w = result.windows.head(take)
        if take:
            writer.add_arrays(w.arrays)
        result.summary.windows = take
        result.summary.target_ids = sorted(set(w.arrays["target_id"].tolist())) if take else []
        card.add(result.summary, w.arrays, w.kinematics)
        collected += take
        bar.update(take)
        empty_in_a_row = empty_in_a_row + 1 if take == 0 else 0
        if empty_in_a_row >= MAX_EMPTY_RUNS:
            spec = result.summary
            raise RuntimeError(f"{MAX_EMPTY_RUNS} runs in a row (up to run {spec.run}) gave no "
                               f"window: SimConfig.duration_s is too short for its warmup_s "
                               f"plus one window")
        if collected >= scenes:
            break
    return collected


def _results_in_order(job, workers: int, scenes: int, per_run: int):
    """Yield ``RunResult`` for runs 0, 1, 2, ... in order, keeping ``workers`` runs in flight.

    Runs are submitted while the windows collected plus those expected from the runs in flight
    fall short of ``scenes``; extra runs still in flight at the end are discarded.
    """
    if workers == 1:
        r = 0
        while True:
            yield run_job(job(r))
            r += 1
    ctx = _pool_context()
    with ctx.Pool(workers) as pool:
        pending: deque = deque()
        next_run, collected = 0, 0
        while True:
            while len(pending) < workers and collected + per_run * len(pending) < scenes:
                pending.append(pool.apply_async(run_job, (job(next_run),)))
                next_run += 1
            if not pending:  # the consumer keeps asking: runs gave fewer windows than expected
                pending.append(pool.apply_async(run_job, (job(next_run),)))
                next_run += 1
            result = pending.popleft().get()
            collected += len(result.windows)
            yield result


def _progress(total: int, enabled: bool, profile: str):
    from tqdm import tqdm

    return tqdm(total=total, unit="window", desc=f"simulating {profile}", disable=not enabled)


def _sumo_version() -> str:
    return str(load_libsumo().getVersion()[1])
