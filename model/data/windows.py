"""Cut a recording's tracks into training windows, one target per ``Scene``.

Every recorded-data loader (NGSIM, highD, ETH/UCY, CommonRoad, AV2, nuScenes) ends here: it turns
a recording into per-agent ``AgentTrack``s in metres and seconds, then calls ``cut_windows``.

Window rule (profile ``p``, history ``H = p.history_seconds``, future ``F = p.future_seconds``):

- Current times ``t_now`` lie on ``t_start + H + k * stride`` (``k = 0, 1, ...``), where
  ``t_start`` is the recording's earliest sample (or ``time_origin``) and the stride is
  ``stride_s`` rounded to a whole number of profile steps (at least one), so ``t_now`` stays on
  the profile grid whenever the tracks do.
- A *target* at ``t_now`` is an agent observed over the whole window ``[t_now - H, t_now + F]``
  with no gap between consecutive samples wider than ``max_gap_s`` (default 1.5 profile steps:
  one missing frame breaks coverage). ``target_filter`` (e.g. a split) decides which agents may
  be targets; it never changes which windows exist.
- *Neighbours* are the other agents with a sample at some history step, i.e. in
  ``[t_now - H, t_now]``; with ``neighbours_full_window=True`` (the ETH/UCY benchmark rule) only
  agents that are themselves targets-eligible over the whole window are kept.
- Every track in a scene is trimmed to ``[t_now - H, t_now + F]``.

Identifiers: agent ids are scoped by the recording, ``f"{recording}/{agent_id}"``, so a target id
is unique across recordings; scene ids are ``f"{source}/{recording}/{t_now:.2f}/{agent_id}"``.
Each scene has exactly one target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Sequence, TypeVar

from pathlib import Path

import numpy as np

from model.config import Profile
from model.scene import AgentTrack, Lane, Scene

TIME_TOLERANCE = 1e-3  # seconds; float time stamps (frame * 0.1) are compared with this slack
SPLITS: tuple[str, ...] = ("train", "val", "test")
SPLIT_FRACTIONS: tuple[float, float, float] = (0.7, 0.1, 0.2)

K = TypeVar("K")


def scoped_agent_id(recording: str, agent_id: str) -> str:
    """Agent id unique across recordings: ``f"{recording}/{agent_id}"``."""
    return f"{recording}/{agent_id}"


def window_scene_id(source: str, recording: str, t_now: float, agent_id: str) -> str:
    """Scene id of the window of target ``agent_id`` (unscoped) at ``t_now``."""
    return f"{source}/{recording}/{t_now:.2f}/{agent_id}"


def check_split(split: str | None) -> None:
    """Raise ``ValueError`` unless ``split`` is None or one of ``SPLITS``."""
    if split is not None and split not in SPLITS:
        raise ValueError(f"split must be None or one of {SPLITS}, got {split!r}")


def split_of_rank(rank: int, count: int,
                  fractions: tuple[float, float, float] = SPLIT_FRACTIONS) -> str:
    """Split of the ``rank``-th (0-based) of ``count`` ordered items: the first ``fractions[0]``
    go to train, the next ``fractions[1]`` to val, the rest to test (cuts at rounded
    cumulative fractions, so 10 items give 7 / 1 / 2)."""
    if not 0 <= rank < count:
        raise ValueError(f"rank {rank} outside [0, {count})")
    cut_train = round(fractions[0] * count)
    cut_val = round((fractions[0] + fractions[1]) * count)
    if rank < cut_train:
        return "train"
    return "val" if rank < cut_val else "test"


def split_by_order(keys: Sequence[K], fractions: tuple[float, float, float] = SPLIT_FRACTIONS
                   ) -> dict[K, str]:
    """Map each key of an *already ordered* sequence to its split (see ``split_of_rank``)."""
    if len(set(keys)) != len(keys):
        raise ValueError("split_by_order: keys must be unique")
    return {k: split_of_rank(i, len(keys), fractions) for i, k in enumerate(keys)}


def stride_steps(stride_s: float, profile: Profile) -> int:
    """``stride_s`` as a whole number of profile steps (nearest, at least one)."""
    if not np.isfinite(stride_s) or stride_s <= 0:
        raise ValueError(f"stride_s must be a positive number of seconds, got {stride_s!r}")
    return max(1, int(round(stride_s / profile.dt)))


def window_times(t_start: float, t_end: float, profile: Profile, stride_s: float,
                 history_s: float | None = None) -> np.ndarray:
    """``[W]`` current times ``t_start + H + k * stride`` whose window ends by ``t_end``
    (``H`` = ``history_s``, by default the profile's whole history)."""
    step = stride_steps(stride_s, profile) * profile.dt
    first = t_start + (profile.history_seconds if history_s is None else history_s)
    last = t_end - profile.future_seconds
    if last < first - TIME_TOLERANCE:
        return np.zeros(0)
    count = int(np.floor((last - first) / step + TIME_TOLERANCE)) + 1
    # rounded to the microsecond so that 2.8 + 2 * 1.0 is 4.8, not 4.800000000000001
    return np.round(first + step * np.arange(count), 6)


@dataclass(frozen=True)
class _Coverage:
    """Gap-free spans of one track: ``starts[i] .. ends[i]`` seconds."""

    starts: np.ndarray
    ends: np.ndarray

    @classmethod
    def of(cls, t: np.ndarray, max_gap_s: float) -> "_Coverage":
        if t.shape[0] == 0:
            return cls(np.zeros(0), np.zeros(0))
        breaks = np.where(np.diff(t) > max_gap_s + TIME_TOLERANCE)[0]
        starts = np.concatenate([[t[0]], t[breaks + 1]])
        ends = np.concatenate([t[breaks], [t[-1]]])
        return cls(starts, ends)

    def covers(self, lo: float, hi: float) -> bool:
        inside = (self.starts <= lo + TIME_TOLERANCE) & (self.ends >= hi - TIME_TOLERANCE)
        return bool(inside.any())


def trim_track(track: AgentTrack, lo: float, hi: float, new_id: str | None = None
               ) -> AgentTrack | None:
    """The samples of ``track`` in ``[lo, hi]`` (with ``TIME_TOLERANCE``), or None if none."""
    keep = (track.t >= lo - TIME_TOLERANCE) & (track.t <= hi + TIME_TOLERANCE)
    if not keep.any():
        return None

    def cut(v: np.ndarray | None) -> np.ndarray | None:
        return None if v is None else v[keep]

    return AgentTrack(new_id if new_id is not None else track.id, track.type, track.t[keep],
                      track.x[keep], track.y[keep], cut(track.vx), cut(track.vy),
                      cut(track.heading), track.length, track.width)


def _check_tracks(tracks: Sequence[AgentTrack], recording: str) -> None:
    seen: set[str] = set()
    for tr in tracks:
        if tr.id in seen:
            raise ValueError(f"recording {recording!r}: agent id {tr.id!r} appears twice")
        seen.add(tr.id)
        if len(tr) > 1 and not np.all(np.diff(tr.t) > 0):
            raise ValueError(f"recording {recording!r}: agent {tr.id!r} times are not strictly "
                             "increasing")


def cut_windows(tracks: Sequence[AgentTrack], lanes: Iterable[Lane], profile: Profile,
                stride_s: float, source: str, recording: str,
                target_filter: Callable[[AgentTrack], bool] | None = None,
                neighbours_full_window: bool = False, max_gap_s: float | None = None,
                time_origin: float | None = None,
                min_history_s: float | None = None) -> Iterator[Scene]:
    """Yield one ``Scene`` per (window, eligible target) of a recording, ordered by time, then
    by the order of ``tracks``.

    Args:
        tracks: every agent of the recording, unscoped ids (unique), times in seconds.
        lanes: lane centrelines of the recording, shared by all its scenes (ids as given).
        profile: sets the history and future lengths and the time step.
        stride_s: seconds between consecutive ``t_now`` (rounded to whole profile steps).
        source: data source name, stored in ``Scene.source`` and the scene id.
        recording: recording name (file stem, location/period...), scopes agent ids.
        target_filter: called with the unscoped track; False excludes it as a target (it may
            still be a neighbour). None: every agent may be a target.
        neighbours_full_window: keep only neighbours observed over the whole window.
        max_gap_s: widest gap between samples that still counts as covered
            (default ``1.5 * profile.dt``).
        time_origin: ``t_start`` of the window grid (default: the earliest sample).
        min_history_s: a target needs only this much observed history (the rest is padded,
            as ``build_sample`` masks it); default: the profile's whole history. The future
            must always be fully observed.

    Yields:
        Scenes with one target each; tracks trimmed to ``[t_now - H, t_now + F]`` and ids scoped
        as ``scoped_agent_id(recording, id)``.
    """
    tracks = [tr for tr in tracks if len(tr) > 0]
    _check_tracks(tracks, recording)
    if not tracks:
        return
    lanes = list(lanes)
    gap = 1.5 * profile.dt if max_gap_s is None else max_gap_s
    coverage = [_Coverage.of(tr.t, gap) for tr in tracks]
    first_t = np.array([tr.t[0] for tr in tracks])
    last_t = np.array([tr.t[-1] for tr in tracks])
    may_target = np.array([target_filter is None or bool(target_filter(tr)) for tr in tracks])
    t_start = float(first_t.min()) if time_origin is None else float(time_origin)
    history, future = profile.history_seconds, profile.future_seconds
    needed = history if min_history_s is None else min(min_history_s, history)

    for t_now in window_times(t_start, float(last_t.max()), profile, stride_s, needed):
        lo, hi = t_now - history, t_now + future
        overlaps = np.flatnonzero((first_t <= t_now + TIME_TOLERANCE)
                                  & (last_t >= lo - TIME_TOLERANCE))
        full = [i for i in overlaps if coverage[i].covers(t_now - needed, hi)]
        targets = [i for i in full if may_target[i]]
        if not targets:
            continue
        members = full if neighbours_full_window else [
            i for i in overlaps if _has_sample_in(tracks[i].t, lo, t_now)]
        trimmed = {i: trim_track(tracks[i], lo, hi, scoped_agent_id(recording, tracks[i].id))
                   for i in members}
        agents = [trimmed[i] for i in members if trimmed[i] is not None]
        for i in targets:
            yield Scene(
                scene_id=window_scene_id(source, recording, float(t_now), tracks[i].id),
                agents=list(agents),
                lanes=lanes,
                target_ids=[scoped_agent_id(recording, tracks[i].id)],
                t_now=float(t_now),
                source=source,
            )


def _has_sample_in(t: np.ndarray, lo: float, hi: float) -> bool:
    j = int(np.searchsorted(t, lo - TIME_TOLERANCE, side="left"))
    return j < t.shape[0] and t[j] <= hi + TIME_TOLERANCE


def parse_number(path: Path, line: int, column: str, text: str, kind: str = "column") -> float:
    """A finite float from a data file's field, or a ValueError naming file, line and column
    (``kind``: what the file calls it, e.g. "field" for headerless files)."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{path}:{line}: {kind} {column!r}: {text!r} is not a number") from None
    if not np.isfinite(value):
        raise ValueError(f"{path}:{line}: {kind} {column!r}: {text!r} is not finite")
    return value


def group_rows(agent_ids: np.ndarray, t: np.ndarray) -> Iterator[tuple[object, np.ndarray]]:
    """Group the rows of a recording table by agent.

    Args:
        agent_ids: ``[N]`` agent id of each row (any sortable dtype).
        t: ``[N]`` time of each row, seconds.

    Yields:
        ``(agent_id, rows)`` in ascending id order, ``rows`` the ``[n]`` row indices of that agent
        sorted by time. Raises ``ValueError`` if an agent has two rows at the same time (loaders
        that know line numbers should check duplicates first for a better message).
    """
    if agent_ids.shape != t.shape:
        raise ValueError(f"group_rows: ids {agent_ids.shape} and times {t.shape} differ in shape")
    order = np.lexsort((t, agent_ids))
    ids_sorted = agent_ids[order]
    bounds = np.flatnonzero(ids_sorted[1:] != ids_sorted[:-1]) + 1
    for rows in np.split(order, bounds):
        if rows.shape[0] == 0:
            continue
        if rows.shape[0] > 1 and np.any(np.diff(t[rows]) <= 0):
            raise ValueError(f"agent {agent_ids[rows[0]]!r} has two rows at the same time")
        key = agent_ids[rows[0]]
        yield (key.item() if isinstance(key, np.generic) else key), rows
