"""Fit a simulation preset's traffic parameters to recorded traffic.

Each trial simulates a short data set (``--runs`` SUMO runs of the profile's duration, ``--scenes``
windows in all, the same seed in every trial so that trials differ by their parameters, not by
their random draws) with one :class:`TrafficParams`, and scores it against the target data set
with :mod:`model.data.compare`: the objective is the mean over the quantities of
``W1 / std(target)``, so every quantity weighs the same whatever its unit. Optuna's TPE sampler
proposes the parameters (the first trial is the built-in traffic, the reference every other
trial is compared to). Event rates stay at the defaults (or those given), except the share of
congested highway runs (``EventRates.stop_and_go``), searched as ``congested_share`` and written
back into the preset's event rates.

    python -m model.data.sim.calibrate --name highway-us101 --profile highway \\
        --target 'commonroad:../shared/data/ngsim-us101-commonroad?groups=1-14' --trials 100
    python -m model.data.sim.calibrate --name urban-lankershim --profile urban \\
        --target 'commonroad:../shared/data/ngsim-lankershim-commonroad?split_by=slice&train=1-18&val=19-22&test=23-26' \\
        --target-split train --trials 60 --max-minutes 25

Urban searches the demand (``demand_scale``) and the traffic lights' green time
(``green_scale``) with the driver parameters; highway the demand and the regime shares.

``--sensor`` searches instead how the simulated vehicles are observed (:mod:`model.data.sim.sensor`:
the position error's spread and correlation time, the mean time between the tracker's fixes,
kinematics derived from the observed positions as the recorded-data loaders derive them), with the
traffic and event rates of the existing preset ``--name`` kept as they are, by the same objective
(trial 0 observes exactly; trial 1 is the preset's own sensor, when it has one); the result is
written back into that preset::

    python -m model.data.sim.calibrate --name highway-us101 --profile highway --sensor \
        --target 'commonroad:../shared/data/ngsim-us101-commonroad?groups=1-14' --trials 24

``--refit-traffic`` runs the traffic search again on an existing preset with every trial observed
through that preset's sensor model, over the wider ``REFIT_SPACE``, from the preset's traffic::

    python -m model.data.sim.calibrate --name highway-us101 --profile highway --refit-traffic \
        --target 'commonroad:../shared/data/ngsim-us101-commonroad?groups=1-14' --trials 80

Each writes ``model/data/sim/presets/NAME.json`` (the best parameters and how they were found) and
a CSV of every trial (``--log``).
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from model.config import get_profile
from model.data.compare import QUANTITIES, collect_quantities, compare_values
from model.data.sim.events import EventRates
from model.data.sim.presets import PRESET_DIR, Preset, load_preset
from model.data.sim.sensor import SensorModel
from model.data.sim.settings import SimConfig
from model.data.sim.traffic import TrafficParams
from model.data.sources import open_dataset

# name -> (low, high, log scale)
SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    "demand_scale": (0.6, 1.6, True),
    "green_scale": (0.5, 2.0, True),
    "congested_share": (0.0, 0.9, False),
    "free_share": (0.0, 0.8, False),
    "speed_factor_mean": (0.6, 1.1, False),
    "speed_factor_spread": (0.5, 3.0, True),
    "tau_scale": (0.5, 1.5, True),
    "accel_scale": (0.5, 1.5, True),
    "decel_scale": (0.6, 1.5, True),
    "lc_speed_gain_scale": (0.05, 2.0, True),
    "lc_keep_right_scale": (0.05, 2.0, True),
    "lc_assertive_scale": (0.3, 3.0, True),
}
SENSOR_SPACE: dict[str, tuple[float, float, bool]] = {
    "position_std_m": (0.02, 1.5, True),
    "correlation_s": (0.1, 3.0, True),
    "fix_interval_s": (0.1, 3.0, True),  # 0.1 s = the step: every step a fix
}
# the refit of a preset's traffic under its sensor (--refit-traffic) reaches slower and denser
# traffic: the first highway search ended at two bounds of SEARCH_SPACE (desired speed x 0.65 of
# 0.6, demand x 1.30 of 1.6) while NGSIM US-101 runs slower still
REFIT_SPACE = {**SEARCH_SPACE, "demand_scale": (0.6, 2.5, True), "speed_factor_mean": (0.4, 1.1, False)}
HIGHWAY_ONLY = ("congested_share", "free_share")
URBAN_ONLY = ("green_scale",)


def objective_of(sim: dict[str, np.ndarray], target: dict[str, np.ndarray]) -> tuple[float, dict[str, float]]:
    """Mean over the quantities of ``W1 / std(target)`` and each quantity's ``W1`` (a quantity
    that either side lacks counts as 1, i.e. one target std)."""
    per_quantity, normalised = {}, []
    for q in QUANTITIES:
        a, b = sim[q.name], target[q.name]
        w1 = compare_values(a, b)["w1"]
        per_quantity[q.name] = w1
        std = float(b.std()) if b.size else 0.0
        normalised.append(w1 / std if np.isfinite(w1) and std > 0 else 1.0)
    return float(np.mean(normalised)), per_quantity


def simulate_quantities(profile: str, traffic: TrafficParams, rates: EventRates, scenes: int,
                        runs: int, seed: int, workers: int, sensor: SensorModel | None = None
                        ) -> dict[str, np.ndarray]:
    """Quantities of one short simulation with ``traffic`` (in a temporary folder)."""
    from model.data.sim.simulate import simulate

    config = replace(SimConfig.for_profile(profile), min_runs=runs)
    with tempfile.TemporaryDirectory(prefix="saml-calib-") as tmp:
        simulate(profile, scenes, seed, tmp, workers=workers, progress=False, rates=rates,
                 config=config, traffic=traffic, sensor=sensor)
        ds = open_dataset(f"sim:{tmp}", profile)
        return collect_quantities(ds, get_profile(profile).dt)


def search_space(profile: str) -> dict[str, tuple[float, float, bool]]:
    left_out = URBAN_ONLY if profile == "highway" else HIGHWAY_ONLY
    return {k: v for k, v in SEARCH_SPACE.items() if k not in left_out}


def _traffic_search(profile: str, target_q: dict[str, np.ndarray], space: dict[str, tuple[float, float, bool]],
                    rates: EventRates, first: dict[str, float], trials: int, scenes: int, runs: int, seed: int,
                    workers: int, progress: bool, simulate_fn: Callable[..., dict[str, np.ndarray]],
                    max_minutes: float | None, sensor: SensorModel | None = None
                    ) -> tuple[TrafficParams, EventRates, list[dict[str, Any]], Any]:
    """The TPE search over ``space`` from the trial ``first``; returns the best traffic, the
    event rates with its congested share written back, every trial's row and the study."""
    import optuna

    rows: list[dict[str, Any]] = []
    extra = {} if sensor is None else {"sensor": sensor}

    def score(trial: "optuna.Trial") -> float:
        params = {k: trial.suggest_float(k, lo, hi, log=log_scale) for k, (lo, hi, log_scale) in space.items()}
        traffic = TrafficParams(**params)
        value, w1 = objective_of(simulate_fn(profile, traffic, rates, scenes, runs, seed, workers, **extra), target_q)
        rows.append({"trial": trial.number, "objective": round(value, 6), **params,
                     **{f"w1_{k}": v for k, v in w1.items()}})
        return value

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({k: float(np.clip(first[k], lo, hi)) for k, (lo, hi, _) in space.items()})
    study.optimize(score, n_trials=trials, show_progress_bar=progress,
                   timeout=None if max_minutes is None else 60.0 * max_minutes)
    best = TrafficParams(**study.best_params)
    if best.congested_share is not None:  # stored where simulate reads it: the event rates
        rates = replace(rates, stop_and_go=best.congested_share)
        best = replace(best, congested_share=None)
    return best, rates, rows, study


