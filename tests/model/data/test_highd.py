import random
import shutil
from pathlib import Path

import numpy as np
import pytest

from model.config import PROFILES
from model.data import highd
from model.transforms import build_sample

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "highd"
HIGHWAY = PROFILES["highway"]
UPPER = (8.51, 12.59, 16.43)
LOWER = (21.00, 24.96, 28.80)


def copy_recording(dst: Path, number: int = 1) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for kind in ("tracks", "tracksMeta", "recordingMeta"):
        shutil.copy(FIXTURES / f"{number:02d}_{kind}.csv", dst / f"{number:02d}_{kind}.csv")
    return dst / f"{number:02d}_tracks.csv"


def edit_lines(path: Path, edit) -> None:
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(edit(lines)))


def set_column(line: str, header: str, column: str, value: str) -> str:
    fields = line.rstrip("\n").split(",")
    fields[header.strip().split(",").index(column)] = value
    return ",".join(fields) + "\n"


def digest(scenes) -> list:
    out = []
    for s in scenes:
        agents = sorted((a.id, a.length, a.width, a.t.tolist(), a.x.tolist(), a.y.tolist(),
                         a.vx.tolist(), a.vy.tolist(), a.heading.tolist()) for a in s.agents)
        out.append((s.scene_id, s.target_ids, s.t_now, agents,
                    [(ln.id, ln.points.tolist()) for ln in s.lanes]))
    return out


def vehicle(rec: highd.HighDRecording, vid: int):
    return next(tr for tr in rec.tracks if tr.id == str(vid))


def test_box_corner_to_centre_and_image_y_flipped():
    rec = highd.read_recording(FIXTURES / "01_tracks.csv", HIGHWAY)
    tr = vehicle(rec, 1)  # lane 5, box 4.6 x 1.9 m, x0 = 5 m, 30 m/s, frames 1..260
    frames = np.round(tr.t * 25).astype(int)
    np.testing.assert_allclose(tr.x, np.round(5.0 + 30.0 * (frames - 1) / 25, 2) + 2.3, atol=1e-9)
    lane_centre = (LOWER[0] + LOWER[1]) / 2  # image y of lane 5's centre
    np.testing.assert_allclose(tr.y, -lane_centre, atol=0.006)
    assert (tr.length, tr.width) == (pytest.approx(4.6), pytest.approx(1.9))
    truck = vehicle(rec, 2)
    assert (truck.length, truck.width) == (pytest.approx(16.0), pytest.approx(2.5))
    # upper lanes have the smaller image y, hence the larger world y
    assert vehicle(rec, 3).y[0] > tr.y[0]


def test_resampling_by_frame_number_and_shuffled_rows(tmp_path):
    rec = highd.read_recording(FIXTURES / "01_tracks.csv", HIGHWAY)
    truck = vehicle(rec, 2)  # first frame 6: the first kept frame is 10, not 6
    frames = np.round(truck.t * 25).astype(int)
    assert frames[0] == 10 and np.all(frames % 5 == 0)
    assert len(truck) == 51  # frames 10, 15, ..., 260
    np.testing.assert_allclose(np.diff(truck.t), 0.2)
    tracks = copy_recording(tmp_path)

    def shuffle(lines):
        body = lines[1:]
        random.Random(1).shuffle(body)
        return lines[:1] + body

    edit_lines(tracks, shuffle)
    assert digest(highd.load_scenes(tracks, HIGHWAY)) == digest(
        highd.load_scenes(FIXTURES / "01_tracks.csv", HIGHWAY))


def test_heading_sign_for_both_driving_directions():
    scenes = list(highd.load_scenes(FIXTURES / "01_tracks.csv", HIGHWAY))
    for s in scenes:
        sample = build_sample(s, s.target_ids[0], HIGHWAY)
        direction2 = s.target_ids[0] in ("01/1", "01/2")
        expected = 0.0 if direction2 else np.pi
        assert abs(np.angle(np.exp(1j * (sample.theta - expected)))) < 1e-6
        assert sample.fut[-1, 0] > 100.0  # forwards in the target frame in both directions
        assert abs(sample.fut[-1, 1]) < 1e-3


