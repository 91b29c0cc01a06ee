"""nuScenes prediction challenge, from the intermediate that ``tools/nuscenes_convert.py`` writes.

``nuscenes-devkit`` 1.2.0 needs ``numpy<2`` and cannot share the service environment (SPEC
section 3), so nuScenes is *converted with the devkit* once, in its own venv (commands in
``tools/nuscenes_convert.py``), into ``OUT/meta.json`` + ``OUT/<split>.jsonl.gz`` (plain
``.jsonl`` is read too): one JSON object per challenge sample with every agent's past keyframes
(the targets' futures too) and the lanes near the targets, already in the canonical layout.
This module reads that intermediate in the main environment; it never imports the devkit.

Keyframe timestamps (2 Hz, jittered by tens of ms) are snapped to their nominal slots
``t_now + k * 0.5 s``. Heading is the annotated box yaw (a current quantity); velocity is the
backward difference of positions over one model step (``transforms.causal_kinematics``), since
a central difference would reach 0.5 s into the future. Tracks are then resampled onto
``t_now + k * profile.dt`` and trimmed to the profile's history and future.
Each challenge item (instance, sample) becomes one ``Scene`` with one target, ids scoped by the
nuScenes scene name as ``model.data.windows`` does; ``stride_s`` is accepted for the common
loader interface and unused (the challenge fixes its samples).

Split rule: the prediction challenge's splits. Their names are accepted as they are (``train``,
``train_val``, ``val``, ``mini_train``, ``mini_val``); the project's canonical names map to
them as ``train`` -> ``train`` (or ``mini_train``), ``val`` -> ``train_val`` (the challenge's
held-out part of the training scenes), ``test`` -> ``val`` (or ``mini_val``; the official test set
has no public annotations). ``split=None`` reads every converted split.
"""

from __future__ import annotations

import gzip
import json
import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from model.config import Profile
from model.data.commonroad import resample_on_grid
from model.data.windows import scoped_agent_id, trim_track, window_scene_id
from model.scene import AGENT_TYPES, AgentTrack, Lane, Scene
from model.transforms import causal_kinematics

SOURCE = "nuscenes"
FORMAT = "saml-nuscenes/1"
KEYFRAME_DT = 0.5
CHALLENGE_SPLITS = ("train", "train_val", "val", "mini_train", "mini_val")
CANONICAL_SPLITS: dict[str, tuple[str, ...]] = {
    "train": ("train", "mini_train"),
    "val": ("train_val",),
    "test": ("val", "mini_val"),
}
AGENT_FIELDS = ("id", "type", "length", "width", "t", "x", "y", "heading")
RECORD_FIELDS = ("scene", "t_now", "targets", "agents", "lanes")


class _Where:
    """Error-message prefix ``FILE:LINE:`` for one record."""

    def __init__(self, path: Path, line: int) -> None:
        self.path, self.line = path, line

    def error(self, field: str, what: str) -> ValueError:
        return ValueError(f"{self.path}:{self.line}: field {field!r}: {what}")


def _field(where: _Where, obj: dict, key: str, prefix: str = "") -> Any:
    if not isinstance(obj, dict) or key not in obj:
        raise where.error(prefix + key, "missing")
    return obj[key]


