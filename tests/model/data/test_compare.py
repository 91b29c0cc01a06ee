import json

import numpy as np
import pytest

from model.config import get_profile
from model.data.compare import QUANTITIES, compare_datasets, compare_values
from model.data.sources import SampleList
from model.scene import AgentTrack, Lane, Scene
from model.transforms import Sample, build_sample
from service.cli import main
from tests.synthetic import write_synthetic_shards

HW = get_profile("highway")
T = np.arange(0.0, 8.01, 0.1)
LANES = [Lane(f"l{k}", [[-200.0, y], [400.0, y]]) for k, y in enumerate((-3.5, 0.0, 3.5))]


def window(i: int, speed: float, leader_gap: float | None = None, lane_change: bool = False,
           follower_in_next_lane: float | None = None) -> Sample:
    """One target on a straight 3-lane road at ``speed``, optionally a leader ``leader_gap`` m
    (centre to centre) ahead at the same speed, a 3.5 m lane change to the left between 3 and
    6 s, and an agent ``follower_in_next_lane`` m behind in the left lane."""
    y = 3.5 * np.clip((T - 3.0) / 3.0, 0, 1) if lane_change else np.zeros_like(T)
    agents = [AgentTrack("tgt", "vehicle", T, speed * T, y)]
    if leader_gap is not None:
        agents.append(AgentTrack("lead", "vehicle", T, leader_gap + speed * T, np.zeros_like(T)))
    if follower_in_next_lane is not None:
        agents.append(AgentTrack("side", "vehicle", T, -follower_in_next_lane + speed * T,
                                 np.full_like(T, 3.5)))
    scene = Scene(f"s{i}", agents, LANES, ["tgt"], t_now=2.8)
    return build_sample(scene, "tgt", HW)


def dataset(samples) -> SampleList:
    return SampleList(list(samples), "highway")


def test_a_data_set_is_at_distance_zero_from_itself():
    ds = dataset(window(i, 15.0 + i, leader_gap=30.0 + i) for i in range(12))
    result = compare_datasets(ds, ds, HW.dt)
    for q in QUANTITIES:
        r = result["quantities"][q.name]
        if r["n_a"]:
            assert r["w1"] == pytest.approx(0.0, abs=1e-9) and r["ks"] == pytest.approx(0.0, abs=1e-9)


def test_a_speed_shift_is_measured_in_metres_per_second():
    slow = dataset(window(i, 20.0) for i in range(6))
    fast = dataset(window(i, 25.0) for i in range(6))
    q = compare_datasets(slow, fast, HW.dt)["quantities"]
    assert q["speed"]["w1"] == pytest.approx(5.0, abs=0.05)
    assert q["speed"]["ks"] == pytest.approx(1.0)
    assert q["speed"]["mean_b"] - q["speed"]["mean_a"] == pytest.approx(5.0, abs=0.05)
    assert q["accel_lon"]["w1"] == pytest.approx(0.0, abs=0.05)  # both cruise


def test_headway_and_ttc_follow_the_leader_gap():
    # 20 m/s, leader 30 m / 50 m ahead centre to centre -> bumper gaps 25.5 / 45.5 m (4.5 m cars)
    close = dataset(window(i, 20.0, leader_gap=30.0) for i in range(4))
    far = dataset(window(i, 20.0, leader_gap=50.0) for i in range(4))
    q = compare_datasets(close, far, HW.dt)["quantities"]
    gap_a = q["time_headway"]["mean_a"] * 20.0
    assert q["time_headway"]["mean_b"] - q["time_headway"]["mean_a"] == pytest.approx(1.0, abs=0.02)
    assert 20.0 < gap_a < 30.0
    assert q["ttc"]["n_a"] == 0 and q["ttc"]["n_b"] == 0  # the same speed: no closing, no TTC


def test_lane_changes_give_a_rate_per_km_and_the_accepted_gap():
    keep = dataset(window(i, 20.0) for i in range(4))
    change = dataset(window(i, 20.0, lane_change=True, follower_in_next_lane=25.0) for i in range(4))
    result = compare_datasets(keep, change, HW.dt)
    rate = result["summary"]["lane_change_rate_per_vehicle_km"]
    assert rate["a"] == 0.0
    # one change per window of 8 s at 20 m/s (the window's 3 s of history + 5 s of future)
    assert rate["b"] == pytest.approx(1 / 0.16, rel=0.1)
    gap = result["quantities"]["gap_acceptance"]
    assert gap["n_a"] == 0 and gap["n_b"] == 4
    assert gap["mean_b"] == pytest.approx(25.0 - 4.5, abs=1.0)
    assert result["quantities"]["accel_lat"]["w1"] > 0.01


def test_compare_values_of_empty_samples_is_nan_not_an_error():
    r = compare_values(np.zeros(0), np.ones(3))
    assert np.isnan(r["w1"]) and r["n_a"] == 0 and r["n_b"] == 3


def test_cli_writes_the_distances_and_the_figure(tmp_path):
    a = write_synthetic_shards(tmp_path / "a", n=40, seed=0)
    b = write_synthetic_shards(tmp_path / "b", n=40, seed=1)
    out, png = tmp_path / "cmp.json", tmp_path / "cmp.png"
    assert main(["data", "compare", f"sim:{a}", f"sim:{b}", "--json", str(out), "--plot", str(png)]) == 0
    result = json.loads(out.read_text())
    assert result["windows_a"] == 40 and result["windows_b"] == 40
    assert set(result["quantities"]) == {q.name for q in QUANTITIES}
    assert 0 < result["quantities"]["speed"]["w1"] < 10  # two draws of the same generator
    assert "_values" not in result
    assert png.stat().st_size > 20_000
