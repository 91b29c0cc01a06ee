"""The committed SUMO networks and their lane geometry (read with sumolib, no SUMO_HOME needed).

Networks (``networks/*.net.xml``, rebuilt by ``build_networks.py``):

- ``highway``: 3-lane highway along +x (2.2 km) with an on-ramp and a 250 m acceleration lane;
- ``intersection``: a signalised 4-way junction with 2 lanes each way;
- ``grid``: a 3 x 3 signalised urban grid, 2 lanes each way, with turns.

The highway profile samples the ``highway`` net, the urban profile ``intersection`` and ``grid``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from model.scene import Lane

NETWORK_DIR = Path(__file__).resolve().parent / "networks"
NETWORKS: dict[str, Path] = {name: NETWORK_DIR / f"{name}.net.xml"
                             for name in ("highway", "intersection", "grid")}
PROFILE_NETWORKS: dict[str, tuple[str, ...]] = {
    "highway": ("highway",),
    "urban": ("intersection", "grid"),
}


def network_path(name: str) -> Path:
    if name not in NETWORKS:
        raise ValueError(f"unknown network {name!r}; choose one of {sorted(NETWORKS)}")
    path = NETWORKS[name]
    if not path.is_file():
        raise FileNotFoundError(f"{path}: network file missing; rebuild it with "
                                f"`python -m model.data.sim.build_networks`")
    return path


@lru_cache(maxsize=None)
def read_net(name: str):
    """The sumolib net of ``name`` with internal (junction) lanes."""
    import sumolib  # the 'sim' extra

    return sumolib.net.readNet(str(network_path(name)), withInternal=True)


@dataclass(frozen=True)
class LanePieces:
    """Lane centrelines cut into short pieces, for fast nearest-lane lookup per window.

    Attributes:
        lanes: one ``Lane`` per piece (id ``f"{lane_id}#{k}"``), points in driving direction.
        centre: ``[M, 2]`` centre of each piece's bounding box.
        half_extent: ``[M]`` half diagonal of each piece's bounding box, metres.
        seg_start, seg_end: ``[M, S, 2]`` the pieces' straight segments, padded by repeating
            the last one.
        lane_of: ``[M]`` index of the lane each piece was cut from (pieces of a lane are
            consecutive, in driving order).
    """

    lanes: tuple[Lane, ...]
    centre: np.ndarray
    half_extent: np.ndarray
    seg_start: np.ndarray
    seg_end: np.ndarray
    lane_of: np.ndarray

    def near(self, xy: np.ndarray, radius: float) -> list[Lane]:
        """Pieces that come within ``radius`` of ``xy`` ``[2]`` (distance to the polyline)."""
        return [self.lanes[i] for i in self.near_indices(xy, radius)]

    def near_indices(self, xy: np.ndarray, radius: float) -> np.ndarray:
        """Indices (ascending) of the pieces that ``near`` returns."""
        d = np.hypot(self.centre[:, 0] - xy[0], self.centre[:, 1] - xy[1])
        idx = np.flatnonzero(d <= radius + self.half_extent)
        a, b = self.seg_start[idx], self.seg_end[idx]  # [K, S, 2]
        ab, ap = b - a, xy - a
        u = np.clip((ab * ap).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
        gap = np.hypot(*np.moveaxis(ap - u[..., None] * ab, -1, 0)).min(axis=1)
        return idx[gap <= radius + 1e-6]

    def near_merged(self, xy: np.ndarray, radius: float) -> list[Lane]:
        """``near``, with consecutive pieces of one lane joined into one polyline (id of its
        first piece): the same geometry in fewer, longer lanes."""
        idx = self.near_indices(xy, radius).tolist()
        if not idx:
            return []
        merged: list[Lane] = []
        run = [idx[0]]
        for i in idx[1:] + [-1]:
            if i == run[-1] + 1 and self.lane_of[i] == self.lane_of[run[-1]]:
                run.append(i)
                continue
            parts = [self.lanes[run[0]].points] + [self.lanes[r].points[1:] for r in run[1:]]
            merged.append(Lane(self.lanes[run[0]].id, np.concatenate(parts)))
            run = [i]
        return merged


def _cut_polyline(points: np.ndarray, piece_length: float) -> list[np.ndarray]:
    """Cut ``[P, 2]`` into consecutive pieces of at most ``piece_length`` metres, sharing ends."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-6])
    points = points[keep]
    if points.shape[0] < 2:
        return [points]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    n_pieces = max(int(np.ceil(s[-1] / piece_length - 1e-9)), 1)
    cuts = np.linspace(0.0, s[-1], n_pieces + 1)
    pieces = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        inner = (s > a + 1e-6) & (s < b - 1e-6)
        sv = np.concatenate([[a], s[inner], [b]])
        pieces.append(np.stack([np.interp(sv, s, points[:, 0]),
                                np.interp(sv, s, points[:, 1])], -1))
    return pieces


@lru_cache(maxsize=None)
def lane_pieces(name: str, piece_length: float) -> LanePieces:
    """Every lane of network ``name`` (internal junction lanes included) cut into pieces.

    ``piece_length`` should be a bit under ``(profile.lane_points - 1) * profile.lane_spacing``
    so that ``build_sample`` keeps each piece as one segment.
    """
    net = read_net(name)
    lanes: list[Lane] = []
    lane_of: list[int] = []
    edges = sorted(net.getEdges(withInternal=True), key=lambda e: e.getID())
    for n, lane in enumerate(lane for edge in edges for lane in edge.getLanes()):
        shape = np.asarray(lane.getShape(), dtype=np.float64)[:, :2]
        for k, piece in enumerate(_cut_polyline(shape, piece_length)):
            lanes.append(Lane(f"{lane.getID()}#{k}", piece))
            lane_of.append(n)
    lo = np.stack([lane.points.min(axis=0) for lane in lanes])
    hi = np.stack([lane.points.max(axis=0) for lane in lanes])
    n_seg = max(max(lane.points.shape[0] - 1, 1) for lane in lanes)
    start = np.zeros((len(lanes), n_seg, 2))
    end = np.zeros_like(start)
    for i, lane in enumerate(lanes):
        p = lane.points if lane.points.shape[0] > 1 else np.repeat(lane.points, 2, axis=0)
        k = p.shape[0] - 1
        start[i, :k], end[i, :k] = p[:-1], p[1:]
        start[i, k:], end[i, k:] = p[-2], p[-1]
    return LanePieces(tuple(lanes), 0.5 * (lo + hi), 0.5 * np.hypot(*(hi - lo).T), start, end,
                      np.asarray(lane_of))


@lru_cache(maxsize=None)
def fringe_edges(name: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``(entries, exits)``: edges leaving / entering a fringe node (one neighbouring node)."""
    net = read_net(name)
    entries, exits = [], []
    for edge in net.getEdges(withInternal=False):
        src, dst = edge.getFromNode(), edge.getToNode()
        if _is_fringe(src):
            entries.append(edge.getID())
        if _is_fringe(dst):
            exits.append(edge.getID())
    return tuple(sorted(entries)), tuple(sorted(exits))


def _is_fringe(node) -> bool:
    neighbours = {e.getToNode().getID() for e in node.getOutgoing()}
    neighbours |= {e.getFromNode().getID() for e in node.getIncoming()}
    return len(neighbours) == 1