def _array(where: _Where, value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise where.error(name, "must be a list of numbers") from None
    if arr.ndim != 1 or arr.shape[0] == 0:
        raise where.error(name, f"must be a non-empty list of numbers, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise where.error(name, "holds a non-finite number")
    return arr


def parse_agent(where: _Where, obj: dict, i: int) -> AgentTrack:
    """Agent entry ``agents[i]`` of a record -> ``AgentTrack`` (velocity left to derive)."""
    p = f"agents[{i}]."
    for key in AGENT_FIELDS:
        _field(where, obj, key, p)
    if obj["type"] not in AGENT_TYPES:
        raise where.error(p + "type", f"{obj['type']!r} not in {AGENT_TYPES}")
    t = _array(where, obj["t"], p + "t")
    if np.any(np.diff(t) <= 0):
        raise where.error(p + "t", "times must be strictly increasing")
    cols = {k: _array(where, obj[k], p + k) for k in ("x", "y", "heading")}
    for k, v in cols.items():
        if v.shape != t.shape:
            raise where.error(p + k, f"has {v.shape[0]} values, t has {t.shape[0]}")
    length, width = (float(_array(where, [obj[k]], p + k)[0]) for k in ("length", "width"))
    return AgentTrack(str(obj["id"]), obj["type"], t, cols["x"], cols["y"], None, None,
                      cols["heading"], length, width)


def parse_lane(where: _Where, obj: dict, i: int) -> Lane:
    p = f"lanes[{i}]."
    ident, points = _field(where, obj, "id", p), _field(where, obj, "points", p)
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise where.error(p + "points", "must be a list of [x, y]") from None
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] == 0 or not np.isfinite(pts).all():
        raise where.error(p + "points", f"must be a non-empty list of finite [x, y], got shape "
                          f"{pts.shape}")
    return Lane(str(ident), pts)


def snap_to_keyframes(where: _Where, t: np.ndarray, t_now: float, name: str) -> np.ndarray:
    """Keyframe times -> the nominal 2 Hz grid ``t_now + k * KEYFRAME_DT``.

    Keyframe timestamps jitter by tens of milliseconds around 2 Hz; the challenge counts
    keyframes (2 s of history = 4 past keyframes), so each is put on its nominal slot. Times
    farther than a quarter step from any slot are kept as they are.
    """
    slots = t_now + KEYFRAME_DT * np.round((t - t_now) / KEYFRAME_DT)
    snapped = np.where(np.abs(t - slots) <= 0.25 * KEYFRAME_DT, slots, t)
    if np.any(np.diff(snapped) <= 0):
        raise where.error(name, f"two keyframes fall on one {KEYFRAME_DT} s slot")
    return snapped


def record_scenes(where: _Where, rec: dict, profile: Profile) -> Iterator[Scene]:
    """One scene per target of one intermediate record."""
    for key in RECORD_FIELDS:
        _field(where, rec, key)
    scene_name = str(rec["scene"])
    t_now = float(_array(where, [rec["t_now"]], "t_now")[0])
    agents = [parse_agent(where, a, i) for i, a in enumerate(rec["agents"])]
    lanes = [parse_lane(where, ln, i) for i, ln in enumerate(rec["lanes"])]
    by_id = {a.id: a for a in agents}
    if len(by_id) != len(agents):
        raise where.error("agents", "an agent id appears twice")
    lo, hi = t_now - profile.history_seconds, t_now + profile.future_seconds
    gridded: list[AgentTrack] = []
    for i, a in enumerate(agents):
        t = snap_to_keyframes(where, a.t, t_now, f"agents[{i}].t")
        vx, vy, _ = causal_kinematics(t, a.x, a.y, max(profile.dt, KEYFRAME_DT))
        full = AgentTrack(a.id, a.type, t, a.x, a.y, vx, vy, a.heading, a.length, a.width)
        g = resample_on_grid(full, profile.dt, t_now, max_gap_s=1.5 * KEYFRAME_DT)
        g = trim_track(g, lo, hi, scoped_agent_id(scene_name, a.id)) if g is not None else None
        if g is not None and g.t[0] <= t_now + 1e-3:
            gridded.append(g)
    for tid in rec["targets"]:
        if tid not in by_id:
            raise where.error("targets", f"target {tid!r} is not among the agents")
        target = by_id[tid]
        if not np.any(np.abs(target.t - t_now) < 1e-3):
            raise where.error("targets", f"target {tid!r} has no state at t_now={t_now}")
        yield Scene(window_scene_id(SOURCE, scene_name, t_now, tid), list(gridded), lanes,
                    [scoped_agent_id(scene_name, tid)], t_now, SOURCE)


def _open_text(path: Path):
    return gzip.open(path, "rt", encoding="utf-8") if path.suffix == ".gz" else open(
        path, encoding="utf-8")


def read_records(path: Path) -> Iterator[tuple[_Where, dict]]:
    """``(where, record)`` per non-empty line of a ``.jsonl`` / ``.jsonl.gz`` file."""
    try:
        with _open_text(path) as f:
            for lineno, line in enumerate(f, start=1):
                if not line.strip():
                    continue
                where = _Where(path, lineno)
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError as e:
                    raise ValueError(f"{path}:{lineno}: corrupt JSON line: {e.msg} "
                                     f"(column {e.colno})") from None
                if not isinstance(rec, dict):
                    raise ValueError(f"{path}:{lineno}: a line must hold a JSON object")
                yield where, rec
    except (OSError, EOFError) as e:  # gzip: truncated or not gzip
        raise ValueError(f"{path}: cannot read: {e}") from None


def split_file(root: Path, name: str) -> Path | None:
    for suffix in (".jsonl.gz", ".jsonl"):
        f = root / f"{name}{suffix}"
        if f.is_file():
            return f
    return None


def check_meta(root: Path) -> dict[str, Any]:
    meta_path = root / "meta.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"{root}: no meta.json; create the intermediate with "
                                "tools/nuscenes_convert.py (see its docstring)")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{meta_path}:{e.lineno}: corrupt JSON: {e.msg}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else None
        raise ValueError(f"{meta_path}: field 'format' must be {FORMAT!r}, got {got!r}")
    return meta


def split_files(root: Path, split: str | None) -> list[Path]:
    """Intermediate files of ``split`` (see the module docstring for the names)."""
    if split is None:
        names = [n for n in CHALLENGE_SPLITS if split_file(root, n)]
        if not names:
            raise FileNotFoundError(f"{root}: no <split>.jsonl[.gz] for any of {CHALLENGE_SPLITS}")
    elif split in CANONICAL_SPLITS:
        names = [n for n in CANONICAL_SPLITS[split] if split_file(root, n)]
        if not names:
            warnings.warn(f"{root}: no converted challenge split for {split!r} (looked for "
                          f"{CANONICAL_SPLITS[split]}); it is empty", stacklevel=3)
    elif split in CHALLENGE_SPLITS:
        if not split_file(root, split):
            raise FileNotFoundError(f"{root}: no {split}.jsonl[.gz]")
        names = [split]
    else:
        raise ValueError(f"split must be None, one of {tuple(CANONICAL_SPLITS)} or a challenge "
                         f"split {CHALLENGE_SPLITS}, got {split!r}")
    return [split_file(root, n) for n in names]  # type: ignore[misc]


def load_scenes(path: str | Path, profile: Profile, split: str | None = None,
                stride_s: float = 1.0) -> Iterator[Scene]:
    """Scenes of the intermediate folder (or one ``.jsonl[.gz]`` file) at ``path``."""
    path = Path(path)
    if path.is_file():
        files = [path]
    else:
        check_meta(path)
        files = split_files(path, split)
    for f in files:
        for where, rec in read_records(f):
            yield from record_scenes(where, rec, profile)
