"""The SUMO simulation source: determinism, SUMO's pitfalls handled, long-tail events labelled.

Every simulation here is tiny (one or a few runs of about a minute of simulated traffic).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("libsumo")
pytest.importorskip("sumolib")

from model.config import PROFILES  # noqa: E402
from model.data.shards import MANIFEST, ShardDataset  # noqa: E402
from model.data.sim import EventRates, SimConfig, WindowConfig, simulate, split_of_run  # noqa: E402
from model.data.sim.demand import highway_demand  # noqa: E402
from model.data.sim.events import Eligibility  # noqa: E402
from model.data.sim.kinematics import (MAX_STEER, body_heading, front_to_centre,  # noqa: E402
                                       sumo_angle_to_heading, vehicle_kinematics)
from model.data.sim.maps import NETWORKS, fringe_edges, lane_pieces  # noqa: E402
from model.data.sim.runner import STEP_S, RunSpec, derive_seed, run_simulation  # noqa: E402
from model.data.sim.windows import WindowCutter, piece_length, target_kinematics  # noqa: E402
from model.transforms import wrap_angle  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
STRAIGHT_EDGES = ("main_up", "accel", "main_down")  # highway edges along +x
NO_EVENTS = EventRates(hard_brake=0, cut_in=0, stopped_vehicle=0, red_light=0, stop_and_go=0,
                       wave=0)
HIGH_RATES = replace(EventRates().scaled(3.0), stopped_vehicle=15.0, stop_and_go=1.0, red_light=1.0)
TINY_HIGHWAY = SimConfig.for_profile(
    "highway", duration_s=60.0, min_runs=3,
    windows=WindowConfig(stride_s=1.0, warmup_s=15.0, crop_s=5.0, crop_m=150.0, max_windows=1000))
TINY_URBAN = SimConfig.for_profile(
    "urban", duration_s=110.0, min_runs=2,
    windows=WindowConfig(stride_s=1.0, warmup_s=25.0, crop_s=5.0, crop_m=30.0, max_windows=1000))


def _record(profile: str, seed: int, duration: float, rates: EventRates,
            crop=(5.0, 150.0)):
    return run_simulation(RunSpec(0, derive_seed(seed, 0), profile, duration, rates,
                                  Eligibility(*crop)))


def _edge(rec, lane_code: np.ndarray) -> np.ndarray:
    return np.array([rec.lane_ids[c].rpartition("_")[0] for c in lane_code])


def _seed_with_regime(regime: str) -> int:
    """First data-set seed whose run 0 draws highway demand ``regime`` (without congestion)."""
    for seed in range(100):
        rng = np.random.default_rng(derive_seed(seed, 0))
        if highway_demand(rng, 0.0).regime == regime:
            return seed
    raise AssertionError(regime)


@pytest.fixture(scope="module")
def free_highway():
    """A dense (not congested) highway run without any injected event."""
    return _record("highway", _seed_with_regime("dense"), 70.0, NO_EVENTS)


@pytest.fixture(scope="module")
def eventful_highway():
    """A congested highway run with every highway event at a high rate."""
    return _record("highway", 12, 70.0, HIGH_RATES)


@pytest.fixture(scope="module")
def urban_recording():
    return _record("urban", 13, 90.0, EventRates(red_light=1.0), crop=(5.0, 30.0))


@pytest.fixture(scope="module")
def highway_sets(tmp_path_factory):
    """The same tiny data set twice (1 and 2 workers) and once with another seed."""
    root = tmp_path_factory.mktemp("sim")
    a = simulate("highway", 150, 5, root / "a", workers=1, progress=False, rates=HIGH_RATES,
                 config=TINY_HIGHWAY)
    b = simulate("highway", 150, 5, root / "b", workers=2, progress=False, rates=HIGH_RATES,
                 config=TINY_HIGHWAY)
    c = simulate("highway", 150, 6, root / "c", workers=1, progress=False, rates=HIGH_RATES,
                 config=TINY_HIGHWAY)
    return root, (a, b, c)


@pytest.fixture(scope="module")
def urban_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("urban")
    card = simulate("urban", 120, 3, out, workers=1, progress=False,
                    rates=replace(EventRates(), red_light=1.0), config=TINY_URBAN)
    return out, card


def _hashes(folder: Path) -> dict[str, str]:
    out = {}
    for p in sorted(folder.iterdir()):
        if p.name.startswith("datacard."):
            continue
        out[p.name] = hashlib.sha256(p.read_bytes()).hexdigest()
    card = json.loads((folder / "datacard.json").read_text())
    card.pop("generation")
    out["datacard.json without timing"] = hashlib.sha256(
        json.dumps(card, sort_keys=True).encode()).hexdigest()
    return out


def _all_arrays(folder: Path) -> dict[str, np.ndarray]:
    parts = list(ShardDataset(folder).iter_arrays())
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


# --- SUMO's conventions: front bumper, degrees clockwise from north --------------------------

def test_sumo_angle_converts_to_ccw_radians_from_east():
    assert sumo_angle_to_heading(90.0) == pytest.approx(0.0)  # east
    assert sumo_angle_to_heading(0.0) == pytest.approx(math.pi / 2)  # north
    assert sumo_angle_to_heading(180.0) == pytest.approx(-math.pi / 2)  # south
    assert abs(sumo_angle_to_heading(270.0)) == pytest.approx(math.pi)  # west
    assert sumo_angle_to_heading(45.0) == pytest.approx(math.pi / 4)  # north-east


def test_centre_is_half_a_length_behind_the_front_along_the_heading():
    x, y = front_to_centre(np.array([10.0]), np.array([5.0]), np.array([math.pi / 2]), 4.0)
    assert (x[0], y[0]) == pytest.approx((10.0, 3.0))
    t = np.arange(50) * STEP_S
    fx, fy = 100.0 + 20.0 * t, np.full_like(t, -5.25)  # driving along +x at 20 m/s
    kin = vehicle_kinematics(t, fx, fy, np.full_like(t, 90.0), 4.6)
    np.testing.assert_allclose(kin["heading"], 0.0, atol=1e-12)
    np.testing.assert_allclose(kin["x"], fx - 2.3, atol=1e-9)
    np.testing.assert_allclose(kin["y"], fy, atol=1e-9)
    np.testing.assert_allclose(kin["vx"], 20.0, atol=1e-9)
    np.testing.assert_allclose(kin["vy"], 0.0, atol=1e-9)


def test_body_heading_ignores_sideways_slide_and_follows_turns():
    # SUMO slides a vehicle sideways at 0.5 m/s while it crawls at 0.3 m/s (59 degrees off the
    # road), a whole lane in 7 s: the body turns only as far as steering the 2.1 m it rolls
    # forward allows (at most MAX_STEER off its axis), smoothly
    n = 70
    fx = 0.03 * np.arange(n)
    fy = 0.05 * np.arange(n)
    h = body_heading(fx, fy, trail=2.76, initial_heading=0.0)
    assert math.degrees(np.arctan2(0.05, 0.03)) == pytest.approx(59.0, abs=0.1)
    assert np.max(np.abs(np.diff(h))) <= math.asin(0.0583 / 2.76)  # asin(|front step| / trail)
    assert 0.0 < h[-1] <= MAX_STEER + 1e-9
    # standing still and sliding a full lane sideways: pure translation, no rotation
    h = body_heading(np.zeros(70), 0.05 * np.arange(70), trail=2.76, initial_heading=0.0)
    np.testing.assert_allclose(h, 0.0, atol=1e-12)
    # on a circle of radius r the trailing point settles on the inner circle sqrt(r^2 - trail^2)
    # and the body lags the front's direction by asin(trail / r), as a car's rear axle does
    r, trail = 30.0, 2.76
    phi = np.linspace(0.0, 2.0, 400)
    h = body_heading(r * np.sin(phi), r - r * np.cos(phi), trail, 0.0)
    lag = math.asin(trail / r)
    assert wrap_angle(h[-1] - (phi[-1] - lag)) == pytest.approx(0.0, abs=0.01)


def test_recorded_positions_are_centres_and_headings_ccw(free_highway):
    rec = free_highway
    heading, raw, behind = [], [], []
    for tr in rec.vehicles.values():
        cx, cy = front_to_centre(tr.front_x, tr.front_y, tr.heading, tr.length)
        np.testing.assert_allclose(tr.x, cx, atol=1e-9)
        np.testing.assert_allclose(tr.y, cy, atol=1e-9)
        straight = np.isin(_edge(rec, tr.lane), STRAIGHT_EDGES) & (tr.speed > 5)
        heading.append(tr.heading[straight])
        raw.append(sumo_angle_to_heading(tr.angle[straight]))
        behind.append((tr.front_x - tr.x)[straight] / tr.length)
    heading, raw, behind = map(np.concatenate, (heading, raw, behind))
    assert heading.size > 5000
    # along +x the heading is ~0 rad (SUMO: 90 degrees); lane changes tilt it by ~3 degrees
    assert np.median(np.abs(heading)) < 1e-3 and np.percentile(np.abs(heading), 99) < 0.07
    assert np.median(np.abs(wrap_angle(heading - raw))) < 1e-3
    # the centre is half a length behind the front bumper
    assert np.median(behind) == pytest.approx(0.5, abs=1e-3)


# --- pitfalls ------------------------------------------------------------------------------

def test_lane_changes_are_gradual_not_one_step_jumps(eventful_highway):
    rec = eventful_highway
    changes, max_vy, durations = 0, 0.0, []
    edge_of, index_of = rec.lane_edge_and_index()
    for tr in rec.vehicles.values():
        straight = np.isin(_edge(rec, tr.lane), STRAIGHT_EDGES)
        if straight.any():
            max_vy = max(max_vy, float(np.abs(tr.vy[straight]).max()))
        e, i = edge_of[tr.lane], index_of[tr.lane]
        for j in np.flatnonzero((e[1:] == e[:-1]) & (i[1:] != i[:-1])):
            changes += 1
            lo, hi = max(j - 40, 0), min(j + 41, len(tr.y))
            y = tr.y[lo:hi]
            moving = np.abs(np.diff(y)) > 1e-4  # 1 mm per step
            durations.append(moving.sum() * STEP_S)
    assert changes >= 20
    assert max_vy < 2.0, f"lateral speed {max_vy:.2f} m/s on the straight highway"
    # a lane is 3.5 m wide: one step would be 35 m/s; SUMO is told to take 3 s
    assert np.median(durations) >= 2.5


def test_acceleration_from_positions_has_no_sign_flip_noise(free_highway):
    rec = free_highway
    flips, pairs, all_acc = 0, 0, []
    for tr in rec.vehicles.values():
        grid = tr.k % 2 == 0
        x, y = tr.x[grid], tr.y[grid]
        speed = np.hypot(np.diff(x), np.diff(y)) / 0.2
        acc = np.diff(speed) / 0.2
        age = tr.t[grid][1:-1] - tr.depart_s
        all_acc.append(acc[age >= 5.0])
        free = (speed[1:] > 15) & np.isin(_edge(rec, tr.lane[grid][1:-1]), STRAIGHT_EDGES)
        free &= age >= 5.0
        a = acc[free]
        signs = np.sign(a[np.abs(a) > 0.05])
        flips += int((signs[1:] != signs[:-1]).sum())
        pairs += max(len(signs) - 1, 0)
    assert pairs > 500
    assert flips / pairs < 0.05  # Krauss with per-step dawdling flips ~15 % of the time
    assert np.percentile(np.abs(np.concatenate(all_acc)), 99) < 9.0


def test_insertion_transients_exist_and_are_cropped(free_highway):
    rec = free_highway
    young, settled = [], []
    for tr in rec.vehicles.values():
        grid = tr.k % 2 == 0
        speed = np.hypot(np.diff(tr.x[grid]), np.diff(tr.y[grid])) / 0.2
        acc = np.diff(speed) / 0.2
        age = tr.t[grid][1:-1] - tr.depart_s
        young.append(acc[age < 2.0])
        settled.append(acc[age >= 5.0])
    young_hard = np.mean(np.concatenate(young) < -4.0)
    settled_hard = np.mean(np.concatenate(settled) < -4.0)
    assert young_hard > 5 * max(settled_hard, 1e-3)  # SUMO's insertion transient is real ...
    cut = WindowCutter(rec, PROFILES["highway"], TINY_HIGHWAY.windows, split=0)
    w = cut.cut(np.random.default_rng(0))
    assert len(w) > 100
    assert w.target_age_s.min() >= 5.0 - 1e-9  # ... and no window's target is inside it
    assert w.target_odometer_m.min() >= 150.0
    assert np.mean(w.arrays["label_hard_brake"]) < 0.05


def test_heading_is_smooth_where_sumo_angle_jumps(urban_recording):
    rec = urban_recording
    ours, raw = [], []
    for tr in rec.vehicles.values():
        moving = (tr.speed[1:] > 2.0) & (tr.speed[:-1] > 2.0)
        ours.append(np.abs(wrap_angle(np.diff(tr.heading)))[moving])
        raw.append(np.abs(wrap_angle(np.diff(sumo_angle_to_heading(tr.angle))))[moving])
        # the body turns at most asin(|front step| / trail) per step, however SUMO moves the front
        step = np.hypot(np.diff(tr.front_x), np.diff(tr.front_y))
        bound = np.arcsin(np.minimum(step / (0.6 * tr.length), 1.0))
        assert np.all(np.abs(wrap_angle(np.diff(tr.heading))) <= bound + 1e-9)
    ours, raw = np.concatenate(ours), np.concatenate(raw)
    assert ours.size > 5000
    assert ours.max() < 0.2  # rad per 0.1 s step, turns included
    assert np.percentile(ours, 99.9) <= np.percentile(raw, 99.9) + 0.01


def test_window_preselection_does_not_change_samples(eventful_highway):
    """Neighbours and lanes are pre-selected per window for speed; build_sample must see the
    same neighbours and the same lane geometry as from every vehicle and every lane piece."""
    from model.scene import Scene
    from model.transforms import build_sample

    p = PROFILES["highway"]
    cut = WindowCutter(eventful_highway, p, TINY_HIGHWAY.windows, split=0)
    cands = cut.candidates()
    for k_now, vid in cands[:: max(len(cands) // 12, 1)]:
        fast, _ = cut.scene(k_now, vid)
        k0 = k_now - cut.hist_steps
        others = [a for tr in cut.tracks if tr.id != vid
                  and (a := cut._agent(tr, k0, k_now)) is not None]
        every = Scene("all", [fast.agents[0]] + others, list(cut.pieces.lanes),
                      fast.target_ids, fast.t_now)
        a, b = (build_sample(sc, fast.target_ids[0], p) for sc in (fast, every))
        np.testing.assert_array_equal(a.hist_mask, b.hist_mask)
        np.testing.assert_allclose(a.hist, b.hist, atol=1e-5)
        np.testing.assert_allclose(a.agent_size, b.agent_size)
        # the same lanes within the radius (segments straddling it are cut elsewhere)
        pa, pb = a.lanes[a.lane_mask], b.lanes[b.lane_mask]
        pb = pb[np.hypot(pb[:, 0], pb[:, 1]) <= p.radius]
        gap = np.hypot(*(pb[:, None, :] - pa[None, :, :]).transpose(2, 0, 1)).min(axis=1)
        assert gap.max() < p.lane_spacing


def test_no_recorded_jumps_and_colliders_never_targets(eventful_highway):
    rec = eventful_highway
    for tr in rec.vehicles.values():
        step = np.hypot(np.diff(tr.front_x), np.diff(tr.front_y))
        assert np.all(step <= tr.speed[1:] * STEP_S + 0.15 + 1e-9), tr.id
        assert np.all(np.diff(tr.k) == 1)
    # mark one vehicle as collided: it must vanish from the window targets
    cut = WindowCutter(rec, PROFILES["highway"], TINY_HIGHWAY.windows, split=0)
    before = {v for _, v in cut.candidates()}
    victim = sorted(before)[0]
    rec.vehicles[victim].tainted_s = 30.0
    try:
        after = {v for _, v in WindowCutter(rec, PROFILES["highway"], TINY_HIGHWAY.windows,
                                            split=0).candidates()}
    finally:
        rec.vehicles[victim].tainted_s = None
    assert victim not in after and after == before - {victim}


def _penetration(c1, h1, s1, c2, h2, s2) -> float:
    """Depth (m) by which two oriented rectangles overlap (<= 0: they do not), by separating
    axes. ``c`` centre, ``h`` heading, ``s`` (length, width)."""
    axes = [np.array([math.cos(h), math.sin(h)]) for h in (h1, h2)]
    axes += [np.array([-a[1], a[0]]) for a in axes]
    d = np.asarray(c2, np.float64) - np.asarray(c1, np.float64)

    def reach(ax, h, size):
        u = np.array([math.cos(h), math.sin(h)])
        return abs(ax @ u) * size[0] / 2 + abs(ax @ np.array([-u[1], u[0]])) * size[1] / 2

    return min(reach(ax, h1, s1) + reach(ax, h2, s2) - abs(ax @ d) for ax in axes)


def test_penetration_of_boxes():
    car = (4.6, 1.8)
    assert _penetration((0, 0), 0, car, (0, 0), 0, car) == pytest.approx(1.8)  # on top
    assert _penetration((0, 0), 0, car, (4.0, 0), 0, car) == pytest.approx(0.6)  # rear-ended
    assert _penetration((0, 0), 0, car, (0, 3.5), 0, car) == pytest.approx(-1.7)  # next lane
    assert _penetration((0, 0), 0, car, (5.0, 0), 0, car) < 0  # 0.4 m apart


def test_no_overlapping_vehicles_in_any_window(highway_sets):
    """Collided vehicles (which ``--collision.action warn`` leaves driving through each other)
    are gone. What remains is SUMO's geometry in jams: a vehicle changing lanes at a crawl is
    turned by up to ~20 degrees and may clip a neighbour's corner by a few decimetres."""
    root, _ = highway_sets
    depths = []
    for folder in ("a", "c"):
        a = _all_arrays(root / folder)
        hist, mask, size = a["hist"], a["hist_mask"], a["agent_size"]
        for n in range(hist.shape[0]):
            agents = np.flatnonzero(mask[n].any(axis=1))
            for t in range(hist.shape[2]):
                live = [i for i in agents if mask[n, i, t]]
                for p, i in enumerate(live):
                    hi = math.atan2(hist[n, i, t, 5], hist[n, i, t, 4])
                    for j in live[p + 1:]:
                        if np.hypot(*(hist[n, i, t, :2] - hist[n, j, t, :2])) > 15.0:
                            depths.append(-1.0)
                            continue
                        hj = math.atan2(hist[n, j, t, 5], hist[n, j, t, 4])
                        depths.append(_penetration(hist[n, i, t, :2], hi, size[n, i],
                                                   hist[n, j, t, :2], hj, size[n, j]))
    depths = np.asarray(depths)
    assert depths.size > 50000
    assert depths.max() < 0.5, f"vehicles overlap by {depths.max():.2f} m"
    assert np.mean(depths > 0) < 1e-3


