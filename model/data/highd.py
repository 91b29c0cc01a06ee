"""highD recordings (``XX_tracks.csv``, ``XX_tracksMeta.csv``, ``XX_recordingMeta.csv``) ->
canonical windows.

``path`` is a folder (every ``*_tracks.csv`` in it, not recursive) or one ``XX_tracks.csv``;
the two meta files of a recording must lie next to its tracks file.

Conversion:

- 25 Hz -> the profile's step by *frame number*: a row is kept iff ``frame`` is a multiple of
  ``dt * frameRate``; ``t = frame / frameRate``;
- ``x, y`` is the top-left corner of the bounding box, ``width`` its extent along x (the
  vehicle length) and ``height`` along y (its width): the centre is
  ``(x + width / 2, y + height / 2)``;
- the image y axis points down: the world frame is ``(x, -y)`` (right-handed), velocities
  ``(xVelocity, -yVelocity)``; headings come from the recorded velocities, held while a vehicle
  is slower than 0.5 m/s, so drivingDirection 2 (lower lanes, left to right) heads ~0 and
  drivingDirection 1 (upper lanes, right to left) heads ~pi;
- lanes: the centreline between consecutive lane markings (``upperLaneMarkings`` and
  ``lowerLaneMarkings``, ``;``-separated image y) at their mid y, spanning the recorded x range,
  ordered in the driving direction (upper lanes from high to low x). Lane ids follow highD's
  ``laneId``: the lane below the k-th marking (counted over upper then lower markings) is
  ``k + 1``, so with 3 + 3 markings the lanes are 2, 3 (upper) and 5, 6 (lower).
- ``class`` Car / Truck -> ``vehicle``; sizes from tracksMeta (``width`` = length,
  ``height`` = width).

Split, by RECORDING: recording number ``r`` (the ``XX`` prefix) goes to train if
``(r - 1) % 10 < 7``, val if it is 7, test if 8 or 9 - so recordings 01-07 train, 08 val,
09-10 test, 11-17 train, ... (42 / 6 / 12 of highD's 60). The rule depends on the number
alone, never on which other recordings are in the folder. Fallback when the recordings at
``path`` do not fill all three splits (e.g. a single recording): within each recording the
vehicles sorted by id (highD numbers them in order of appearance, so id blocks are blocks of
contiguous time) are split 70 / 10 / 20 %, applied to the target, so all windows of one
vehicle stay in one split.

Errors: a missing companion file or column, a row with the wrong number of fields, a value
that is not a finite number, a track id absent from tracksMeta, a vehicle whose row count
differs from ``numFrames`` (a truncated file), an unknown class or driving direction raise
``ValueError`` naming the file and the 1-based line or field.
"""

from __future__ import annotations

import csv
from array import array
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from model.config import Profile
from model.data.windows import check_split, cut_windows, group_rows, parse_number, split_by_order
from model.scene import AgentTrack, Lane, Scene

SOURCE = "highd"
TRACK_COLUMNS = ("frame", "id", "x", "y", "width", "height", "xVelocity", "yVelocity", "laneId")
TRACK_META_COLUMNS = ("id", "width", "height", "numFrames", "class", "drivingDirection")
RECORDING_META_COLUMNS = ("id", "frameRate", "upperLaneMarkings", "lowerLaneMarkings")
CLASSES = {"car": "vehicle", "truck": "vehicle"}
DIRECTION_UPPER, DIRECTION_LOWER = 1, 2  # right-to-left, left-to-right
MIN_SPEED_FOR_HEADING = 0.5  # m/s
TRAIN_OF_TEN, VAL_OF_TEN = 7, 1


@dataclass
class VehicleMeta:
    """One row of ``XX_tracksMeta.csv``: length/width metres, ``num_frames`` at 25 Hz."""

    id: int
    length: float
    width: float
    num_frames: int
    type: str
    driving_direction: int
    line: int


@dataclass
class RecordingMeta:
    """``XX_recordingMeta.csv``: frame rate and the lane markings (image y, metres)."""

    id: int
    frame_rate: float
    upper_markings: list[float]
    lower_markings: list[float]


@dataclass
class HighDRecording:
    """One recording in the world frame.

    Attributes:
        name: the ``XX`` prefix.
        number: ``int(XX)``.
        tracks: one track per vehicle, unscoped ids ``str(id)``, sorted by id.
        lanes: lane centrelines from the markings.
        vehicle_ids: every id of tracksMeta, ascending (the fallback split ranks these).
    """

    name: str
    number: int
    tracks: list[AgentTrack]
    lanes: list[Lane]
    vehicle_ids: list[int]


