import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from model.config import PROFILES
from model.data import commonroad as cr
from model.transforms import build_sample

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "commonroad"
FILE = FIXTURES / "USA_US101-3_1_T-1.xml"
REPEAT = FIXTURES / "group_repeat"
REPO = Path(__file__).resolve().parents[3]
REAL = REPO.parent / "shared" / "data" / "ngsim-us101-commonroad"
HIGHWAY = PROFILES["highway"]


def stored_states(path: Path, obstacle_id: str) -> list[tuple[int, float, float, float]]:
    """(step, x, y, stored orientation) of one obstacle, straight from the XML."""
    root = etree.parse(str(path)).getroot()
    obs = root.find(f"dynamicObstacle[@id='{obstacle_id}']")
    states = [obs.find("initialState")] + obs.findall("trajectory/state")
    return [(int(s.findtext("time/exact")), float(s.findtext("position/point/x")),
             float(s.findtext("position/point/y")), float(s.findtext("orientation/exact")))
            for s in states]


def copy_as_group(src: Path, dst_dir: Path, group: int, config: int = 1) -> Path:
    dst_dir.mkdir(parents=True, exist_ok=True)
    dst = dst_dir / f"USA_US101-{group}_{config}_T-1.xml"
    shutil.copy(src, dst)
    return dst


# ----------------------------------------------------------------------------- parsing


def test_parse_reads_dt_lanelets_and_obstacles():
    sc = cr.parse_scenario(FILE)
    assert sc.dt == pytest.approx(0.1)
    assert (sc.location, sc.group, sc.config, sc.recording) == ("USA_US101", 3, 1, "USA_US101-3")
    assert [lane.id for lane in sc.lanes] == ["534", "535"]
    assert [o.id for o in sc.obstacles] == ["100", "101"]
    car, truck = sc.obstacles
    assert (car.type, car.length, car.width) == ("vehicle", 4.8, 1.9)
    assert (truck.type, truck.length, truck.width) == ("vehicle", 12.0, 2.5)  # truck -> vehicle
    np.testing.assert_array_equal(car.steps, np.arange(81))
    np.testing.assert_allclose(car.xy[0], [-40.0, 1.75])
    np.testing.assert_allclose(car.xy[10], [-20.0, 1.75])  # 20 m/s for 1 s


def test_centerline_is_midpoint_of_bounds_resampled_when_counts_differ():
    lanes = {lane.id: lane.points for lane in cr.parse_scenario(FILE).lanes}
    # 534: 3 + 3 bound points, paired as stored
    np.testing.assert_allclose(lanes["534"], [[-100, 1.75], [150, 1.75], [400, 1.75]])
    # 535: left has 4 points, right 3: both resampled to 4 by arc length, then averaged
    np.testing.assert_allclose(lanes["535"], [[-100, 5.25], [-100 + 500 / 3, 5.25],
                                              [-100 + 1000 / 3, 5.25], [400, 5.25]], atol=1e-9)


def test_centerline_from_bounds_on_a_curve():
    a = np.linspace(0, math.pi / 2, 30)
    left = np.stack([9 * np.cos(a), 9 * np.sin(a)], -1)
    b = np.linspace(0, math.pi / 2, 17)
    right = np.stack([11 * np.cos(b), 11 * np.sin(b)], -1)
    mid = cr.centerline_from_bounds(left, right)
    assert mid.shape == (30, 2)
    np.testing.assert_allclose(np.hypot(mid[:, 0], mid[:, 1]), 10.0, atol=0.05)


def test_type_mapping_covers_commonroad_types():
    assert cr.OBSTACLE_TYPES["car"] == "vehicle"
    assert cr.OBSTACLE_TYPES["bus"] == "vehicle"
    assert cr.OBSTACLE_TYPES["motorcycle"] == "vehicle"
    assert cr.OBSTACLE_TYPES["bicycle"] == "cyclist"
    assert cr.OBSTACLE_TYPES["pedestrian"] == "pedestrian"


# ----------------------------------------------------------------------------- kinematics


