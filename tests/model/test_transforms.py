import numpy as np
import pytest
import torch

from model.config import get_profile
from model.scene import AgentTrack, Lane, Scene
from model.transforms import (build_sample, collate, derive_kinematics, from_target_frame, history_times, observed_part,
                              heading_from_positions, lane_segments, resample_track,
                              to_target_frame, wrap_angle)

HW = get_profile("highway")


def straight_track(aid, x0, y0, vx, vy, t0=0.0, t1=8.0, dt=0.1, **kw):
    t = np.arange(t0, t1 + 1e-9, dt)
    return AgentTrack(aid, kw.pop("type", "vehicle"), t, x0 + vx * (t - t0), y0 + vy * (t - t0), **kw)


def test_target_frame_round_trip_and_orientation():
    rng = np.random.default_rng(0)
    xy = rng.normal(size=(7, 2)) * 50
    origin, theta = np.array([12.0, -3.0]), 0.7
    local = to_target_frame(xy, origin, theta)
    back = from_target_frame(local[None], origin[None], np.array([theta]))[0]
    np.testing.assert_allclose(back, xy, atol=1e-9)
    # a point one metre ahead along the heading lands on +x
    ahead = origin + [np.cos(theta), np.sin(theta)]
    np.testing.assert_allclose(to_target_frame(ahead[None], origin, theta), [[1.0, 0.0]], atol=1e-12)
    tb = from_target_frame(torch.tensor(local[None]), torch.tensor(origin[None]),
                           torch.tensor([theta], dtype=torch.float64))
    np.testing.assert_allclose(tb[0].numpy(), xy, atol=1e-9)


def test_heading_from_noisy_positions_is_smooth_and_held_when_stopped():
    rng = np.random.default_rng(1)
    t = np.arange(0, 5, 0.1)
    x = 10 * t + rng.normal(scale=0.05, size=t.size)
    y = 0.3 * t + rng.normal(scale=0.05, size=t.size)
    h = heading_from_positions(t, x, y)
    err = np.abs(h - np.arctan2(0.3, 10))
    assert np.max(err[:-1]) < 0.02
    # the current frame's estimate sees only the past: unbiased (see the circle test) but noisier
    assert err[-1] < 0.035
    # standing still: no heading jitter, the last moving heading is held
    t2 = np.arange(0, 4, 0.1)
    x2 = np.where(t2 < 2, 5 * t2, 10.0) + rng.normal(scale=0.02, size=t2.size) * (t2 >= 2)
    h2 = heading_from_positions(t2, x2, np.zeros_like(t2))
    assert np.all(np.abs(wrap_angle(h2)) < 0.05)


def test_current_heading_and_velocity_have_no_lag_on_a_turn():
    """Past-only estimates at the last sample must not lag (a moving average would)."""
    r, v = 50.0, 10.0
    t = np.arange(0, 3.01, 0.1)
    ang = v * t / r
    d = derive_kinematics(AgentTrack("c", "vehicle", t, r * np.sin(ang), r - r * np.cos(ang)))
    assert abs(d.heading[-1] - ang[-1]) < 2e-3
    np.testing.assert_allclose([d.vx[-1], d.vy[-1]], [v * np.cos(ang[-1]), v * np.sin(ang[-1])], atol=0.02)


def test_derive_kinematics_keeps_recorded_and_fills_missing():
    tr = straight_track("a", 0, 0, 10, 5)
    d = derive_kinematics(tr)
    np.testing.assert_allclose(d.vx, 10, atol=1e-9)
    np.testing.assert_allclose(d.vy, 5, atol=1e-9)
    np.testing.assert_allclose(d.heading, np.arctan2(5, 10), atol=1e-6)
    t = np.arange(0, 8.01, 0.1)
    rec = AgentTrack("b", "vehicle", t, 10 * t, 0 * t, vx=np.full(t.size, 3.0), vy=np.zeros(t.size),
                     heading=np.full(t.size, 0.1))
    d2 = derive_kinematics(rec)
    np.testing.assert_allclose(d2.vx, 3.0)
    np.testing.assert_allclose(d2.heading, 0.1)


def test_resample_interpolates_and_masks_outside_span():
    tr = derive_kinematics(straight_track("a", 0, 0, 10, 0, t0=1.0, t1=3.0))
    st, valid = resample_track(tr, np.array([0.5, 1.0, 1.3, 3.0, 3.5]))
    assert valid.tolist() == [False, True, True, True, False]
    np.testing.assert_allclose(st[valid, 0], [0.0, 3.0, 20.0], atol=1e-9)
    assert np.isnan(st[0]).all()


def test_resample_heading_across_pi_does_not_average_to_zero():
    t = np.array([0.0, 1.0])
    tr = AgentTrack("a", "vehicle", t, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2),
                    np.array([np.pi - 0.1, -np.pi + 0.1]))
    st, _ = resample_track(tr, np.array([0.5]))
    assert abs(abs(st[0, 4]) - np.pi) < 1e-9


