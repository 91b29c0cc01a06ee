"""NGSIM US-101 / I-80 raw vehicle trajectories -> canonical windows.

Accepted files (``path`` is one file or a folder searched recursively for ``*.csv`` and
``trajectories-*.txt``):

- the US DOT "Vehicle Trajectories and Vehicle Data" CSV with a header row (columns matched
  case-insensitively: ``Vehicle_ID, Frame_ID, Total_Frames, Global_Time, Local_X, Local_Y,
  Global_X, Global_Y, v_Length, v_Width, v_Class, v_Vel, v_Acc, Lane_ID, Preceding, Following,
  Space_Headway, Time_Headway`` and optionally ``O_Zone, D_Zone, Int_ID, Section_ID, Direction,
  Movement, Location``);
- the original whitespace-separated ``trajectories-*.txt`` files without a header (the 18
  columns above, in that order).

Conversion:

- feet -> metres (positions and sizes);
- 10 Hz -> the profile's step by *frame number*: a row is kept iff ``Frame_ID`` is a multiple
  of ``dt / 0.1`` (so a dropped row never shifts the grid), ``t = Frame_ID * 0.1`` s;
- axes: ``x = Local_Y`` (along the road, the direction of travel) and ``y = -Local_X``
  (``Local_X`` grows to the right of the direction of travel, so the minus sign keeps the frame
  right-handed and headings counter-clockwise); driving along the road gives heading ~0;
- ``Local_Y`` is the front bumper: the centre is ``Local_Y - v_Length / 2``;
- ``v_Class`` 1 (motorcycle), 2 (auto), 3 (truck) -> ``vehicle``; velocity and heading are
  left to ``derive_kinematics`` (NGSIM records speed only).

Recordings: one per file, except that a file holding several locations or 15-minute periods (the
combined CSV) is split by ``Location`` and by the period start ``Global_Time - 100 * Frame_ID``
(ms, to the minute); vehicle ids are only unique within a recording.

Lanes: NGSIM ships no map. Each recording gets one straight centreline per ``Lane_ID`` (> 0)
at the median lateral position of the rows in that lane, from the smallest to the largest
longitudinal position seen in it, pointing along +x. On-ramps and off-ramps (US-101 lanes 7/8,
I-80 lane 7) therefore become straight segments at their median offset: an approximation.

Split (the pipeline of Deo & Trivedi, 2018): within each recording the vehicles are sorted by
``Vehicle_ID``; the first 70 % are train, the next 10 % val, the last 20 % test (cut at
rounded cumulative fractions). The split applies to the *target*: every window of a vehicle
lands in that vehicle's split; other vehicles appear as neighbours in any split.

Errors: a row with the wrong number of fields, a value that is not a finite number, a
non-integer id or frame, an unknown ``v_Class``, two different rows for the same vehicle and
frame, a missing column or a file that ends before the last vehicle's ``Total_Frames`` rows
raises ``ValueError`` naming the file and the 1-based line or the column. Rows repeated
verbatim (same values in every column read) are kept once.
"""

from __future__ import annotations

import csv
from array import array
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from model.config import Profile
from model.data.windows import check_split, cut_windows, group_rows, parse_number, split_by_order
from model.scene import AgentTrack, Lane, Scene

SOURCE = "ngsim"
FEET_TO_METRES = 0.3048
FRAME_SECONDS = 0.1
VEHICLE_CLASSES = {1: "vehicle", 2: "vehicle", 3: "vehicle"}  # motorcycle, auto, truck
RAW_COLUMNS: tuple[str, ...] = (
    "Vehicle_ID", "Frame_ID", "Total_Frames", "Global_Time", "Local_X", "Local_Y", "Global_X",
    "Global_Y", "v_Length", "v_Width", "v_Class", "v_Vel", "v_Acc", "Lane_ID", "Preceding",
    "Following", "Space_Headway", "Time_Headway",
)
REQUIRED_COLUMNS: tuple[str, ...] = (
    "Vehicle_ID", "Frame_ID", "Local_X", "Local_Y", "v_Length", "v_Width", "v_Class", "Lane_ID",
)
OPTIONAL_COLUMNS: tuple[str, ...] = ("Total_Frames", "Global_Time", "Location")
INT_FIELDS = ("Vehicle_ID", "Frame_ID", "v_Class", "Lane_ID", "Total_Frames")
FLOAT_FIELDS = ("Local_X", "Local_Y", "v_Length", "v_Width", "Global_Time")
PERIOD_ROUNDING_MS = 60_000


