"""Stream frames answered together (``process_frames``, ``StreamBatcher``) over the tiny real
model: each frame gets what it gets alone, errors stay with their frame, deadlines and admission
hold per frame."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from service.dataplane import DataPlane, DeadlineExceeded, Overloaded
from service.observability import ServiceMetrics
from service.schemas import FrameIn
from service.stream_batcher import StreamBatcher
from service.streaming import FrameJob, StreamState, process_frame, process_frames
from tests.service.conftest import make_settings


@pytest.fixture(scope="module")
def dataplane(tiny_checkpoint):
    plane = DataPlane(make_settings(tiny_checkpoint, workers=1, max_pending=8), ServiceMetrics())
    plane.load()
    plane.warmup()
    yield plane
    plane.close()


def frame(i: int, stream: int, bad: bool = False) -> FrameIn:
    """Frame ``i`` (10 Hz) of stream ``stream``: ``2 + stream`` vehicles side by side."""
    t = round(0.1 * i, 6)
    agents = [{"id": f"v{j}", "type": "vehicle", "x": (18.0 + j + stream) * t, "y": 3.5 * j}
              for j in range(2 + stream)]
    if bad:
        agents[0]["x"] = 1e9  # past the coordinate limit
    lanes = [{"id": f"l{k}", "points": [[-100.0, 3.5 * k], [400.0, 3.5 * k]]} for k in range(3)] if i == 0 else []
    return FrameIn.model_validate({"frame_id": i, "timestamp": t, "agents": agents, "lanes": lanes})


def streams(dataplane: DataPlane, n: int, frames: int) -> list[StreamState]:
    states = [StreamState(dataplane.profile, dataplane.settings) for _ in range(n)]
    for s, state in enumerate(states):
        for i in range(frames):
            process_frame(state, lambda i=i, s=s: frame(i, s), dataplane, i, 0.1 * i)
    return states


def positions(answer) -> np.ndarray:
    return np.array([[m.x, m.y] for p in answer.predictions for m in p.modes])


def test_frames_answered_together_equal_frames_answered_alone(dataplane):
    alone, together = streams(dataplane, 4, 30), streams(dataplane, 4, 30)
    k = 30
    want = [process_frame(state, lambda s=s: frame(k, s, bad=s == 2), dataplane, k, 0.1 * k)
            for s, state in enumerate(alone)]
    jobs = [FrameJob(state, lambda s=s: frame(k, s, bad=s == 2), k, 0.1 * k) for s, state in enumerate(together)]
    got = process_frames(jobs, dataplane)
    for s, (g, w) in enumerate(zip(got, want, strict=True)):
        if s == 2:  # the invalid frame is refused alone, naming its field; the others are forecast
            assert g.error is not None and g.error.code == "INVALID_ARGUMENT"
            assert [f.field for f in g.error.fields] == [f.field for f in w.error.fields] == ["agents[0].x"]
            continue
        assert g.error is None and [p.agent_id for p in g.predictions] == [p.agent_id for p in w.predictions]
        assert len(g.predictions) == 2 + s
        np.testing.assert_allclose(positions(g), positions(w), atol=1e-4)
        assert [p.tail_index for p in g.predictions] == pytest.approx([p.tail_index for p in w.predictions],
                                                                      rel=1e-4, abs=1e-5)


def test_the_batcher_answers_each_frame_and_releases_it(dataplane):
    states = streams(dataplane, 3, 30)
    batcher = StreamBatcher(dataplane, max_frames=8)

    async def all_at_once():
        return await asyncio.gather(*(batcher.answer(FrameJob(state, lambda s=s: frame(30, s), 30, 3.0), 30.0)
                                      for s, state in enumerate(states)))

    answers = asyncio.run(all_at_once())
    assert [len(a.predictions) for a in answers] == [2, 3, 4]
    assert dataplane._pending == 0


def test_a_frame_past_its_deadline_is_answered_deadline_exceeded(dataplane):
    [state] = streams(dataplane, 1, 30)
    batcher = StreamBatcher(dataplane, max_frames=8)

    async def late():
        return await batcher.answer(FrameJob(state, lambda: frame(30, 0), 30, 3.0), 0.0)

    with pytest.raises(DeadlineExceeded, match="deadline"):
        asyncio.run(late())
    assert dataplane._pending == 0


def test_frames_past_max_pending_are_refused(dataplane):
    states = streams(dataplane, 9, 29)
    batcher = StreamBatcher(dataplane, max_frames=4)

    async def nine():
        return await asyncio.gather(*(batcher.answer(FrameJob(state, lambda s=s: frame(29, s), 29, 2.9), 30.0)
                                      for s, state in enumerate(states)), return_exceptions=True)

    answers = asyncio.run(nine())
    refused = [a for a in answers if isinstance(a, Overloaded)]
    assert len(refused) == 1 and "limit 8" in str(refused[0])  # max_pending = 8 frames
    assert dataplane._pending == 0


def test_max_frames_must_be_positive(dataplane):
    with pytest.raises(ValueError, match="max_frames"):
        StreamBatcher(dataplane, 0)
