import random
import shutil
from pathlib import Path

import numpy as np
import pytest

from model.config import PROFILES
from model.data import ethucy
from model.transforms import build_sample

ROOT = Path(__file__).resolve().parent / "fixtures" / "ethucy"
ETH_TEST = ROOT / "eth" / "test" / "biwi_eth.txt"
ZARA_TEST = ROOT / "zara1" / "test" / "crowds_zara01.txt"
PED = PROFILES["pedestrian"]  # dt 0.4, 8 history frames (current included), 12 future


def digest(scenes) -> list:
    return [(s.scene_id, s.target_ids, s.t_now,
             sorted((a.id, a.t.tolist(), a.x.tolist(), a.y.tolist()) for a in s.agents))
            for s in scenes]


def brute_force_windows(path: Path) -> set[tuple[int, int]]:
    """(first frame of the window, ped id) of every pedestrian present in all 20 frames, with a
    one-frame stride - the benchmark definition, computed straight from the text."""
    rows = np.loadtxt(path)
    present = {(int(f), int(p)) for f, p, _, _ in rows}
    frames = sorted({f for f, _ in present})
    out = set()
    for f0 in range(frames[0], frames[-1] + 1, 10):
        for pid in {p for _, p in present}:
            if all((f0 + 10 * k, pid) in present for k in range(20)):
                out.add((f0, pid))
    return out


def test_present_in_all_20_frames_matches_the_benchmark_definition():
    scenes = list(ethucy.load_scenes(ETH_TEST, PED, stride_s=0.4))
    got = {(round((s.t_now - 2.8) / 0.04), int(s.target_ids[0].split("/")[1])) for s in scenes}
    assert got == brute_force_windows(ETH_TEST)
    # peds 1, 2: all 60 frames; 3: 50 frames; 5: 30 + 29 frames either side of its gap
    assert len(got) == 41 + 41 + 31 + (11 + 10)
    for s in scenes:
        for a in s.agents:
            assert len(a) == 20
            np.testing.assert_allclose(np.diff(a.t), 0.4, atol=1e-9)
        assert all(a.type == "pedestrian" for a in s.agents) and s.lanes == []
    assert not any(a.id == "biwi_eth/4" for s in scenes for a in s.agents)  # only 18 frames


def test_partial_and_gappy_pedestrians_are_not_neighbours():
    scenes = list(ethucy.load_scenes(ETH_TEST, PED, stride_s=0.4))
    # pedestrian 5 misses annotation 30 (frame 1080): no window covering it holds pedestrian 5
    covering = [s for s in scenes if s.t_now - 2.8 <= 1080 * 0.04 <= s.t_now + 4.8]
    assert covering
    assert all("biwi_eth/5" not in {a.id for a in s.agents} for s in covering)
    assert all({a.id for a in s.agents} >= {"biwi_eth/1", "biwi_eth/2"} for s in covering)


def test_times_from_frame_numbers():
    first = next(iter(ethucy.load_scenes(ETH_TEST, PED)))
    assert first.t_now == pytest.approx(780 * 0.04 + 7 * 0.4)  # 34.0 s
    assert first.scene_id == "ethucy/biwi_eth/34.00/1"
    target = first.agent("biwi_eth/1")
    np.testing.assert_allclose(target.x[:3], [0.0, 0.48, 0.96])  # 1.2 m/s
    coarse = PED.__class__(**{**PED.to_dict(), "dt": 0.8, "history_steps": 4, "future_steps": 6})
    s = next(iter(ethucy.load_scenes(ETH_TEST, coarse)))
    np.testing.assert_allclose(np.diff(s.agent("biwi_eth/1").t), 0.8)
    bad = PED.__class__(**{**PED.to_dict(), "dt": 0.5})
    with pytest.raises(ValueError, match="not a multiple of the ETH/UCY annotation step"):
        list(ethucy.load_scenes(ETH_TEST, bad))


def test_shuffled_lines_and_spaces_or_tabs_give_identical_scenes(tmp_path):
    lines = ETH_TEST.read_text().splitlines(keepends=True)
    random.Random(3).shuffle(lines)
    shuffled = tmp_path / "biwi_eth.txt"
    shuffled.write_text("".join(line.replace("\t", "   ") for line in lines))
    assert digest(ethucy.load_scenes(shuffled, PED)) == digest(ethucy.load_scenes(ETH_TEST, PED))


