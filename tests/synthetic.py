"""Small synthetic highway windows (no simulator) for fast training/service tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from model.config import get_profile
from model.data.shards import ShardWriter
from model.scene import AgentTrack, Lane, Scene
from model.transforms import build_sample

# SAMLConfig overrides of a model small enough to train in a test
SMALL_MODEL = {"d_model": 32, "btp_hidden": 32, "btp_latent": 16}


def synthetic_scene(rng: np.random.Generator, i: int) -> Scene:
    """A 3-lane road with a target that cruises, brakes or changes lane, and 0-4 neighbours."""
    t = np.arange(0.0, 8.01, 0.1)
    lane_y = np.array([-3.5, 0.0, 3.5])
    kind = i % 3
    v0 = rng.uniform(15, 30)
    y0 = lane_y[rng.integers(3)]
    if kind == 0:
        x, y = v0 * t, np.full_like(t, y0)
    elif kind == 1:
        v = np.maximum(v0 - rng.uniform(3, 7) * np.clip(t - 3.5, 0, None), 2.0)
        x, y = np.concatenate([[0], np.cumsum(v[:-1] * 0.1)]), np.full_like(t, y0)
    else:
        x = v0 * t
        y = y0 + np.sign(-y0 + 1e-3) * 3.5 * np.clip((t - 3.0) / 3.0, 0, 1)
    agents = [AgentTrack("tgt", "vehicle", t, x, y)]
    for j in range(int(rng.integers(0, 5))):
        vn = rng.uniform(15, 30)
        agents.append(AgentTrack(f"n{j}", "vehicle", t, rng.uniform(-30, 40) + vn * t,
                                 np.full_like(t, lane_y[rng.integers(3)])))
    lanes = [Lane(f"l{k}", [[-100.0, yy], [300.0, yy]]) for k, yy in enumerate(lane_y)]
    return Scene(f"syn/{i}", agents, lanes, ["tgt"], t_now=2.8, source="synthetic")


def write_synthetic_shards(out: str | Path, n: int = 96, seed: int = 0) -> Path:
    """``n`` windows with a 70/15/15 split label, as a ``sim``-style shard folder."""
    rng = np.random.default_rng(seed)
    hw = get_profile("highway")
    w = ShardWriter(out, "highway", "synthetic", shard_size=64, meta={"seed": seed})
    for i in range(n):
        s = build_sample(synthetic_scene(rng, i), "tgt", hw)
        s.target_id = f"syn{i}/tgt"
        split = 0 if i % 20 < 14 else (1 if i % 20 < 17 else 2)
        w.add(s, {"split": split, "hard_brake": int(i % 3 == 1), "lane_change": int(i % 3 == 2)})
    w.close()
    return Path(out)
