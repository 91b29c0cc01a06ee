import numpy as np
import pytest

from model.config import PROFILES
from model.data.windows import (
    check_split, cut_windows, group_rows, scoped_agent_id, split_by_order, split_of_rank,
    stride_steps, trim_track, window_scene_id, window_times,
)
from model.scene import AgentTrack, Lane
from model.transforms import build_sample

HIGHWAY = PROFILES["highway"]  # dt 0.2, 15 history steps (2.8 s), 25 future (5.0 s)
PEDESTRIAN = PROFILES["pedestrian"]


def track(agent_id: str, t0: float, t1: float, y: float = 0.0, dt: float = 0.2,
          drop: tuple[float, ...] = ()) -> AgentTrack:
    t = np.round(np.arange(t0, t1 + 1e-9, dt), 6)
    t = t[~np.isin(t, np.round(drop, 6))]
    return AgentTrack(agent_id, "vehicle", t, 10.0 * t, np.full(t.shape, y))


def test_window_times_start_after_history_and_end_before_future():
    times = window_times(0.0, 20.0, HIGHWAY, 1.0)
    np.testing.assert_allclose(times, 2.8 + np.arange(13))
    assert times[-1] + HIGHWAY.future_seconds <= 20.0 + 1e-9
    assert window_times(0.0, 7.0, HIGHWAY, 1.0).shape == (0,)  # 7.8 s needed


def test_stride_is_rounded_to_whole_profile_steps():
    assert stride_steps(1.0, HIGHWAY) == 5
    assert stride_steps(1.0, PEDESTRIAN) == 2  # 2.5 steps -> 2 (0.8 s)
    assert stride_steps(0.01, PEDESTRIAN) == 1
    with pytest.raises(ValueError, match="stride_s"):
        stride_steps(0.0, HIGHWAY)


def test_only_fully_covered_agents_become_targets_one_per_scene():
    a = track("a", 0.0, 19.8)
    b = track("b", 2.0, 11.8, y=3.0)  # covers t_now 4.8, 5.8, 6.8 only
    scenes = list(cut_windows([a, b], [], HIGHWAY, 1.0, "src", "rec"))
    by_target = {}
    for s in scenes:
        assert len(s.target_ids) == 1
        by_target.setdefault(s.target_ids[0], []).append(round(s.t_now, 6))
    assert by_target["rec/a"] == pytest.approx(list(2.8 + np.arange(13)))
    assert by_target["rec/b"] == pytest.approx([4.8, 5.8, 6.8])
    s = next(s for s in scenes if s.target_ids == ["rec/b"])
    assert s.scene_id == "src/rec/4.80/b" == window_scene_id("src", "rec", 4.8, "b")
    assert s.source == "src"


def test_a_missing_sample_breaks_target_coverage():
    a = track("a", 0.0, 19.8, drop=(6.0,))
    t_nows = [s.t_now for s in cut_windows([a], [], HIGHWAY, 1.0, "src", "rec")]
    # windows [t_now - 2.8, t_now + 5] containing 6.0 are t_now in [1.0, 8.8]
    assert t_nows == pytest.approx([9.8, 10.8, 11.8, 12.8, 13.8, 14.8])


def test_min_history_admits_a_target_with_1_s_of_history_and_the_sample_masks_the_rest():
    a = track("a", 0.0, 6.0)             # exactly 1 s + 5 s: only t_now = 1.0
    b = track("b", 0.2, 6.0, y=3.0)      # 0.8 s of history at t_now = 1.0: a neighbour only
    assert list(cut_windows([a, b], [], HIGHWAY, 1.0, "s", "r")) == []  # 7.8 s needed
    scenes = list(cut_windows([a, b], [], HIGHWAY, 1.0, "s", "r", min_history_s=1.0))
    assert [s.scene_id for s in scenes] == ["s/r/1.00/a"]
    s = scenes[0]
    assert s.t_now == pytest.approx(1.0)
    tgt = s.agent("r/a")
    past = tgt.t[tgt.t <= s.t_now + 1e-9]
    assert s.t_now - past[0] == pytest.approx(1.0) and len(past) == 6  # 0.0, 0.2, ..., 1.0
    assert {x.id for x in s.agents} == {"r/a", "r/b"}

    sample = build_sample(s, "r/a", HIGHWAY)
    # history steps at t_now - 2.8 ... t_now, i.e. -1.8 ... 1.0: the first 9 are not observed
    np.testing.assert_array_equal(sample.hist_mask[0], [False] * 9 + [True] * 6)
    np.testing.assert_array_equal(sample.hist[0, :9], 0.0)
    np.testing.assert_allclose(sample.hist[0, 9:, 0], 10.0 * (np.arange(6) * 0.2 - 1.0), atol=1e-4)
    np.testing.assert_array_equal(sample.hist_mask[1], [False] * 10 + [True] * 5)  # b from 0.2
    assert sample.fut_mask.all()
    np.testing.assert_allclose(sample.fut[-1], [50.0, 0.0], atol=1e-4)  # 10 m/s for 5 s