def test_lane_segments_spacing_and_overlap():
    segs = lane_segments(np.array([[0.0, 0.0], [100.0, 0.0]]), 2.5, 20)
    assert all(len(s) <= 20 for s in segs)
    np.testing.assert_allclose(np.diff(segs[0][:, 0]), 2.5)
    np.testing.assert_allclose(segs[0][-1], segs[1][0])  # connected
    assert segs[-1][-1, 0] == pytest.approx(100.0)


def make_scene():
    tgt = straight_track("t", 100.0, 50.0, 0.0, 20.0)  # driving north
    nb = straight_track("n", 103.5, 40.0, 0.0, 18.0)
    far = straight_track("far", 1000.0, 0.0, 1.0, 0.0)
    lanes = [Lane("l0", [[100.0, 0.0], [100.0, 400.0]]), Lane("l1", [[103.5, 0.0], [103.5, 400.0]])]
    return Scene("s0", [tgt, nb, far], lanes, ["t"], t_now=3.0, source="test")


def test_build_sample_target_centric_with_masks():
    s = build_sample(make_scene(), "t", HW)
    assert s.hist.shape == (1 + HW.max_agents, HW.history_steps, 6)
    assert s.fut.shape == (HW.future_steps, 2)
    np.testing.assert_allclose(s.hist[0, -1, :2], [0, 0], atol=1e-5)  # origin at current position
    np.testing.assert_allclose(s.hist[0, -1, 2:4], [20, 0], atol=1e-4)  # velocity along +x
    np.testing.assert_allclose(s.fut[:, 0], 20 * 0.2 * np.arange(1, 26), atol=1e-3)
    np.testing.assert_allclose(s.fut[:, 1], 0, atol=1e-4)
    # neighbour: behind-right (east of a north-bound car is its right, -y in the target frame)
    assert s.hist_mask[1].all() and not s.hist_mask[2:].any()  # "far" is outside the radius
    assert s.hist[1, -1, 1] == pytest.approx(-3.5, abs=1e-4)
    assert s.lane_mask.any(axis=1).sum() >= 2
    assert np.isfinite(s.hist).all() and np.isfinite(s.lanes).all()


def test_build_sample_pads_short_history_at_start():
    sc = make_scene()
    sc.agents[1] = straight_track("n", 103.5, 40.0, 0.0, 18.0, t0=2.0)
    s = build_sample(sc, "t", HW)
    m = s.hist_mask[1]
    assert not m[0] and m[-1] and m.sum() == 6  # 2.0 .. 3.0 s at 0.2 s
    assert (s.hist[1][~m] == 0).all()


def test_collate_shapes_and_dtypes():
    sc = make_scene()
    b = collate([build_sample(sc, "t", HW)] * 3)
    assert b.hist.shape == (3, 33, 15, 6) and b.hist.dtype == torch.float32
    assert b.hist_mask.dtype == torch.bool and b.lanes.shape == (3, 64, 20, 2)
    assert b.origin.dtype == torch.float64 and len(b.target_ids) == 3
    sub = b.index([0, 2])
    assert len(sub) == 2 and sub.target_ids == ["t", "t"]


def test_agent_validation_names_the_field():
    with pytest.raises(ValueError, match="vx"):
        AgentTrack("a", "vehicle", [0, 1], [0, 1], [0, 1], vx=[1, 2, 3])
    with pytest.raises(ValueError, match="type"):
        AgentTrack("a", "tank", [0, 1], [0, 1], [0, 1])


def test_inputs_never_see_the_future():
    """Changing the track after t_now must not change any history feature."""
    sc = make_scene()
    a = build_sample(sc, "t", HW)
    tgt = sc.agents[0]
    bend = tgt.t > sc.t_now + 1e-6
    sc.agents[0] = AgentTrack("t", "vehicle", tgt.t, np.where(bend, tgt.x + 5 * (tgt.t - 3) ** 2, tgt.x), tgt.y)
    b = build_sample(sc, "t", HW)
    np.testing.assert_array_equal(a.hist, b.hist)
    assert not np.allclose(a.fut, b.fut)