# --- data sets: determinism, splits, labels, data card ------------------------------------

def test_same_seed_gives_byte_identical_files_whatever_the_workers(highway_sets):
    root, _ = highway_sets
    ha, hb, hc = (_hashes(root / x) for x in "abc")
    assert set(ha) >= {MANIFEST, "shard-00000.npz", "shard-00001.npz", "shard-00002.npz"}
    assert ha == hb
    assert ha[MANIFEST] != hc[MANIFEST]
    assert all(ha[k] != hc[k] for k in ha if k.startswith("shard-"))
    assert "generation" not in json.loads((root / "a" / MANIFEST).read_text())


def test_splits_follow_runs_and_ids_are_unique(highway_sets):
    root, (card, _, _) = highway_sets
    a = _all_arrays(root / "a")
    assert len(a["hist"]) == 150 == card["counts"]["windows"]
    runs = np.array([s.split("/")[1] for s in a["scene_id"]])
    for r in np.unique(runs):
        splits = np.unique(a["label_split"][runs == r])
        assert splits.tolist() == [split_of_run(int(r[3:]))]
    assert sorted(np.unique(a["label_split"]).tolist()) == [0, 1, 2]
    assert [split_of_run(r) for r in range(10)] == [0, 1, 2, 0, 0, 0, 0, 0, 0, 0]
    assert len(set(a["scene_id"].tolist())) == len(a["scene_id"])
    assert all(t.startswith("run") and "/" in t for t in a["target_id"].tolist())
    per_split = card["counts"]["per_split"]
    assert sum(s["windows"] for s in per_split.values()) == 150


