import gzip
import importlib.util
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from model.config import PROFILES
from model.data import nuscenes as nu
from model.transforms import build_sample

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "nuscenes"
REPO = Path(__file__).resolve().parents[3]
URBAN = PROFILES["urban"]


def load_tool():
    """tools/nuscenes_convert.py (a script for the devkit's own venv; stdlib-only at import)."""
    path = REPO / "tools" / "nuscenes_convert.py"
    spec = importlib.util.spec_from_file_location("nuscenes_convert", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tool = load_tool()


# ----------------------------------------------------------------------------- reader


def test_reader_splits_map_to_challenge_files():
    def ids(split):
        return [s.scene_id for s in nu.load_scenes(FIXTURES, URBAN, split)]

    assert ids("train") == ["nuscenes/scene-0061/2.00/inst-car"]
    assert ids("test") == ["nuscenes/scene-0103/4.50/inst-bus",
                           "nuscenes/scene-0103/4.50/inst-bike"]
    assert ids("mini_val") == ids("test")
    assert ids(None) == ids("train") + ids("test")
    with pytest.warns(UserWarning, match="no converted challenge split for 'val'"):
        assert ids("val") == []
    with pytest.raises(FileNotFoundError, match="no train_val.jsonl"):
        ids("train_val")
    with pytest.raises(ValueError, match="split must be None"):
        ids("everything")


def test_tracks_resampled_onto_grid_with_causal_velocity():
    (scene,) = nu.load_scenes(FIXTURES, URBAN, "train")
    car = scene.agent("scene-0061/inst-car")
    # jittered keyframes (0.02, 0.51, 1.49, 3.02, 4.98 ...) snap to the 0.5 s slots of t_now = 2.0
    np.testing.assert_allclose(car.t, 0.5 * np.arange(17))
    recorded = json.loads((FIXTURES / "mini_train.jsonl").read_text())["agents"][0]["x"]
    np.testing.assert_allclose(car.x, recorded)  # each keyframe on its slot, values as recorded
    np.testing.assert_allclose(car.vx[1:], np.diff(recorded) / 0.5)  # backward differences
    assert car.vx[0] == pytest.approx(car.vx[1])  # no past: forward difference
    np.testing.assert_allclose(car.heading, 0.0)
    ped = scene.agent("scene-0061/inst-ped")
    assert ped.type == "pedestrian"
    np.testing.assert_allclose(ped.t, [1.0, 1.5, 2.0])
    np.testing.assert_allclose(ped.vy, 1.4)  # 0.7 m per keyframe
    s = build_sample(scene, scene.target_ids[0], URBAN)
    assert s.hist_mask[0].all() and s.fut_mask.all()
    np.testing.assert_allclose(s.fut[:, 0], np.asarray(recorded[5:]) - 120.0, atol=1e-4)
    assert s.hist_mask[1].sum() == 3  # the pedestrian: 1.0 .. 2.0 s of the 0 .. 2 s history


def test_gzip_intermediate_reads_the_same(tmp_path):
    shutil.copy(FIXTURES / "meta.json", tmp_path / "meta.json")
    with gzip.open(tmp_path / "mini_val.jsonl.gz", "wt") as f:
        f.write((FIXTURES / "mini_val.jsonl").read_text())
    def digest(scenes):
        return [(s.scene_id, [x.x.tolist() for x in s.agents]) for s in scenes]

    assert digest(nu.load_scenes(tmp_path, URBAN)) == digest(nu.load_scenes(FIXTURES, URBAN, "test"))


def rewrite(tmp_path: Path, mutate) -> Path:
    rec = json.loads((FIXTURES / "mini_train.jsonl").read_text())
    mutate(rec)
    shutil.copy(FIXTURES / "meta.json", tmp_path / "meta.json")
    path = tmp_path / "mini_train.jsonl"
    path.write_text("\n" + json.dumps(rec) + "\n")  # record on line 2
    return tmp_path


@pytest.mark.parametrize("mutate, message", [
    (lambda r: r["agents"][0].pop("x"), r"mini_train\.jsonl:2: field 'agents\[0\]\.x': missing"),
    (lambda r: r["agents"][1]["y"].pop(), r":2: field 'agents\[1\]\.y': has 2 values, t has 3"),
    (lambda r: r["agents"][0]["t"].reverse(), r":2: field 'agents\[0\]\.t': times must be"),
    (lambda r: r["agents"][0].update(type="truck"), r":2: field 'agents\[0\]\.type': 'truck'"),
    (lambda r: r.update(targets=["ghost"]), r":2: field 'targets': target 'ghost' is not among"),
    (lambda r: r["lanes"][0].update(points=[[1, 2, 3]]), r":2: field 'lanes\[0\]\.points'"),
    (lambda r: r.pop("t_now"), r":2: field 't_now': missing"),
    (lambda r: r["agents"][0]["x"].__setitem__(0, None), r"'agents\[0\]\.x': holds a non-finite"),
])
def test_bad_records_name_file_line_and_field(tmp_path, mutate, message):
    root = rewrite(tmp_path, mutate)
    with pytest.raises(ValueError, match=message):
        list(nu.load_scenes(root, URBAN, "train"))


def test_corrupt_line_and_meta(tmp_path):
    shutil.copy(FIXTURES / "meta.json", tmp_path / "meta.json")
    (tmp_path / "mini_train.jsonl").write_text((FIXTURES / "mini_train.jsonl").read_text()[:300])
    with pytest.raises(ValueError, match=r"mini_train\.jsonl:1: corrupt JSON line"):
        list(nu.load_scenes(tmp_path, URBAN, "train"))
    (tmp_path / "meta.json").write_text(json.dumps({"format": "other/2"}))
    with pytest.raises(ValueError, match="field 'format' must be 'saml-nuscenes/1'"):
        list(nu.load_scenes(tmp_path, URBAN))
    (tmp_path / "meta.json").unlink()
    with pytest.raises(FileNotFoundError, match="no meta.json"):
        list(nu.load_scenes(tmp_path, URBAN))


def test_truncated_gzip_names_the_file(tmp_path):
    shutil.copy(FIXTURES / "meta.json", tmp_path / "meta.json")
    data = gzip.compress((FIXTURES / "mini_train.jsonl").read_bytes())
    (tmp_path / "mini_train.jsonl.gz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"mini_train\.jsonl\.gz: cannot read"):
        list(nu.load_scenes(tmp_path, URBAN, "train"))


# ----------------------------------------------------------------------------- converter


def test_quaternion_yaw_and_categories():
    assert tool.quaternion_yaw([1, 0, 0, 0]) == pytest.approx(0.0)
    quarter = [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]
    assert tool.quaternion_yaw(quarter) == pytest.approx(math.pi / 2)
    assert tool.quaternion_yaw([math.cos(-1.5), 0, 0, math.sin(-1.5)]) == pytest.approx(-3.0)
    assert tool.category_type("vehicle.car") == "vehicle"
    assert tool.category_type("vehicle.motorcycle") == "vehicle"
    assert tool.category_type("vehicle.bicycle") == "cyclist"
    assert tool.category_type("human.pedestrian.adult") == "pedestrian"
    assert tool.category_type("movable_object.barrier") == "unknown"
    assert tool.challenge_targets(["i1_s1", "i2_s2", "i3_s1"]) == {"s1": ["i1", "i3"], "s2": ["i2"]}
    with pytest.raises(ValueError, match="not <instance_token>_<sample_token>"):
        tool.challenge_targets(["nounderscore"])


def fake_tables():
    """A devkit-shaped database: one scene, 13 keyframes at 0.5 s (timestamps in us), a car
    annotated at every keyframe (x = 10 t) and a pedestrian at keyframes 2..5."""
    yaw = 0.3
    q = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    db = {"scene": {"sc": {"name": "scene-0001", "first_sample_token": "k0", "log_token": "log"}},
          "log": {"log": {"location": "boston-seaport"}}, "sample": {}, "sample_annotation": {}}
    n = 20
    for k in range(n):
        db["sample"][f"k{k}"] = {"timestamp": 1_000_000 + 500_000 * k, "scene_token": "sc",
                                 "anns": []}

    def annotate(inst, cat, size, ks, pos):
        for j, k in enumerate(ks):
            tok = f"{inst}-{k}"
            db["sample_annotation"][tok] = {
                "token": tok, "sample_token": f"k{k}", "instance_token": inst, "category_name": cat,
                "translation": [*pos(0.5 * k), 0.0], "size": size, "rotation": q,
                "prev": f"{inst}-{ks[j - 1]}" if j > 0 else "",
                "next": f"{inst}-{ks[j + 1]}" if j + 1 < len(ks) else ""}
            db["sample"][f"k{k}"]["anns"].append(tok)

    annotate("car", "vehicle.car", [1.9, 4.6, 1.5], list(range(n)), lambda t: (10.0 * t, 2.0))
    annotate("ped", "human.pedestrian.adult", [0.6, 0.7, 1.8], [2, 3, 4, 5], lambda t: (5.0, t))
    return db, (lambda table, token: db[table][token])


def test_sample_record_walks_history_and_future():
    db, get = fake_tables()
    seen = []

    def lanes_near(map_name, points):
        seen.append((map_name, points))
        return [{"id": "lane-1", "points": [[0.0, 2.0], [100.0, 2.0]]}]

    rec = tool.sample_record(get, "k5", ["car"], history_s=2.0, future_s=6.0, lanes_near=lanes_near)
    assert rec["scene"] == "scene-0001" and rec["map"] == "boston-seaport"
    assert rec["t_now"] == pytest.approx(2.5) and rec["targets"] == ["car"]
    car, ped = rec["agents"]
    np.testing.assert_allclose(car["t"], 0.5 * np.arange(1, 18))  # 2 s back, 6 s ahead
    np.testing.assert_allclose(car["x"], 10.0 * np.asarray(car["t"]))
    np.testing.assert_allclose(car["heading"], 0.3)
    assert (car["length"], car["width"], car["type"]) == (4.6, 1.9, "vehicle")
    np.testing.assert_allclose(ped["t"], [1.0, 1.5, 2.0, 2.5])  # neighbours: no future
    assert ped["type"] == "pedestrian"
    assert seen == [("boston-seaport", [(25.0, 2.0)])]
    with pytest.raises(ValueError, match="not annotated"):
        tool.sample_record(get, "k10", ["ped"], 2.0, 6.0, lanes_near)


def test_converter_output_is_read_by_the_reader(tmp_path):
    _, get = fake_tables()
    lanes = lambda m, p: [{"id": "lane-1", "points": [[0.0, 2.0], [100.0, 2.0]]}]  # noqa: E731
    recs = [tool.sample_record(get, "k5", ["car"], 2.0, 6.0, lanes)]
    assert tool.write_jsonl(recs, tmp_path / "train.jsonl.gz") == 1
    first = (tmp_path / "train.jsonl.gz").read_bytes()
    tool.write_jsonl(recs, tmp_path / "train.jsonl.gz")
    assert (tmp_path / "train.jsonl.gz").read_bytes() == first  # deterministic
    (tmp_path / "meta.json").write_text(json.dumps({"format": tool.FORMAT}))
    (scene,) = nu.load_scenes(tmp_path, URBAN, "train")
    assert scene.scene_id == "nuscenes/scene-0001/2.50/car"
    s = build_sample(scene, scene.target_ids[0], URBAN)
    assert s.hist_mask[0].all() and s.fut_mask.all()
    # the frame follows the annotated yaw (0.3 rad) while the car moves along +x
    assert s.theta == pytest.approx(0.3)
    step = 5.0 * np.arange(1, 13)
    np.testing.assert_allclose(s.fut[:, 0], step * math.cos(0.3), atol=1e-4)
    np.testing.assert_allclose(s.fut[:, 1], -step * math.sin(0.3), atol=1e-4)


def test_tool_imports_no_project_or_devkit_module():
    text = (REPO / "tools" / "nuscenes_convert.py").read_text()
    top = [ln for ln in text.splitlines() if ln.startswith(("import ", "from "))]
    assert not [ln for ln in top if "model" in ln or "nuscenes" in ln or "numpy" in ln], top


def test_devkit_conversion_of_mini(tmp_path):
    pytest.importorskip("nuscenes")
    root = os.environ.get("NUSCENES_DATAROOT")
    if not root or not Path(root, "v1.0-mini").is_dir():
        pytest.skip("set NUSCENES_DATAROOT to a nuScenes root holding v1.0-mini")
    meta = tool.convert(root, "v1.0-mini", tmp_path, 2.0, 6.0, 60.0, 1.0, limit=3)
    assert meta["splits"]["mini_train"]["lines"] == 3
    scenes = list(nu.load_scenes(tmp_path, URBAN, "train"))
    assert len(scenes) >= 3 and all(s.lanes for s in scenes)
