import json
import math
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from model.config import PROFILES
from model.data import av2
from model.transforms import build_sample

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "av2"
VAL_ID = "0f0e0d0c-0000-4000-8000-00000000000a"
VAL_DIR = FIXTURES / "val" / VAL_ID
PARQUET = VAL_DIR / f"scenario_{VAL_ID}.parquet"
MAP = VAL_DIR / f"log_map_archive_{VAL_ID}.json"
REPO = Path(__file__).resolve().parents[3]
REAL = REPO.parent / "shared" / "data" / "av2-sample"
URBAN, HIGHWAY = PROFILES["urban"], PROFILES["highway"]


def copy_scenario(tmp_path: Path) -> Path:
    dst = tmp_path / VAL_ID
    shutil.copytree(VAL_DIR, dst)
    return dst


def test_one_scene_per_focal_and_scored_target_at_the_current_time():
    scenes = list(av2.load_scenes(VAL_DIR, URBAN))
    assert [s.scene_id for s in scenes] == [f"av2/{VAL_ID}/4.90/1001", f"av2/{VAL_ID}/4.90/1002"]
    focal = scenes[0]
    assert focal.target_ids == [f"{VAL_ID}/1001"] and focal.labels == {"focal": 1}
    assert focal.t_now == pytest.approx(4.9)
    # 1005 (a scored cyclist) appears only after the current time: neither target nor agent
    assert sorted(a.id.split("/")[1] for a in focal.agents) == ["1001", "1002", "1003", "1004"]
    types = {a.id.split("/")[1]: a.type for a in focal.agents}
    assert types == {"1001": "vehicle", "1002": "pedestrian", "1003": "vehicle", "1004": "unknown"}


def test_tracks_resampled_to_profile_grid_around_current_time():
    focal = next(av2.load_scenes(VAL_DIR, URBAN))
    car = focal.agent(f"{VAL_ID}/1001")
    np.testing.assert_allclose(car.t, 2.9 + 0.5 * np.arange(17))  # 2 s history, 6 s future
    np.testing.assert_allclose(car.x, 10.0 * car.t)
    np.testing.assert_allclose(car.vx, 10.0)
    ped = focal.agent(f"{VAL_ID}/1002")
    np.testing.assert_allclose(ped.heading, math.pi / 2)  # recorded heading kept
    frag = focal.agent(f"{VAL_ID}/1003")  # steps 20..60 -> grid 2.9 ... 5.9
    np.testing.assert_allclose(frag.t, [2.9, 3.4, 3.9, 4.4, 4.9, 5.4, 5.9])

    hw = next(av2.load_scenes(VAL_DIR, HIGHWAY))
    car = hw.agent(f"{VAL_ID}/1001")
    np.testing.assert_allclose(np.diff(car.t), 0.2)
    assert car.t[0] == pytest.approx(4.9 - 2.8) and car.t[-1] == pytest.approx(9.9)


def test_sample_of_the_focal_track():
    focal = next(av2.load_scenes(VAL_DIR, URBAN))
    s = build_sample(focal, focal.target_ids[0], URBAN)
    assert s.hist_mask[0].all() and s.fut_mask.all()
    np.testing.assert_allclose(s.hist[0, :, 0], [-20, -15, -10, -5, 0], atol=1e-5)
    np.testing.assert_allclose(s.fut[:, 0], 5.0 * np.arange(1, 13), atol=1e-5)
    assert s.lane_mask.any(axis=1).sum() >= 2


def test_centerline_is_midpoint_of_boundaries():
    lanes = {lane.id: lane.points for lane in av2.read_map_lanes(MAP)}
    assert set(lanes) == {"201", "202"}
    straight = lanes["201"]
    np.testing.assert_allclose(straight[:, 1], 0.0, atol=1e-9)
    assert straight[0, 0] == pytest.approx(-50) and straight[-1, 0] == pytest.approx(100)
    turn = lanes["202"]  # bounds of radius 18.25 (16 points) and 21.75 (12 points)
    np.testing.assert_allclose(np.hypot(turn[:, 0] - 100, turn[:, 1] - 20), 20.0, atol=0.1)
    np.testing.assert_allclose(turn[0], [100, 0], atol=1e-6)
    np.testing.assert_allclose(turn[-1], [120, 20], atol=1e-6)


def test_split_from_official_folders():
    def ids(split):
        return sorted({s.scene_id.split("/")[1] for s in av2.load_scenes(FIXTURES, URBAN, split)})

    assert ids("val") == [VAL_ID]
    assert ids("train") == ["0f0e0d0c-0000-4000-8000-00000000000b"]
    assert ids("test") == []
    assert len(ids(None)) == 2
    with pytest.raises(ValueError, match="split must be one of"):
        ids("validation")


def test_folder_without_split_parent_is_read_for_every_split(tmp_path):
    folder = copy_scenario(tmp_path)
    for split in (None, "train", "test"):
        assert len(list(av2.load_scenes(folder, URBAN, split))) == 2