def test_events_occur_and_are_labelled(highway_sets, eventful_highway):
    root, (card, _, _) = highway_sets
    a = _all_arrays(root / "a")
    for label in ("hard_brake", "lane_change", "stop_and_go", "cut_in", "stopped_vehicle",
                  "event_hard_brake"):
        assert a[f"label_{label}"].sum() > 0, label
    for kind in ("hard_brake", "cut_in", "stopped_vehicle", "wave"):
        assert card["events"][kind]["realised"] > 0, kind
    # an injected hard brake shows in the window's own kinematics, measured from positions
    injected = a["label_event_hard_brake"] == 1
    assert np.mean(a["label_hard_brake"][injected]) > 0.6
    # realised cut-ins are real: when the cutter's lane switches, it is in the lane its follower
    # drove in when the cut-in began, just ahead of it (the follower may swerve away meanwhile)
    rec = eventful_highway
    real, checked = 0, 0
    for ev in (e for e in rec.events if e.kind == "cut_in" and e.realised):
        cutter, follower = rec.vehicles.get(ev.vehicle), rec.vehicles.get(ev.other)
        if cutter is None or follower is None:
            continue
        k = int(round((ev.t_end - 3.0) / STEP_S))  # the switch (t_end = switch + 3 s)
        ic, jf = k - cutter.k[0], k - follower.k[0]
        if not (0 <= ic < len(cutter.k) and 0 <= jf < len(follower.k)):
            continue
        k0 = int(round(ev.t_start / STEP_S)) - follower.k[0]
        checked += 1
        same_lane = rec.lane_ids[cutter.lane[ic]] == rec.lane_ids[follower.lane[k0]]
        gap = cutter.front_x[ic] - cutter.length - follower.front_x[jf]
        real += int(same_lane and 0.0 < gap < 25.0)
    assert checked >= 5 and real >= 0.8 * checked, (real, checked)