@contextmanager
def _csv_table(path: Path, required: tuple[str, ...]
               ) -> Iterator[tuple[dict[str, int], Iterator[tuple[int, list[str]]]]]:
    """Open a highD CSV: yields the header index of ``required`` columns and an iterator over
    ``(line, fields)`` of its non-blank data rows, field counts checked against the header."""
    if not path.is_file():
        raise ValueError(f"highD: missing file {path}")
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{path}: file is empty")
        names = [h.strip() for h in header]
        missing = [c for c in required if c not in names]
        if missing:
            raise ValueError(f"{path}: missing column(s) {', '.join(missing)} "
                             f"(header: {','.join(names)})")

        def rows() -> Iterator[tuple[int, list[str]]]:
            for fields in reader:
                if not any(s.strip() for s in fields):
                    continue
                if len(fields) != len(names):
                    raise ValueError(f"{path}:{reader.line_num}: expected {len(names)} fields, "
                                     f"got {len(fields)} (truncated or corrupt row)")
                yield reader.line_num, fields

        yield {c: names.index(c) for c in required}, rows()


def _integer(path: Path, line: int, column: str, text: str) -> int:
    value = parse_number(path, line, column, text)
    if not value.is_integer():
        raise ValueError(f"{path}:{line}: column {column!r}: {text!r} is not an integer")
    return int(value)


def _markings(path: Path, line: int, column: str, text: str) -> list[float]:
    parts = [p for p in text.split(";") if p.strip()]
    values = [parse_number(path, line, column, p) for p in parts]
    if len(values) < 2:
        raise ValueError(f"{path}:{line}: column {column!r}: need at least 2 lane markings, "
                         f"got {text!r}")
    return values


def read_recording_meta(path: Path) -> RecordingMeta:
    """Parse ``XX_recordingMeta.csv`` (exactly one data row)."""
    with _csv_table(path, RECORDING_META_COLUMNS) as (index, rows):
        data = list(rows)
    if len(data) != 1:
        raise ValueError(f"{path}: expected exactly one data row, got {len(data)}")
    line, fields = data[0]
    rate = parse_number(path, line, "frameRate", fields[index["frameRate"]])
    if rate <= 0:
        raise ValueError(f"{path}:{line}: column 'frameRate': must be positive, got {rate}")
    return RecordingMeta(
        id=_integer(path, line, "id", fields[index["id"]]), frame_rate=rate,
        upper_markings=_markings(path, line, "upperLaneMarkings",
                                 fields[index["upperLaneMarkings"]]),
        lower_markings=_markings(path, line, "lowerLaneMarkings",
                                 fields[index["lowerLaneMarkings"]]),
    )


def read_tracks_meta(path: Path) -> dict[int, VehicleMeta]:
    """Parse ``XX_tracksMeta.csv`` into ``{id: VehicleMeta}``."""
    out: dict[int, VehicleMeta] = {}
    with _csv_table(path, TRACK_META_COLUMNS) as (index, rows):
        for line, fields in rows:
            _add_vehicle_meta(path, line, fields, index, out)
    if not out:
        raise ValueError(f"{path}: no data rows after the header")
    return out


def _add_vehicle_meta(path: Path, line: int, fields: list[str], index: dict[str, int],
                      out: dict[int, VehicleMeta]) -> None:
    """Check one tracksMeta row and add it to ``out``."""
    vid = _integer(path, line, "id", fields[index["id"]])
    if vid in out:
        raise ValueError(f"{path}:{line}: id {vid} already listed at line {out[vid].line}")
    klass = fields[index["class"]].strip()
    if klass.lower() not in CLASSES:
        raise ValueError(f"{path}:{line}: column 'class': {klass!r} is not Car or Truck")
    direction = _integer(path, line, "drivingDirection", fields[index["drivingDirection"]])
    if direction not in (DIRECTION_UPPER, DIRECTION_LOWER):
        raise ValueError(f"{path}:{line}: column 'drivingDirection': {direction} is not 1 or 2")
    out[vid] = VehicleMeta(
        id=vid, length=parse_number(path, line, "width", fields[index["width"]]),
        width=parse_number(path, line, "height", fields[index["height"]]),
        num_frames=_integer(path, line, "numFrames", fields[index["numFrames"]]),
        type=CLASSES[klass.lower()], driving_direction=direction, line=line)


