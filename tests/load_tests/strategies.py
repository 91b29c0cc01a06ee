"""Hypothesis strategies for fuzzing ``/predict`` and the gRPC messages.

``valid_requests``: v1 requests the service must answer 200 (random sizes, rates, unicode ids,
optional columns, lanes, targets) for the highway profile under ``tests.service.conftest``'s
``TEST_LIMITS``. ``corrupted_requests``: a valid request with 1-3 corruptions (NaN / inf, wrong
types, unsorted or duplicate times, empty or oversize arrays, unicode and duplicate ids, deep
nesting, unknown fields, ...). ``typed`` corruptions keep every value's JSON type, so they can
also be put into a protobuf message. ``raw_bodies``: bytes that are mostly not JSON at all.
"""

from __future__ import annotations

import copy
import json
import math
import os
from typing import Any, Callable

from hypothesis import strategies as st

from model.scene import AGENT_TYPES
from tests.service.conftest import TEST_LIMITS

HISTORY_S = 2.8  # the highway profile's, current frame included
NUM_MODES = 6
SCALE = int(os.environ.get("SAML_FUZZ_EXAMPLES", "2000")) / 2000.0


def examples(n: int) -> int:
    """``n`` scaled by ``SAML_FUZZ_EXAMPLES`` / 2000 (the default run has 2000+ cases in all)."""
    return max(1, int(round(n * SCALE)))


IDS = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=12)
RATES = st.sampled_from([2.0, 2.5, 5.0, 10.0, 12.5, 20.0])
COORD = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@st.composite
def agent_dicts(draw, agent_id: str, t_now: float, target: bool) -> dict[str, Any]:
    hz = draw(RATES)
    seconds = draw(st.floats(HISTORY_S + 0.05, 4.0)) if target else draw(st.floats(0.0, 4.0))
    end = t_now if target or draw(st.booleans()) else t_now - draw(st.floats(0.05, 1.0))
    n = int(math.ceil(seconds * hz - 1e-9)) + 1  # (n - 1) / hz >= seconds
    t = [round(end - (n - 1 - k) / hz, 6) for k in range(n)]
    if len(set(t)) != n:
        t = [round(end - (n - 1 - k) / hz, 9) for k in range(n)]
    x0, y0 = draw(COORD), draw(COORD)
    speed, heading = draw(st.floats(0.0, 40.0)), draw(st.floats(-math.pi, math.pi))
    vx, vy = speed * math.cos(heading), speed * math.sin(heading)
    out: dict[str, Any] = {"id": agent_id, "type": "vehicle" if target else draw(st.sampled_from(AGENT_TYPES)),
                           "t": t, "x": [x0 + vx * (s - t[0]) for s in t], "y": [y0 + vy * (s - t[0]) for s in t]}
    if draw(st.booleans()):
        out.update(vx=[vx] * n, vy=[vy] * n)
    if draw(st.booleans()):
        out["heading"] = [heading] * n
    if draw(st.booleans()):
        out.update(length=draw(st.floats(0.1, 20.0)), width=draw(st.floats(0.1, 5.0)))
    return out


@st.composite
def lane_dicts(draw, lane_id: str) -> dict[str, Any]:
    n = draw(st.integers(2, 20))
    x0, y0 = draw(COORD), draw(COORD)
    step = draw(st.floats(0.5, 10.0))
    return {"id": lane_id, "points": [[x0 + step * k, y0 + draw(st.floats(-1, 1))] for k in range(n)]}


@st.composite
def valid_requests(draw) -> dict[str, Any]:
    ids = draw(st.lists(IDS, min_size=1, max_size=8, unique=True))
    n_targets = draw(st.integers(1, min(len(ids), TEST_LIMITS["max_targets"])))
    t_now = round(draw(st.floats(0.0, 1e4)), 3)
    agents = [draw(agent_dicts(a, t_now, target=i < n_targets)) for i, a in enumerate(ids)]
    order = draw(st.permutations(range(len(agents))))
    req: dict[str, Any] = {"agents": [agents[i] for i in order],
                           "lanes": [draw(lane_dicts(f"lane{k}")) for k in range(draw(st.integers(0, 5)))]}
    targets = ids[:n_targets]
    if draw(st.integers(0, 9)) > 0:  # mostly explicit targets, sometimes 'every eligible vehicle'
        req["targets"] = draw(st.permutations(targets))
    if draw(st.booleans()):
        req["num_modes"] = draw(st.integers(1, NUM_MODES))
    if draw(st.integers(0, 9)) == 0:
        req["mc"] = draw(st.booleans())
    if draw(st.booleans()):
        req["scene_id"] = draw(st.text(max_size=30))
    return req


