import json

import numpy as np
import pytest

from model.data.compare import QUANTITIES
from model.data.sim.calibrate import calibrate, calibrate_sensor, objective_of
from model.data.sim.drivers import DRIVER_TYPES, vtype_distribution_xml
from model.data.sim.events import EventRates
from model.data.sim.presets import Preset, available_presets, load_preset
from model.data.sim.sensor import SensorModel
from model.data.sim.traffic import TrafficParams
from tests.synthetic import write_synthetic_shards

pytest.importorskip("optuna")


def quantities(speed_mean: float, n: int = 2000, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = {x.name: rng.normal(0.0, 1.0, n) for x in QUANTITIES}
    q["speed"] = rng.normal(speed_mean, 3.0, n)
    return q


def test_objective_is_zero_for_the_same_sample_and_grows_with_a_shift():
    target = quantities(10.0)
    assert objective_of(target, target)[0] == pytest.approx(0.0)
    near, far = objective_of(quantities(11.0, seed=1), target)[0], objective_of(quantities(16.0, seed=1), target)[0]
    assert near < far
    value, w1 = objective_of(quantities(16.0, seed=1), target)
    assert w1["speed"] == pytest.approx(6.0, abs=0.3)


def test_the_search_finds_the_parameter_that_reproduces_the_target(tmp_path, monkeypatch):
    # a stand-in simulator whose mean speed is 25 m/s x speed_factor_mean: the target (20 m/s)
    # is reproduced at 0.8, the built-in traffic (1.0) is 5 m/s off
    target_dir = write_synthetic_shards(tmp_path / "target", n=30)

    def fake_simulate(profile, traffic, rates, scenes, runs, seed, workers):
        return quantities(25.0 * traffic.speed_factor_mean, seed=seed)

    import model.data.sim.calibrate as cal

    target_q = quantities(20.0, seed=7)
    monkeypatch.setattr(cal, "collect_quantities", lambda ds, dt, max_windows=None: target_q)
    preset = calibrate("fit", "highway", f"sim:{target_dir}", trials=40, out_dir=tmp_path,
                       log=tmp_path / "trials.csv", progress=False, simulate_fn=fake_simulate)
    assert preset.traffic.speed_factor_mean == pytest.approx(0.8, abs=0.04)
    c = preset.calibration
    assert c["objective_best"] < c["objective_default_traffic"]
    assert c["trials"] == 40 and (tmp_path / "trials.csv").read_text().count("\n") == 41
    stored = load_preset("fit", tmp_path)
    assert stored == preset
    assert stored.traffic.congested_share is None  # written back into the event rates
    assert 0.0 <= stored.rates.stop_and_go <= 0.9


def test_the_sensor_search_fits_the_error_spread_and_keeps_the_traffic(tmp_path, monkeypatch):
    # a stand-in simulator whose jerk spread is 10 x the position error's: the target (3 m/s^3)
    # is reproduced at 0.3 m; observing exactly (0) is the reference trial
    target_dir = write_synthetic_shards(tmp_path / "target", n=30)
    Preset("fit", "highway", EventRates(hard_brake=5.0), TrafficParams(demand_scale=1.2),
           calibration={"trials": 3}).write(tmp_path)

    def fake_simulate(profile, traffic, rates, scenes, runs, seed, workers, sensor):
        assert traffic.demand_scale == 1.2 and rates.hard_brake == 5.0
        q = quantities(20.0, seed=seed)
        q["jerk"] = np.random.default_rng(seed).normal(0.0, 0.1 + 10.0 * sensor.position_std_m, 4000)
        return q

    import model.data.sim.calibrate as cal

    target_q = quantities(20.0, seed=7)
    target_q["jerk"] = np.random.default_rng(7).normal(0.0, 3.1, 4000)
    monkeypatch.setattr(cal, "collect_quantities", lambda ds, dt, max_windows=None: target_q)
    preset = calibrate_sensor("fit", f"sim:{target_dir}", trials=30, out_dir=tmp_path, progress=False,
                              simulate_fn=fake_simulate)
    assert preset.sensor.position_std_m == pytest.approx(0.3, abs=0.04) and preset.sensor.derive_kinematics
    search = preset.calibration["sensor_search"]
    assert search["objective_best"] < search["objective_exact_sensor"] and search["trials"] == 30
    assert preset.calibration["trials"] == 3  # the traffic search's record is kept
    assert load_preset("fit", tmp_path) == preset
    assert preset.traffic == TrafficParams(demand_scale=1.2)
    assert isinstance(preset.sensor, SensorModel)


def test_the_traffic_refit_sees_the_sensor_reaches_slower_traffic_and_keeps_the_rest(tmp_path, monkeypatch):
    # the target (12.5 m/s) is 25 m/s x 0.5: below SEARCH_SPACE's speed bound, inside REFIT_SPACE's
    target_dir = write_synthetic_shards(tmp_path / "target", n=30)
    sensor = SensorModel(position_std_m=0.05, derive_kinematics=True, fix_interval_s=0.4)
    Preset("fit", "highway", EventRates(hard_brake=5.0), TrafficParams(speed_factor_mean=0.9),
           calibration={"trials": 3}, sensor=sensor).write(tmp_path)
    seen = []

    def fake_simulate(profile, traffic, rates, scenes, runs, seed, workers, sensor):
        seen.append((traffic.speed_factor_mean, sensor))
        return quantities(25.0 * traffic.speed_factor_mean, seed=seed)

    import model.data.sim.calibrate as cal

    monkeypatch.setattr(cal, "collect_quantities", lambda ds, dt, max_windows=None: quantities(12.5, seed=7))
    preset = cal.refit_traffic("fit", f"sim:{target_dir}", trials=40, out_dir=tmp_path, progress=False,
                               simulate_fn=fake_simulate)
    assert seen[0][0] == 0.9 and all(s == sensor for _, s in seen)  # from the preset, through its sensor
    assert preset.traffic.speed_factor_mean == pytest.approx(0.5, abs=0.04)
    refit = preset.calibration["traffic_refit"]
    assert refit["objective_best"] < refit["objective_preset_traffic"] and refit["trials"] == 40
    assert preset.calibration["trials"] == 3 and preset.sensor == sensor and preset.rates.hard_brake == 5.0
    assert load_preset("fit", tmp_path) == preset


def test_a_real_search_simulates_every_trial_and_writes_the_preset(tmp_path):
    pytest.importorskip("libsumo")
    target = write_synthetic_shards(tmp_path / "target", n=40)
    preset = calibrate("tiny", "highway", f"sim:{target}", trials=2, scenes=20, runs=2, workers=1,
                       out_dir=tmp_path, log=tmp_path / "trials.csv", progress=False)
    rows = (tmp_path / "trials.csv").read_text().splitlines()
    assert len(rows) == 3 and "w1_speed" in rows[0]
    assert 0 < preset.calibration["objective_best"] <= preset.calibration["objective_default_traffic"]
    assert (tmp_path / "tiny.json").is_file()


def test_traffic_params_scale_the_driver_types_written_for_sumo():
    t = TrafficParams(speed_factor_mean=0.8, tau_scale=1.5, lc_speed_gain_scale=0.1)
    normal = t.driver_types()[0]
    assert normal.speed_factor[0] == pytest.approx(0.8 * DRIVER_TYPES[0].speed_factor[0])
    assert normal.tau == pytest.approx(1.5 * DRIVER_TYPES[0].tau)
    xml = vtype_distribution_xml(None, t.driver_types())
    assert 'speedFactor="normc(0.8,0.08,0.64,0.96)"' in xml
    assert TrafficParams().driver_types() == DRIVER_TYPES
    with pytest.raises(ValueError, match="demand_scale"):
        TrafficParams(demand_scale=0.0)
    with pytest.raises(ValueError, match="unknown traffic parameter"):
        TrafficParams.from_dict({"tua_scale": 1.0})


def test_a_preset_file_round_trips_and_unknown_names_are_refused(tmp_path):
    p = Preset("x", "highway", EventRates(hard_brake=5.0), TrafficParams(demand_scale=1.2),
               calibration={"trials": 3})
    path = p.write(tmp_path)
    assert json.loads(path.read_text())["traffic"]["demand_scale"] == 1.2
    assert load_preset("x", tmp_path) == p
    with pytest.raises(ValueError, match="unknown simulation preset 'y'"):
        load_preset("y", tmp_path)


@pytest.mark.skipif("highway-us101" not in available_presets(), reason="no committed highway-us101 preset")
def test_simulate_with_the_committed_preset_records_it(tmp_path, capsys):
    pytest.importorskip("libsumo")
    from service.cli import main

    out = tmp_path / "sim"
    assert main(["simulate", "--preset", "highway-us101", "--scenes", "2", "--seed", "3",
                 "--out", str(out), "--workers", "1", "--quiet"]) == 0
    card = json.loads((out / "datacard.json").read_text())
    preset = load_preset("highway-us101")
    assert card["preset"] == "highway-us101"
    assert card["traffic"] == preset.traffic.to_dict()
    assert card["event_rates"] == preset.rates.to_dict()
    assert card["sensor"] == preset.sensor.to_dict()
    assert main(["simulate", "--preset", "highway-us101", "--profile", "urban", "--scenes", "5",
                 "--out", str(tmp_path / "u")]) != 0
    assert "is a highway preset, not --profile urban" in capsys.readouterr().err
    assert not (tmp_path / "u").exists()


@pytest.mark.parametrize("flag, fit, record", [("--refit-traffic", "refit_traffic", "traffic_refit"),
                                               ("--sensor", "calibrate_sensor", "sensor_search"),
                                               (None, "calibrate", None)])
def test_the_command_runs_the_search_its_flag_names(flag, fit, record, monkeypatch, capsys):
    import model.data.sim.calibrate as cal

    calls = []
    result = {"objective_preset_traffic": 0.3, "objective_exact_sensor": 0.3, "objective_default_traffic": 0.3,
              "objective_best": 0.2, "best_trial": 4, "trials": 9}

    def fake(*args, **kwargs):
        calls.append((args, kwargs))
        return Preset("x", "highway", EventRates(), TrafficParams(),
                      calibration={record: result} if record else result)

    monkeypatch.setattr(cal, fit, fake)
    argv = ["--name", "x", "--profile", "highway", "--target", "sim:nowhere", "--trials", "9"]
    assert cal.main(argv + ([flag] if flag else [])) == 0
    (args, kwargs), = calls
    assert args[0] == "x" and 9 in args and kwargs["progress"] is True
    assert "0.3000" in capsys.readouterr().out