def test_heading_is_derived_from_past_positions_not_stored_orientation():
    states = stored_states(FILE, "101")  # the truck changes lane between 3 s and 6 s
    scenes = [s for s in cr.load_scenes(FILE, HIGHWAY) if s.target_ids == ["USA_US101-3/101"]]
    assert [s.t_now for s in scenes] == pytest.approx([1.0, 2.0, 3.0])  # all contain 3.4 s
    by_step = {s: (x, y, o) for s, x, y, o in states}
    k = 34  # 3.4 s (on the 0.2 s grid): the lane change is curving most
    x, y, stored = by_step[k]
    x_back, y_back, _ = by_step[k - 2]  # one model step (0.2 s) back
    expected = math.atan2(y - y_back, x - x_back)
    for scene in scenes:  # kinematics belong to the track, not to the window
        truck = scene.agent("USA_US101-3/101")
        i = int(np.flatnonzero(np.isclose(truck.t, k * 0.1))[0])
        assert truck.heading[i] == pytest.approx(expected, abs=1e-9)
        assert truck.vx[i] == pytest.approx((x - x_back) / 0.2, abs=1e-9)
        assert truck.vy[i] == pytest.approx((y - y_back) / 0.2, abs=1e-9)
    # the stored orientation points to the next position: measurably different here
    assert abs(stored - expected) > 5e-3
    nxt = by_step[k + 1]
    assert stored == pytest.approx(math.atan2(nxt[1] - y, nxt[0] - x), abs=1e-4)


def test_causal_kinematics_never_reads_the_future():
    t = np.arange(0, 3.0, 0.1)
    x = 5.0 * t
    y = np.zeros_like(t)
    vx, vy, h = cr.causal_kinematics(t, x, y, 0.2)
    x2 = x.copy()
    x2[20:] += 50.0  # change the future after step 19
    vx2, _, _ = cr.causal_kinematics(t, x2, y, 0.2)
    np.testing.assert_allclose(vx2[:20], vx[:20])
    np.testing.assert_allclose(vx, 5.0)
    np.testing.assert_allclose(h, 0.0)


def test_heading_held_while_stopped():
    t = np.arange(0, 2.0, 0.1)
    x = np.where(t < 1.0, 3.0 * t, 3.0)  # drives along +x then stops
    y = np.where(t < 1.0, 3.0 * t, 3.0)
    _, _, h = cr.causal_kinematics(t, x, y, 0.2)
    np.testing.assert_allclose(h[-5:], math.pi / 4)


def test_tracks_are_resampled_to_the_profile_step():
    scenes = list(cr.load_scenes(FILE, HIGHWAY))
    car = scenes[0].agent("USA_US101-3/100")
    np.testing.assert_allclose(np.diff(car.t), 0.2)
    np.testing.assert_allclose(car.t / 0.2, np.round(car.t / 0.2), atol=1e-9)
    states = {s: (x, y) for s, x, y, _ in stored_states(FILE, "100")}
    for ti, xi in zip(car.t, car.x):
        assert xi == pytest.approx(states[int(round(ti * 10))][0], abs=1e-6)


# ----------------------------------------------------------------------------- windows


def test_windows_of_the_fixture():
    scenes = list(cr.load_scenes(FILE, HIGHWAY))
    # 8.0 s of data from t = 0; a target needs 1 s of history + 5 s of future, t_now on
    # 1.0 + k * 1 s: t_now = 1.0, 2.0, 3.0 (3.0 + 5 = 8.0 is the last sample)
    assert cr.MIN_HISTORY_S == 1.0
    assert [s.scene_id for s in scenes] == [f"commonroad/USA_US101-3/{t}/{a}"
                                            for t in ("1.00", "2.00", "3.00") for a in (100, 101)]
    first = scenes[0]
    assert first.t_now == pytest.approx(1.0)
    sample = build_sample(first, first.target_ids[0], HIGHWAY)
    # history steps at -1.8 ... 1.0 s: only 0.0 ... 1.0 (the last 6 of 15) are observed
    np.testing.assert_array_equal(sample.hist_mask[0], [False] * 9 + [True] * 6)
    assert sample.fut_mask.all()
    np.testing.assert_allclose(sample.hist[0, 9:, 0], 20.0 * (np.arange(6) * 0.2 - 1.0), atol=1e-4)
    np.testing.assert_array_equal(sample.hist[0, :9], 0.0)  # padding
    last = build_sample(scenes[-2], scenes[-2].target_ids[0], HIGHWAY)  # t_now 3.0: 0.2 ... 3.0
    assert last.hist_mask[0].all()