def _search_record(target: str, target_split: str | None, rows: list[dict[str, Any]], scenes: int, runs: int,
                   seed: int, study: Any, start: float, reference: str) -> dict[str, Any]:
    return {"target": target, "target_split": target_split or "all", "trials": len(rows),
            "scenes_per_trial": scenes, "runs_per_trial": runs, "seed": seed,
            "objective": "mean over quantities of W1 / std(target)",
            reference: rows[0]["objective"], "objective_best": round(study.best_value, 6),
            "best_trial": study.best_trial.number, "seconds": round(time.time() - start, 1)}


def calibrate(name: str, profile: str, target: str, trials: int, scenes: int = 300, runs: int = 6,
              seed: int = 0, workers: int = 2, rates: EventRates | None = None,
              log: str | Path | None = None, out_dir: str | Path = PRESET_DIR,
              progress: bool = True,
              simulate_fn: Callable[..., dict[str, np.ndarray]] = simulate_quantities,
              target_split: str | None = None, max_minutes: float | None = None) -> Preset:
    """Run the search (module docstring) and write the preset; returns it. ``target_split``:
    fit only that split of the target (None: every window); ``max_minutes`` stops the search
    after the trial running then (``calibration["trials"]`` is the number done)."""
    rates = rates or EventRates()
    target_q = collect_quantities(open_dataset(target, profile, target_split), get_profile(profile).dt)
    start = time.time()
    default = {**TrafficParams().to_dict(), "congested_share": rates.stop_and_go}
    best, rates, rows, study = _traffic_search(profile, target_q, search_space(profile), rates, default, trials,
                                               scenes, runs, seed, workers, progress, simulate_fn, max_minutes)
    if log:
        _write_log(rows, log)
    preset = Preset(name, profile, rates, best, description=f"{profile} traffic fitted to {target}",
                    calibration=_search_record(target, target_split, rows, scenes, runs, seed, study, start,
                                               "objective_default_traffic"))
    preset.write(out_dir)
    return preset


