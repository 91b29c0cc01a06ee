"""Lanes as the model will see them: cut to a box around the targets, then held to a budget.

A request's coordinates are bounded but a lane's length is not: one 2-point lane from
(9e6, 9e6) to (-9e6, -9e6) resamples to ten million points at the highway profile's 2.5 m. The
model only looks at segments within the profile's radius of a target, so everything farther is
cut away first (``crop_lanes``): each polyline is clipped to the box that holds every target
with ``radius`` metres to spare (Liang-Barsky, per edge, vectorised), a lane leaving and
re-entering the box becomes several pieces. The box's edges are snapped outwards to a grid of
``radius / 2``, so the cropped map (the lane cache's key) only changes when a target crosses a
grid line: a stream or a planner sending the same map every cycle keeps hitting the cache, and a
map that lies inside the box is returned as it came (the same objects).

What is left is then held to a budget (``check_lane_budget``): metres of lane and segments after
resampling (``LaneSegments.counts``, the resampler's own arithmetic), each error naming the lane
at which the total ran past the limit. Both steps look at all lanes of a request at once (one
concatenated point array, ``stacked_polylines``), not lane by lane: a request has tens of lanes,
and per-lane numpy calls cost more than the arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.config import Profile
from model.scene import Lane
from model.transforms import LaneSegments, polyline_lengths, stacked_polylines
from service.schemas import FieldError

GRID_FRACTION = 0.5  # the crop box snaps to multiples of radius * GRID_FRACTION


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[x0, x1] x [y0, y1]`` in metres."""

    x0: float
    y0: float
    x1: float
    y1: float

    def contains(self, points: np.ndarray) -> bool:
        """Every point of ``[N, 2]`` inside (the box is convex: so is the polyline through them)."""
        x, y = points[:, 0], points[:, 1]
        return bool(((x >= self.x0) & (x <= self.x1) & (y >= self.y0) & (y <= self.y1)).all())


@dataclass(frozen=True)
class CroppedLane:
    """A piece of a request's lane; ``source`` is that lane's index in the request."""

    lane: Lane
    source: int


def crop_radius(radius_m: float, profile: Profile) -> float:
    """``radius_m``, but never less than what the model can reach: a segment is kept when its
    nearest point is within ``profile.radius``, and a segment spans ``(P - 1) * spacing`` metres."""
    return max(radius_m, profile.radius + (profile.lane_points - 1) * profile.lane_spacing)


def crop_box(centres: np.ndarray, radius: float) -> Box:
    """The box around ``centres`` ``[N, 2]`` with ``radius`` to spare, snapped outwards to the grid."""
    grid = radius * GRID_FRACTION
    lo = np.floor((centres.min(axis=0) - radius) / grid) * grid
    hi = np.ceil((centres.max(axis=0) + radius) / grid) * grid
    return Box(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def _edge_intervals(a: np.ndarray, d: np.ndarray, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """Liang-Barsky: for edges ``a + u d``, ``u`` in [0, 1], the part ``[u0, u1]`` inside ``box``
    (empty where ``u0 > u1``)."""
    u0, u1 = np.zeros(len(a)), np.ones(len(a))
    for p, q in ((-d[:, 0], a[:, 0] - box.x0), (d[:, 0], box.x1 - a[:, 0]),
                 (-d[:, 1], a[:, 1] - box.y0), (d[:, 1], box.y1 - a[:, 1])):
        parallel = p == 0
        u0 = np.where(parallel & (q < 0), 1.0, u0)  # parallel to this side and outside it
        u1 = np.where(parallel & (q < 0), 0.0, u1)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            r = q / p
        u0 = np.where(p < 0, np.maximum(u0, r), u0)
        u1 = np.where(p > 0, np.minimum(u1, r), u1)
    return u0, u1


def clip_polyline(points: np.ndarray, box: Box) -> list[np.ndarray]:
    """The parts of ``points`` ``[N, 2]`` inside ``box``, each a polyline of >= 2 points; a
    polyline wholly inside comes back as the same array. Runs of consecutive edges that stay
    inside form one piece (vectorised; the loop is over pieces, not points)."""
    if box.contains(points):
        return [points]
    if len(points) < 2:
        return []
    a, d = points[:-1], np.diff(points, axis=0)
    u0, u1 = _edge_intervals(a, d, box)
    kept = np.flatnonzero(u0 < u1)
    if kept.size == 0:
        return []
    breaks = (np.diff(kept) != 1) | (u1[kept[:-1]] != 1.0) | (u0[kept[1:]] != 0.0)
    first = np.concatenate([[0], np.flatnonzero(breaks) + 1])
    last = np.concatenate([first[1:] - 1, [kept.size - 1]])
    pieces = []
    for s, e in zip(kept[first], kept[last]):
        start = points[s] if u0[s] == 0.0 else a[s] + u0[s] * d[s]
        end = points[e + 1] if u1[e] == 1.0 else a[e] + u1[e] * d[e]
        pieces.append(np.vstack([start, points[s + 1:e + 1], end]))
    return pieces


def _inside_each(polylines: list[np.ndarray], box: Box) -> np.ndarray:
    """``[box.contains(p) for p in polylines]`` as a bool array, from one stacked array."""
    points, owner = stacked_polylines(polylines)
    x, y = points[:, 0], points[:, 1]
    outside = ~((x >= box.x0) & (x <= box.x1) & (y >= box.y0) & (y <= box.y1))
    return np.bincount(owner[outside], minlength=len(polylines)) == 0


def crop_lanes(lanes: list[Lane], centres: np.ndarray, radius: float) -> list[CroppedLane]:
    """Each lane clipped to ``crop_box(centres, radius)``; pieces of lane ``k`` are named
    ``k``'s id with ``#n`` appended when it splits."""
    if not lanes or len(centres) == 0:
        return []
    box = crop_box(np.asarray(centres, dtype=np.float64).reshape(-1, 2), radius)
    polylines = [np.asarray(lane.points, dtype=np.float64).reshape(-1, 2) for lane in lanes]
    out: list[CroppedLane] = []
    for k, (lane, points, inside) in enumerate(zip(lanes, polylines, _inside_each(polylines, box))):
        if inside:
            out.append(CroppedLane(lane, k))
            continue
        pieces = clip_polyline(points, box)
        for n, piece in enumerate(pieces):
            out.append(CroppedLane(Lane(lane.id if len(pieces) == 1 else f"{lane.id}#{n}", piece), k))
    return out


def check_lane_budget(lanes: list[CroppedLane], profile: Profile, max_length_m: float, max_segments: int,
                      field: str = "lanes") -> list[FieldError]:
    """The cropped lanes' total length and segment count against the limits; an error names
    ``{field}[k].points`` of the lane at which a total first runs past its limit."""
    if not lanes:
        return []
    polylines = [piece.lane.points for piece in lanes]
    length = np.cumsum(polyline_lengths(polylines))
    segments = np.cumsum(LaneSegments.counts(polylines, profile.lane_spacing, profile.lane_points))
    over = np.flatnonzero((length > max_length_m) | (segments > max_segments))
    if over.size == 0:
        return []
    k = int(over[0])
    where = f"{field}[{lanes[k].source}].points"
    if length[k] > max_length_m:
        return [FieldError(where, f"lanes up to this one hold {length[k]:.6g} m within reach of the targets; the "
                                  f"limit is {max_length_m:.6g} m of lane per request (max_lane_length_m)")]
    return [FieldError(where, f"lanes up to this one make {int(segments[k])} segments of "
                              f"{profile.lane_points} points within reach of the targets; the limit is "
                              f"{max_segments} (max_lane_segments)")]