def test_image_y_velocity_flips_into_world_heading(tmp_path):
    tracks = copy_recording(tmp_path)
    header = tracks.read_text().splitlines()[0]

    def drift_down_in_image(lines):
        return lines[:1] + [set_column(ln, header, "yVelocity", "3.00") for ln in lines[1:]]

    edit_lines(tracks, drift_down_in_image)
    rec = highd.read_recording(tracks, HIGHWAY)
    right = vehicle(rec, 1)  # direction 2, moving +x and down in the image = -y in the world
    np.testing.assert_allclose(right.vy, -3.0)
    np.testing.assert_allclose(right.heading, np.arctan2(-3.0, 30.0))
    left = vehicle(rec, 3)  # direction 1, moving -x and -y: heading in (-pi, -pi/2)
    np.testing.assert_allclose(left.heading, np.arctan2(-3.0, -32.0))


def test_lane_centrelines_from_markings_in_driving_direction():
    rec = highd.read_recording(FIXTURES / "01_tracks.csv", HIGHWAY)
    lanes = {ln.id: ln.points for ln in rec.lanes}
    assert sorted(lanes) == ["01/lane2", "01/lane3", "01/lane5", "01/lane6"]
    expected_y = {"01/lane2": (UPPER[0] + UPPER[1]) / 2, "01/lane3": (UPPER[1] + UPPER[2]) / 2,
                  "01/lane5": (LOWER[0] + LOWER[1]) / 2, "01/lane6": (LOWER[1] + LOWER[2]) / 2}
    x_min = 5.0  # vehicle 1's first box corner
    x_max = 400.0 + 4.6  # vehicle 3's first box corner plus its length
    for lane_id, y in expected_y.items():
        pts = lanes[lane_id]
        np.testing.assert_allclose(pts[:, 1], -y)
        upper = lane_id in ("01/lane2", "01/lane3")
        np.testing.assert_allclose(pts[:, 0], [x_max, x_min] if upper else [x_min, x_max])


def test_split_by_recording_number():
    assert [highd.split_of_recording(n) for n in range(1, 13)] == (
        ["train"] * 7 + ["val"] + ["test"] * 2 + ["train"] * 2)
    counts = [highd.split_of_recording(n) for n in range(1, 61)]
    assert (counts.count("train"), counts.count("val"), counts.count("test")) == (42, 6, 12)
    recordings = {}
    for split in ("train", "val", "test"):
        recordings[split] = {s.target_ids[0].split("/")[0]
                             for s in highd.load_scenes(FIXTURES, HIGHWAY, split)}
    assert recordings == {"train": {"01"}, "val": {"08"}, "test": {"09"}}
    everything = list(highd.load_scenes(FIXTURES, HIGHWAY))
    assert len({s.scene_id for s in everything}) == len(everything)


def test_a_single_recording_falls_back_to_vehicle_id_blocks(tmp_path):
    tracks = copy_recording(tmp_path, 8)  # recording 08 alone would be val only
    targets = {sp: {s.target_ids[0] for s in highd.load_scenes(tmp_path, HIGHWAY, sp)}
               for sp in ("train", "val", "test")}
    assert targets == {"train": {"08/1", "08/2", "08/3"}, "val": set(), "test": {"08/4"}}
    all_targets = {s.target_ids[0] for s in highd.load_scenes(tracks, HIGHWAY)}
    assert all_targets == targets["train"] | targets["test"]


def test_build_sample_is_finite_and_sees_lanes():
    scene = next(iter(highd.load_scenes(FIXTURES / "08_tracks.csv", HIGHWAY)))
    sample = build_sample(scene, scene.target_ids[0], HIGHWAY)
    for arr in (sample.hist, sample.fut, sample.lanes, sample.agent_size):
        assert np.isfinite(arr).all()
    assert sample.hist_mask[0].all() and sample.fut_mask.all() and sample.lane_mask.any()


