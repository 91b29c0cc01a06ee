"""Lane segments shared between the rows of a training batch.

Windows cut from the same map see the same lane segments, each from its own target frame. The
lane GRU reads a segment in the segment's own frame (``encoder.lane_local_frame``), so its shape
features do not depend on the frame the points come in: a segment that several rows see needs
encoding once. :func:`share_lane_segments` finds the batch's distinct segments (by their world
position, recovered from each row's ``origin`` and ``theta`` in float64 and rounded to
``resolution`` metres) and attaches them to the batch; ``SAML.forward`` then runs the lane GRU
over those only and gathers the features back to every slot. On the simulated highway a
256-window batch has ~4 000 valid segment slots and ~700 distinct segments.

Segments whose rounded positions agree are one segment: with the default 1 cm that merges only
copies of the same segment (float32 target-frame points are exact to ~1e-5 m at 100 m), and a
copy that falls across a rounding boundary is merely encoded twice.
"""

from __future__ import annotations

import torch

from model.scene import Batch

DEFAULT_RESOLUTION = 0.01  # metres


def world_lane_points(batch: Batch) -> torch.Tensor:
    """``[B, L, P, 2]`` float64 world positions of the batch's lane points (zeros where padded)."""
    pts = batch.lanes.double()
    c, s = torch.cos(batch.theta)[:, None, None], torch.sin(batch.theta)[:, None, None]
    x = c * pts[..., 0] - s * pts[..., 1] + batch.origin[:, None, None, 0]
    y = s * pts[..., 0] + c * pts[..., 1] + batch.origin[:, None, None, 1]
    return torch.stack([x, y], -1) * batch.lane_mask[..., None]


def share_lane_segments(batch: Batch, resolution: float = DEFAULT_RESOLUTION) -> Batch:
    """``batch`` with ``lane_shape_points [U, P, 2]`` (each distinct segment, anchored at its
    first point), ``lane_shape_mask [U, P]`` and ``lane_shape_index [B, L]`` (-1 where padded)."""
    world = world_lane_points(batch)
    valid = batch.lane_mask.any(-1)  # [B, L]
    slots = valid.nonzero()  # [n, 2]
    index = torch.full(valid.shape, -1, dtype=torch.int64)
    if slots.shape[0] == 0:
        points = torch.zeros(0, *batch.lanes.shape[2:])
        mask = torch.zeros(0, batch.lanes.shape[2], dtype=torch.bool)
    else:
        seg_world = world[valid]  # [n, P, 2]
        seg_mask = batch.lane_mask[valid]  # [n, P]
        key = torch.cat([torch.round(seg_world / resolution).to(torch.int64).flatten(1),
                         seg_mask.to(torch.int64)], 1)
        inverse, first = distinct_rows(key)
        anchored = seg_world[first] - seg_world[first, :1]
        points = (anchored * seg_mask[first][..., None]).float()
        mask = seg_mask[first]
        index[valid] = inverse
    kw = {name: getattr(batch, name) for name in batch.__dataclass_fields__}
    kw.update(lane_shape_points=points, lane_shape_mask=mask, lane_shape_index=index)
    return Batch(**kw)


_HASH_PRIME = 2_147_483_647  # 2^31 - 1: every partial product stays below 2^62
_HASH_BASE = 1_000_003


def _first_of_groups(inverse: torch.Tensor) -> torch.Tensor:
    """``[U]`` the first row of each group of ``inverse [n]`` (group ids 0 .. U - 1)."""
    first = torch.full((int(inverse.max()) + 1,), inverse.shape[0], dtype=torch.int64)
    return first.scatter_reduce(0, inverse, torch.arange(inverse.shape[0]), "amin")


def distinct_rows(key: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The distinct rows of ``key [n, W]`` (int64, n >= 1): ``inverse [n]`` (each row's group)
    and ``first [U]`` (each group's first row).

    ``torch.unique(dim=0)`` sorts whole rows (a few ms for a training batch's ~4 000 segment
    slots); here the rows are hashed to one integer each (a polynomial mod 2^31 - 1), the hashes
    made unique, and the grouping checked row by row against each group's first row, falling back
    to ``unique(dim=0)`` should two different rows ever share a hash."""
    h = torch.zeros(key.shape[0], dtype=torch.int64)
    for column in (key % _HASH_PRIME).unbind(1):
        h = (h * _HASH_BASE + column) % _HASH_PRIME
    _, inverse = torch.unique(h, return_inverse=True)
    first = _first_of_groups(inverse)
    if not torch.equal(key[first][inverse], key):
        _, inverse = torch.unique(key, dim=0, return_inverse=True)
        first = _first_of_groups(inverse)
    return inverse, first


def gather_shared_shapes(shapes: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``shapes [U, D]`` of the distinct segments, ``index [B, L]`` -> ``[B, L, D]`` (zeros
    where ``index`` is -1)."""
    table = torch.cat([shapes, shapes.new_zeros(1, shapes.shape[-1])], 0)
    return table[torch.where(index < 0, shapes.shape[0], index)]