def read_tracks(path: Path) -> dict[str, np.ndarray]:
    """``TRACK_COLUMNS`` of every row as ``[N]`` float64 arrays, plus ``line`` ``[N]`` int64."""
    columns = {c: array("d") for c in TRACK_COLUMNS}
    appenders = [columns[c].append for c in TRACK_COLUMNS]
    lines = array("q")
    with _csv_table(path, TRACK_COLUMNS) as (index, rows):
        positions = [index[c] for c in TRACK_COLUMNS]
        for line, fields in rows:
            try:
                for append, i in zip(appenders, positions):
                    append(float(fields[i]))
            except ValueError:
                for c in TRACK_COLUMNS:
                    parse_number(path, line, c, fields[index[c]])  # raises, naming the column
                raise
            lines.append(line)
    if not lines:
        raise ValueError(f"{path}: no data rows after the header")
    out = {c: np.frombuffer(columns[c], dtype=np.float64).copy() for c in TRACK_COLUMNS}
    out["line"] = np.frombuffer(lines, dtype=np.int64).copy()
    for c in TRACK_COLUMNS:
        v = out[c]
        bad = ~np.isfinite(v)
        if c in ("frame", "id", "laneId"):
            bad |= np.isfinite(v) & (v != np.round(v))
        if bad.any():
            j = int(np.argmax(bad))
            what = "is not finite" if not np.isfinite(v[j]) else "is not an integer"
            raise ValueError(f"{path}:{int(out['line'][j])}: column {c!r}: {v[j]:g} {what}")
    return out


def companion_paths(tracks_path: Path) -> tuple[str, Path, Path]:
    """``(prefix, tracksMeta path, recordingMeta path)`` of an ``XX_tracks.csv``."""
    name = tracks_path.name
    if not name.endswith("_tracks.csv"):
        raise ValueError(f"{tracks_path}: a highD tracks file is named XX_tracks.csv")
    prefix = name[: -len("_tracks.csv")]
    return (prefix, tracks_path.with_name(f"{prefix}_tracksMeta.csv"),
            tracks_path.with_name(f"{prefix}_recordingMeta.csv"))


def recording_number(tracks_path: Path) -> int:
    """``int(XX)`` of ``XX_tracks.csv``; ``ValueError`` if ``XX`` is not a number."""
    prefix = companion_paths(tracks_path)[0]
    try:
        return int(prefix)
    except ValueError:
        raise ValueError(f"{tracks_path}: the recording prefix {prefix!r} must be a "
                         "number") from None


