import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from model.config import PROFILES
from model.data import convert as cv
from model.data import sources
from model.data.shards import ShardDataset

FIXTURES = Path(__file__).resolve().parent / "fixtures"
CR_FILE = FIXTURES / "commonroad" / "USA_US101-3_1_T-1.xml"
HIGHWAY, URBAN = PROFILES["highway"], PROFILES["urban"]


@pytest.fixture()
def commonroad_groups(tmp_path: Path) -> Path:
    """The CommonRoad fixture as groups 3 (train), 13 (val) and 15 (test)."""
    folder = tmp_path / "commonroad"
    folder.mkdir()
    for g in (3, 13, 15):
        text = CR_FILE.read_text().replace("USA_US101-3_1_T-1", f"USA_US101-{g}_1_T-1")
        (folder / f"USA_US101-{g}_1_T-1.xml").write_text(text)
    return folder


def rows_by_target(ds: ShardDataset) -> dict[str, object]:
    return {ds[i].target_id: ds[i] for i in range(len(ds))}


def rows_by_window(ds: ShardDataset) -> dict[tuple[str, float], object]:
    return {(ds[i].target_id, round(ds[i].t_now, 2)): ds[i] for i in range(len(ds))}


def test_convert_commonroad_writes_three_shard_sets_with_labels(commonroad_groups, tmp_path):
    out = tmp_path / "shards"
    counts = cv.convert("commonroad", commonroad_groups, HIGHWAY, out, progress=False)
    # 0-8 s per file, >= 1 s history + 5 s future at a 1 s stride: t_now 1, 2, 3 x 2 targets
    assert counts == {"train": 6, "val": 6, "test": 6}
    for split, group in (("train", 3), ("val", 13), ("test", 15)):
        manifest = json.loads((out / split / "manifest.json").read_text())
        assert manifest["profile"] == "highway" and manifest["source"] == "commonroad"
        assert manifest["split"] == split and manifest["num_samples"] == 6
        assert manifest["profile_config"]["dt"] == 0.2
        ds = ShardDataset(out / split, verify=True)
        rows = rows_by_window(ds)
        car_id, truck_id = f"USA_US101-{group}/100", f"USA_US101-{group}/101"
        assert sorted(rows) == [(a, t) for a in (car_id, truck_id) for t in (1.0, 2.0, 3.0)]
        for t_now in (1.0, 2.0, 3.0):  # every window holds the braking (3.5-5 s) and the
            car, truck = rows[car_id, t_now], rows[truck_id, t_now]  # lane change (3-6 s)
            # car 100 brakes at -6 m/s^2; truck 101 changes lane by 3.5 m; neither stops
            assert car.labels == {"hard_brake": 1, "lane_change": 0, "stop_and_go": 0}
            assert truck.labels == {"hard_brake": 0, "lane_change": 1, "stop_and_go": 0}
            assert car.hist.shape == (1 + HIGHWAY.max_agents, HIGHWAY.history_steps, 6)
            assert car.fut_mask.all()
        car = rows[car_id, 1.0]
        np.testing.assert_allclose(car.fut[:, 0][:3], [4.0, 8.0, 12.0], atol=1e-3)  # 20 m/s
        np.testing.assert_array_equal(car.hist_mask[0], [False] * 9 + [True] * 6)  # 0-1 s seen
    # the shard folders are what sources.open_dataset reads back
    ds = sources.open_dataset(f"commonroad:{out}", "highway", split="test")
    assert len(ds) == 6


def test_convert_is_deterministic_and_refuses_to_overwrite(commonroad_groups, tmp_path):
    out = tmp_path / "shards"
    cv.convert("commonroad", commonroad_groups, HIGHWAY, out, progress=False)
    first = (out / "train" / "shard-00000.npz").read_bytes()
    with pytest.raises(FileExistsError, match="already holds shards"):
        cv.convert("commonroad", commonroad_groups, HIGHWAY, out, progress=False)
    cv.convert("commonroad", commonroad_groups, HIGHWAY, out, progress=False, overwrite=True)
    assert (out / "train" / "shard-00000.npz").read_bytes() == first


def test_convert_accepts_group_queries_and_profile_names(commonroad_groups, tmp_path):
    counts = cv.convert("commonroad", f"{commonroad_groups}?train=3,13&test=15", "highway",
                        tmp_path / "o", progress=False)
    assert counts == {"train": 12, "val": 6, "test": 6}  # 13 is in train and (by default) val


def test_convert_av2_by_official_folders(tmp_path):
    counts = cv.convert("av2", FIXTURES / "av2", URBAN, tmp_path / "av2", progress=False)
    assert counts == {"train": 2, "val": 2, "test": 0}
    ds = ShardDataset(tmp_path / "av2" / "val")
    rows = rows_by_target(ds)
    focal = rows["0f0e0d0c-0000-4000-8000-00000000000a/1001"]  # 10 m/s along its lane
    assert focal.labels == {"hard_brake": 0, "lane_change": 0, "stop_and_go": 0}
    ped = rows["0f0e0d0c-0000-4000-8000-00000000000a/1002"]  # walks across that lane
    assert ped.labels["lane_change"] == 1
    assert ShardDataset(tmp_path / "av2" / "test").num_total == 0


def test_convert_nuscenes_intermediate(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # mini has no train_val split: 'val' is empty
        counts = cv.convert("nuscenes", FIXTURES / "nuscenes", URBAN, tmp_path / "nu",
                            progress=False)
    assert counts == {"train": 1, "val": 0, "test": 2}


def test_progress_bar_names_source_and_split(commonroad_groups, tmp_path, capsys):
    cv.convert("commonroad", commonroad_groups, HIGHWAY, tmp_path / "o", splits=["val"])
    err = capsys.readouterr().err
    assert "commonroad val" in err and "6scene" in err.replace(" ", "")


def test_bad_source_and_split_fail_before_writing(tmp_path):
    with pytest.raises(ValueError, match="unknown source 'kitti'"):
        cv.convert("kitti", tmp_path, HIGHWAY, tmp_path / "o")
    with pytest.raises(ValueError, match="splits must be among"):
        cv.convert("commonroad", tmp_path, HIGHWAY, tmp_path / "o", splits=["dev"])
    assert not (tmp_path / "o").exists()


def test_loader_registry_matches_sources():
    assert {k: v for k, v in sources.SOURCES.items() if k != "sim"} == cv.LOADERS


def test_cli_entry(commonroad_groups, tmp_path, capsys):
    rc = cv.main(["commonroad", str(commonroad_groups), "--profile", "highway", "--out",
                  str(tmp_path / "cli"), "--no-progress"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out) == {"train": 6, "val": 6, "test": 6}