def _preset_and_target(name: str, out_dir: str | Path, profile: str | None, target: str,
                       target_split: str | None) -> tuple[Preset, dict[str, np.ndarray]]:
    """The existing preset ``name`` (``profile``, if given, must be its) and the target's quantities."""
    preset = load_preset(name, out_dir)
    if profile is not None and profile != preset.profile:
        raise ValueError(f"preset {name} is a {preset.profile} preset, not --profile {profile}")
    return preset, collect_quantities(open_dataset(target, preset.profile, target_split),
                                      get_profile(preset.profile).dt)


def refit_traffic(name: str, target: str, trials: int, scenes: int = 300, runs: int = 6, seed: int = 0,
                  workers: int = 2, log: str | Path | None = None, out_dir: str | Path = PRESET_DIR,
                  progress: bool = True,
                  simulate_fn: Callable[..., dict[str, np.ndarray]] = simulate_quantities,
                  target_split: str | None = None, max_minutes: float | None = None,
                  profile: str | None = None) -> Preset:
    """Fit preset ``name``'s traffic again, every trial observed through the preset's own sensor
    model (the first traffic search ran without one), over ``REFIT_SPACE``; the first trial is
    the preset's traffic as it is (the reference). Writes the preset back, its sensor kept and
    the search recorded as ``calibration["traffic_refit"]``; returns it."""
    preset, target_q = _preset_and_target(name, out_dir, profile, target, target_split)
    space = {k: REFIT_SPACE[k] for k in search_space(preset.profile)}
    start = time.time()
    current = {**preset.traffic.to_dict(), "congested_share": preset.rates.stop_and_go}
    best, rates, rows, study = _traffic_search(preset.profile, target_q, space, preset.rates, current, trials,
                                               scenes, runs, seed, workers, progress, simulate_fn, max_minutes,
                                               sensor=preset.sensor)
    if log:
        _write_log(rows, log)
    calibration = {**preset.calibration, "traffic_refit": _search_record(
        target, target_split, rows, scenes, runs, seed, study, start, "objective_preset_traffic")}
    preset = replace(preset, rates=rates, traffic=best, calibration=calibration)
    preset.write(out_dir)
    return preset