def test_test_split_scenarios_have_no_future(tmp_path):
    folder = tmp_path / "test" / VAL_ID
    folder.mkdir(parents=True)
    table = pq.read_table(PARQUET)
    table = table.filter(pc.less(table["timestep"], 50))
    pq.write_table(table, folder / PARQUET.name)
    shutil.copy(MAP, folder / MAP.name)
    (focal, _) = av2.load_scenes(tmp_path, URBAN, "test")
    assert focal.t_now == pytest.approx(4.9)
    s = build_sample(focal, focal.target_ids[0], URBAN)
    assert s.hist_mask[0].all() and not s.fut_mask.any()


# ----------------------------------------------------------------------------- errors


def write_table(folder: Path, table: pa.Table) -> Path:
    path = folder / PARQUET.name
    pq.write_table(table, path)
    return path


def test_missing_column_names_file_and_column(tmp_path):
    folder = copy_scenario(tmp_path)
    path = write_table(folder, pq.read_table(PARQUET).drop_columns(["heading"]))
    with pytest.raises(ValueError, match=r"scenario_.*\.parquet: column 'heading' missing"):
        av2.parse_scenario(path)


def test_nan_position_names_row_and_column(tmp_path):
    folder = copy_scenario(tmp_path)
    table = pq.read_table(PARQUET)
    x = table["position_x"].to_numpy().copy()
    x[7] = np.nan
    table = table.set_column(table.schema.get_field_index("position_x"), "position_x", pa.array(x))
    path = write_table(folder, table)
    with pytest.raises(ValueError, match=r"column 'position_x', row\(s\) 7: not finite"):
        av2.parse_scenario(path)


def test_duplicate_timestep_is_rejected(tmp_path):
    folder = copy_scenario(tmp_path)
    table = pq.read_table(PARQUET)
    path = write_table(folder, pa.concat_tables([table, table.slice(3, 1)]))
    with pytest.raises(ValueError, match="track '1001' has two rows at timestep 3"):
        av2.parse_scenario(path)


def test_unknown_object_type_is_rejected(tmp_path):
    folder = copy_scenario(tmp_path)
    table = pq.read_table(PARQUET)
    types = table["object_type"].to_pylist()
    types[0] = "spaceship"
    table = table.set_column(table.schema.get_field_index("object_type"), "object_type",
                             pa.array(types))
    with pytest.raises(ValueError, match=r"column 'object_type', row\(s\) 0: unknown type"):
        av2.parse_scenario(write_table(folder, table))


def test_corrupt_parquet_and_map_name_the_file(tmp_path):
    folder = copy_scenario(tmp_path)
    (folder / PARQUET.name).write_bytes(PARQUET.read_bytes()[:200])
    with pytest.raises(ValueError, match="not a readable parquet file"):
        av2.parse_scenario(folder / PARQUET.name)

    folder = copy_scenario(tmp_path / "b")
    text = MAP.read_text()
    (folder / MAP.name).write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match=r"log_map_archive_.*\.json:\d+: corrupt map JSON"):
        av2.parse_scenario(folder / PARQUET.name)

    folder = copy_scenario(tmp_path / "c")
    data = json.loads(MAP.read_text())
    del data["lane_segments"]["202"]["right_lane_boundary"]
    (folder / MAP.name).write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"lane_segments\[202\] has no 'right_lane_boundary'"):
        av2.parse_scenario(folder / PARQUET.name)

    folder = copy_scenario(tmp_path / "d")
    (folder / MAP.name).unlink()
    with pytest.raises(FileNotFoundError, match="no map log_map_archive_"):
        av2.parse_scenario(folder / PARQUET.name)


# ----------------------------------------------------------------------------- real data


@pytest.fixture(scope="module")
def real_scenes():
    if not REAL.is_dir():
        pytest.skip(f"{REAL} is absent")
    return list(av2.load_scenes(REAL, URBAN))


def test_real_scenario_has_focal_track_and_map(real_scenes):
    focal = real_scenes[0]
    assert focal.labels == {"focal": 1}
    focal_id = focal.target_ids[0].split("/")[1]
    assert focal_id == "138951"
    assert len(focal.lanes) > 50
    assert len(focal.agents) > 20
    s = build_sample(focal, focal.target_ids[0], URBAN)
    assert s.hist_mask[0].all() and s.fut_mask.all()
    assert s.lane_mask.any(axis=1).sum() > 20
    # this export also stores AV2's centerline: the midpoints agree with it
    (map_path,) = REAL.rglob("log_map_archive_*.json")
    stored = json.loads(map_path.read_text())["lane_segments"]
    lanes = {lane.id: lane.points for lane in focal.lanes}
    worst = 0.0
    for key, seg in stored.items():
        ref = np.array([[p["x"], p["y"]] for p in seg["centerline"]])
        dense = av2.resample_polyline(ref, 400)
        d = np.hypot(*(lanes[key][:, None, :] - dense[None]).transpose(2, 0, 1)).min(axis=1)
        worst = max(worst, float(d.max()))
    assert worst < 0.25
