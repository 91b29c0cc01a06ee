"""ETH/UCY pedestrian text files -> canonical windows.

File format (the Social-GAN / Trajectron++ copies): one observation per line,
``frame ped_id x y`` separated by tabs or spaces; x, y in metres; annotated frames step by 10
video frames = 0.4 s, so ``t = frame * 0.04`` s. Every frame must sit on the file's 10-frame
grid (counted from its first frame); a profile step of ``k * 0.4`` s keeps every k-th annotated
frame.

Layout and ``split`` (leave-one-scene-out, scenes ``eth``, ``hotel``, ``univ``, ``zara1``,
``zara2``; the scene named by the folder is the held-out test scene):

- ``path`` a scene folder ``<root>/<scene>/{train,val,test}/*.txt``: ``split`` selects the
  subfolder; None takes all three (each recording once);
- ``path`` the root holding scene folders (sub-folders with ``train``/``val``/``test``; others,
  such as Trajectron++'s ``all_data``, are not scenes): ``split`` selects that subfolder in
  every scene; files of the same name in several scenes (the other scenes' training files
  repeat across folds) are read once and must be identical. None takes every scene's ``test``
  folder, i.e. each scene's full recording once;
- ``path`` a folder of ``*.txt`` files or a single file: everything, ``split`` must be None.

Windows: history 8 frames (current included) and future 12 at 0.4 s; a window keeps only the
pedestrians present in all 20 frames (the benchmark's rule), each of them the target of one
scene and a neighbour in the others. Type ``pedestrian``, no lanes; velocity and heading are
left to ``derive_kinematics``. The benchmark strides by one frame: pass ``stride_s=0.4``.

Errors: a line without exactly 4 fields, a value that is not a finite number, a non-integer
frame or id, a frame off the 10-frame grid, two rows for one pedestrian in one frame, an empty
file, or same-named files that differ raise ``ValueError`` naming the file and 1-based line.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Iterator

import numpy as np

from model.config import Profile
from model.data.windows import SPLITS, check_split, cut_windows, group_rows, parse_number
from model.scene import AgentTrack, Scene

SOURCE = "ethucy"
SCENES: tuple[str, ...] = ("eth", "hotel", "univ", "zara1", "zara2")
FRAMES_PER_ANNOTATION = 10
ANNOTATION_SECONDS = 0.4
FIELDS = ("frame", "ped_id", "x", "y")


def read_rows(path: str | Path) -> dict[str, np.ndarray]:
    """``frame``, ``ped_id`` (int64), ``x``, ``y`` (float64) and ``line`` of every row ``[N]``,
    checked as the module docstring says."""
    path = Path(path)
    frames, peds, xs, ys, lines = [], [], [], [], []
    with open(path, encoding="utf-8-sig") as f:
        for line_no, raw in enumerate(f, start=1):
            parts = raw.split()
            if not parts:
                continue
            if len(parts) != len(FIELDS):
                raise ValueError(f"{path}:{line_no}: expected 4 fields (frame ped_id x y), got "
                                 f"{len(parts)} (truncated or corrupt line)")
            values = [parse_number(path, line_no, name, p, kind="field") for name, p in zip(FIELDS, parts)]
            for name, v in zip(FIELDS[:2], values[:2]):
                if not v.is_integer():
                    raise ValueError(f"{path}:{line_no}: field {name!r}: {v} is not an integer")
            frames.append(int(values[0]))
            peds.append(int(values[1]))
            xs.append(values[2])
            ys.append(values[3])
            lines.append(line_no)
    if not lines:
        raise ValueError(f"{path}: no rows")
    rows = {"frame": np.array(frames, dtype=np.int64), "ped_id": np.array(peds, dtype=np.int64),
            "x": np.array(xs), "y": np.array(ys), "line": np.array(lines, dtype=np.int64)}
    _check_rows(path, rows)
    return rows


def _check_rows(path: Path, rows: dict[str, np.ndarray]) -> None:
    frame, ped, line = rows["frame"], rows["ped_id"], rows["line"]
    first = int(frame.min())
    off = (frame - first) % FRAMES_PER_ANNOTATION != 0
    if off.any():
        j = int(np.argmax(off))
        raise ValueError(f"{path}:{int(line[j])}: frame {int(frame[j])} is off the "
                         f"{FRAMES_PER_ANNOTATION}-frame ({ANNOTATION_SECONDS} s) grid that "
                         f"starts at frame {first}")
    order = np.lexsort((line, frame, ped))
    dup = (ped[order][1:] == ped[order][:-1]) & (frame[order][1:] == frame[order][:-1])
    if dup.any():
        j = int(np.argmax(dup))
        raise ValueError(f"{path}:{int(line[order[j + 1]])}: pedestrian {int(ped[order[j]])} "
                         f"already has a row in frame {int(frame[order[j]])} at line "
                         f"{int(line[order[j]])}")


def annotations_per_step(profile: Profile) -> int:
    """Annotated frames per profile step; ``ValueError`` unless dt is a multiple of 0.4 s."""
    k = profile.dt / ANNOTATION_SECONDS
    if abs(k - round(k)) > 1e-6 or round(k) < 1:
        raise ValueError(f"profile {profile.name!r}: dt={profile.dt} s is not a multiple of the "
                         f"ETH/UCY annotation step {ANNOTATION_SECONDS} s")
    return int(round(k))


def read_tracks(path: str | Path, profile: Profile) -> list[AgentTrack]:
    """One ``pedestrian`` track per ped id of a file (unscoped ids ``str(ped_id)``, ascending),
    resampled to the profile by frame number."""
    rows = read_rows(path)
    k = annotations_per_step(profile)
    first = int(rows["frame"].min())
    keep = ((rows["frame"] - first) // FRAMES_PER_ANNOTATION) % k == 0
    frame, ped = rows["frame"][keep], rows["ped_id"][keep]
    t = frame * (ANNOTATION_SECONDS / FRAMES_PER_ANNOTATION)
    x, y = rows["x"][keep], rows["y"][keep]
    return [AgentTrack(str(pid), "pedestrian", t[idx], x[idx], y[idx], length=0.5, width=0.5)
            for pid, idx in group_rows(ped, t)]


def _txt_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.txt") if p.is_file())


def _is_scene_folder(folder: Path) -> bool:
    return any((folder / s).is_dir() for s in SPLITS)


def files_for(path: str | Path, split: str | None) -> list[Path]:
    """The text files that ``path`` and ``split`` select (see the module docstring)."""
    check_split(split)
    path = Path(path)
    if path.is_file():
        if split is not None:
            raise ValueError(f"{path}: split={split!r} needs a scene folder or the root, "
                             "not a single file")
        return [path]
    if not path.is_dir():
        raise ValueError(f"ETH/UCY path {path} does not exist")
    if _is_scene_folder(path):
        wanted = [split] if split is not None else list(SPLITS)
        for s in wanted:
            if not (path / s).is_dir():
                raise ValueError(f"ETH/UCY scene folder {path} has no {s!r} subfolder")
        files = [f for s in wanted for f in _txt_files(path / s)]
    else:
        scenes = sorted(p for p in path.iterdir() if p.is_dir() and _is_scene_folder(p))
        if scenes:
            sub = split if split is not None else "test"
            missing = [str(s) for s in scenes if not (s / sub).is_dir()]
            if missing:
                raise ValueError(f"ETH/UCY scene folder(s) {', '.join(missing)} have no {sub!r} "
                                 "subfolder")
            files = _unique_by_name([f for s in scenes for f in _txt_files(s / sub)])
        else:
            if split is not None:
                raise ValueError(f"{path}: split={split!r} needs <root>/<scene>/{split}/ folders; "
                                 f"{path} is a plain folder of files")
            files = _txt_files(path)
    if not files:
        raise ValueError(f"ETH/UCY path {path} (split={split!r}) holds no *.txt file")
    return files


def _unique_by_name(files: list[Path]) -> list[Path]:
    """One file per name; same-named files must have the same bytes."""
    chosen: dict[str, tuple[Path, str]] = {}
    for f in files:
        digest = hashlib.sha256(f.read_bytes()).hexdigest()
        if f.name in chosen:
            first, first_digest = chosen[f.name]
            if digest != first_digest:
                raise ValueError(f"{f}: differs from the same-named {first}; one recording name "
                                 "must mean one recording")
            continue
        chosen[f.name] = (f, digest)
    return sorted((p for p, _ in chosen.values()), key=lambda p: (p.name, str(p)))


def load_scenes(path: str | Path, profile: Profile, split: str | None = None,
                stride_s: float = 1.0) -> Iterator[Scene]:
    """Windows of the ETH/UCY files that ``path`` and ``split`` select; each recording is the
    file stem, pedestrians present in all window frames only."""
    files = files_for(path, split)
    stems = [f.stem for f in files]
    if len(set(stems)) != len(stems):
        dup = sorted({s for s in stems if stems.count(s) > 1})
        raise ValueError(f"ETH/UCY path {path}: several files named {dup} in one selection")
    for f in files:
        tracks = read_tracks(f, profile)
        yield from cut_windows(tracks, [], profile, stride_s, SOURCE, f.stem,
                               neighbours_full_window=True)
