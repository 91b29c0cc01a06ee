"""Fixtures of the load-test tests: the service tests' tiny checkpoint and in-process servers
(imported, not copied), a small shard folder with windows of every load-test size, and a
predictor wrapper that is slow on purpose (overload)."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest
import torch

from model.config import get_profile
from model.data.shards import ShardWriter
from model.scene import AgentTrack, Lane, Scene
from model.transforms import build_sample
from tests.service.conftest import (  # noqa: F401 - fixtures re-exported
    RunningService,
    make_settings,
    service,
    start_in_thread,
    stop_service,
    tiny_checkpoint,
)

# In-process servers share this process with the test client: one intra-op thread, as
# `saml serve --intra-op-threads 1` (two spinning OpenMP threads on a busy 2-core machine make a
# 10 ms forward pass take hundreds of ms).
torch.set_num_threads(1)

REPO = Path(__file__).resolve().parents[2]
LANE_Y = (-3.5, 0.0, 3.5)


def road_scene(i: int, num_agents: int, rng: np.random.Generator) -> Scene:
    """A 3-lane road, 8 s at 10 Hz, ``num_agents`` vehicles (the target first) within 50 m."""
    t = np.arange(0.0, 8.01, 0.1)
    agents = []
    for j in range(num_agents):
        v = rng.uniform(18, 30)
        x0 = 0.0 if j == 0 else rng.uniform(-50, 50)
        y = LANE_Y[(i + j) % 3] + rng.normal(0, 0.1)
        accel = rng.uniform(-2, 1) if j == 0 else 0.0
        x = x0 + v * t + 0.5 * accel * np.clip(t - 2.8, 0, None) ** 2
        agents.append(AgentTrack("tgt" if j == 0 else f"v{j}", "vehicle", t, x, np.full_like(t, y),
                                 length=4.6, width=1.9))
    lanes = [Lane(f"l{k}", [[-150.0, y], [0.0, y], [350.0, y]]) for k, y in enumerate(LANE_Y)]
    return Scene(f"road/{i}", agents, lanes, ["tgt"], t_now=2.8, source="synthetic")


def write_scene_shards(out: Path, sizes: tuple[int, ...] = (2, 3, 6, 8, 10, 15, 18, 22), per_size: int = 3) -> Path:
    """Windows with each number of agents in ``sizes`` (small, typical, dense and planner for ``scenes``)."""
    rng = np.random.default_rng(7)
    w = ShardWriter(out, "highway", "synthetic", shard_size=64)
    i = 0
    for n in sizes:
        for _ in range(per_size):
            s = build_sample(road_scene(i, n, rng), "tgt", get_profile("highway"))
            s.target_id = f"road{i}/tgt"
            w.add(s, {"split": 0})
            i += 1
    w.close()
    return out


@pytest.fixture(scope="session")
def scene_shards(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_scene_shards(tmp_path_factory.mktemp("load-scenes") / "shards")


# Room for the load-test scenes (up to 26 agents and 24 lane segments, 16 targets).
LOAD_LIMITS = dict(max_agents=64, max_lanes=64, max_lane_points=100, max_targets=16, stream_max_agents=64,
                   max_body_bytes=1024 * 1024)


@pytest.fixture(scope="session")
def load_service(tiny_checkpoint: Path) -> Iterator[RunningService]:  # noqa: F811 - the fixture above
    """Both servers over the tiny model with limits that fit the load-test scenes."""
    svc = start_in_thread(make_settings(tiny_checkpoint, **LOAD_LIMITS))
    yield svc
    stop_service(svc)


class SlowPredictor:
    """A real predictor that sleeps ``delay_s`` before every forecast (warm-up stays fast);
    ``started`` is set when a forecast begins, so a test can act while one is running."""

    def __init__(self, inner: Any, delay_s: float) -> None:
        self._inner = inner
        self.delay_s = delay_s
        self.started = threading.Event()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def predict(self, *args: Any, **kwargs: Any):
        self.started.set()
        time.sleep(self.delay_s)
        return self._inner.predict(*args, **kwargs)