def calibrate_sensor(name: str, target: str, trials: int, scenes: int = 300, runs: int = 6, seed: int = 0,
                     workers: int = 2, log: str | Path | None = None, out_dir: str | Path = PRESET_DIR,
                     progress: bool = True,
                     simulate_fn: Callable[..., dict[str, np.ndarray]] = simulate_quantities,
                     target_split: str | None = None, max_minutes: float | None = None,
                     profile: str | None = None) -> Preset:
    """Fit preset ``name``'s sensor model (``SENSOR_SPACE``, kinematics derived) with its traffic
    fixed; the first trial observes exactly (the reference). Writes the preset back; returns it.
    ``profile``, if given, must be the preset's."""
    import optuna

    preset, target_q = _preset_and_target(name, out_dir, profile, target, target_split)
    profile = preset.profile
    rows: list[dict[str, Any]] = []
    start = time.time()

    def score(trial: "optuna.Trial") -> float:
        if trial.number == 0:
            sensor, params = SensorModel(), {"position_std_m": 0.0, "correlation_s": 0.5, "fix_interval_s": 0.0}
        else:
            params = {k: trial.suggest_float(k, lo, hi, log=log_scale) for k, (lo, hi, log_scale) in SENSOR_SPACE.items()}
            sensor = SensorModel(**params, derive_kinematics=True)
        value, w1 = objective_of(simulate_fn(profile, preset.traffic, preset.rates, scenes, runs, seed, workers,
                                             sensor=sensor), target_q)
        rows.append({"trial": trial.number, "objective": round(value, 6), **params,
                     **{f"w1_{k}": v for k, v in w1.items()}})
        return value

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({})  # trial 0: observed exactly (its parameters are not used)
    if preset.sensor.enabled:
        study.enqueue_trial(_in_space(preset.sensor))
    study.optimize(score, n_trials=trials, show_progress_bar=progress,
                   timeout=None if max_minutes is None else 60.0 * max_minutes)
    best = study.best_trial
    sensor = SensorModel(**best.params, derive_kinematics=True) if best.number else SensorModel()
    if log:
        _write_log(rows, log)
    calibration = {**preset.calibration, "sensor_search": _search_record(
        target, target_split, rows, scenes, runs, seed, study, start, "objective_exact_sensor")}
    preset = replace(preset, sensor=sensor, calibration=calibration)
    preset.write(out_dir)
    return preset


def _in_space(sensor: SensorModel) -> dict[str, float]:
    """``sensor``'s parameters clipped into ``SENSOR_SPACE`` (a fix every step is its low end)."""
    values = sensor.to_dict()
    return {k: float(np.clip(values[k], lo, hi)) for k, (lo, hi, _) in SENSOR_SPACE.items()}


def _write_log(rows: list[dict[str, Any]], path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--name", required=True, help="preset name (file stem)")
    ap.add_argument("--profile", choices=["highway", "urban"], required=True)
    ap.add_argument("--target", required=True, help="SOURCE:PATH of the recorded traffic to fit")
    ap.add_argument("--target-split", choices=["train", "val", "test"],
                    help="fit only this split of the target (default: every window)")
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--max-minutes", type=float, help="stop the search after this long")
    ap.add_argument("--scenes", type=int, default=300, help="windows per trial")
    ap.add_argument("--runs", type=int, default=6, help="SUMO runs per trial")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--log", help="CSV of every trial's parameters and distances")
    ap.add_argument("--out-dir", default=str(PRESET_DIR))
    ap.add_argument("--quiet", action="store_true")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--sensor", action="store_true",
                      help="fit the sensor model of the existing preset --name (its traffic kept)")
    mode.add_argument("--refit-traffic", action="store_true",
                      help="fit the traffic of the existing preset --name again, observed through its "
                           "sensor model (its sensor kept)")
    args = ap.parse_args(argv)
    on_preset = {"log": args.log, "out_dir": args.out_dir, "progress": not args.quiet,
                 "target_split": args.target_split, "max_minutes": args.max_minutes}
    search = (args.name, args.target, args.trials, args.scenes, args.runs, args.seed, args.workers)
    if args.refit_traffic or args.sensor:
        fit, record, reference = ((refit_traffic, "traffic_refit", "objective_preset_traffic") if args.refit_traffic
                                  else (calibrate_sensor, "sensor_search", "objective_exact_sensor"))
        preset = fit(*search, profile=args.profile, **on_preset)
        c = preset.calibration[record]
        found = f": {preset.sensor}" if args.sensor else ""
    else:
        preset = calibrate(args.name, args.profile, *search[1:], **on_preset)
        c, reference, found = preset.calibration, "objective_default_traffic", ""
    print(f"{preset.name}: objective {c[reference]:.4f} ({reference.removeprefix('objective_').replace('_', ' ')}) "
          f"-> {c['objective_best']:.4f} (trial {c['best_trial']} of {c['trials']}){found}; "
          f"wrote {Path(args.out_dir) / (preset.name + '.json')}")
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
