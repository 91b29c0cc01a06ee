import numpy as np
import pytest

from model.config import get_profile
from model.data.stats import window_kinematics
from model.scene import AgentTrack, Lane, Scene
from model.transforms import build_sample, collate

HW = get_profile("highway")


def arrays(track, lanes):
    s = build_sample(Scene("s", [track], lanes, [track.id], t_now=3.0), track.id, HW)
    b = collate([s])
    return {k: getattr(b, k).numpy() for k in ("hist", "hist_mask", "fut", "fut_mask", "lanes", "lane_mask")}


def test_hard_brake_detected_from_positions():
    t = np.arange(0, 8.01, 0.1)
    v = np.where(t < 4, 25.0, np.maximum(25.0 - 6.0 * (t - 4), 5.0))
    x = np.concatenate([[0], np.cumsum(v[:-1] * 0.1)])
    k = window_kinematics(arrays(AgentTrack("a", "vehicle", t, x, np.zeros_like(t)),
                                 [Lane("l", [[-100, 0], [400, 0]])]), HW.dt)
    assert k["hard_brake"][0] and not k["lane_change"][0]
    assert np.nanmin(k["accel"]) == pytest.approx(-6.0, abs=0.7)


def test_lane_change_on_a_curved_road_uses_lane_direction():
    # a road curving with radius 500 m; the car keeps its lane -> no lane change
    t = np.arange(0, 8.01, 0.1)
    r, v = 500.0, 25.0
    ang = v * t / r
    keep = AgentTrack("a", "vehicle", t, r * np.sin(ang), r - r * np.cos(ang))
    phi = np.linspace(-0.5, 1.0, 400)
    lane = Lane("l", np.stack([r * np.sin(phi), r - r * np.cos(phi)], 1))
    assert not window_kinematics(arrays(keep, [lane]), HW.dt)["lane_change"][0]
    # the same car moving 3.5 m towards the centre over 3 s -> a lane change
    rr = r - np.clip((t - 3) / 3, 0, 1) * 3.5
    change = AgentTrack("b", "vehicle", t, rr * np.sin(ang), r - rr * np.cos(ang))
    k = window_kinematics(arrays(change, [lane]), HW.dt)
    assert k["lane_change"][0] and abs(k["lateral_m"][0]) == pytest.approx(3.5, abs=0.5)


def test_stop_and_go():
    t = np.arange(0, 8.01, 0.1)
    v = np.where(t < 4, np.maximum(12 - 4 * t, 0.5), np.minimum(0.5 + 3 * (t - 4), 10))
    x = np.concatenate([[0], np.cumsum(v[:-1] * 0.1)])
    k = window_kinematics(arrays(AgentTrack("a", "vehicle", t, x, np.zeros_like(t)), []), HW.dt)
    assert k["stop_and_go"][0]