def test_windows_of_the_fixture_with_the_whole_history():
    scenes = list(cr.load_scenes(FILE, HIGHWAY, min_history_s=None))
    # 8.0 s of data, windows of 2.8 s + 5 s at a 1 s stride: only t_now = 2.8 fits
    assert [s.scene_id for s in scenes] == ["commonroad/USA_US101-3/2.80/100",
                                            "commonroad/USA_US101-3/2.80/101"]
    s = scenes[0]
    assert s.source == "commonroad" and s.t_now == pytest.approx(2.8)
    assert {lane.id for lane in s.lanes} == {"534", "535"}
    sample = build_sample(s, s.target_ids[0], HIGHWAY)
    assert sample.hist_mask[0].all() and sample.fut_mask.all()
    # car at 20 m/s along +x: history in its own frame is -2.8*20 ... 0
    np.testing.assert_allclose(sample.hist[0, :, 0], 20.0 * (np.arange(15) * 0.2 - 2.8), atol=1e-4)
    np.testing.assert_allclose(sample.hist[0, :, 2], 20.0, atol=1e-4)


def test_repeated_vehicles_of_a_group_are_deduplicated():
    recs = cr.load_recordings(REPEAT)
    assert len(recs) == 1
    rec = recs[0]
    spans = {o.id: (int(o.steps[0]), int(o.steps[-1]), len(o.steps)) for o in rec.obstacles}
    # file 2 starts at group step 20: 100 and 101 are merged into one track each
    assert spans == {"100": (0, 100, 101), "101": (0, 100, 101), "102": (20, 100, 81)}
    scenes = list(cr.load_scenes(REPEAT, HIGHWAY))
    keys = [(s.target_ids[0], round(s.t_now, 2)) for s in scenes]
    # merged 100 and 101 span 0-10 s: t_now 1.0 ... 5.0; 102 (2-10 s) needs t_now - 1 >= 2
    assert len(keys) == len(set(keys)) == 5 + 5 + 3
    assert sorted(t for tid, t in keys if tid.endswith("/100")) == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert sorted(t for tid, t in keys if tid.endswith("/102")) == [3.0, 4.0, 5.0]
    full = [(s.target_ids[0], round(s.t_now, 2)) for s in
            cr.load_scenes(REPEAT, HIGHWAY, min_history_s=None)]
    assert len(full) == len(set(full)) == 7  # 2.8, 3.8, 4.8 for 100 and 101; 4.8 for 102
    # every agent id appears once per scene
    for s in scenes:
        ids = [a.id for a in s.agents]
        assert len(ids) == len(set(ids))


def test_unaligned_file_keeps_its_own_timeline(tmp_path):
    copy_as_group(FILE, tmp_path, 3, 1)
    other = (FILE.read_text().replace('id="100"', 'id="900"').replace('id="101"', 'id="901"')
             .replace("USA_US101-3_1_T-1", "USA_US101-3_2_T-1"))
    (tmp_path / "USA_US101-3_2_T-1.xml").write_text(other)
    recs = cr.load_recordings(tmp_path)
    assert [r.id for r in recs] == ["USA_US101-3", "USA_US101-3#USA_US101-3_2_T-1"]
    assert [o.id for o in recs[1].obstacles] == ["900", "901"]