# ---- corruptions --------------------------------------------------------------------------------
Corruption = Callable[[Any, dict[str, Any]], dict[str, Any]]
BAD_FLOATS = st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e6 * TEST_LIMITS["max_coordinate"]])
WRONG_TYPES = st.sampled_from([None, "1.0", "abc", True, [], {}, [[1.0]], {"a": 1}])


def _agent(draw, req):
    return draw(st.sampled_from(req["agents"]))


def _column(draw, a):
    return draw(st.sampled_from([k for k in ("t", "x", "y", "vx", "vy", "heading") if k in a]))


def c_bad_float(draw, req):
    a = _agent(draw, req)
    col = _column(draw, a)
    a[col][draw(st.integers(0, len(a[col]) - 1))] = draw(BAD_FLOATS)
    return req


def c_unsorted_or_duplicate_times(draw, req):
    a = draw(st.sampled_from([a for a in req["agents"] if len(a["t"]) > 1] or req["agents"]))
    if len(a["t"]) > 1:
        i = draw(st.integers(1, len(a["t"]) - 1))
        a["t"][i] = a["t"][i - 1] if draw(st.booleans()) else a["t"][i - 1] - draw(st.floats(1e-6, 10.0))
    else:
        a["t"] = []
    return req


def c_length_mismatch(draw, req):
    a = _agent(draw, req)
    col = draw(st.sampled_from(["x", "y"] + [k for k in ("vx", "vy", "heading") if k in a]))
    a[col] = a[col][:-1] if draw(st.booleans()) else a[col] + [0.0] * draw(st.integers(1, 3))
    return req


def c_empty_arrays(draw, req):
    what = draw(st.sampled_from(["agents", "t", "points", "targets"]))
    if what == "agents":
        req["agents"] = []
    elif what == "t":
        a = _agent(draw, req)
        a["t"], a["x"], a["y"] = [], [], []
    elif what == "points" and req["lanes"]:
        draw(st.sampled_from(req["lanes"]))["points"] = []
    else:
        req["targets"] = []
    return req


def c_huge_arrays(draw, req):
    what = draw(st.sampled_from(["history", "agents", "lanes", "points", "targets"]))
    if what == "history":
        a = _agent(draw, req)
        n = TEST_LIMITS["max_history_points"] + draw(st.integers(1, 50))
        a.update(t=[0.01 * k for k in range(n)], x=[0.0] * n, y=[0.0] * n)
        for k in ("vx", "vy", "heading"):
            a.pop(k, None)
    elif what == "agents":
        base = req["agents"][0]
        req["agents"] += [{**copy.deepcopy(base), "id": f"clone{k}"} for k in range(TEST_LIMITS["max_agents"])]
    elif what == "lanes":
        req["lanes"] = [{"id": f"l{k}", "points": [[0.0, k], [1.0, k]]} for k in range(TEST_LIMITS["max_lanes"] + 1)]
    elif what == "points":
        req["lanes"] = [{"id": "long", "points": [[0.5 * k, 0.0] for k in range(TEST_LIMITS["max_lane_points"] + 1)]}]
    else:
        req["targets"] = [a["id"] for a in req["agents"]] * (TEST_LIMITS["max_targets"] + 1)
    return req


def c_ids(draw, req):
    a = _agent(draw, req)
    choice = draw(st.sampled_from(["empty", "long", "duplicate", "unicode", "nul"]))
    if choice == "empty":
        a["id"] = ""
    elif choice == "long":
        a["id"] = "é" * (TEST_LIMITS.get("max_id_length", 128) + draw(st.integers(1, 1000)))
    elif choice == "duplicate":
        a["id"] = req["agents"][0]["id"] if a is not req["agents"][0] else a["id"]
        req["agents"].append(copy.deepcopy(a))
    elif choice == "unicode":
        a["id"] = draw(st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=40))
    else:
        a["id"] = "a\x00b\u202e\U0001F697"
    return req


def c_targets(draw, req):
    ids = [a["id"] for a in req["agents"]]
    choice = draw(st.sampled_from(["unknown", "duplicate", "short_history", "unicode"]))
    if choice == "unknown":
        req["targets"] = ids[:1] + ["ghost-" + draw(IDS)]
    elif choice == "duplicate":
        req["targets"] = ids[:1] * 2
    elif choice == "short_history":
        a = _agent(draw, req)
        a.update(t=a["t"][-2:], x=a["x"][-2:], y=a["y"][-2:])
        for k in ("vx", "vy", "heading"):
            if k in a:
                a[k] = a[k][-2:]
        req["targets"] = [a["id"]]
    else:
        req["targets"] = [draw(IDS)]
    return req