def find_tracks_files(path: str | Path) -> list[Path]:
    """The ``*_tracks.csv`` files at ``path`` (a tracks file or a folder), sorted."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise ValueError(f"highD path {path} does not exist")
    files = sorted(path.glob("*_tracks.csv"))
    if not files:
        raise ValueError(f"highD folder {path} holds no XX_tracks.csv file")
    return files


def frame_step(profile: Profile, frame_rate: float, source: Path) -> int:
    """Recorded frames per profile step; ``ValueError`` unless a whole number."""
    steps = profile.dt * frame_rate
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        raise ValueError(f"{source}: profile {profile.name!r} dt={profile.dt} s is not a whole "
                         f"number of frames at frameRate={frame_rate}")
    return int(round(steps))


def heading_from_velocity(vx: np.ndarray, vy: np.ndarray, fallback: float) -> np.ndarray:
    """``[T]`` heading of the velocity ``[T]``; slow steps hold the last moving heading (the
    first moving one before it, ``fallback`` if the vehicle never moves)."""
    moving = np.hypot(vx, vy) >= MIN_SPEED_FOR_HEADING
    if not moving.any():
        return np.full(vx.shape[0], fallback)
    h = np.arctan2(vy, vx)
    idx = np.maximum.accumulate(np.where(moving, np.arange(vx.shape[0]), -1))
    idx[idx < 0] = int(np.argmax(moving))
    return h[idx]


def lane_centrelines(name: str, meta: RecordingMeta, x_min: float, x_max: float) -> list[Lane]:
    """Centrelines between consecutive markings in the world frame (y flipped), upper lanes
    from ``x_max`` to ``x_min`` (driving direction 1), lower lanes the other way."""
    lanes = []
    upper, lower = meta.upper_markings, meta.lower_markings
    for offset, markings, forward in ((0, upper, False), (len(upper), lower, True)):
        for k in range(len(markings) - 1):
            y = -(markings[k] + markings[k + 1]) / 2.0
            xs = (x_min, x_max) if forward else (x_max, x_min)
            lanes.append(Lane(f"{name}/lane{offset + k + 2}", np.array([[xs[0], y], [xs[1], y]])))
    return lanes


def read_recording(tracks_path: str | Path, profile: Profile) -> HighDRecording:
    """Parse, check and convert one recording (see the module docstring)."""
    tracks_path = Path(tracks_path)
    prefix, tracks_meta_path, recording_meta_path = companion_paths(tracks_path)
    number = recording_number(tracks_path)
    rec_meta = read_recording_meta(recording_meta_path)
    vehicles = read_tracks_meta(tracks_meta_path)
    rows = read_tracks(tracks_path)
    _check_against_meta(tracks_path, tracks_meta_path, rows, vehicles)

    step = frame_step(profile, rec_meta.frame_rate, recording_meta_path)
    keep = rows["frame"].astype(np.int64) % step == 0
    cx = rows["x"] + rows["width"] / 2.0
    cy = -(rows["y"] + rows["height"] / 2.0)
    vx, vy = rows["xVelocity"], -rows["yVelocity"]
    t = rows["frame"] / rec_meta.frame_rate
    ids = rows["id"].astype(np.int64)

    tracks = []
    kept = np.flatnonzero(keep)
    for vid, idx in group_rows(ids[kept], t[kept]):
        r = kept[idx]
        meta = vehicles[vid]
        fallback = np.pi if meta.driving_direction == DIRECTION_UPPER else 0.0
        tracks.append(AgentTrack(
            id=str(vid), type=meta.type, t=t[r], x=cx[r], y=cy[r], vx=vx[r], vy=vy[r],
            heading=heading_from_velocity(vx[r], vy[r], fallback),
            length=meta.length, width=meta.width))
    x_min = float(rows["x"].min())
    x_max = float((rows["x"] + rows["width"]).max())
    return HighDRecording(prefix, number, tracks, lane_centrelines(prefix, rec_meta, x_min, x_max),
                          sorted(vehicles))


def _check_against_meta(tracks_path: Path, meta_path: Path, rows: dict[str, np.ndarray],
                        vehicles: dict[int, VehicleMeta]) -> None:
    ids = rows["id"].astype(np.int64)
    known = np.isin(ids, np.fromiter(vehicles, dtype=np.int64))
    if not known.all():
        j = int(np.argmax(~known))
        raise ValueError(f"{tracks_path}:{int(rows['line'][j])}: track id {int(ids[j])} is not "
                         f"listed in {meta_path.name}")
    unique, counts = np.unique(ids, return_counts=True)
    count_of = dict(zip(unique.tolist(), counts.tolist()))
    for vid, meta in vehicles.items():
        have = count_of.get(vid, 0)
        if have != meta.num_frames:
            raise ValueError(f"{tracks_path}: vehicle {vid} has {have} rows but {meta_path.name} "
                             f"line {meta.line} says numFrames={meta.num_frames} (truncated or "
                             "corrupt file)")
    frames = rows["frame"].astype(np.int64)
    order = np.lexsort((frames, ids))
    dup = (ids[order][1:] == ids[order][:-1]) & (frames[order][1:] == frames[order][:-1])
    if dup.any():
        j = int(np.argmax(dup))
        a, b = sorted((int(rows["line"][order[j]]), int(rows["line"][order[j + 1]])))
        raise ValueError(f"{tracks_path}:{b}: vehicle {int(ids[order[j]])} frame "
                         f"{int(frames[order[j]])} already has a row at line {a}")


def split_of_recording(number: int) -> str:
    """The split of recording ``number`` (see the module docstring)."""
    position = (number - 1) % 10
    if position < TRAIN_OF_TEN:
        return "train"
    return "val" if position < TRAIN_OF_TEN + VAL_OF_TEN else "test"


def load_scenes(path: str | Path, profile: Profile, split: str | None = None,
                stride_s: float = 1.0) -> Iterator[Scene]:
    """Windows of every highD recording at ``path``; ``split`` None/'train'/'val'/'test'
    selects recordings (or, in the fallback, target vehicles) as the module docstring says."""
    check_split(split)
    files = find_tracks_files(path)
    numbers = {f: recording_number(f) for f in files}
    by_recording = {split_of_recording(n) for n in numbers.values()} == {"train", "val", "test"}
    for f in files:
        if split is not None and by_recording and split_of_recording(numbers[f]) != split:
            continue
        rec = read_recording(f, profile)
        target_filter = None
        if split is not None and not by_recording:
            splits = split_by_order([str(v) for v in rec.vehicle_ids])
            target_filter = lambda tr, s=splits: s[tr.id] == split  # noqa: E731
        yield from cut_windows(rec.tracks, rec.lanes, profile, stride_s, SOURCE, rec.name,
                               target_filter=target_filter)