def test_data_card_reports_counts_percentiles_and_rates(highway_sets):
    root, (card, _, _) = highway_sets
    on_disk = json.loads((root / "a" / "datacard.json").read_text())
    assert on_disk["counts"] == card["counts"]
    assert card["counts"]["runs"] == 3 and card["counts"]["vehicles"] > 50
    for unit in ("speed_mps", "accel_mps2", "jerk_mps3", "yaw_rate_radps"):
        p = card["percentiles"][unit]
        assert set(p) >= {"p5", "p50", "p95", "p99"} and p["p5"] <= p["p50"] <= p["p99"]
    assert 0 < card["percentiles"]["speed_mps"]["p50"] < 40
    assert card["event_rates"]["hard_brake"] == HIGH_RATES.hard_brake
    assert card["simulator"].startswith("SUMO 1.28")
    assert card["generation"]["samples_per_s"] > 0 and card["seed"] == 5
    assert 0 < card["fraction_of_windows"]["lane_change"] < 1
    md = (root / "a" / "datacard.md").read_text()
    assert "| accel_mps2 |" in md and "hard_brake" in md


def test_urban_profile_windows_with_junction_lanes_and_red_lights(urban_set, urban_recording):
    out, card = urban_set
    ds = ShardDataset(out)
    p = PROFILES["urban"]
    assert ds.profile == "urban" and len(ds) == 120
    s = ds[0]
    assert s.hist.shape == (p.max_agents + 1, p.history_steps, 6)
    assert s.fut.shape == (p.future_steps, 2) and s.fut_mask.all()
    a = _all_arrays(out)
    assert a["lane_mask"].any(axis=2).sum(axis=1).min() > 0
    # target frame: last history position is the origin, heading along +x
    np.testing.assert_allclose(a["hist"][:, 0, -1, :2], 0.0, atol=1e-4)
    np.testing.assert_allclose(a["hist"][:, 0, -1, 4], 1.0, atol=1e-5)
    assert set(card["networks"]) <= {"intersection", "grid"}
    for net in ("intersection", "grid"):
        ids = [lane.id for lane in lane_pieces(net, piece_length(p)).lanes]
        assert any(i.startswith(":") for i in ids), net  # internal junction lanes are lanes too
    runners = [e for e in urban_recording.events if e.kind == "red_light" and e.realised]
    assert runners, "no red-light runner in the urban run"
    entered = 0
    for ev in runners:
        tr = urban_recording.vehicles.get(ev.vehicle)
        if tr is None or tr.tainted_s is not None:  # crashed into cross traffic: no windows
            continue
        span = (tr.t >= ev.t_start) & (tr.t <= ev.t_end)
        lanes = {urban_recording.lane_ids[c] for c in tr.lane[span]}
        assert any(lane.startswith(":") for lane in lanes)  # it did drive into the junction
        entered += 1
    assert entered > 0
    assert card["events"]["red_light"]["realised"] > 0
    assert a["label_red_light"].sum() > 0


