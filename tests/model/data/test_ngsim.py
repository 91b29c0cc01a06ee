import random
import shutil
from pathlib import Path

import numpy as np
import pytest

from model.config import PROFILES
from model.data import ngsim
from model.transforms import build_sample

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "ngsim"
TXT = FIXTURES / "us-101" / "trajectories-0750am-0805am.txt"
CSV = FIXTURES / "i-80-vehicle-trajectories.csv"
HIGHWAY = PROFILES["highway"]
FT = 0.3048


def recording(path: Path) -> ngsim.NGSIMRecording:
    (rec,) = ngsim.recordings_of(ngsim.read_table(path), HIGHWAY)
    return rec


def track_of(rec: ngsim.NGSIMRecording, vid: int):
    return next(tr for tr in rec.tracks if tr.id == str(vid))


def digest(scenes) -> list:
    """Everything a scene carries, as comparable plain values."""
    out = []
    for s in scenes:
        agents = sorted((a.id, a.type, a.length, a.width, a.t.tolist(), a.x.tolist(),
                         a.y.tolist()) for a in s.agents)
        lanes = [(ln.id, ln.points.tolist()) for ln in s.lanes]
        out.append((s.scene_id, s.target_ids, s.t_now, agents, lanes))
    return out


def write_lines(path: Path, lines: list[str]) -> Path:
    path.write_text("".join(lines))
    return path


def test_header_csv_and_headerless_txt_give_the_same_tracks():
    a, b = recording(TXT), recording(CSV)
    assert a.name == "trajectories-0750am-0805am" and b.name == "i-80-vehicle-trajectories"
    assert len(a.tracks) == len(b.tracks) == 10
    for ta, tb in zip(a.tracks, b.tracks):
        assert ta.id == tb.id
        np.testing.assert_array_equal(ta.t, tb.t)
        np.testing.assert_array_equal(ta.x, tb.x)
        np.testing.assert_array_equal(ta.y, tb.y)


def test_feet_to_metres_front_bumper_to_centre_and_axes():
    # vehicle 2: lane 2, Local_Y = 150 ft + 45 ft/s, 15 x 6 ft, first frame 12
    tr = track_of(recording(TXT), 2)
    frame = np.round(tr.t / 0.1).astype(int)
    local_y = 150.0 + 45.0 * (frame - 12) * 0.1
    local_x = 18.0 + 0.2 * np.sin(0.1 * frame + 2)
    np.testing.assert_allclose(tr.x, local_y * FT - 15.0 * FT / 2, atol=1e-6)
    np.testing.assert_allclose(tr.y, -np.round(local_x, 3) * FT, atol=1e-9)
    assert tr.length == pytest.approx(15.0 * FT) and tr.width == pytest.approx(6.0 * FT)
    assert track_of(recording(TXT), 5).length == pytest.approx(40.0 * FT)  # truck
    assert {t.type for t in recording(TXT).tracks} == {"vehicle"}


def test_resampling_keeps_even_frame_numbers_not_every_other_row():
    rec = recording(TXT)
    tr = track_of(rec, 1)  # rows start at frame 11: every other row would keep odd frames
    frames = np.round(tr.t / 0.1).astype(int)
    assert frames[0] == 12 and np.all(frames % 2 == 0)
    np.testing.assert_allclose(np.diff(tr.t), 0.2)
    assert len(tr) == 55  # frames 12, 14, ..., 120


def test_shuffled_rows_give_identical_scenes(tmp_path):
    lines = TXT.read_text().splitlines(keepends=True)
    random.Random(0).shuffle(lines)
    shuffled = write_lines(tmp_path / "trajectories-0750am-0805am.txt", lines)
    assert digest(ngsim.load_scenes(shuffled, HIGHWAY)) == digest(ngsim.load_scenes(TXT, HIGHWAY))


def test_a_missing_frame_only_removes_the_windows_that_span_it():
    tr = track_of(recording(TXT), 7)  # frame 60 (t = 6.0 s) is missing
    assert not np.any(np.isclose(tr.t, 6.0))
    scenes = list(ngsim.load_scenes(TXT, HIGHWAY))
    t7 = [s.t_now for s in scenes if s.target_ids == ["trajectories-0750am-0805am/7"]]
    assert t7, "vehicle 7 must still be a target where its windows avoid the gap"
    assert all(t - 2.8 > 6.0 for t in t7)
    spanning = [s for s in scenes if s.t_now - 2.8 <= 6.0 <= s.t_now + 5.0]
    spanning_targets = {int(s.target_ids[0].rsplit("/", 1)[1]) for s in spanning}
    assert spanning_targets == set(range(1, 11)) - {7}
    # vehicle 7 still shows up as a neighbour of the windows across its gap
    assert all("trajectories-0750am-0805am/7" in {a.id for a in s.agents} for s in spanning)


