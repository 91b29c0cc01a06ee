"""Argoverse 2 motion forecasting scenarios, read directly with pyarrow and json.

The ``av2`` package is not used: it pulls numba, kornia, opencv, av and an unpinned torch
(SPEC section 3). The on-disk format is simple and documented, so it is read as it is::

    <split>/<scenario_id>/scenario_<scenario_id>.parquet       one row per (track, timestep)
    <split>/<scenario_id>/log_map_archive_<scenario_id>.json   the scenario's static map

- Parquet columns used: ``observed``, ``track_id``, ``object_type``, ``object_category``,
  ``timestep``, ``position_x``, ``position_y``, ``heading``, ``velocity_x``, ``velocity_y``,
  ``focal_track_id``, ``scenario_id`` (plus the constant ``start_timestamp``,
  ``end_timestamp``, ``num_timestamps``, ``city`` columns of the format, which are not needed).
  Time is ``timestep * 0.1`` s (10 Hz, 110 steps = 11 s). Recorded heading and velocity are kept.
- Map: every ``lane_segments`` entry becomes a lane whose centreline is the midpoint of
  ``left_lane_boundary`` and ``right_lane_boundary`` (lists of ``{x, y, z}``), both resampled by
  arc length to a common count first (as ``av2``'s ``compute_midpoint_line`` does). A stored
  ``centerline``, present in some exported maps, is not needed and not used.

One window per scenario, at the format's own current time: the last ``observed`` timestep of
the focal track (49 = 4.9 s in train/val; test scenarios hold only those 5 s, so their windows
have no future). Targets are the focal track (``object_category`` 3) and the scored tracks (2)
observed at that time, one ``Scene`` each, as ``model.data.windows.cut_windows`` produces;
``stride_s`` is accepted for the common loader interface and unused, since AV2 scenarios are cut
already. Tracks are resampled onto the profile grid ``t_now + k * profile.dt`` (e.g. 0.5 s for the
urban profile) and trimmed to the profile's history and future.

Split rule: the official folders. A scenario belongs to the split named by the nearest folder
called ``train``, ``val`` or ``test`` on its path; ``split=None`` reads everything. A folder of
scenarios with no such parent (e.g. a single downloaded scenario) is read whatever split is
asked, so point the loader at the official layout to get disjoint splits.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from model.config import Profile
from model.data.commonroad import resample_on_grid, resample_polyline
from model.data.windows import scoped_agent_id, trim_track, window_scene_id
from model.scene import DEFAULT_SIZE, AgentTrack, Lane, Scene

SOURCE = "av2"
SPLIT_NAMES = ("train", "val", "test")
AV2_DT = 0.1
FOCAL, SCORED = 3, 2
TARGET_CATEGORIES = (FOCAL, SCORED)
REQUIRED_COLUMNS: dict[str, tuple[str, ...]] = {
    "observed": ("bool",),
    "track_id": ("string", "large_string"),
    "object_type": ("string", "large_string"),
    "object_category": ("int", "uint"),
    "timestep": ("int", "uint"),
    "position_x": ("double", "float"),
    "position_y": ("double", "float"),
    "heading": ("double", "float"),
    "velocity_x": ("double", "float"),
    "velocity_y": ("double", "float"),
    "focal_track_id": ("string", "large_string"),
    "scenario_id": ("string", "large_string"),
}
# AV2 object types -> our agent types (motorcyclists ride in lanes at vehicle speed: vehicles,
# as CommonRoad's motorcycles); parked/static objects stay in the scene as "unknown".
OBJECT_TYPES: dict[str, str] = {
    "vehicle": "vehicle", "bus": "vehicle", "motorcyclist": "vehicle",
    "cyclist": "cyclist", "pedestrian": "pedestrian",
    "riderless_bicycle": "unknown", "static": "unknown", "background": "unknown",
    "construction": "unknown", "unknown": "unknown",
}
# AV2 records no box sizes: typical ones per object type.
OBJECT_SIZES: dict[str, tuple[float, float]] = {
    "vehicle": DEFAULT_SIZE["vehicle"], "bus": (12.0, 2.5), "motorcyclist": (2.0, 0.8),
    "cyclist": DEFAULT_SIZE["cyclist"], "pedestrian": DEFAULT_SIZE["pedestrian"],
    "riderless_bicycle": (1.8, 0.6),
}
CENTERLINE_SPACING_M = 1.0  # bounds are resampled at least this densely before the midpoint


@dataclass
class AV2Track:
    """One track of a scenario at the format's 10 Hz.

    Attributes:
        id: ``track_id``; object_type: AV2 type; category: ``object_category``.
        steps: ``[N]`` timesteps, strictly increasing; observed: ``[N]`` bool.
        xy: ``[N, 2]``; heading: ``[N]``; velocity: ``[N, 2]``.
    """

    id: str
    object_type: str
    category: int
    steps: np.ndarray
    observed: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    velocity: np.ndarray

    def agent_track(self) -> AgentTrack:
        agent_type = OBJECT_TYPES[self.object_type]
        length, width = OBJECT_SIZES.get(self.object_type, DEFAULT_SIZE[agent_type])
        return AgentTrack(self.id, agent_type, self.steps * AV2_DT, self.xy[:, 0], self.xy[:, 1],
                          self.velocity[:, 0], self.velocity[:, 1], self.heading, length, width)


@dataclass
class AV2Scenario:
    """A parsed scenario: its tracks (file order of first appearance), focal id and lanes."""

    scenario_id: str
    path: Path
    focal_track_id: str
    tracks: list[AV2Track]
    lanes: list[Lane]

    def track(self, track_id: str) -> AV2Track:
        for tr in self.tracks:
            if tr.id == track_id:
                return tr
        raise KeyError(f"{self.path}: no track {track_id!r}")


# ----------------------------------------------------------------------------- scenario parquet


def _check_schema(path: Path, schema: pa.Schema) -> None:
    for name, kinds in REQUIRED_COLUMNS.items():
        if name not in schema.names:
            raise ValueError(f"{path}: column {name!r} missing (an AV2 scenario parquet has "
                             f"{sorted(REQUIRED_COLUMNS)})")
        kind = str(schema.field(name).type)
        if not kind.startswith(kinds):
            raise ValueError(f"{path}: column {name!r} has type {kind}, expected {kinds[0]}")


def _bad_rows(path: Path, column: str, rows: np.ndarray, what: str) -> ValueError:
    first = ", ".join(str(int(r)) for r in rows[:5])
    return ValueError(f"{path}: column {column!r}, row(s) {first}: {what}")


def read_scenario_table(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a scenario parquet as numpy arrays, validated (row numbers 0-based)."""
    path = Path(path)
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as e:
        raise ValueError(f"{path}: not a readable parquet file: {e}") from None
    _check_schema(path, table.schema)
    cols: dict[str, np.ndarray] = {}
    for name in REQUIRED_COLUMNS:
        col = table.column(name)
        if col.null_count:
            nulls = np.flatnonzero(np.asarray(col.is_null()))
            raise _bad_rows(path, name, nulls, "null value")
        cols[name] = np.asarray(col.to_numpy(zero_copy_only=False))
    for name in ("position_x", "position_y", "heading", "velocity_x", "velocity_y"):
        bad = np.flatnonzero(~np.isfinite(cols[name].astype(np.float64)))
        if bad.size:
            raise _bad_rows(path, name, bad, "not finite")
    if table.num_rows == 0:
        raise ValueError(f"{path}: no rows")
    for name in ("focal_track_id", "scenario_id"):
        if len(set(cols[name].tolist())) != 1:
            raise ValueError(f"{path}: column {name!r} must hold one value, has "
                             f"{sorted(set(cols[name].tolist()))[:3]}")
    unknown = sorted(set(cols["object_type"].tolist()) - set(OBJECT_TYPES))
    if unknown:
        rows = np.flatnonzero(np.isin(cols["object_type"], unknown))
        raise _bad_rows(path, "object_type", rows, f"unknown type {unknown[0]!r}; AV2 has "
                        f"{sorted(OBJECT_TYPES)}")
    return cols