def test_target_kinematics_match_recorded_speed(highway_sets):
    root, _ = highway_sets
    a = _all_arrays(root / "a")
    kin = target_kinematics(a, PROFILES["highway"].dt)
    v_hist = np.hypot(a["hist"][:, 0, 1:-1, 2], a["hist"][:, 0, 1:-1, 3])  # recorded speed
    v_pos = kin["speed"][:, 1:a["hist"].shape[2] - 1]  # from positions, smoothed
    assert np.nanmedian(np.abs(v_hist - v_pos)) < 0.1


# --- inputs and files ------------------------------------------------------------------------

def test_bad_inputs_get_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="no simulation network"):
        simulate("pedestrian", 10, 0, tmp_path, workers=1, progress=False)
    with pytest.raises(ValueError, match="scenes"):
        simulate("highway", 0, 0, tmp_path, workers=1, progress=False)
    with pytest.raises(ValueError, match="workers"):
        simulate("highway", 10, 0, tmp_path, workers=0, progress=False)
    with pytest.raises(ValueError, match="EventRates.hard_brake"):
        EventRates(hard_brake=-1.0)
    with pytest.raises(ValueError, match="EventRates.red_light is a probability"):
        EventRates(red_light=1.5)
    with pytest.raises(ValueError, match="duration_s"):
        SimConfig.for_profile("highway", duration_s=10.0)
    too_short = SimConfig.for_profile("highway", duration_s=16.0, min_runs=1,
                                      windows=WindowConfig(warmup_s=15.0))
    with pytest.raises(RuntimeError, match="3 runs in a row .* gave no window"):
        simulate("highway", 10, 0, tmp_path, workers=1, progress=False, config=too_short)