def test_heading_is_along_the_road_and_a_right_lane_change_turns_clockwise():
    scenes = [s for s in ngsim.load_scenes(TXT, HIGHWAY)]
    thetas = {s.scene_id: build_sample(s, s.target_ids[0], HIGHWAY).theta for s in scenes}
    assert max(abs(v) for v in thetas.values()) < 0.2
    # vehicle 4 moves from lane 2 to lane 3 (to the right, -y) between frames 50 and 80:
    # 12 ft in 3 s at 42 ft/s is a heading of atan(4 / 42) = -0.095 rad
    for t_now in ("5.80", "6.80"):
        assert thetas[f"ngsim/trajectories-0750am-0805am/{t_now}/4"] == pytest.approx(-0.095,
                                                                                      abs=0.01)
        assert abs(thetas[f"ngsim/trajectories-0750am-0805am/{t_now}/2"]) < 0.02
    rec = recording(TXT)
    tr = track_of(rec, 4)
    changing = (tr.t > 5.2) & (tr.t < 7.8)
    assert np.all(np.diff(tr.y)[changing[1:]] < 0)


def test_lanes_are_straight_centrelines_at_median_lateral_position():
    lanes = {ln.id: ln.points for ln in recording(TXT).lanes}
    assert sorted(lanes) == [f"trajectories-0750am-0805am/lane{k}" for k in range(1, 6)]
    for k in range(1, 6):
        pts = lanes[f"trajectories-0750am-0805am/lane{k}"]
        assert pts.shape == (2, 2) and pts[1, 0] > pts[0, 0]  # along +x, the driving direction
        np.testing.assert_allclose(pts[:, 1], -(6.0 + 12.0 * (k - 1)) * FT, atol=0.07)


def test_split_by_vehicle_id_is_disjoint_and_complete():
    targets = {}
    for split in ("train", "val", "test"):
        targets[split] = {s.target_ids[0] for s in ngsim.load_scenes(FIXTURES, HIGHWAY, split)}
    everything = {s.target_ids[0] for s in ngsim.load_scenes(FIXTURES, HIGHWAY)}
    assert targets["train"].isdisjoint(targets["val"])
    assert targets["train"].isdisjoint(targets["test"])
    assert targets["val"].isdisjoint(targets["test"])
    assert targets["train"] | targets["val"] | targets["test"] == everything
    vid = lambda ids: {int(t.rsplit("/", 1)[1]) for t in ids}  # noqa: E731
    assert vid(targets["train"]) <= set(range(1, 8))
    assert vid(targets["val"]) == {8} and vid(targets["test"]) == {9, 10}
    assert len({t.split("/")[0] for t in everything}) == 2  # both files, ids scoped by file


def test_build_sample_on_a_scene_is_finite():
    scene = next(iter(ngsim.load_scenes(CSV, HIGHWAY)))
    sample = build_sample(scene, scene.target_ids[0], HIGHWAY)
    for arr in (sample.hist, sample.fut, sample.lanes, sample.agent_size):
        assert np.isfinite(arr).all()
    assert sample.hist_mask[0].all() and sample.fut_mask.all()
    assert sample.lane_mask.any()
    assert sample.fut[-1, 0] > 40.0  # >= 35 ft/s for 5 s ahead


def test_a_combined_file_is_split_by_location_and_period(tmp_path):
    lines = CSV.read_text().splitlines(keepends=True)
    other = [ln.replace(",i-80", ",us-101") for ln in lines[1:]]
    later = [ln.replace("1118846", "1118850", 1) for ln in lines[1:]]  # +4000 s, same frames
    combined = write_lines(tmp_path / "combined.csv", lines + other + later)
    recs = ngsim.recordings_of(ngsim.read_table(combined), HIGHWAY)
    names = [r.name for r in recs]
    assert names == ["combined/i-80-1118847000000", "combined/i-80-1118850960000",
                     "combined/us-101-1118847000000"]  # period starts to the minute
    single = recording(CSV)
    for rec in recs:
        assert [tr.id for tr in rec.tracks] == [tr.id for tr in single.tracks]
        np.testing.assert_array_equal(rec.tracks[3].x, single.tracks[3].x)