@dataclass
class NGSIMTable:
    """The rows of one file that the loader reads (all rows, before resampling).

    Attributes:
        path: the file.
        line: ``[N]`` 1-based line of each row.
        vehicle, frame, v_class, lane: ``[N]`` int64.
        local_x, local_y, length, width: ``[N]`` float64, feet, as recorded.
        total_frames: ``[N]`` int64 or None when the column is absent.
        period: ``[N]`` int64 period start (ms, rounded to the minute) or None.
        location: ``[N]`` str or None when the column is absent.
    """

    path: Path
    line: np.ndarray
    vehicle: np.ndarray
    frame: np.ndarray
    v_class: np.ndarray
    lane: np.ndarray
    local_x: np.ndarray
    local_y: np.ndarray
    length: np.ndarray
    width: np.ndarray
    total_frames: np.ndarray | None
    period: np.ndarray | None
    location: np.ndarray | None


@dataclass
class NGSIMRecording:
    """One recording (file, or location/period of a combined file) in the world frame.

    Attributes:
        name: recording name (file stem, plus ``/location-period`` for combined files).
        tracks: one track per vehicle, unscoped ids ``str(Vehicle_ID)``, sorted by id.
        lanes: straight lane centrelines from ``Lane_ID`` statistics.
        vehicle_ids: every vehicle of the recording before resampling, ascending (the split
            ranks these).
    """

    name: str
    tracks: list[AgentTrack]
    lanes: list[Lane]
    vehicle_ids: list[int]


def find_files(path: str | Path) -> list[Path]:
    """The NGSIM files at ``path`` (a file, or a folder searched recursively), sorted."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise ValueError(f"NGSIM path {path} does not exist")
    files = sorted({*path.rglob("*.csv"), *path.rglob("trajectories-*.txt")})
    if not files:
        raise ValueError(f"NGSIM folder {path} holds no *.csv or trajectories-*.txt file")
    return files


def _records(path: Path) -> Iterator[tuple[int, list[str]]]:
    """``(line, fields)`` of every non-blank line (1-based line numbers); comma-separated if
    the first non-blank line holds a comma, whitespace-separated otherwise."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        first = f.readline()
        while first and not first.strip():
            first = f.readline()
        comma = "," in first
        f.seek(0)
        if comma:
            reader = csv.reader(f)
            for fields in reader:
                if any(s.strip() for s in fields):
                    yield reader.line_num, [s.strip() for s in fields]
        else:
            line_no = 0
            for raw in iter(f.readline, ""):
                line_no += 1
                fields = raw.split()
                if fields:
                    yield line_no, fields


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _column_index(path: Path, header: list[str] | None) -> dict[str, int]:
    names = list(RAW_COLUMNS) if header is None else header
    lower = {n.lower(): i for i, n in enumerate(names)}
    index = {}
    for name in REQUIRED_COLUMNS + OPTIONAL_COLUMNS:
        if name.lower() in lower:
            index[name] = lower[name.lower()]
        elif name in REQUIRED_COLUMNS:
            raise ValueError(f"{path}: missing column {name!r} (header: {','.join(names)})")
    return index


def read_table(path: str | Path) -> NGSIMTable:
    """Parse one NGSIM file strictly (see the module docstring for the errors raised)."""
    path = Path(path)
    records = _records(path)
    try:
        first_line, first = next(records)
    except StopIteration:
        raise ValueError(f"{path}: file is empty") from None
    header = None if _is_number(first[0]) else first
    index = _column_index(path, header)
    width = len(first)
    if header is None and width != len(RAW_COLUMNS):
        raise ValueError(f"{path}:{first_line}: a file without a header row must have the "
                         f"{len(RAW_COLUMNS)} columns {', '.join(RAW_COLUMNS)}; got {width} fields")
    numeric = [c for c in INT_FIELDS + FLOAT_FIELDS if c in index]
    positions = [index[c] for c in numeric]
    columns = {c: array("d") for c in numeric}
    appenders = [columns[c].append for c in numeric]
    lines, locations = array("q"), array("q")
    location_at = index.get("Location")
    location_codes: dict[str, int] = {}

    def take(line: int, fields: list[str]) -> None:
        if len(fields) != width:
            raise ValueError(f"{path}:{line}: expected {width} fields, got {len(fields)} "
                             "(truncated or corrupt row)")
        try:
            for append, i in zip(appenders, positions):
                append(float(fields[i]))
        except ValueError:
            for c in numeric:
                parse_number(path, line, c, fields[index[c]])  # raises, naming the column
            raise
        location = fields[location_at] if location_at is not None else ""
        locations.append(location_codes.setdefault(location, len(location_codes)))
        lines.append(line)

    if header is None:
        take(first_line, first)
    for line, fields in records:
        take(line, fields)
    if not lines:
        raise ValueError(f"{path}: no data rows after the header")

    line_arr = np.frombuffer(lines, dtype=np.int64).copy()
    values = {c: np.frombuffer(columns[c], dtype=np.float64).copy() for c in numeric}
    _check_values(path, line_arr, values)

    def arr(c: str) -> np.ndarray:
        return values[c].astype(np.int64) if c in INT_FIELDS else values[c]

    names = np.array(sorted(location_codes, key=location_codes.get), dtype=np.str_)
    frame = arr("Frame_ID")
    table = NGSIMTable(
        path=path, line=line_arr, vehicle=arr("Vehicle_ID"), frame=frame,
        v_class=arr("v_Class"), lane=arr("Lane_ID"), local_x=arr("Local_X"),
        local_y=arr("Local_Y"), length=arr("v_Length"), width=arr("v_Width"),
        total_frames=arr("Total_Frames") if "Total_Frames" in index else None,
        period=_period(arr("Global_Time"), frame) if "Global_Time" in index else None,
        location=(names[np.frombuffer(locations, dtype=np.int64)]
                  if location_at is not None else None),
    )
    table = _drop_verbatim_repeats(table)
    _check_not_truncated(table)
    return table