@pytest.mark.parametrize("missing", ["tracksMeta", "recordingMeta"])
def test_missing_companion_file(tmp_path, missing):
    tracks = copy_recording(tmp_path)
    (tmp_path / f"01_{missing}.csv").unlink()
    with pytest.raises(ValueError, match=rf"highD: missing file .*01_{missing}.csv"):
        list(highd.load_scenes(tracks, HIGHWAY))


def test_truncated_tracks_mid_line_and_between_rows(tmp_path):
    tracks = copy_recording(tmp_path)
    text = tracks.read_text()
    cut = text[: text.index("\n", len(text) // 2) + 20]
    tracks.write_text(cut)
    with pytest.raises(ValueError, match=rf"01_tracks.csv:{cut.count(chr(10)) + 1}: expected 25 "
                                         "fields, got"):
        highd.read_recording(tracks, HIGHWAY)
    lines = text.splitlines(keepends=True)
    tracks.write_text("".join(lines[:-10]))
    with pytest.raises(ValueError, match=r"vehicle 4 has 240 rows but 01_tracksMeta.csv line 5 "
                                         r"says numFrames=250"):
        highd.read_recording(tracks, HIGHWAY)


def test_corrupt_values_and_unknown_ids_name_file_and_line(tmp_path):
    tracks = copy_recording(tmp_path)
    header = tracks.read_text().splitlines()[0]
    edit_lines(tracks, lambda ls: ls[:3] + [set_column(ls[3], header, "x", "n/a")] + ls[4:])
    with pytest.raises(ValueError, match=r"01_tracks.csv:4: column 'x': 'n/a' is not a number"):
        highd.read_recording(tracks, HIGHWAY)
    tracks = copy_recording(tmp_path)
    edit_lines(tracks, lambda ls: ls[:3] + [set_column(ls[3], header, "x", "inf")] + ls[4:])
    with pytest.raises(ValueError, match=r"01_tracks.csv:4: column 'x': inf is not finite"):
        highd.read_recording(tracks, HIGHWAY)
    tracks = copy_recording(tmp_path)
    edit_lines(tracks, lambda ls: ls[:6] + [set_column(ls[6], header, "frame", "6.5")] + ls[7:])
    with pytest.raises(ValueError, match=r"01_tracks.csv:7: column 'frame': 6.5 is not an integer"):
        highd.read_recording(tracks, HIGHWAY)
    tracks = copy_recording(tmp_path)
    edit_lines(tracks, lambda ls: ls[:3] + [set_column(ls[3], header, "id", "77")] + ls[4:])
    with pytest.raises(ValueError, match=r"01_tracks.csv:4: track id 77 is not listed in "
                                         r"01_tracksMeta.csv"):
        highd.read_recording(tracks, HIGHWAY)
    copy_recording(tmp_path)
    meta = tmp_path / "01_tracksMeta.csv"
    meta_header = meta.read_text().splitlines()[0]
    edit_lines(meta, lambda ls: ls[:2] + [set_column(ls[2], meta_header, "drivingDirection", "3")]
               + ls[3:])
    with pytest.raises(ValueError, match=r"01_tracksMeta.csv:3: column 'drivingDirection': 3"):
        highd.read_recording(tracks, HIGHWAY)


def test_missing_column_and_bad_markings(tmp_path):
    tracks = copy_recording(tmp_path)
    edit_lines(tracks, lambda ls: [ls[0].replace("xVelocity", "xVel")] + ls[1:])
    with pytest.raises(ValueError, match=r"01_tracks.csv: missing column\(s\) xVelocity"):
        highd.read_recording(tracks, HIGHWAY)
    tracks = copy_recording(tmp_path)
    rec_meta = tmp_path / "01_recordingMeta.csv"
    edit_lines(rec_meta, lambda ls: [ls[0], ls[1].replace("8.51;12.59;16.43", "8.51")])
    with pytest.raises(ValueError, match=r"01_recordingMeta.csv:2: column 'upperLaneMarkings': "
                                         r"need at least 2"):
        highd.read_recording(tracks, HIGHWAY)
    with pytest.raises(ValueError, match="XX_tracks.csv"):
        highd.companion_paths(tmp_path / "01_tracksMeta.csv")