def test_group_split_is_disjoint_and_follows_the_rule(tmp_path):
    for g in (2, 12, 13, 15, 20):
        copy_as_group(FILE, tmp_path, g)
    recs = {split: {r.id for r in cr.load_recordings(tmp_path, split)}
            for split in ("train", "val", "test")}
    assert recs == {"train": {"USA_US101-2", "USA_US101-12"}, "val": {"USA_US101-13"},
                    "test": {"USA_US101-15", "USA_US101-20"}}
    targets = {split: {s.target_ids[0] for s in cr.load_scenes(tmp_path, HIGHWAY, split)}
               for split in recs}
    assert not targets["train"] & targets["val"]
    assert not targets["train"] & targets["test"]
    assert not targets["val"] & targets["test"]
    everything = {s.target_ids[0] for s in cr.load_scenes(tmp_path, HIGHWAY)}
    assert everything == targets["train"] | targets["val"] | targets["test"]


def test_explicit_groups_by_kwarg_and_path_query(tmp_path):
    for g in (1, 5, 14, 15, 18):
        copy_as_group(FILE, tmp_path, g)

    def groups(path, **kw):
        return sorted(int(r.id.split("-")[-1]) for r in cr.load_recordings(path, **kw))

    assert groups(tmp_path, groups=[5, 15]) == [5, 15]
    assert groups(f"{tmp_path}?groups=1-14") == [1, 5, 14]
    assert groups(f"{tmp_path}?groups=1-14", split="train") == [1, 5]  # intersected with 1-12
    assert groups(f"{tmp_path}?groups=1-14", split="val") == [14]
    assert groups(f"{tmp_path}?train=1-14&test=15-20", split="train") == [1, 5, 14]
    assert groups(f"{tmp_path}?train=1-14&test=15-20", split="test") == [15, 18]
    assert groups(tmp_path, split="train", split_groups={"train": [18]}) == [18]
    assert cr.parse_groups("1-3, 7,9-10") == [1, 2, 3, 7, 9, 10]


def test_slices_select_files_of_a_group_by_their_config_number(tmp_path):
    for config in (1, 2, 3):
        shutil.copy(FILE, tmp_path / f"USA_US101-4_{config}_T-1.xml")

    def files(path):
        return sorted(p.name for r in cr.load_recordings(path) for p in r.files)

    assert files(tmp_path) == [f"USA_US101-4_{c}_T-1.xml" for c in (1, 2, 3)]
    assert files(f"{tmp_path}?slices=2-3") == ["USA_US101-4_2_T-1.xml", "USA_US101-4_3_T-1.xml"]
    assert files(f"{tmp_path}?slices=1&groups=4") == ["USA_US101-4_1_T-1.xml"]
    assert files(f"{tmp_path}?slices=9") == []


def write_slice(dst_dir: Path, config: int, shift=(0.0, 0.0), stretch: float = 1.0,
                id_offset: int = 0) -> Path:
    """FILE as slice ``config`` of group 2: every point moved by ``shift`` (after scaling x by
    ``stretch``, which changes the vehicles' speeds), obstacle ids raised by ``id_offset``."""
    root = etree.parse(str(FILE)).getroot()
    for point in root.iter("point"):
        x, y = point.find("x"), point.find("y")
        x.text = repr(float(x.text) * stretch + shift[0])
        y.text = repr(float(y.text) + shift[1])
    for obs in root.iterfind("dynamicObstacle"):
        obs.set("id", str(int(obs.get("id")) + id_offset))
    name = f"USA_Lanker-2_{config}_T-1"
    root.set("benchmarkID", name)
    dst_dir.mkdir(parents=True, exist_ok=True)
    path = dst_dir / f"{name}.xml"
    etree.ElementTree(root).write(str(path))
    return path


