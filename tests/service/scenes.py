"""Request builders for the service tests (v1 JSON dicts)."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np


def agent(agent_id: str, x0: float, y0: float, speed: float, *, seconds: float = 3.0, hz: float = 10.0,
          t0: float = 0.0, agent_type: str = "vehicle", kinematics: bool = False) -> dict[str, Any]:
    """A straight track along +x at ``speed`` m/s, ``seconds`` of history at ``hz``."""
    n = int(round(seconds * hz)) + 1
    t = t0 + np.arange(n) / hz
    out: dict[str, Any] = {"id": agent_id, "type": agent_type, "t": t.round(6).tolist(),
                           "x": (x0 + speed * (t - t0)).round(6).tolist(), "y": [y0] * n}
    if kinematics:
        out.update(vx=[speed] * n, vy=[0.0] * n, heading=[0.0] * n, length=4.6, width=1.9)
    return out


def highway_request(num_neighbours: int = 3, targets: list[str] | None = ("ego",), **extra: Any) -> dict[str, Any]:
    """A valid highway scene: target ``ego`` plus neighbours on three lanes, 3 s at 10 Hz."""
    agents = [agent("ego", 0.0, 0.0, 20.0, kinematics=True)]
    for j in range(num_neighbours):
        agents.append(agent(f"n{j}", -30.0 + 25.0 * j, 3.5 * ((j % 3) - 1), 18.0 + j))
    req: dict[str, Any] = {
        "scene_id": "test-scene",
        "agents": agents,
        "lanes": [{"id": f"l{k}", "points": [[-100.0, y], [0.0, y], [200.0, y]]}
                  for k, y in enumerate((-3.5, 0.0, 3.5))],
        "num_modes": 6,
    }
    if targets is not None:
        req["targets"] = list(targets)
    req.update(extra)
    return req


def modified(req: dict[str, Any], path: tuple, value: Any) -> dict[str, Any]:
    """A deep copy of ``req`` with ``req[path[0]][path[1]]... = value``."""
    out = copy.deepcopy(req)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out