def _tracks(path: Path, cols: dict[str, np.ndarray]) -> list[AV2Track]:
    ids, steps = cols["track_id"], cols["timestep"].astype(np.int64)
    order = np.lexsort((steps, ids))
    sorted_ids = ids[order]
    bounds = np.flatnonzero(sorted_ids[1:] != sorted_ids[:-1]) + 1
    tracks = []
    for rows in np.split(order, bounds):
        dup = np.flatnonzero(np.diff(steps[rows]) == 0)
        if dup.size:
            raise _bad_rows(path, "timestep", rows[dup[:1]].tolist() + rows[dup[:1] + 1].tolist(),
                            f"track {ids[rows[0]]!r} has two rows at timestep "
                            f"{steps[rows[dup[0]]]}")
        cats = set(cols["object_category"][rows].tolist())
        types = set(cols["object_type"][rows].tolist())
        if len(cats) != 1 or len(types) != 1:
            raise _bad_rows(path, "object_category" if len(cats) != 1 else "object_type", rows,
                            f"track {ids[rows[0]]!r} changes category or type")
        tracks.append(AV2Track(
            str(ids[rows[0]]), types.pop(), int(cats.pop()), steps[rows],
            cols["observed"][rows].astype(bool),
            np.stack([cols["position_x"][rows], cols["position_y"][rows]], -1).astype(np.float64),
            cols["heading"][rows].astype(np.float64),
            np.stack([cols["velocity_x"][rows], cols["velocity_y"][rows]], -1).astype(np.float64)))
    first_row = {tr.id: int(np.flatnonzero(ids == tr.id)[0]) for tr in tracks}
    return sorted(tracks, key=lambda tr: first_row[tr.id])