def test_slice_split_keeps_each_copied_window_once_in_the_split_of_highest_precedence(tmp_path):
    """Slice 2 is slice 1 with new ids in a shifted frame (as Lankershim's copies are): its
    windows are test windows, and slice 1, in train, gives none; slice 3 is other traffic."""
    write_slice(tmp_path, 1)
    write_slice(tmp_path, 2, shift=(7.25, -5.21), id_offset=500)
    write_slice(tmp_path, 3, stretch=1.2, id_offset=900)
    per_file = len(list(cr.load_scenes(f"{tmp_path}?slices=1", HIGHWAY)))
    assert per_file > 0
    query = f"{tmp_path}?split_by=slice&train=1&val=3&test=2"
    scenes = {split: list(cr.load_scenes(query, HIGHWAY, split)) for split in ("train", "val", "test")}
    assert {k: len(v) for k, v in scenes.items()} == {"train": 0, "val": per_file, "test": per_file}
    assert {s.target_ids[0].split("/")[-1] for s in scenes["test"]} == {"600", "601"}
    assert len(list(cr.load_scenes(query, HIGHWAY))) == 2 * per_file  # each window once
    swapped = f"{tmp_path}?split_by=slice&train=2,3&val=1&test=9"
    assert len(list(cr.load_scenes(swapped, HIGHWAY, "val"))) == per_file
    assert len(list(cr.load_scenes(swapped, HIGHWAY, "train"))) == per_file  # slice 3 only


def test_window_fingerprints_tell_apart_the_windows_of_one_slice():
    scenes = list(cr.load_scenes(FILE, HIGHWAY))
    assert len({cr.window_fingerprint(s) for s in scenes}) == len(scenes)


@pytest.mark.parametrize("query, message", [
    ("?split_by=slice&train=1&val=2", "missing test="),
    ("?split_by=lane&train=1&val=2&test=3", "use split_by=group or split_by=slice"),
])
def test_bad_slice_split_queries(query, message):
    with pytest.raises(ValueError, match=message):
        cr.split_path(f"/data{query}")


def test_a_slice_in_two_splits_is_an_error():
    with pytest.raises(ValueError, match="slice 2 is in both train= and test="):
        cr.slice_splits(cr.split_path("/data?split_by=slice&train=1,2&val=3&test=2")[1])


@pytest.mark.parametrize("query, message", [
    ("?groups=a-b", "not N or N-M"), ("?groups=5-2", "range '5-2' is empty"),
    ("?colour=red", "unknown option"),
])
def test_bad_group_queries(query, message):
    with pytest.raises(ValueError, match=message):
        cr.split_path(f"/data{query}")


def test_bad_split_name():
    with pytest.raises(ValueError, match="split must be one of"):
        list(cr.load_scenes(FILE, HIGHWAY, split="training"))


# ----------------------------------------------------------------------------- errors


def test_truncated_xml_names_file_and_line(tmp_path):
    text = FILE.read_text()
    bad = tmp_path / "USA_US101-3_1_T-1.xml"
    bad.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match=r"USA_US101-3_1_T-1\.xml:\d+: corrupt or truncated XML"):
        cr.parse_scenario(bad)


def test_malformed_xml_reports_the_line_of_the_fault(tmp_path):
    lines = FILE.read_text().splitlines(keepends=True)
    lines[9] = "  <lanelet id=\"534\"\n"  # unterminated start tag on line 10
    bad = tmp_path / "USA_US101-3_1_T-1.xml"
    bad.write_text("".join(lines))
    with pytest.raises(ValueError) as e:
        cr.parse_scenario(bad)
    line = int(str(e.value).split(".xml:")[1].split(":")[0])
    assert 10 <= line <= 12


@pytest.mark.parametrize("old, new, message", [
    ("<width>1.9</width>", "", r"<rectangle> has no <width>"),
    ('timeStepSize="0.1"', "", "has no timeStepSize attribute"),
    ("<type>truck</type>", "<type>spaceship</type>", "unknown obstacle type 'spaceship'"),
    ("<x>-40.0</x>", "<x>abc</x>", r"<x> is not a number: 'abc'"),
    ("leftBound>", "leftBoundary>", r"<lanelet id='534'> has no <leftBound>"),
])
def test_missing_or_bad_elements_name_file_line_and_element(tmp_path, old, new, message):
    text = FILE.read_text()
    assert old in text
    bad = tmp_path / "USA_US101-3_1_T-1.xml"
    bad.write_text(text.replace(old, new, 2 if old == "leftBound>" else 1))  # open + close tag
    with pytest.raises(ValueError, match=message) as e:
        cr.parse_scenario(bad)
    assert str(e.value).startswith(f"{bad}:")
    assert str(e.value).split(":")[1].strip().isdigit()  # the line number follows the file


