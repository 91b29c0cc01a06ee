"""CommonRoad 2020a XML scenarios (e.g. NGSIM US-101 converted by TU Munich), read directly.

Read with lxml, not with ``commonroad-io``: that package pins ``protobuf==3.20.2`` and cannot share
the service environment (SPEC section 3). What is read:

- ``<commonRoad timeStepSize>``: the scenario step ``dt`` (0.1 s for NGSIM);
- ``<lanelet>``: the centreline is the pointwise midpoint of ``leftBound`` and ``rightBound``
  (both resampled to the same number of points by arc length when their counts differ), in the
  driving direction;
- ``<dynamicObstacle>``: ``type``, ``shape/rectangle`` length and width (circles and polygons are
  accepted too), and the centre ``position/point`` at ``initialState`` and every
  ``trajectory/state`` (time = ``time/exact`` x ``dt``).

Current kinematics come from positions up to now. A stored ``orientation`` (and the speed along
it) points towards the *next* position, so it carries a little of the future; velocity is the
backward difference over one model step, ``v(t) = (p(t) - p(t - dt_model)) / dt_model``, and the
heading its direction (held while the agent is slower than ``MIN_SPEED_FOR_HEADING``). Only the
first state of a track, which has no past, uses a forward difference. Tracks are then resampled
onto the profile's time grid (multiples of ``profile.dt`` from the scenario start, e.g. 0.2 s for
the highway profile) and cut into one-target windows by ``model.data.windows.cut_windows``;
a target needs its whole future and at least ``MIN_HISTORY_S`` (1 s) of history, the rest of the
history being padded and masked.

Files of one recording group (``USA_US101-<group>_<config>_T-<n>``) repeat the same vehicles.
Within a group the files are aligned on one timeline (the time offset that makes the same
obstacle id sit at the same positions) and a track is kept once: an obstacle id whose states
overlap in time and agree in position is merged, not duplicated. A file that shares no vehicle
with the others of its group keeps its own timeline.

Split rule (by recording group, so no vehicle is in two splits): ``train`` = groups 1-12,
``val`` = 13-14, ``test`` = 15-20; ``split=None`` reads every group. Explicit choices override it,
as keyword arguments or in the path's query string::

    load_scenes("DIR", profile, groups=range(1, 15))        # restrict to these groups
    load_scenes("DIR?groups=1-14", profile, split="train")    # intersected with the split rule
    load_scenes("DIR?train=1-14&val=13,14&test=15-20", profile, split="test")  # own split lists
    load_scenes("DIR?slices=23-26", profile)                 # only these files of each group

A *slice* is a file's config number (``USA_Lanker-2_<slice>_T-1``: NGSIM Lankershim is one
recording group cut into 26 consecutive slices). With ``split_by=slice`` the split lists name
slices instead of groups, for data that is one recording group::

    load_scenes("DIR?split_by=slice&train=1-18&val=19-22&test=23-26", profile, split="test")

Slices of one group can record the same moments, under other obstacle ids and even in a shifted
frame (in the Lankershim copy slices 16-26 repeat slices 1-15: 24 is 5 with new ids, 14 is 13
two seconds later and 8.9 m away), which the id-based merge below cannot see. So every listed slice
is read, and windows are deduplicated by what they hold (``window_fingerprint``: the target's
size, its place on the map, its future and the agents around it). A
(vehicle, moment) recorded by slices of several splits goes to the first of test, val, train
among them: no training window repeats a validation or test one, and the test split is every
window its slices recorded.

``path`` may be a folder (every ``*.xml`` in it) or one file. Corrupt or truncated XML raises a
``ValueError`` naming the file and line; a missing element or attribute raises one naming the
file, the line of its parent and the element.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, Mapping

import numpy as np
from lxml import etree

from model.config import Profile
from model.data.windows import cut_windows, scoped_agent_id
from model.scene import AgentTrack, Lane, Scene
from model.transforms import causal_kinematics, resample_track

SOURCE = "commonroad"
# Every obstacle of the NGSIM conversion starts at the scenario's first step and lasts 8-12.6 s,
# so demanding the whole 2.8 s history keeps only ~360 windows of the 18 groups; a target with
# at least 1 s of observed history (the rest padded and masked) gives 972.
MIN_HISTORY_S = 1.0
SPLIT_NAMES = ("train", "val", "test")
DEFAULT_SPLIT_GROUPS: dict[str, tuple[int, ...]] = {
    "train": tuple(range(1, 13)),
    "val": (13, 14),
    "test": tuple(range(15, 21)),
}
# CommonRoad 2020a obstacle types -> our agent types. Motorcycles drive in lanes at vehicle speed,
# so they are vehicles here; only bicycles are cyclists.
OBSTACLE_TYPES: dict[str, str] = {
    "car": "vehicle", "truck": "vehicle", "bus": "vehicle", "taxi": "vehicle",
    "priorityVehicle": "vehicle", "parkedVehicle": "vehicle", "motorcycle": "vehicle",
    "bicycle": "cyclist", "pedestrian": "pedestrian",
    "train": "unknown", "constructionZone": "unknown", "roadBoundary": "unknown",
    "building": "unknown", "pillar": "unknown", "median_strip": "unknown", "unknown": "unknown",
}
# benchmark id: COUNTRY_SCENE-MAP_CONFIG_T-PREDICTION, e.g. USA_US101-3_1_T-1
BENCHMARK_RE = re.compile(r"^(?P<location>[A-Z]{2,3}_[A-Za-z0-9]+)-(?P<group>\d+)_(?P<config>\d+)"
                          r"(?:_T-(?P<prediction>\d+))?$")
SAME_POSITION_M = 0.05  # positions of one vehicle in two files of its group agree to rounding


@dataclass
class Obstacle:
    """A dynamic obstacle as stored in one file.

    Attributes:
        id: obstacle id (``dynamicObstacle id``).
        type: our agent type.
        length, width: metres.
        steps: ``[N]`` int time steps, strictly increasing.
        xy: ``[N, 2]`` centre positions, metres.
        coverage: slice (file config number) -> first and last step of the states it recorded,
            on the same timeline as ``steps``.
    """

    id: str
    type: str
    length: float
    width: float
    steps: np.ndarray
    xy: np.ndarray
    coverage: dict[int, tuple[int, int]] = field(default_factory=dict)

    def shifted(self, offset: int) -> "Obstacle":
        """The same obstacle ``offset`` steps later on the timeline."""
        return Obstacle(self.id, self.type, self.length, self.width, self.steps + offset, self.xy,
                        {c: (a + offset, b + offset) for c, (a, b) in self.coverage.items()})

    def slices_between(self, first_step: float, last_step: float) -> set[int]:
        """Slices that recorded this obstacle at some step in ``[first_step, last_step]``."""
        return {c for c, (a, b) in self.coverage.items() if a <= last_step and b >= first_step}


@dataclass
class CommonRoadScenario:
    """One parsed XML file.

    Attributes:
        path: the file.
        benchmark_id: ``benchmarkID`` attribute (or the file stem).
        location: e.g. ``USA_US101``; group: recording group number; config: file index.
        dt: seconds per time step.
        lanes: lanelet centrelines.
        obstacles: dynamic obstacles.
    """

    path: Path
    benchmark_id: str
    location: str
    group: int
    config: int
    dt: float
    lanes: list[Lane]
    obstacles: list[Obstacle]

    @property
    def recording(self) -> str:
        """Recording group id, e.g. ``USA_US101-3``."""
        return f"{self.location}-{self.group}"


# ----------------------------------------------------------------------------- XML helpers


def _where(path: Path, elem: etree._Element) -> str:
    ident = elem.get("id")
    tag = f"<{elem.tag} id={ident!r}>" if ident is not None else f"<{elem.tag}>"
    return f"{path}:{elem.sourceline}: {tag}"


def _child(path: Path, elem: etree._Element, tag: str) -> etree._Element:
    found = elem.find(tag)
    if found is None:
        raise ValueError(f"{_where(path, elem)} has no <{tag}>")
    return found


def _number(path: Path, elem: etree._Element, tag: str) -> float:
    node = _child(path, elem, tag)
    try:
        value = float((node.text or "").strip())
    except ValueError:
        raise ValueError(f"{_where(path, node)} is not a number: {node.text!r}") from None
    if not np.isfinite(value):
        raise ValueError(f"{_where(path, node)} is not finite: {node.text!r}")
    return value


def _point(path: Path, elem: etree._Element) -> tuple[float, float]:
    return _number(path, elem, "x"), _number(path, elem, "y")


def parse_benchmark_id(name: str) -> tuple[str, int, int]:
    """``"USA_US101-3_1_T-1"`` -> ``("USA_US101", 3, 1)``."""
    m = BENCHMARK_RE.match(name)
    if m is None:
        raise ValueError(f"{name!r} is not a CommonRoad benchmark id "
                         "(COUNTRY_SCENE-GROUP_CONFIG_T-N, e.g. USA_US101-3_1_T-1)")
    return m["location"], int(m["group"]), int(m["config"])


# ----------------------------------------------------------------------------- geometry


def resample_polyline(points: np.ndarray, n: int) -> np.ndarray:
    """``[P, 2]`` polyline -> ``[n, 2]`` points equally spaced by arc length (ends kept)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if points.shape[0] == 1:
        return np.repeat(points, n, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    if s[-1] <= 0.0:
        return np.repeat(points[:1], n, axis=0)
    si = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(si, s, points[:, 0]), np.interp(si, s, points[:, 1])], axis=-1)