# ----------------------------------------------------------------------------- map JSON


def _polyline(path: Path, lane_id: str, key: str, value: Any) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise ValueError(f"{path}: lane_segments[{lane_id}].{key} must be a non-empty list of "
                         "{x, y, z}")
    try:
        pts = np.asarray([[float(p["x"]), float(p["y"])] for p in value], dtype=np.float64)
    except (TypeError, KeyError, ValueError):
        raise ValueError(f"{path}: lane_segments[{lane_id}].{key}: every point needs numeric "
                         "x and y") from None
    if not np.isfinite(pts).all():
        raise ValueError(f"{path}: lane_segments[{lane_id}].{key}: non-finite coordinate")
    return pts


def midpoint_centerline(left: np.ndarray, right: np.ndarray,
                        spacing: float = CENTERLINE_SPACING_M) -> np.ndarray:
    """Centreline of a lane from its boundaries ``[P, 2]`` (driving direction).

    Both boundaries are resampled by arc length to the same count (the larger of their point
    counts and one point per ``spacing`` metres of the longer one), then averaged pointwise.
    """
    lengths = [float(np.hypot(*np.diff(b, axis=0).T).sum()) if len(b) > 1 else 0.0
               for b in (left, right)]
    n = max(left.shape[0], right.shape[0], int(np.ceil(max(lengths) / spacing)) + 1, 2)
    return 0.5 * (resample_polyline(left, n) + resample_polyline(right, n))


