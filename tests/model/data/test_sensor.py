"""The simulation's sensor model: correlated position errors, kinematics derived as the
recorded-data loaders derive them, and the preset that carries it."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from model.data.sim.events import EventRates
from model.data.sim.presets import Preset, load_preset
from model.data.sim.runner import STEP_S, VehicleTrack
from model.data.sim.sensor import SensorModel
from model.data.sim.traffic import TrafficParams
from model.transforms import causal_kinematics


def _track(vid: str, k0: int, n: int, speed: float) -> VehicleTrack:
    k = np.arange(k0, k0 + n)
    x, y = speed * k * STEP_S, np.full(n, 3.5)
    z = np.zeros(n)
    return VehicleTrack(vid, "car", 4.5, 1.8, k, x, y, z, x, y, np.full(n, speed), z.copy(), z.copy(),
                        np.full(n, speed), x.copy(), np.zeros(n, dtype=np.int64), k0 * STEP_S)


def _recording(*tracks: VehicleTrack) -> SimpleNamespace:
    return SimpleNamespace(vehicles={t.id: t for t in tracks})


def test_errors_have_the_set_spread_and_correlation_time():
    sensor = SensorModel(position_std_m=0.4, correlation_s=0.5)
    e = sensor.errors(20_000, 4, np.random.default_rng(0))  # [steps, tracks, 2]
    assert e.std() == pytest.approx(0.4, rel=0.05)
    lag1 = np.mean(e[1:] * e[:-1]) / np.mean(e * e)
    assert lag1 == pytest.approx(np.exp(-STEP_S / 0.5), abs=0.02)


def test_observe_moves_positions_by_the_errors_of_each_vehicles_own_steps():
    sensor = SensorModel(position_std_m=0.3, correlation_s=0.4)
    a, b = _track("a", 0, 300, 20.0), _track("b", 120, 100, 10.0)
    clean = {t.id: (t.x.copy(), t.y.copy()) for t in (a, b)}
    sensor.observe(_recording(a, b), np.random.default_rng(5), window_s=0.2)
    e = sensor.errors(300, 2, np.random.default_rng(5))  # the same draw: tracks sorted by id
    for j, t in enumerate((a, b)):
        np.testing.assert_allclose(t.x - clean[t.id][0], e[t.k, j, 0])
        np.testing.assert_allclose(t.y - clean[t.id][1], e[t.k, j, 1])
    np.testing.assert_array_equal(a.vx, np.full(300, 20.0))  # kinematics as SUMO gave them


def test_derived_kinematics_are_the_recorded_loaders_and_no_sensor_changes_nothing():
    t = _track("a", 0, 100, 15.0)
    before = (t.x.copy(), t.vx.copy(), t.heading.copy())
    SensorModel().observe(_recording(t), np.random.default_rng(0), window_s=0.2)
    for old, new in zip(before, (t.x, t.vx, t.heading)):
        np.testing.assert_array_equal(old, new)
    SensorModel(position_std_m=0.2, derive_kinematics=True).observe(_recording(t), np.random.default_rng(1), 0.2)
    vx, vy, heading = causal_kinematics(t.t, t.x, t.y, 0.2)
    np.testing.assert_array_equal(t.vx, vx)
    np.testing.assert_array_equal(t.heading, heading)
    assert np.abs(t.vy).max() > 0.1  # the errors reach the derived velocity


def test_a_preset_carries_its_sensor_and_refuses_a_bad_one(tmp_path):
    p = Preset("noisy", "highway", EventRates(), TrafficParams(),
               sensor=SensorModel(position_std_m=0.25, correlation_s=0.3, derive_kinematics=True))
    assert json.loads(p.write(tmp_path).read_text())["sensor"]["position_std_m"] == 0.25
    assert load_preset("noisy", tmp_path) == p
    exact = Preset("exact", "highway", EventRates(), TrafficParams())
    assert "sensor" not in json.loads(exact.write(tmp_path).read_text())
    assert load_preset("exact", tmp_path).sensor == SensorModel()
    with pytest.raises(ValueError, match="correlation_s"):
        SensorModel(position_std_m=0.1, correlation_s=0.0)


def test_between_tracker_fixes_a_track_is_a_straight_line():
    sensor = SensorModel(fix_interval_s=0.5)  # a fix every 5 steps on average, no position error
    t = _track("a", 0, 400, 20.0)
    t.y = 3.5 + 0.5 * np.sin(t.k * STEP_S)  # a weave, so that straight lines differ from the truth
    true_y = t.y.copy()
    sensor.observe(_recording(t), np.random.default_rng(2), window_s=0.2)
    fixed = sensor.fixes(400, np.random.default_rng(2))  # the same draw
    assert fixed[0] and fixed[-1] and 0.12 < fixed.mean() < 0.28
    np.testing.assert_allclose(t.y[fixed], true_y[fixed])  # exact at the fixes
    kinks = np.abs(np.diff(t.y, 2)) > 1e-9  # second differences: zero inside every stretch
    assert kinks.sum() <= fixed.sum() and not kinks[~fixed[1:-1]].any()
    assert np.abs(t.y - true_y).max() > 1e-4


def test_a_fix_every_step_changes_nothing_and_a_negative_interval_is_refused():
    t = _track("a", 0, 50, 15.0)
    before = t.x.copy()
    assert not SensorModel(fix_interval_s=STEP_S).enabled
    SensorModel(fix_interval_s=STEP_S).observe(_recording(t), np.random.default_rng(0), window_s=0.2)
    np.testing.assert_array_equal(t.x, before)
    assert SensorModel.from_dict({"position_std_m": 0.03, "correlation_s": 2.0}).fix_interval_s == 0.0
    with pytest.raises(ValueError, match="fix_interval_s"):
        SensorModel(fix_interval_s=-1.0)