def test_verbatim_repeated_rows_are_read_once(tmp_path):
    lines = CSV.read_text().splitlines(keepends=True)
    repeated = write_lines(tmp_path / CSV.name, lines[:50] + lines[10:20] + lines[50:])
    assert digest(ngsim.load_scenes(repeated, HIGHWAY)) == digest(ngsim.load_scenes(CSV, HIGHWAY))


def test_truncated_mid_line_names_file_and_line(tmp_path):
    text = TXT.read_text()
    cut = text[: text.index("\n", len(text) // 2) + 40]
    bad = tmp_path / TXT.name
    bad.write_text(cut)
    line = cut.count("\n") + 1
    with pytest.raises(ValueError, match=rf"{bad.name}:{line}: expected 18 fields"):
        ngsim.read_table(bad)


def test_truncated_between_rows_is_caught_by_total_frames(tmp_path):
    lines = CSV.read_text().splitlines(keepends=True)
    bad = write_lines(tmp_path / CSV.name, lines[:-30])
    with pytest.raises(ValueError, match=rf"{bad.name}:{len(lines) - 30}: .*76 of the 106 rows"
                                         r".*vehicle 10: truncated"):
        ngsim.read_table(bad)


def test_corrupt_value_names_line_and_column(tmp_path):
    lines = CSV.read_text().splitlines(keepends=True)
    fields = lines[7].split(",")
    fields[5] = "12.3.4"
    lines[7] = ",".join(fields)
    bad = write_lines(tmp_path / CSV.name, lines)
    with pytest.raises(ValueError,
                       match=rf"{bad.name}:8: column 'Local_Y': '12.3.4' is not a number"):
        ngsim.read_table(bad)
    fields[5] = "nan"
    lines[7] = ",".join(fields)
    write_lines(bad, lines)
    with pytest.raises(ValueError, match=rf"{bad.name}:8: column 'Local_Y': nan is not finite"):
        ngsim.read_table(bad)
    fields[5], fields[1] = "100.0", "17.5"
    lines[7] = ",".join(fields)
    write_lines(bad, lines)
    with pytest.raises(ValueError, match=rf"{bad.name}:8: column 'Frame_ID': 17.5 is not an "
                                         "integer"):
        ngsim.read_table(bad)
    fields[1], fields[10] = "17", "9"
    lines[7] = ",".join(fields)
    write_lines(bad, lines)
    with pytest.raises(ValueError, match=rf"{bad.name}:8: column 'v_Class': 9"):
        ngsim.read_table(bad)


def test_missing_column_and_conflicting_duplicate_are_named(tmp_path):
    lines = CSV.read_text().splitlines(keepends=True)
    bad = write_lines(tmp_path / CSV.name, [lines[0].replace("Local_Y", "LocalY")] + lines[1:])
    with pytest.raises(ValueError, match=rf"{bad.name}: missing column 'Local_Y'"):
        ngsim.read_table(bad)
    clash = lines[5].split(",")
    clash[4] = "99.000"
    write_lines(bad, lines[:9] + [",".join(clash)] + lines[9:])
    with pytest.raises(ValueError, match=rf"{bad.name}:10: vehicle 1 frame 15 already has a "
                                         r"different row at line 6"):
        ngsim.read_table(bad)


def test_empty_file_headerless_width_and_bad_profile(tmp_path):
    empty = tmp_path / "trajectories-empty.txt"
    empty.write_text("\n\n")
    with pytest.raises(ValueError, match="trajectories-empty.txt: file is empty"):
        ngsim.read_table(empty)
    header_only = write_lines(tmp_path / "h.csv", CSV.read_text().splitlines(keepends=True)[:1])
    with pytest.raises(ValueError, match="h.csv: no data rows"):
        ngsim.read_table(header_only)
    short = write_lines(tmp_path / "s.txt", ["1 2 3 4\n"])
    with pytest.raises(ValueError, match="s.txt:1: a file without a header row must have the 18"):
        ngsim.read_table(short)
    odd = PROFILES["highway"].__class__(**{**HIGHWAY.to_dict(), "dt": 0.25})
    with pytest.raises(ValueError, match="not a whole number of NGSIM frames"):
        list(ngsim.load_scenes(TXT, odd))


def test_folder_search_and_missing_path(tmp_path):
    assert ngsim.find_files(FIXTURES) == sorted([CSV, TXT])
    with pytest.raises(ValueError, match="does not exist"):
        ngsim.find_files(tmp_path / "nope")
    with pytest.raises(ValueError, match="holds no"):
        ngsim.find_files(tmp_path)
    shutil.copy(TXT, tmp_path / TXT.name)
    assert ngsim.find_files(tmp_path) == [tmp_path / TXT.name]