def read_map_lanes(path: str | Path) -> list[Lane]:
    """Lane centrelines of a ``log_map_archive_*.json`` (see ``midpoint_centerline``)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}:{e.lineno}: corrupt map JSON: {e.msg}") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e}") from None
    segments = data.get("lane_segments") if isinstance(data, dict) else None
    if not isinstance(segments, dict):
        raise ValueError(f"{path}: no 'lane_segments' object (an AV2 map has drivable_areas, "
                         "lane_segments, pedestrian_crossings)")
    lanes = []
    for key, seg in segments.items():
        if not isinstance(seg, dict):
            raise ValueError(f"{path}: lane_segments[{key}] is not an object")
        for field in ("left_lane_boundary", "right_lane_boundary"):
            if field not in seg:
                raise ValueError(f"{path}: lane_segments[{key}] has no {field!r}")
        left = _polyline(path, key, "left_lane_boundary", seg["left_lane_boundary"])
        right = _polyline(path, key, "right_lane_boundary", seg["right_lane_boundary"])
        lanes.append(Lane(str(seg.get("id", key)), midpoint_centerline(left, right)))
    return lanes


# ----------------------------------------------------------------------------- scenarios


def map_file(scenario_file: Path, scenario_id: str) -> Path:
    """The map JSON beside a scenario parquet."""
    exact = scenario_file.parent / f"log_map_archive_{scenario_id}.json"
    if exact.is_file():
        return exact
    found = sorted(scenario_file.parent.glob("log_map_archive_*.json"))
    if len(found) == 1:
        return found[0]
    raise FileNotFoundError(f"{scenario_file}: no map {exact.name} beside it")


def parse_scenario(path: str | Path) -> AV2Scenario:
    """Tracks and lanes of one ``scenario_<id>.parquet`` and the map beside it."""
    path = Path(path)
    cols = read_scenario_table(path)
    scenario_id = str(cols["scenario_id"][0])
    focal = str(cols["focal_track_id"][0])
    tracks = _tracks(path, cols)
    if focal not in {tr.id for tr in tracks}:
        raise ValueError(f"{path}: focal_track_id {focal!r} has no rows")
    lanes = read_map_lanes(map_file(path, scenario_id))
    return AV2Scenario(scenario_id, path, focal, tracks, lanes)


def current_time(scenario: AV2Scenario) -> float:
    """The format's current time: the focal track's last observed timestep, in seconds."""
    focal = scenario.track(scenario.focal_track_id)
    if not focal.observed.any():
        raise ValueError(f"{scenario.path}: focal track {focal.id!r} has no observed row")
    return float(focal.steps[focal.observed].max()) * AV2_DT


def scenario_scenes(scenario: AV2Scenario, profile: Profile) -> Iterator[Scene]:
    """One scene per target (focal first, then scored tracks observed at the current time)."""
    t_now = current_time(scenario)
    lo, hi = t_now - profile.history_seconds, t_now + profile.future_seconds
    rec = scenario.scenario_id
    agents: list[AgentTrack] = []
    target_ids: list[str] = []
    for tr in scenario.tracks:
        gridded = resample_on_grid(tr.agent_track(), profile.dt, t_now, max_gap_s=1.5 * AV2_DT)
        if gridded is None or gridded.t[0] > t_now + 1e-3:
            continue  # appears only after the current time: unknown to a forecaster
        trimmed = trim_track(gridded, lo, hi, scoped_agent_id(rec, tr.id))
        if trimmed is None:
            continue
        agents.append(trimmed)
        observed_now = bool(np.any(np.abs(trimmed.t - t_now) < 1e-3))
        if tr.category in TARGET_CATEGORIES and observed_now:
            target_ids.append(tr.id)
    target_ids.sort(key=lambda i: i != scenario.focal_track_id)
    for tid in target_ids:
        yield Scene(window_scene_id(SOURCE, rec, t_now, tid), list(agents), scenario.lanes,
                    [scoped_agent_id(rec, tid)], t_now, SOURCE,
                    labels={"focal": int(tid == scenario.focal_track_id)})


def split_of(file: Path, root: Path) -> str | None:
    """Nearest ``train``/``val``/``test`` folder between ``file`` and ``root``, else ``root``
    itself or its parent when so named (a path pointing into a split), else None."""
    for parent in file.relative_to(root).parents:
        if parent.name in SPLIT_NAMES:
            return parent.name
    resolved = root.resolve()
    for folder in (resolved, resolved.parent):
        if folder.name in SPLIT_NAMES:
            return folder.name
    return None


def scenario_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such AV2 scenario file or folder")
    files = sorted(path.rglob("scenario_*.parquet"))
    if not files:
        raise FileNotFoundError(f"{path}: no scenario_*.parquet below it")
    return files


def load_scenes(path: str | Path, profile: Profile, split: str | None = None,
                stride_s: float = 1.0) -> Iterator[Scene]:
    """Scenes of every AV2 scenario under ``path`` in ``split`` (see the module docstring)."""
    if split is not None and split not in SPLIT_NAMES:
        raise ValueError(f"split must be one of {SPLIT_NAMES} or None, got {split!r}")
    path = Path(path)
    root = path.parent if path.is_file() else path
    for f in scenario_files(path):
        folder_split = split_of(f, root)
        if split is not None and folder_split is not None and folder_split != split:
            continue
        yield from scenario_scenes(parse_scenario(f), profile)
