"""Per-stream track state on its own: bounded ring buffers, eviction, skip reasons."""

from __future__ import annotations

import numpy as np
import pytest

from model.config import get_profile
from service.schemas import FrameIn, InvalidRequest
from service.settings import ServiceSettings
from service.streaming import StreamState

HIGHWAY = get_profile("highway")


def settings(**kw) -> ServiceSettings:
    base = dict(stream_max_agents=4, stream_evict_after_s=0.5, stream_history_slack_s=0.5,
                stream_max_points_per_agent=256)
    base.update(kw)
    return ServiceSettings(**base)


def frame(i: int, t: float, agents: dict[str, tuple[float, float]], **kw) -> FrameIn:
    states = [{"id": k, "type": "vehicle", "x": x, "y": y} for k, (x, y) in agents.items()]
    return FrameIn.model_validate({"frame_id": i, "timestamp": t, "agents": states, **kw})


def feed(state: StreamState, hz: float, seconds: float, ids=("ego",)) -> None:
    for i in range(int(round(seconds * hz)) + 1):
        t = i / hz
        state.ingest(frame(i, t, {k: (20.0 * t, 3.5 * j) for j, k in enumerate(ids)}), 6)


@pytest.mark.parametrize("hz", [5.0, 10.0, 25.0])
def test_buffer_length_follows_the_client_rate(hz):
    state = StreamState(HIGHWAY, settings())
    feed(state, hz, seconds=10.0)
    window = HIGHWAY.history_seconds + 0.5  # 3.3 s
    assert state.max_buffer_length() == int(np.floor(window * hz + 1e-9)) + 1
    buf = state.tracks["ego"]
    assert buf.history_seconds == pytest.approx(np.floor(window * hz + 1e-9) / hz)


def test_hard_cap_on_points_per_agent():
    state = StreamState(HIGHWAY, settings(stream_max_points_per_agent=10))
    feed(state, 100.0, seconds=2.0)
    assert state.max_buffer_length() == 10


def test_agents_unseen_for_the_eviction_time_are_evicted():
    state = StreamState(HIGHWAY, settings())
    state.ingest(frame(0, 0.0, {"ego": (0, 0), "gone": (10, 0)}), 6)
    state.ingest(frame(1, 0.5, {"ego": (10, 0)}), 6)
    assert set(state.tracks) == {"ego", "gone"}  # unseen for exactly 0.5 s: kept
    state.ingest(frame(2, 0.6, {"ego": (12, 0)}), 6)
    assert set(state.tracks) == {"ego"}


def test_agent_bound_evicts_the_least_recently_seen_absent_agent():
    state = StreamState(HIGHWAY, settings(stream_evict_after_s=10.0))
    state.ingest(frame(0, 0.0, {"a": (0, 0), "b": (5, 0)}), 6)
    state.ingest(frame(1, 0.1, {"b": (6, 0), "c": (10, 0)}), 6)
    state.ingest(frame(2, 0.2, {"c": (11, 0), "d": (20, 0)}), 6)
    assert set(state.tracks) == {"a", "b", "c", "d"}
    state.ingest(frame(3, 0.3, {"d": (21, 0), "e": (30, 0)}), 6)
    assert set(state.tracks) == {"b", "c", "d", "e"}  # a was seen longest ago
    with pytest.raises(InvalidRequest) as info:
        state.ingest(frame(4, 0.4, {k: (float(i), 0.0) for i, k in enumerate("vwxyz")}), 6)
    assert info.value.errors[0].field == "agents"
    assert set(state.tracks) == {"b", "c", "d", "e"} and state.last_timestamp == pytest.approx(0.3)


def test_rejected_frame_leaves_the_state_unchanged():
    state = StreamState(HIGHWAY, settings())
    state.ingest(frame(0, 1.0, {"ego": (0, 0)}), 6)
    for bad, field in [(frame(1, 1.0, {"ego": (1, 0)}), "timestamp"),
                       (frame(2, 1.1, {"ego": (1, 0)}, num_modes=9), "num_modes"),
                       (frame(3, 1.1, {"ego": (2e7, 0)}), "agents[0].x"),
                       (frame(4, 1.1, {"ego": (1, 0)}, targets=["ego", "ego"]), "targets")]:
        with pytest.raises(InvalidRequest) as info:
            state.ingest(bad, 6)
        assert info.value.errors[0].field == field
    assert len(state.tracks["ego"]) == 1 and state.last_frame_id == 0


