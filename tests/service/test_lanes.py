"""Lanes as the model sees them (issue 11, finding 1): cropping to the targets' box, the lane
budget, the resampler's segment count computed without resampling, the byte-bounded lane cache."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from model.config import get_profile
from model.inference.predictor import LaneCache, load_predictor
from model.scene import Lane
from model.transforms import LaneSegments, lane_segments, polyline_lengths
from service.lanes import (Box, CroppedLane, _inside_each, check_lane_budget, clip_polyline, crop_box, crop_lanes,
                           crop_radius)

HIGHWAY = get_profile("highway")
BOMB = np.array([[9e6, 9e6], [-9e6, -9e6]])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), min_size=1, max_size=12),
       st.sampled_from([0.5, 1.0, 2.5]), st.sampled_from([2, 5, 20]))
def test_segment_count_is_the_resamplers_own(points, spacing, seg_points):
    pts = np.asarray(points, dtype=np.float64)
    assert LaneSegments.count(pts, spacing, seg_points) == len(lane_segments(pts, spacing, seg_points))


POLYLINE = st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=0, max_size=12).map(
    lambda pts: np.asarray(pts, dtype=np.float64).reshape(-1, 2))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(POLYLINE, POLYLINE.map(lambda p: np.repeat(p, 2, axis=0))), max_size=6),
       st.sampled_from([0.5, 2.5]), st.sampled_from([2, 20]))
def test_all_lanes_at_once_count_and_measure_as_each_alone(polylines, spacing, seg_points):
    """The request path's one-pass forms: segment counts (repeated points included), lengths and
    containment equal the per-lane ones."""
    counts = LaneSegments.counts(polylines, spacing, seg_points)
    assert counts.tolist() == [LaneSegments.count(p, spacing, seg_points) for p in polylines]
    lengths = [float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0 for p in polylines]
    np.testing.assert_allclose(polyline_lengths(polylines), lengths, rtol=1e-12, atol=1e-9)
    box = Box(-300.0, -200.0, 400.0, 250.0)
    assert _inside_each(polylines, box).tolist() == [box.contains(p) for p in polylines]


def test_segment_count_of_the_bomb_lane_without_resampling_it():
    """2.5e7 m at 2.5 m: ten million points, counted in microseconds instead of resampled."""
    n = LaneSegments.count(BOMB, HIGHWAY.lane_spacing, HIGHWAY.lane_points)
    length = float(np.hypot(*(BOMB[1] - BOMB[0])))
    assert n == int(np.ceil((np.ceil(length / 2.5)) / 19))


def test_a_lane_inside_the_box_comes_back_as_the_same_object():
    lane = Lane("a", np.array([[-50.0, 0.0], [150.0, 0.0]]))
    [kept] = crop_lanes([lane], np.array([[0.0, 0.0]]), 200.0)
    assert kept.lane is lane and kept.source == 0


def test_the_bomb_lane_is_cut_to_the_box_around_the_target():
    [piece] = crop_lanes([Lane("bomb", BOMB)], np.array([[10.0, 10.0]]), 200.0)
    box = crop_box(np.array([[10.0, 10.0]]), 200.0)
    pts = piece.lane.points
    assert box.contains(pts) and len(pts) == 2
    assert np.allclose(pts[:, 0], pts[:, 1])  # still on the diagonal
    length = float(np.hypot(*(pts[1] - pts[0])))
    assert 2 * 200 * np.sqrt(2) <= length <= 2 * 300 * np.sqrt(2)  # the snapped box is at most 100 m wider


def test_a_lane_far_from_every_target_is_dropped():
    assert crop_lanes([Lane("far", np.array([[5e5, 0.0], [6e5, 0.0]]))], np.array([[0.0, 0.0]]), 200.0) == []


def test_a_lane_leaving_and_reentering_the_box_becomes_two_pieces():
    box = Box(-100.0, -100.0, 100.0, 100.0)
    u_turn = np.array([[-50.0, 0.0], [500.0, 0.0], [500.0, 50.0], [-50.0, 50.0]])
    first, second = clip_polyline(u_turn, box)
    assert np.allclose(first, [[-50.0, 0.0], [100.0, 0.0]])
    assert np.allclose(second, [[100.0, 50.0], [-50.0, 50.0]])
    pieces = crop_lanes([Lane("u", u_turn)], np.array([[0.0, 0.0]]), 50.0)
    assert [p.lane.id for p in pieces] == ["u#0", "u#1"] and {p.source for p in pieces} == {0}


def test_interior_vertices_are_kept_exactly():
    zigzag = np.array([[-1000.0, 0.0], [-10.0, 1.0], [0.0, -1.0], [10.0, 1.0], [1000.0, 0.0]])
    [piece] = clip_polyline(zigzag, Box(-100.0, -100.0, 100.0, 100.0))
    assert np.array_equal(piece[1:-1], zigzag[1:-1])
    assert piece[0][0] == pytest.approx(-100.0) and piece[-1][0] == pytest.approx(100.0)


def test_the_box_snaps_so_a_moving_target_keeps_its_crop():
    """Targets moving a few metres per frame keep the same box (and the cache its map) until
    they cross a grid line of radius / 2."""
    boxes = {crop_box(np.array([[x, 3.0]]), 200.0) for x in np.arange(0.5, 99.0, 3.0)}
    assert len(boxes) == 1


def test_the_crop_radius_never_cuts_what_the_model_reaches():
    assert crop_radius(10.0, HIGHWAY) == HIGHWAY.radius + 19 * HIGHWAY.lane_spacing
    assert crop_radius(500.0, HIGHWAY) == 500.0


def test_lane_budget_names_the_lane_where_the_total_runs_past():
    lanes = [CroppedLane(Lane(f"l{k}", np.array([[0.0, 10.0 * k], [300.0, 10.0 * k]])), k) for k in range(5)]
    assert check_lane_budget(lanes, HIGHWAY, 1500.0, 10_000) == []
    [err] = check_lane_budget(lanes, HIGHWAY, 1000.0, 10_000)
    assert err.field == "lanes[3].points" and "1200 m" in err.message and "max_lane_length_m" in err.message
    [err] = check_lane_budget(lanes, HIGHWAY, 1e9, 20)
    assert err.field == "lanes[2].points" and "max_lane_segments" in err.message  # 7 segments per 300 m lane


def test_lane_cache_is_bounded_in_bytes(tiny_checkpoint):
    predictor = load_predictor(tiny_checkpoint)
    one = predictor.lane_cache.get([Lane("a", np.array([[0.0, 0.0], [400.0, 0.0]]))], predictor.profile,
                                   predictor.backend)
    entry = LaneCache.entry_bytes(one)
    cache = LaneCache(max_bytes=3 * entry)
    for k in range(10):  # ten maps of the same size: only the last three fit
        cache.get([Lane("a", np.array([[0.0, float(k)], [400.0, float(k)]]))], predictor.profile, predictor.backend)
    assert len(cache) == 3 and cache.nbytes == 3 * entry <= cache.max_bytes
    big = [Lane("b", np.array([[0.0, 0.0], [40_000.0, 0.0]]))]
    cache.get(big, predictor.profile, predictor.backend)  # larger than the whole cache: served, not kept
    assert len(cache) == 3 and cache.misses == 11