def _check_values(path: Path, line: np.ndarray, values: dict[str, np.ndarray]) -> None:
    """Finite numbers everywhere, integers in ``INT_FIELDS``, a known ``v_Class``: the first
    offending row raises ``ValueError`` with its line and column."""
    for c, v in values.items():
        bad = ~np.isfinite(v)
        if c in INT_FIELDS:
            bad |= np.isfinite(v) & (v != np.round(v))
        if c == "v_Class":
            bad |= ~np.isin(v, list(VEHICLE_CLASSES))
        if bad.any():
            j = int(np.argmax(bad))
            what = ("is not finite" if not np.isfinite(v[j]) else
                    "is not an integer" if v[j] != round(v[j]) else
                    f"is not one of {sorted(VEHICLE_CLASSES)} (motorcycle, auto, truck)")
            raise ValueError(f"{path}:{int(line[j])}: column {c!r}: {v[j]:g} {what}")


def _period(global_time_ms: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """``[N]`` start of the 15-minute period of each row (ms, rounded to the minute)."""
    start = global_time_ms - 100.0 * frame
    return (np.round(start / PERIOD_ROUNDING_MS) * PERIOD_ROUNDING_MS).astype(np.int64)


def _recording_keys(table: NGSIMTable) -> tuple[np.ndarray, list[tuple[str, int]]]:
    """``[N]`` recording code of each row and the ``(location, period)`` of each code."""
    n = table.line.shape[0]
    loc = table.location if table.location is not None else np.full(n, "", dtype=np.str_)
    per = table.period if table.period is not None else np.zeros(n, dtype=np.int64)
    loc_names, loc_code = np.unique(loc, return_inverse=True)
    pairs, code = np.unique(np.stack([loc_code.reshape(-1), per]), axis=1, return_inverse=True)
    keys = [(str(loc_names[a]), int(b)) for a, b in pairs.T]
    return code.reshape(-1), keys


def _select(table: NGSIMTable, rows: np.ndarray) -> NGSIMTable:
    """The table restricted to ``rows``."""
    cut = {f.name: getattr(table, f.name)[rows] for f in dataclasses.fields(table)
           if isinstance(getattr(table, f.name), np.ndarray)}
    return dataclasses.replace(table, **cut)


def _drop_verbatim_repeats(table: NGSIMTable) -> NGSIMTable:
    """Keep one of rows repeated with identical values; two *different* rows for the same
    (recording, vehicle, frame) raise ``ValueError`` naming both lines."""
    keys, _ = _recording_keys(table)
    order = np.lexsort((table.line, table.frame, table.vehicle, keys))
    same_key = ((keys[order][1:] == keys[order][:-1])
                & (table.vehicle[order][1:] == table.vehicle[order][:-1])
                & (table.frame[order][1:] == table.frame[order][:-1]))
    if not same_key.any():
        return table
    repeat = np.zeros(order.shape[0], dtype=bool)
    for j in np.flatnonzero(same_key):
        a, b = order[j], order[j + 1]
        identical = all(
            getattr(table, f) is None or getattr(table, f)[a] == getattr(table, f)[b]
            for f in ("v_class", "lane", "local_x", "local_y", "length", "width", "total_frames"))
        if not identical:
            raise ValueError(f"{table.path}:{int(table.line[b])}: vehicle {int(table.vehicle[b])}"
                             f" frame {int(table.frame[b])} already has a different row at line "
                             f"{int(table.line[a])}")
        repeat[j + 1] = True
    return _select(table, np.sort(order[~repeat]))


def _check_not_truncated(table: NGSIMTable) -> None:
    """The vehicle on the file's last row must have all its ``Total_Frames`` rows: a file cut
    between rows otherwise loses the end of that vehicle without any broken line."""
    if table.total_frames is None:
        return
    keys, _ = _recording_keys(table)
    last = int(np.argmax(table.line))
    same = (keys == keys[last]) & (table.vehicle == table.vehicle[last])
    have, expected = int(same.sum()), int(table.total_frames[last])
    if have < expected:
        raise ValueError(f"{table.path}:{int(table.line[last])}: file ends after {have} of the "
                         f"{expected} rows (Total_Frames) of vehicle {int(table.vehicle[last])}: "
                         "truncated file")


def frame_step(profile: Profile) -> int:
    """NGSIM frames (0.1 s) per profile step; ``ValueError`` unless a whole number."""
    steps = profile.dt / FRAME_SECONDS
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        raise ValueError(f"profile {profile.name!r}: dt={profile.dt} s is not a whole number of "
                         f"NGSIM frames ({FRAME_SECONDS} s)")
    return int(round(steps))


def lane_centrelines(recording: str, lane: np.ndarray, x: np.ndarray, y: np.ndarray
                     ) -> list[Lane]:
    """Straight centrelines from per-row lane ids and world positions ``[N]``: for each
    ``Lane_ID > 0`` a segment at the median ``y`` from min to max ``x`` of its rows."""
    lanes = []
    for lane_id in np.unique(lane):
        if lane_id <= 0:
            continue
        rows = lane == lane_id
        y_med = float(np.median(y[rows]))
        x_lo, x_hi = float(x[rows].min()), float(x[rows].max())
        if x_hi - x_lo < 1e-6:
            continue
        lanes.append(Lane(f"{recording}/lane{int(lane_id)}",
                          np.array([[x_lo, y_med], [x_hi, y_med]])))
    return lanes


def recordings_of(table: NGSIMTable, profile: Profile) -> list[NGSIMRecording]:
    """Resample, convert and group a parsed file into recordings (see the module docstring)."""
    step = frame_step(profile)
    codes, keys = _recording_keys(table)
    out = []
    for code, (location, period) in enumerate(keys):
        in_rec = (codes == code) & (table.frame % step == 0)
        name = table.path.stem
        if len(keys) > 1:
            name = f"{name}/{location or 'all'}-{period}"
        rows = np.flatnonzero(in_rec)
        length_m = table.length[rows] * FEET_TO_METRES
        x = table.local_y[rows] * FEET_TO_METRES - length_m / 2.0
        y = -table.local_x[rows] * FEET_TO_METRES
        t = table.frame[rows] * FRAME_SECONDS
        tracks = []
        for vehicle, idx in group_rows(table.vehicle[rows], t):
            tracks.append(AgentTrack(
                id=str(vehicle), type=VEHICLE_CLASSES[int(table.v_class[rows[idx[0]]])],
                t=t[idx], x=x[idx], y=y[idx],
                length=float(np.median(length_m[idx])),
                width=float(np.median(table.width[rows[idx]])) * FEET_TO_METRES,
            ))
        lanes = lane_centrelines(name, table.lane[rows], x, y)
        vehicle_ids = np.unique(table.vehicle[codes == code]).tolist()
        out.append(NGSIMRecording(name, tracks, lanes, vehicle_ids))
    return out


def vehicle_splits(recording: NGSIMRecording) -> dict[str, str]:
    """Vehicle id -> split: ids sorted numerically, 70 / 10 / 20 %."""
    return split_by_order([str(v) for v in recording.vehicle_ids])


def load_scenes(path: str | Path, profile: Profile, split: str | None = None,
                stride_s: float = 1.0) -> Iterator[Scene]:
    """Windows of every NGSIM file at ``path``; ``split`` None/'train'/'val'/'test' selects the
    targets by the vehicle-id rule of the module docstring."""
    check_split(split)
    for file in find_files(path):
        for rec in recordings_of(read_table(file), profile):
            target_filter = None
            if split is not None:
                splits = vehicle_splits(rec)
                target_filter = lambda tr, s=splits: s[tr.id] == split  # noqa: E731
            yield from cut_windows(rec.tracks, rec.lanes, profile, stride_s, SOURCE, rec.name,
                                   target_filter=target_filter)