def test_scene_targets_and_skip_reasons():
    state = StreamState(HIGHWAY, settings())
    feed(state, 10.0, seconds=2.8, ids=("ego",))
    last = frame(29, 2.9, {"ego": (58.0, 0.0), "new": (70.0, 3.5)}, targets=["ego", "new", "ghost"])
    state.ingest(last, 6)
    scene, targets, skipped = state.scene(last)
    assert targets == ["ego"] and scene.t_now == pytest.approx(2.9)
    assert {s.agent_id: s.reason for s in skipped} == {"new": "insufficient_history", "ghost": "unknown_agent"}
    later = frame(30, 3.0, {"new": (72.0, 3.5)}, targets=["ego"])
    state.ingest(later, 6)
    _, targets, skipped = state.scene(later)
    assert targets == [] and skipped[0].reason == "not_in_frame"


def test_track_uses_sent_velocities_only_when_complete():
    state = StreamState(HIGHWAY, settings())
    for i in range(3):
        state.ingest(FrameIn.model_validate({"frame_id": i, "timestamp": 0.1 * i, "agents": [
            {"id": "a", "type": "vehicle", "x": 2.0 * i, "y": 0.0, "vx": 20.0, "vy": 0.0, "heading": 0.0},
            {"id": "b", "type": "vehicle", "x": 2.0 * i, "y": 4.0, **({"vx": 1.0, "vy": 0.0} if i else {})}]}), 6)
    a, b = state.tracks["a"].track(), state.tracks["b"].track()
    assert a.vx.tolist() == [20.0] * 3 and a.heading.tolist() == [0.0] * 3
    assert b.vx is None and b.vy is None and b.heading is None  # derived by the Predictor


def test_reclassified_agent_starts_a_new_track():
    state = StreamState(HIGHWAY, settings())
    state.ingest(frame(0, 0.0, {"a": (0, 0)}), 6)
    state.ingest(FrameIn.model_validate({"frame_id": 1, "timestamp": 0.1,
                                         "agents": [{"id": "a", "type": "cyclist", "x": 1.0, "y": 0.0}]}), 6)
    buf = state.tracks["a"]
    assert buf.type == "cyclist" and len(buf) == 1 and (buf.length, buf.width) == (1.8, 0.6)


def _lanes(offset: float = 0.0) -> list[dict]:
    """Three straight 2 km lanes along x, crossing every crop box."""
    return [{"id": f"L{j}", "points": [[-1000.0, 3.5 * j + offset], [1000.0, 3.5 * j + offset]]} for j in range(3)]


def _scene_lanes(state: StreamState, i: int, t: float, x: float, **kw):
    state.ingest(frame(i, t, {"ego": (x, 0.0)}, **kw), 6)
    scene, targets, _ = state.scene(frame(i, t, {"ego": (x, 0.0)}, targets=["ego"]))
    assert targets == ["ego"]
    return scene.lanes


def test_cropped_lanes_are_reused_until_the_box_or_the_lanes_change():
    from service.dataplane import cropped_lanes

    state = StreamState(HIGHWAY, settings(stream_max_points_per_agent=256))
    for i in range(30):  # 2.9 s of history at 10 Hz
        state.ingest(frame(i, i / 10, {"ego": (0.1 * i, 0.0)}, **({"lanes": _lanes()} if i == 0 else {})), 6)
    first = _scene_lanes(state, 30, 3.0, 3.0)
    again = _scene_lanes(state, 31, 3.1, 3.1)  # moved 0.1 m: same snapped box
    assert again is first
    fresh = cropped_lanes(state.lanes, np.array([[3.1, 0.0]]), state.limits, HIGHWAY)
    assert [(la.id, la.points.tolist()) for la in again] == [(la.id, la.points.tolist()) for la in fresh]

    grid = state.crop_radius / 2  # past the next grid line: the box moves, the lanes are cut again
    moved = _scene_lanes(state, 32, 3.2, 3.1 + grid)
    assert moved is not first
    assert max(la.points[:, 0].max() for la in moved) > max(la.points[:, 0].max() for la in first)

    resent = _scene_lanes(state, 33, 3.3, 3.1 + grid, lanes=_lanes(offset=1.0))  # same box, new map
    assert resent is not moved and resent[0].points[0, 1] == pytest.approx(1.0)


def test_track_buffer_grows_on_demand_and_keeps_its_states_in_order():
    from service.streaming import INITIAL_TRACK_ROWS, State, TrackBuffer

    buf = TrackBuffer("a", "vehicle", 4.5, 1.8, maxlen=40)
    assert buf._rows.shape[0] == INITIAL_TRACK_ROWS
    for i in range(200):  # past the cap many times: compacted, never above 2 * maxlen rows
        buf.append(State(0.1 * i, float(i), 0.0, None, None, None))
        assert buf._rows.shape[0] <= 80
        if i % 7 == 0:
            buf.trim(0.1 * i - 2.0)  # 2 s kept: 21 states
        track = buf.track()
        assert np.array_equal(track.x, np.arange(i - len(buf) + 1, i + 1, dtype=float))
    assert len(buf) <= 40 and buf.track() is buf.track()  # kept until the buffer changes