def test_non_increasing_time_steps_are_rejected(tmp_path):
    text = FILE.read_text().replace("<exact>5</exact>", "<exact>3</exact>", 1)
    bad = tmp_path / "USA_US101-3_1_T-1.xml"
    bad.write_text(text)
    with pytest.raises(ValueError, match="not strictly increasing"):
        cr.parse_scenario(bad)


def test_bad_file_name_and_missing_folder(tmp_path):
    other = tmp_path / "scenario.xml"
    shutil.copy(FILE, other)
    with pytest.raises(ValueError, match="not a CommonRoad benchmark id"):
        cr.parse_scenario(other)
    with pytest.raises(FileNotFoundError, match="no such CommonRoad"):
        list(cr.load_scenes(tmp_path / "missing", HIGHWAY))


# ----------------------------------------------------------------------------- real data


@pytest.fixture(scope="module")
def real_windows():
    if not REAL.is_dir():
        pytest.skip(f"{REAL} is absent")
    return {split: list(cr.load_scenes(REAL, HIGHWAY, split)) for split in ("train", "val", "test")}


def test_real_ngsim_groups_window_counts(real_windows):
    counts = {k: len(v) for k, v in real_windows.items()}
    targets = {k: {s.target_ids[0] for s in v} for k, v in real_windows.items()}
    # 18 groups (7 and 19 missing), 585 tracks of at most 8-12.6 s: windows with at least
    # 1 s of history + 5 s observed at a 1 s stride (972; 358 with the whole 2.8 s history)
    assert 900 <= sum(counts.values()) <= 1050, counts
    assert min(counts.values()) > 50, counts
    assert not targets["train"] & targets["test"] and not targets["train"] & targets["val"]
    recs = {k: {s.scene_id.split("/")[1] for s in v} for k, v in real_windows.items()}
    assert recs["test"] == {f"USA_US101-{g}" for g in (15, 16, 17, 18, 20)}
    # group 14's tracks are all shorter than 7.8 s (whole history) but not than 6 s
    assert recs["val"] == {"USA_US101-13", "USA_US101-14"}
    s = real_windows["train"][0]
    assert s.t_now == pytest.approx(1.0)  # the first window has 1 s of its 2.8 s history
    sample = build_sample(s, s.target_ids[0], HIGHWAY)
    np.testing.assert_array_equal(sample.hist_mask[0], [False] * 9 + [True] * 6)
    assert sample.fut_mask.all()
    for s in real_windows["val"][::10]:
        m = build_sample(s, s.target_ids[0], HIGHWAY)
        assert m.hist_mask[0, -6:].all() and m.fut_mask.all()
    assert sample.lane_mask.any(axis=1).sum() > 5
    speed = np.hypot(sample.hist[0, -1, 2], sample.hist[0, -1, 3])
    assert 0.0 < speed < 40.0


def test_resample_on_grid_keeps_gaps():
    from model.scene import AgentTrack

    t = np.concatenate([np.arange(0, 1.01, 0.1), np.arange(2.0, 3.01, 0.1)])  # hole 1.0 .. 2.0
    tr = AgentTrack("a", "vehicle", t, 2 * t, 0 * t, 2 + 0 * t, 0 * t, 0 * t)
    g = cr.resample_on_grid(tr, 0.2, 0.0, max_gap_s=0.15)
    np.testing.assert_allclose(g.t, [0, 0.2, 0.4, 0.6, 0.8, 1.0, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0],
                               atol=1e-9)
    np.testing.assert_allclose(g.x, 2 * g.t)
    assert cr.resample_on_grid(tr, 0.2, 0.1, max_gap_s=0.15).t[0] == pytest.approx(0.1)