def centerline_from_bounds(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Midpoints of a lane's left and right bounds ``[P, 2]`` (same driving direction).

    Bounds with different point counts are both resampled by arc length to the larger count,
    so that point ``i`` of each lies at the same fraction of its length.
    """
    left = np.asarray(left, dtype=np.float64).reshape(-1, 2)
    right = np.asarray(right, dtype=np.float64).reshape(-1, 2)
    if left.shape[0] == 0 or right.shape[0] == 0:
        raise ValueError("lane bound without points")
    if left.shape[0] != right.shape[0]:
        n = max(left.shape[0], right.shape[0], 2)
        left, right = resample_polyline(left, n), resample_polyline(right, n)
    return 0.5 * (left + right)


# ----------------------------------------------------------------------------- parsing


def _parse_bound(path: Path, lanelet: etree._Element, tag: str) -> np.ndarray:
    bound = _child(path, lanelet, tag)
    pts = [_point(path, p) for p in bound.findall("point")]
    if not pts:
        raise ValueError(f"{_where(path, bound)} of lanelet {lanelet.get('id')!r} has no <point>")
    return np.asarray(pts, dtype=np.float64)


def _parse_lanelet(path: Path, elem: etree._Element) -> Lane:
    ident = elem.get("id")
    if ident is None:
        raise ValueError(f"{_where(path, elem)} has no id attribute")
    left = _parse_bound(path, elem, "leftBound")
    right = _parse_bound(path, elem, "rightBound")
    return Lane(ident, centerline_from_bounds(left, right))


def _parse_shape(path: Path, obstacle: etree._Element) -> tuple[float, float]:
    shape = _child(path, obstacle, "shape")
    rect = shape.find("rectangle")
    if rect is not None:
        return _number(path, rect, "length"), _number(path, rect, "width")
    circle = shape.find("circle")
    if circle is not None:
        d = 2.0 * _number(path, circle, "radius")
        return d, d
    polygon = shape.find("polygon")
    if polygon is not None:
        pts = np.asarray([_point(path, p) for p in polygon.findall("point")])
        if pts.shape[0] < 3:
            raise ValueError(f"{_where(path, polygon)} needs at least 3 <point>")
        ext = pts.max(axis=0) - pts.min(axis=0)
        return float(ext.max()), float(ext.min())
    raise ValueError(f"{_where(path, shape)} has no <rectangle>, <circle> or <polygon>")


def _parse_state(path: Path, state: etree._Element) -> tuple[int, float, float]:
    position = _child(path, state, "position")
    point = position.find("point")
    if point is None:
        raise ValueError(f"{_where(path, position)} has no exact <point> (only exact positions "
                         "of recorded trajectories are supported)")
    time = _child(path, state, "time")
    step = _number(path, time, "exact")
    if step != int(step):
        raise ValueError(f"{_where(path, time)} is not an integer time step: {step}")
    x, y = _point(path, point)
    return int(step), x, y


def _parse_obstacle(path: Path, elem: etree._Element) -> Obstacle:
    ident = elem.get("id")
    if ident is None:
        raise ValueError(f"{_where(path, elem)} has no id attribute")
    type_node = _child(path, elem, "type")
    raw_type = (type_node.text or "").strip()
    if raw_type not in OBSTACLE_TYPES:
        raise ValueError(f"{_where(path, type_node)}: unknown obstacle type {raw_type!r}; "
                         f"CommonRoad 2020a has {sorted(OBSTACLE_TYPES)}")
    length, width = _parse_shape(path, elem)
    states = [_parse_state(path, _child(path, elem, "initialState"))]
    trajectory = elem.find("trajectory")
    if trajectory is not None:
        states += [_parse_state(path, s) for s in trajectory.findall("state")]
    steps = np.asarray([s[0] for s in states], dtype=np.int64)
    bad = np.flatnonzero(np.diff(steps) <= 0)
    if bad.size:
        node = trajectory.findall("state")[int(bad[0])] if trajectory is not None else elem
        raise ValueError(f"{_where(path, node)}: time steps of obstacle {ident!r} are not "
                         f"strictly increasing ({steps[bad[0]]} then {steps[bad[0] + 1]})")
    xy = np.asarray([s[1:] for s in states], dtype=np.float64)
    return Obstacle(ident, OBSTACLE_TYPES[raw_type], length, width, steps, xy)


def parse_scenario(path: str | Path) -> CommonRoadScenario:
    """Parse one CommonRoad 2020a XML file (lanelets and dynamic obstacles)."""
    path = Path(path)
    try:
        root = etree.parse(str(path), etree.XMLParser(remove_comments=True)).getroot()
    except etree.XMLSyntaxError as e:
        raise ValueError(f"{path}:{e.lineno}: corrupt or truncated XML: {e.msg}") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e}") from None
    if root.tag != "commonRoad":
        raise ValueError(f"{_where(path, root)} is not a CommonRoad scenario (root must be "
                         "<commonRoad>)")
    benchmark_id = root.get("benchmarkID") or path.stem
    location, group, config = parse_benchmark_id(path.stem)
    dt_attr = root.get("timeStepSize")
    if dt_attr is None:
        raise ValueError(f"{_where(path, root)} has no timeStepSize attribute")
    try:
        dt = float(dt_attr)
    except ValueError:
        raise ValueError(f"{_where(path, root)}: timeStepSize {dt_attr!r} is not a "
                         "number") from None
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"{_where(path, root)}: timeStepSize must be positive, got {dt_attr!r}")
    lanes = [_parse_lanelet(path, e) for e in root.iterfind("lanelet")]
    obstacles = [_parse_obstacle(path, e) for e in root.iterfind("dynamicObstacle")]
    for obs in obstacles:
        obs.coverage = {config: (int(obs.steps[0]), int(obs.steps[-1]))}
    seen: dict[str, int] = {}
    for e, obs in zip(root.iterfind("dynamicObstacle"), obstacles):
        if obs.id in seen:
            raise ValueError(f"{_where(path, e)}: obstacle id repeated (first at line "
                             f"{seen[obs.id]})")
        seen[obs.id] = e.sourceline
    return CommonRoadScenario(path, benchmark_id, location, group, config, dt, lanes, obstacles)


# ----------------------------------------------------------------------------- recording groups


@dataclass
class Recording:
    """Deduplicated tracks of one recording group on one timeline.

    Attributes:
        id: recording id (``USA_US101-3``; with ``#<benchmark id>`` for a file that could not
            be aligned with the rest of its group).
        dt: seconds per time step.
        lanes: lanelet centrelines of every file (each lanelet id once).
        obstacles: tracks, each vehicle once; ``steps`` on the recording's timeline.
        files: the files merged into it.
    """

    id: str
    dt: float
    lanes: list[Lane]
    obstacles: list[Obstacle]
    files: list[Path]


def _agree(a: Obstacle, b: Obstacle, offset: int) -> int:
    """Number of common steps where ``b`` shifted by ``offset`` sits where ``a`` does; -1 if
    they share steps but disagree somewhere."""
    common, ia, ib = np.intersect1d(a.steps, b.steps + offset, return_indices=True)
    if common.size == 0:
        return 0
    err = np.hypot(*(a.xy[ia] - b.xy[ib]).T)
    return int(common.size) if float(err.max()) <= SAME_POSITION_M else -1


def _time_offset(placed: Mapping[str, list[Obstacle]], obstacles: list[Obstacle]) -> int | None:
    """Offset (in steps) that puts ``obstacles`` on the timeline of ``placed``: the shift under
    which the most shared obstacle ids sit at the same positions; None if no id matches."""
    votes: dict[int, int] = {}
    for obs in obstacles:
        for other in placed.get(obs.id, []):
            d = np.hypot(*(other.xy - obs.xy[0]).T)
            for j in np.flatnonzero(d <= SAME_POSITION_M):
                offset = int(other.steps[j] - obs.steps[0])
                if _agree(other, obs, offset) > 0:
                    votes[offset] = votes.get(offset, 0) + 1
    if not votes:
        return None
    return max(votes, key=lambda o: (votes[o], -abs(o)))


def _merge(a: Obstacle, b: Obstacle) -> Obstacle:
    """Union of the states of one vehicle seen in two files (``a``'s values where both)."""
    extra = ~np.isin(b.steps, a.steps)
    steps = np.concatenate([a.steps, b.steps[extra]])
    xy = np.concatenate([a.xy, b.xy[extra]])
    order = np.argsort(steps, kind="stable")
    coverage = dict(a.coverage)
    for c, (lo, hi) in b.coverage.items():
        old = coverage.get(c, (lo, hi))
        coverage[c] = (min(lo, old[0]), max(hi, old[1]))
    return Obstacle(a.id, a.type, a.length, a.width, steps[order], xy[order], coverage)


def merge_group(scenarios: list[CommonRoadScenario]) -> list[Recording]:
    """Align the files of one recording group and keep each vehicle once.

    Files are taken in config order; each later file is shifted onto the group timeline by
    ``_time_offset``. An obstacle whose shifted states overlap a placed track of the same id and
    agree in position is merged into it; one that disagrees (a reused id) is kept apart.
    """
    scenarios = sorted(scenarios, key=lambda s: (s.config, str(s.path)))
    first = scenarios[0]
    for sc in scenarios[1:]:
        if abs(sc.dt - first.dt) > 1e-9:
            raise ValueError(f"{sc.path}: timeStepSize {sc.dt} differs from {first.dt} of "
                             f"{first.path} in the same recording group {first.recording}")
    main = Recording(first.recording, first.dt, [], [], [])
    placed: dict[str, list[Obstacle]] = {}
    separate: list[Recording] = []
    for k, sc in enumerate(scenarios):
        offset = 0 if k == 0 else _time_offset(placed, sc.obstacles)
        if offset is None:
            separate.append(Recording(f"{sc.recording}#{sc.benchmark_id}", sc.dt, list(sc.lanes),
                                      list(sc.obstacles), [sc.path]))
            continue
        main.files.append(sc.path)
        known_lanes = {lane.id for lane in main.lanes}
        main.lanes += [lane for lane in sc.lanes if lane.id not in known_lanes]
        for obs in sc.obstacles:
            shifted = obs.shifted(offset)
            same = placed.setdefault(obs.id, [])
            for i, other in enumerate(same):
                if _agree(other, shifted, 0) > 0:
                    same[i] = _merge(other, shifted)
                    break
            else:
                same.append(shifted)
    for ident, tracks in placed.items():
        for i, obs in enumerate(tracks):
            name = ident if i == 0 else f"{ident}~{i}"
            main.obstacles.append(Obstacle(name, obs.type, obs.length, obs.width, obs.steps,
                                           obs.xy, obs.coverage))
    return [main] + separate


# ----------------------------------------------------------------------------- kinematics


def resample_on_grid(track: AgentTrack, step: float, anchor: float = 0.0,
                     max_gap_s: float | None = None) -> AgentTrack | None:
    """A kinematically complete track at the grid times ``anchor + k * step`` it covers.

    Grid times inside a gap wider than ``max_gap_s`` between two samples are dropped (so a
    track with a hole keeps the hole). Returns None when no grid time is covered.
    """
    t = track.t
    k0 = int(np.ceil((t[0] - anchor) / step - 1e-6))
    k1 = int(np.floor((t[-1] - anchor) / step + 1e-6))
    if k1 < k0:
        return None
    grid = anchor + np.arange(k0, k1 + 1) * step
    states, valid = resample_track(track, grid)
    if max_gap_s is not None and t.shape[0] > 1:
        j = np.clip(np.searchsorted(t, grid), 1, t.shape[0] - 1)
        wide = (t[j] - t[j - 1]) > max_gap_s
        inside_gap = wide & (grid > t[j - 1] + 1e-3) & (grid < t[j] - 1e-3)
        valid &= ~inside_gap
    if not valid.any():
        return None
    states, grid = states[valid], grid[valid]
    return AgentTrack(track.id, track.type, grid, states[:, 0], states[:, 1], states[:, 2],
                      states[:, 3], states[:, 4], track.length, track.width)


def grid_track(obs: Obstacle, dt: float, profile: Profile) -> AgentTrack | None:
    """An obstacle on the profile's time grid (multiples of ``profile.dt`` from the scenario
    start) with causal kinematics derived at the file's rate; None if it covers no grid time."""
    t = obs.steps * dt
    vx, vy, heading = causal_kinematics(t, obs.xy[:, 0], obs.xy[:, 1], max(profile.dt, dt))
    raw = AgentTrack(obs.id, obs.type, t, obs.xy[:, 0], obs.xy[:, 1], vx, vy, heading,
                     obs.length, obs.width)
    return resample_on_grid(raw, profile.dt, 0.0, max_gap_s=1.5 * dt)


# ----------------------------------------------------------------------------- selection


def parse_groups(text: str) -> list[int]:
    """``"1-12,15"`` -> ``[1, ..., 12, 15]``."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi) if sep else int(lo)
        except ValueError:
            raise ValueError(f"bad group list {text!r}: {part!r} is not N or N-M") from None
        if b < a:
            raise ValueError(f"bad group list {text!r}: range {part!r} is empty")
        out += list(range(a, b + 1))
    if not out:
        raise ValueError(f"empty group list {text!r}")
    return out


SPLIT_UNITS = ("group", "slice")


def split_path(path: str | Path) -> tuple[Path, dict[str, list[int]]]:
    """``"DIR?groups=1-14&test=15-20"`` -> ``(Path("DIR"), {"groups": [...], "test": [...]})``.
    ``split_by=slice`` is returned as ``{"split_by_slice": [1]}`` (``split_by=group``: absent)."""
    text = str(path)
    base, sep, query = text.partition("?")
    options: dict[str, list[int]] = {}
    if sep:
        for item in query.split("&"):
            if not item:
                continue
            key, eq, value = item.partition("=")
            if key == "split_by":
                if value not in SPLIT_UNITS:
                    raise ValueError(f"{text}: split_by={value!r}; use split_by=group or "
                                     "split_by=slice")
                if value == "slice":
                    options["split_by_slice"] = [1]
                continue
            if not eq or key not in ("groups", "slices") + SPLIT_NAMES:
                raise ValueError(f"{text}: unknown option {item!r}; use groups=, slices=, train=, "
                                 "val=, test= with lists like 1-12,15, or split_by=slice")
            options[key] = parse_groups(value)
    if "split_by_slice" in options:
        missing = [name for name in SPLIT_NAMES if name not in options]
        if missing:
            raise ValueError(f"{text}: split_by=slice needs every split's slice list; missing "
                             f"{', '.join(f'{m}=' for m in missing)}")
    return Path(base), options


def slice_splits(options: Mapping[str, list[int]]) -> dict[int, str]:
    """With ``split_by=slice``: slice -> its split; a slice in two lists is an error."""
    owner: dict[int, str] = {}
    for name in SPLIT_NAMES:
        for c in options[name]:
            if c in owner:
                raise ValueError(f"slice {c} is in both {owner[c]}= and {name}=")
            owner[c] = name
    return owner


def selected_groups(split: str | None, groups: Iterable[int] | None = None,
                    split_groups: Mapping[str, Iterable[int]] | None = None) -> set[int] | None:
    """Groups to read: the split's groups (default rule or ``split_groups``), intersected with
    ``groups``; None means every group."""
    if split is not None and split not in SPLIT_NAMES:
        raise ValueError(f"split must be one of {SPLIT_NAMES} or None, got {split!r}")
    chosen: set[int] | None = None
    if split is not None:
        table = {**DEFAULT_SPLIT_GROUPS, **{k: tuple(v) for k, v in (split_groups or {}).items()}}
        chosen = set(table[split])
    if groups is not None:
        groups = set(int(g) for g in groups)
        chosen = groups if chosen is None else chosen & groups
    return chosen


def scenario_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such CommonRoad file or folder")
    files = sorted(path.glob("*.xml"))
    if not files:
        raise FileNotFoundError(f"{path}: no *.xml CommonRoad scenarios")
    return files


def load_recordings(path: str | Path, split: str | None = None,
                    groups: Iterable[int] | None = None,
                    split_groups: Mapping[str, Iterable[int]] | None = None) -> list[Recording]:
    """Parse and deduplicate the selected files, one ``Recording`` per group (see module doc)."""
    base, options = split_path(path)
    if groups is None and "groups" in options:
        groups = options["groups"]
    slices = set(options["slices"]) if "slices" in options else None
    if "split_by_slice" in options:
        # every listed slice is read (whatever the split): load_scenes keeps a split's windows
        listed = set(slice_splits(options))
        slices = listed if slices is None else slices & listed
        chosen = selected_groups(None, groups)
    else:
        from_query = {k: v for k, v in options.items() if k in SPLIT_NAMES}
        split_groups = {**from_query, **(split_groups or {})}
        chosen = selected_groups(split, groups, split_groups)
    by_group: dict[tuple[str, int], list[CommonRoadScenario]] = {}
    for f in scenario_files(base):
        location, group, config = parse_benchmark_id(f.stem)
        if (chosen is not None and group not in chosen) or (slices is not None and config not in slices):
            continue
        by_group.setdefault((location, group), []).append(parse_scenario(f))
    recordings: list[Recording] = []
    for key in sorted(by_group):
        recordings += merge_group(by_group[key])
    return recordings


def load_scenes(path: str | Path, profile: Profile, split: str | None = None,
                stride_s: float = 1.0, groups: Iterable[int] | None = None,
                split_groups: Mapping[str, Iterable[int]] | None = None,
                min_history_s: float | None = MIN_HISTORY_S) -> Iterator[Scene]:
    """One-target windows of the CommonRoad scenarios under ``path`` (see the module docstring
    for the split rule, the ``?groups=`` syntax and how kinematics are derived).

    ``min_history_s``: observed history a target needs (the rest is padded and masked by
    ``build_sample``), passed to ``cut_windows``; None demands the profile's whole history.
    The window grid starts at ``min_history_s`` (or the whole history) after the scenario
    start, so the two settings give different ``t_now``.
    """
    _, options = split_path(path)
    if split is not None and split not in SPLIT_NAMES:
        raise ValueError(f"split must be one of {SPLIT_NAMES} or None, got {split!r}")
    if "split_by_slice" in options:
        yield from _slice_split_windows(path, profile, split, stride_s, groups, min_history_s)
        return
    for rec in load_recordings(path, split, groups, split_groups):
        yield from _recording_windows(rec, profile, stride_s, min_history_s)


def _recording_windows(rec: Recording, profile: Profile, stride_s: float,
                       min_history_s: float | None) -> Iterator[Scene]:
    tracks = [tr for tr in (grid_track(o, rec.dt, profile) for o in rec.obstacles)
              if tr is not None]
    yield from cut_windows(tracks, rec.lanes, profile, stride_s, SOURCE, rec.id,
                           time_origin=0.0, min_history_s=min_history_s)


def _slice_split_windows(path: str | Path, profile: Profile, split: str | None, stride_s: float,
                         groups: Iterable[int] | None,
                         min_history_s: float | None) -> Iterator[Scene]:
    """``split_by=slice``: every listed slice's windows, each (vehicle, moment) once, in the
    split of highest precedence (test, val, train) among the slices that recorded it."""
    owner = slice_splits(split_path(path)[1])
    rank = {name: i for i, name in enumerate(("test", "val", "train"))}
    kept: dict[tuple, tuple[int, Scene]] = {}  # fingerprint -> (best rank, that copy)
    for rec in load_recordings(path, None, groups):
        by_id = {scoped_agent_id(rec.id, o.id): o for o in rec.obstacles}
        for scene in _recording_windows(rec, profile, stride_s, min_history_s):
            splits = _window_splits(scene, by_id[scene.target_ids[0]], owner, rec.dt, profile)
            best = min(rank[name] for name in splits)
            key = window_fingerprint(scene)
            if key not in kept or best < kept[key][0]:
                kept[key] = (best, scene)
    for best, scene in kept.values():
        if split is None or rank[split] == best:
            yield scene


def _window_splits(scene: Scene, target: Obstacle, owner: Mapping[int, str], dt: float,
                   profile: Profile) -> set[str]:
    """Splits of the slices that recorded the target from ``t_now - H`` to ``t_now + F``."""
    first = (scene.t_now - profile.history_seconds) / dt - 1e-6
    last = (scene.t_now + profile.future_seconds) / dt + 1e-6
    return {owner[c] for c in target.slices_between(first, last)}


FINGERPRINT_M = 0.1  # positions of one vehicle in two copies of a slice agree far better
FINGERPRINT_RADIUS_M = 30.0


def window_fingerprint(scene: Scene) -> tuple:
    """What identifies a (vehicle, moment) window across copies of a recording in shifted
    frames and timelines, rounded to ``FINGERPRINT_M``: the target's size, where it is on the
    map (relative to the lanes' lower-left corner), its future relative to its current position,
    and where the agents within ``FINGERPRINT_RADIUS_M`` are relative to it now and at the
    horizon (which tells apart the windows of a vehicle waiting at a light)."""
    target = scene.agent(scene.target_ids[0])
    now = int(np.argmin(np.abs(target.t - scene.t_now)))
    origin = target.xy[now]
    corner = (np.min(np.concatenate([lane.points for lane in scene.lanes]), axis=0)
              if scene.lanes else np.zeros(2))
    on_map = tuple(_grid(origin - corner))
    future = _grid(target.xy[now + 1:] - origin)
    around = []
    for k in (now, len(target) - 1):
        here, t = target.xy[k], target.t[k]
        for agent in scene.agents:
            at = np.flatnonzero(np.abs(agent.t - t) < 1e-6)
            if agent.id == target.id or at.size == 0:
                continue
            rel = agent.xy[at[0]] - here
            if float(np.hypot(*rel)) <= FINGERPRINT_RADIUS_M:
                around.append((k > now, *_grid(rel)))
    size = (round(target.length, 2), round(target.width, 2))
    return size, on_map, tuple(future.ravel()), tuple(sorted(around))


def _grid(values: np.ndarray) -> np.ndarray:
    # the grid is offset by an odd fraction of a cell: round numbers (x.x5 m) then lie far from
    # a cell boundary, where two copies' rounding errors could put them in different cells
    return np.rint(np.asarray(values) / FINGERPRINT_M + 0.137).astype(np.int64)