def test_scene_folder_selects_its_split_subfolders():
    files = {sp: [f.name for f in ethucy.files_for(ROOT / "eth", sp)]
             for sp in ("train", "val", "test")}
    assert files == {"train": ["biwi_hotel_train.txt", "crowds_zara01_train.txt"],
                     "val": ["biwi_hotel_val.txt", "crowds_zara01_val.txt"],
                     "test": ["biwi_eth.txt"]}
    everything = [f.name for f in ethucy.files_for(ROOT / "eth", None)]
    assert sorted(everything) == sorted(sum(files.values(), []))
    test_targets = {s.target_ids[0].split("/")[0] for s in ethucy.load_scenes(ROOT / "eth", PED,
                                                                               "test")}
    train_targets = {s.target_ids[0].split("/")[0] for s in ethucy.load_scenes(ROOT / "eth", PED,
                                                                                "train")}
    assert test_targets == {"biwi_eth"} and train_targets == {"biwi_hotel_train",
                                                              "crowds_zara01_train"}


def test_root_reads_each_same_named_file_once():
    train = [f.name for f in ethucy.files_for(ROOT, "train")]
    assert train == ["biwi_eth_train.txt", "biwi_hotel_train.txt", "crowds_zara01_train.txt"]
    assert [f.name for f in ethucy.files_for(ROOT, None)] == [
        "biwi_eth.txt", "biwi_hotel.txt", "crowds_zara01.txt"]
    scenes = list(ethucy.load_scenes(ROOT, PED, "val"))
    assert len({s.scene_id for s in scenes}) == len(scenes)


def test_layout_errors(tmp_path):
    shutil.copytree(ROOT, tmp_path / "root")
    changed = tmp_path / "root" / "zara1" / "train" / "biwi_hotel_train.txt"
    changed.write_text(changed.read_text().replace("0.0\t1.0\t", "0.0\t9.0\t", 1))
    with pytest.raises(ValueError, match="biwi_hotel_train.txt: differs from the same-named"):
        ethucy.files_for(tmp_path / "root", "train")
    with pytest.raises(ValueError, match="needs a scene folder or the root"):
        ethucy.files_for(ETH_TEST, "train")
    with pytest.raises(ValueError, match="is a plain folder"):
        ethucy.files_for(ROOT / "eth" / "test", "test")
    with pytest.raises(ValueError, match="does not exist"):
        ethucy.files_for(tmp_path / "missing", None)
    with pytest.raises(ValueError, match="split must be None or one of"):
        ethucy.files_for(ROOT, "dev")


def test_build_sample_is_finite():
    scene = next(iter(ethucy.load_scenes(ZARA_TEST, PED)))
    sample = build_sample(scene, scene.target_ids[0], PED)
    assert np.isfinite(sample.hist).all() and np.isfinite(sample.fut).all()
    assert sample.hist_mask[: len(scene.agents)].all() and sample.fut_mask.all()
    assert not sample.lane_mask.any()


@pytest.mark.parametrize("bad_line, message", [
    ("780.0\t1.0\t8.46\n", r":{line}: expected 4 fields"),
    ("780.0\t1.0\tabc\t3.59\n", r":{line}: field 'x': 'abc' is not a number"),
    ("780.0\t1.5\t8.46\t3.59\n", r":{line}: field 'ped_id': 1.5 is not an integer"),
    ("785.0\t9.0\t8.46\t3.59\n", r":{line}: frame 785 is off the 10-frame"),
    ("790.0\t1.0\t8.46\t3.59\n", r":{line}: pedestrian 1 already has a row in frame 790 at line"),
    ("800.0\t7.0\tnan\t3.59\n", r":{line}: field 'x': 'nan' is not finite"),
])
def test_corrupt_lines_name_file_and_line(tmp_path, bad_line, message):
    lines = ETH_TEST.read_text().splitlines(keepends=True)
    lines.insert(40, bad_line)
    bad = tmp_path / "biwi_eth.txt"
    bad.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"biwi_eth.txt" + message.format(line=41)):
        list(ethucy.load_scenes(bad, PED))


def test_truncated_and_empty_files(tmp_path):
    text = ETH_TEST.read_text()
    bad = tmp_path / "biwi_eth.txt"
    cut = text[: text.index("\n", len(text) // 2) + 9]  # inside the next line's ped id
    bad.write_text(cut)
    line = cut.count("\n") + 1
    with pytest.raises(ValueError, match=rf"biwi_eth.txt:{line}: expected 4 fields"):
        ethucy.read_rows(bad)
    bad.write_text("\n")
    with pytest.raises(ValueError, match="biwi_eth.txt: no rows"):
        ethucy.read_rows(bad)