def test_networks_load_without_sumo_home():
    code = (
        "import libsumo, sumolib\n"
        "from model.data.sim.maps import NETWORKS, read_net\n"
        "for name, path in NETWORKS.items():\n"
        "    assert read_net(name).getEdges(), name\n"
        "    libsumo.start(['sumo', '-n', str(path), '--no-step-log', 'true'])\n"
        "    libsumo.simulationStep(); libsumo.close()\n"
        "print('ok')\n")
    env = {k: v for k, v in os.environ.items() if k != "SUMO_HOME"}
    res = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.strip().endswith("ok"), res.stderr[-2000:]
    assert fringe_edges("highway") == (("main_up", "ramp"), ("main_down",))


def _strip_header(text: str) -> str:
    # the "generated on <date>" comment and the absolute input paths differ between builds
    return text[text.index("<net "):]


@pytest.mark.skipif(shutil.which("netconvert") is None
                    and not (Path(sys.executable).parent / "netconvert").is_file(),
                    reason="netconvert (eclipse-sumo, build only) is not installed")
def test_committed_networks_match_their_sources(tmp_path):
    from model.data.sim.build_networks import NETWORK_DIR, build

    work = tmp_path / "networks"
    shutil.copytree(NETWORK_DIR, work)
    for p in work.glob("*.net.xml"):
        p.unlink()
    built = build(work)
    assert len(built) == len(NETWORKS)
    for p in built:
        committed = (NETWORK_DIR / p.name).read_text()
        assert _strip_header(p.read_text()) == _strip_header(committed), p.name