def c_num_modes(draw, req):
    req["num_modes"] = draw(st.sampled_from([0, -1, NUM_MODES + 1, 10**9, -(2**31)]))
    return req


def c_agent_type(draw, req):
    _agent(draw, req)["type"] = draw(st.text(max_size=10).filter(lambda s: s not in AGENT_TYPES))
    return req


def c_lane_shape(draw, req):
    lane = {"id": "bad", "points": [[0.0, 0.0]]}
    choice = draw(st.sampled_from(["one_point", "nan", "far"]))
    if choice == "nan":
        lane["points"] = [[0.0, 0.0], [draw(BAD_FLOATS), 1.0]]
    elif choice == "far":
        lane["points"] = [[0.0, 0.0], [2 * TEST_LIMITS["max_coordinate"], 0.0]]
    req["lanes"] = req["lanes"] + [lane]
    return req


def c_size(draw, req):
    a = _agent(draw, req)
    a["length"] = draw(st.sampled_from([0.0, -1.0, 101.0, math.nan, math.inf]))
    return req


TYPED: tuple[Corruption, ...] = (c_bad_float, c_unsorted_or_duplicate_times, c_length_mismatch, c_empty_arrays,
                                 c_huge_arrays, c_ids, c_targets, c_num_modes, c_agent_type, c_lane_shape, c_size)


def c_wrong_type(draw, req):
    where = draw(st.sampled_from(["agents", "agent", "column", "element", "lanes", "point", "targets",
                                  "num_modes", "mc", "scene_id", "root_field"]))
    value = draw(WRONG_TYPES)
    if where == "agents":
        req["agents"] = value
    elif where == "agent":
        req["agents"][0] = value
    elif where == "column":
        a = _agent(draw, req)
        a[_column(draw, a)] = value
    elif where == "element":
        a = _agent(draw, req)
        a[_column(draw, a)][0] = value
    elif where == "lanes":
        req["lanes"] = value
    elif where == "point" and req["lanes"]:
        req["lanes"][0]["points"][0] = value
    elif where == "targets":
        req["targets"] = value
    elif where == "root_field":
        req["unexpected_" + draw(st.text(max_size=5))] = value
    else:
        req[where] = value
    return req


def c_deep_nesting(draw, req):
    depth = draw(st.integers(10, 3000))
    nested: Any = 0.0
    for _ in range(min(depth, 60)):  # json.dumps recursion; deeper bodies are in raw_bodies
        nested = [nested]
    where = draw(st.sampled_from(["agents", "x", "targets", "scene_id"]))
    if where == "x":
        _agent(draw, req)["x"] = nested
    else:
        req[where] = nested
    return req


def c_unknown_agent_field(draw, req):
    _agent(draw, req)[draw(st.sampled_from(["heading_deg", "speed", "", "T"]))] = draw(WRONG_TYPES | BAD_FLOATS)
    return req


UNTYPED: tuple[Corruption, ...] = (c_wrong_type, c_deep_nesting, c_unknown_agent_field)


@st.composite
def corrupted_requests(draw, typed_only: bool = False) -> dict[str, Any]:
    req = copy.deepcopy(draw(valid_requests()))
    pool = TYPED if typed_only else TYPED + UNTYPED
    for corrupt in draw(st.lists(st.sampled_from(pool), min_size=1, max_size=3)):
        try:
            req = corrupt(draw, req)
        except (TypeError, KeyError, IndexError, AttributeError):  # an earlier corruption changed the shape
            continue
    return req


def encode(req: Any) -> bytes:
    """JSON with NaN / Infinity tokens where the request has them (what a careless client sends)."""
    return json.dumps(req, allow_nan=True).encode()


@st.composite
def raw_bodies(draw) -> bytes:
    kind = draw(st.sampled_from(["binary", "text", "truncated", "nested", "numbers", "bom"]))
    if kind == "binary":
        return draw(st.binary(max_size=2000))
    if kind == "text":
        return draw(st.text(max_size=500)).encode("utf-8", "surrogatepass")
    if kind == "truncated":
        body = encode(draw(valid_requests()))
        return body[:draw(st.integers(0, len(body) - 1))]
    if kind == "nested":
        depth = draw(st.integers(1, 100_000))
        opener, closer = draw(st.sampled_from([(b"[", b"]"), (b'{"agents":', b"}")]))
        return opener * depth + b"0" + closer * depth
    if kind == "numbers":
        return draw(st.sampled_from([b"1e999999", b"-0", b"NaN", b"null", b"[]", b"{}", b'"agents"', b"true"]))
    return b"\xef\xbb\xbf" + encode(draw(valid_requests()))
