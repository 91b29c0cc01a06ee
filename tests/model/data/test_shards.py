import dataclasses
import hashlib

import numpy as np
import pytest
import torch

from model.config import get_profile
from model.data.shards import ShardDataset, ShardWriter
from model.data.sources import open_dataset, parse_spec
from model.data.stats import dataset_stats
from model.transforms import build_sample, collate
from tests.model.test_transforms import make_scene

HW = get_profile("highway")


def write_set(out, n=10, shard_size=4):
    s = build_sample(make_scene(), "t", HW)
    w = ShardWriter(out, "highway", "test", shard_size=shard_size, meta={"seed": 1})
    for i in range(n):
        w.add(dataclasses.replace(s, target_id=f"t{i}"), {"split": i % 3, "hard_brake": int(i == 0)})
    return w.close()


def digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_round_trip_lazy_and_deterministic(tmp_path):
    m = write_set(tmp_path / "a")
    write_set(tmp_path / "b")
    assert m["num_samples"] == 10 and len(m["shards"]) == 3
    assert digest(tmp_path / "a") == digest(tmp_path / "b")
    ds = ShardDataset(tmp_path / "a", verify=True)
    assert len(ds) == 10
    item = ds[9]
    assert item.target_id == "t9" and item.labels["split"] == 0
    np.testing.assert_array_equal(item.hist, build_sample(make_scene(), "t", HW).hist)
    assert len(ds._cache) <= 2


def test_split_selection_and_profile_check(tmp_path):
    write_set(tmp_path / "a")
    test = open_dataset(f"sim:{tmp_path / 'a'}", "highway", "test")
    assert [test[i].target_id for i in range(len(test))] == ["t2", "t5", "t8"]
    with pytest.raises(ValueError, match="profile"):
        open_dataset(f"sim:{tmp_path / 'a'}", "urban")


def test_corrupt_shard_is_named(tmp_path):
    write_set(tmp_path / "a")
    (tmp_path / "a" / "shard-00001.npz").write_bytes(b"garbage")
    ds = ShardDataset(tmp_path / "a")
    with pytest.raises(ValueError, match="shard-00001.npz"):
        ds[5]
    with pytest.raises(ValueError, match="sha256"):
        ShardDataset(tmp_path / "a", verify=True)[5]


def test_parse_spec_errors():
    with pytest.raises(ValueError, match="SOURCE:PATH"):
        parse_spec("nocolon")
    with pytest.raises(ValueError, match="unknown data source"):
        parse_spec("kitti:/x")


def test_stats_on_constant_velocity_windows(tmp_path):
    write_set(tmp_path / "a")
    st = dataset_stats(open_dataset(f"sim:{tmp_path / 'a'}"), HW.dt)
    assert st["windows"] == 10 and st["agents"] == 10
    assert st["frac_hard_brake"] == 0 and st["frac_lane_change"] == 0
    assert st["speed_mps"]["p50"] == pytest.approx(20.0, abs=0.01)
    assert st["labels"]["hard_brake"] == pytest.approx(0.1)


def test_a_batch_read_at_once_equals_its_rows_read_one_by_one(tmp_path):
    s = build_sample(make_scene(), "t", HW)
    w = ShardWriter(tmp_path / "a", "highway", "test", shard_size=4)
    for i in range(11):  # rows that differ, over three shards
        w.add(dataclasses.replace(s, hist=s.hist + i, theta=0.1 * i, t_now=float(i), target_id=f"t{i}"),
              {"split": i % 2})
    w.close()
    ds = ShardDataset(tmp_path / "a", indices=[0, 2, 3, 5, 8, 9, 10])
    items = [6, 0, 3, 1, 5, 4]  # across the shards, out of order
    block, rows = collate(ds.__getitems__(items)), collate([ds[i] for i in items])
    for name, value in vars(rows).items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(getattr(block, name), value) and getattr(block, name).dtype == value.dtype, name
        else:
            assert getattr(block, name) == value, name
    assert block.target_ids == ["t10", "t0", "t5", "t2", "t9", "t8"]