def test_vectorised_history_states_equal_the_per_agent_path():
    from model.transforms import history_states
    rng = np.random.default_rng(3)
    t = np.arange(0, 4.01, 0.1)
    agents = [AgentTrack(f"a{i}", "vehicle", t, 10 * t + rng.normal(0, 0.05, t.size) + i,
                         0.3 * t ** 2 + rng.normal(0, 0.05, t.size)) for i in range(4)]
    t_irregular = np.sort(rng.uniform(0.5, 4.0, 30))
    agents.append(AgentTrack("irr", "cyclist", t_irregular, 4 * t_irregular, np.sin(t_irregular)))
    agents.append(AgentTrack("rec", "vehicle", t, 5 * t, 0 * t, vx=np.full(t.size, 5.0), vy=0 * t,
                             heading=np.full(t.size, 0.2)))
    agents.append(AgentTrack("late", "vehicle", t + 10, t, t))  # not observed yet
    times = history_times(3.0, HW)
    states, valid = history_states(agents, 3.0, times)
    for i, a in enumerate(agents):
        past = observed_part(a, 3.0)
        if past is None:
            assert not valid[i].any()
            continue
        ref, ref_valid = resample_track(derive_kinematics(past), times)
        np.testing.assert_array_equal(valid[i], ref_valid)
        np.testing.assert_allclose(states[i][ref_valid], ref[ref_valid], atol=1e-9)


def test_every_target_of_a_scene_gets_the_sample_it_gets_alone():
    """Predictor.prepare computes the scene's history states once (``scene_history``) and passes
    them to every target's ``build_sample``; the agents' frame transform runs on all rows at once
    and equals the per-agent one."""
    from model.transforms import _agent_features, scene_history

    agents = [straight_track(f"v{i}", 12.0 * i - 30.0, 3.5 * (i % 3), 20.0 + i, 0.4 * (i % 2 - 0.5))
              for i in range(7)]
    agents.append(straight_track("late", 5.0, -6.0, 1.2, 0.8, t0=3.0, type="pedestrian"))
    scene = Scene("s", agents, [Lane("l", np.array([[-100.0, 0.0], [200.0, 0.0]]))],
                  [a.id for a in agents], t_now=4.0)
    history = scene_history(scene, HW)
    for target in scene.target_ids:
        shared, alone = build_sample(scene, target, HW, history=history), build_sample(scene, target, HW)
        for name in ("hist", "hist_mask", "agent_type", "agent_size", "lanes", "lane_mask", "fut"):
            np.testing.assert_array_equal(getattr(shared, name), getattr(alone, name))
    states, valid = history
    assert not valid[-1, 0] and valid[-1, -1]  # the late agent: observed for the last second only
    origin, theta = np.array([3.0, -1.0]), 0.7
    frame = origin[None], np.array([theta])
    per_agent = np.stack([_agent_features(states[None, i:i + 1], valid[None, i:i + 1], *frame)[0, 0]
                          for i in range(len(agents))])
    np.testing.assert_array_equal(_agent_features(states[None], valid[None], *frame)[0], per_agent)


def test_samples_built_together_equal_the_samples_built_one_by_one():
    """``build_samples`` (a planner's frame: every vehicle a target) selects neighbours and lanes
    and transforms them for all targets at once; each target's arrays are those it gets alone,
    also where a target has more neighbours than ``max_agents`` or more lanes than ``max_lanes``,
    or neighbours and lanes beyond the radius."""
    from model.transforms import build_samples

    agents = [straight_track(f"v{i}", 15.0 * i - 40.0, 3.5 * (i % 3), 18.0 + i, 0.3 * (i % 2 - 0.5))
              for i in range(8)]
    agents.append(straight_track("far", 900.0, 0.0, 10.0, 0.0))
    agents.append(straight_track("late", 5.0, -6.0, 1.2, 0.8, t0=3.0, type="pedestrian"))
    lanes = [Lane(f"l{k}", np.array([[-150.0, 3.5 * k], [250.0, 3.5 * k]])) for k in range(4)]
    lanes.append(Lane("far", np.array([[2000.0, 0.0], [2100.0, 0.0]])))
    scene = Scene("s", agents, lanes, [a.id for a in agents[:-1]], t_now=4.0)
    for max_agents, max_lanes in ((3, 5), (None, None)):
        together = build_samples(scene, scene.target_ids, HW, max_agents=max_agents, max_lanes=max_lanes)
        assert [s.target_id for s in together] == scene.target_ids
        for got in together:
            alone = build_sample(scene, got.target_id, HW, max_agents=max_agents, max_lanes=max_lanes)
            for name in ("hist", "hist_mask", "agent_type", "agent_size", "lanes", "lane_mask", "lane_index",
                         "fut", "fut_mask", "origin"):
                np.testing.assert_array_equal(getattr(got, name), getattr(alone, name), err_msg=name)
            assert got.theta == alone.theta
    capped = build_samples(scene, ["v0"], HW, max_agents=3, max_lanes=5)[0]
    assert capped.hist_mask.any(-1).sum() == 4 and (capped.lane_index >= 0).sum() == 5
    with pytest.raises(ValueError, match="not observed"):
        build_samples(Scene("s", agents, lanes, [], t_now=2.0), ["late"], HW)
    assert build_samples(scene, [], HW) == []