def test_green_scale_lengthens_green_phases_only_and_scales_urban_demand(tmp_path):
    import numpy as np

    from model.data.sim.demand import urban_demand
    from model.data.sim.maps import network_path
    from model.data.sim.runner import load_libsumo, scale_green_phases
    from model.data.sim.traffic import TrafficParams

    ts = load_libsumo()
    routes = tmp_path / "empty.rou.xml"
    routes.write_text("<routes/>\n")
    ts.start(["sumo", "-n", str(network_path("intersection")), "-r", str(routes), "--no-step-log",
              "true", "--no-warnings", "true"])
    try:
        before = [(p.duration, p.state) for p in ts.trafficlight.getAllProgramLogics("C")[0].phases]
        scale_green_phases(ts, 1.5)
        after = [(p.duration, p.state) for p in ts.trafficlight.getAllProgramLogics("C")[0].phases]
    finally:
        ts.close()
    assert [s for _, s in after] == [s for _, s in before]
    for (d0, state), (d1, _) in zip(before, after):
        green = "y" not in state.lower() and any(c in "Gg" for c in state)
        assert d1 == pytest.approx(d0 * 1.5 if green else d0), state
    plain = urban_demand("intersection", np.random.default_rng(3))
    busy = urban_demand("intersection", np.random.default_rng(3), TrafficParams(demand_scale=1.4))
    assert busy.veh_per_hour == pytest.approx(plain.veh_per_hour * 1.4)