def test_neighbours_need_a_history_sample_and_tracks_are_trimmed():
    target = track("t", 0.0, 20.0)
    only_future = track("f", 4.0, 20.0, y=3.0)   # appears after t_now = 2.8
    one_step = track("h", 0.0, 0.0, y=-3.0)      # seen only at t_now - 2.8
    first = next(iter(cut_windows([target, only_future, one_step], [], HIGHWAY, 1.0, "s", "r")))
    assert first.t_now == pytest.approx(2.8)
    ids = {a.id for a in first.agents}
    assert ids == {"r/t", "r/h"}
    tgt = first.agent("r/t")
    assert tgt.t[0] == pytest.approx(0.0) and tgt.t[-1] == pytest.approx(7.8)
    assert len(tgt) == HIGHWAY.history_steps + HIGHWAY.future_steps


def test_neighbours_full_window_keeps_only_agents_present_in_every_frame():
    target = track("t", 0.0, 20.0)
    partial = track("p", 0.0, 5.0, y=2.0)
    gappy = track("g", 0.0, 20.0, y=4.0, drop=(1.0,))
    full = track("o", 0.0, 20.0, y=6.0)
    first = next(iter(cut_windows([target, partial, gappy, full], [], HIGHWAY, 1.0, "s", "r",
                                  neighbours_full_window=True)))
    assert {a.id for a in first.agents} == {"r/t", "r/o"}
    assert all(len(a) == 40 for a in first.agents)


def test_target_filter_selects_targets_without_moving_windows():
    a, b = track("a", 0.0, 19.8), track("b", 0.0, 19.8, y=3.0)
    both = list(cut_windows([a, b], [], HIGHWAY, 1.0, "s", "r"))
    only_b = list(cut_windows([a, b], [], HIGHWAY, 1.0, "s", "r",
                              target_filter=lambda tr: tr.id == "b"))
    assert {s.target_ids[0] for s in only_b} == {"r/b"}
    assert [s.scene_id for s in only_b] == [s.scene_id for s in both if s.target_ids == ["r/b"]]
    assert all({x.id for x in s.agents} == {"r/a", "r/b"} for s in only_b)


def test_lanes_are_passed_to_every_scene_and_samples_are_finite():
    lane = Lane("r/lane1", np.array([[0.0, 0.0], [300.0, 0.0]]))
    scenes = list(cut_windows([track("a", 0.0, 12.0), track("b", 0.0, 12.0, y=3.5)], [lane],
                              HIGHWAY, 1.0, "s", "r"))
    assert scenes and all(s.lanes == [lane] for s in scenes)
    sample = build_sample(scenes[0], scenes[0].target_ids[0], HIGHWAY)
    assert np.isfinite(sample.hist).all() and sample.hist_mask[:2].all()
    assert sample.fut_mask.all()
    np.testing.assert_allclose(sample.fut[-1], [50.0, 0.0], atol=1e-4)  # 10 m/s for 5 s
    assert sample.lane_mask.any()


def test_time_origin_shifts_the_grid():
    t_nows = [s.t_now for s in cut_windows([track("a", 0.0, 19.8)], [], HIGHWAY, 1.0, "s", "r",
                                           time_origin=0.4)]
    assert t_nows[0] == pytest.approx(3.2)


def test_bad_tracks_raise():
    with pytest.raises(ValueError, match="appears twice"):
        list(cut_windows([track("a", 0, 9), track("a", 0, 9)], [], HIGHWAY, 1.0, "s", "r"))
    bad = AgentTrack("a", "vehicle", [0.0, 0.2, 0.2], [0, 1, 2], [0, 0, 0])
    with pytest.raises(ValueError, match="strictly increasing"):
        list(cut_windows([bad], [], HIGHWAY, 1.0, "s", "r"))


def test_trim_track_keeps_given_kinematics():
    t = np.arange(0, 2.01, 0.2)
    tr = AgentTrack("a", "vehicle", t, t, t, vx=t + 1, vy=t + 2, heading=t + 3)
    out = trim_track(tr, 0.4, 1.0, new_id="r/a")
    assert out.id == "r/a"
    np.testing.assert_allclose(out.t, [0.4, 0.6, 0.8, 1.0])
    np.testing.assert_allclose(out.heading, out.t + 3)
    assert trim_track(tr, 5.0, 6.0) is None
    assert scoped_agent_id("rec", "7") == "rec/7"


def test_split_by_order_is_70_10_20():
    splits = split_by_order([str(i) for i in range(10)])
    assert [splits[str(i)] for i in range(10)] == ["train"] * 7 + ["val"] + ["test"] * 2
    ranks = [split_of_rank(i, 100) for i in range(100)]
    counts = {s: ranks.count(s) for s in ("train", "val", "test")}
    assert counts == {"train": 70, "val": 10, "test": 20}
    assert split_of_rank(0, 1) == "train"
    with pytest.raises(ValueError, match="unique"):
        split_by_order(["a", "a"])
    with pytest.raises(ValueError, match="split"):
        check_split("training")


def test_group_rows_sorts_by_id_then_time_and_rejects_duplicates():
    ids = np.array([2, 1, 2, 1])
    t = np.array([0.4, 0.2, 0.2, 0.0])
    groups = [(k, rows.tolist()) for k, rows in group_rows(ids, t)]
    assert groups == [(1, [3, 1]), (2, [2, 0])]
    with pytest.raises(ValueError, match="two rows at the same time"):
        list(group_rows(np.array([1, 1]), np.array([0.2, 0.2])))
