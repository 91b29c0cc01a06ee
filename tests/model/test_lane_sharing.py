import numpy as np
import torch

from model.config import SAMLConfig, get_profile
from model.lane_sharing import _HASH_BASE, distinct_rows, share_lane_segments, world_lane_points
from model.saml import SAML
from model.transforms import build_sample, collate
from tests.synthetic import SMALL_MODEL, synthetic_scene



def _batch(n=12):
    rng = np.random.default_rng(3)
    hw = get_profile("highway")
    return collate([build_sample(synthetic_scene(rng, i), "tgt", hw) for i in range(n)])


def test_world_points_recover_the_map():
    b = _batch()
    world = world_lane_points(b)[b.lane_mask]
    # the synthetic map's lanes lie at y = -3.5, 0, 3.5
    assert np.abs(np.abs(world[:, 1].numpy()) - np.array([3.5, 0.0])[:, None]).min(0).max() < 1e-3


def test_copies_of_one_segment_are_shared_and_every_slot_maps_to_its_own_geometry():
    b = _batch()
    s = share_lane_segments(b)
    valid = b.lane_mask.any(-1)
    assert s.lane_shape_points.shape[0] < int(valid.sum()) / 2  # every window sees the same 3 lanes
    assert ((s.lane_shape_index >= 0) == valid).all()
    world = world_lane_points(b)
    for bi, li in valid.nonzero().tolist()[::7]:
        u = int(s.lane_shape_index[bi, li])
        own = world[bi, li] - world[bi, li, :1]
        m = b.lane_mask[bi, li]
        assert torch.equal(s.lane_shape_mask[u], m)
        assert (s.lane_shape_points[u][m].double() - own[m]).abs().max() < 0.011


def test_model_outputs_match_the_dense_path():
    torch.manual_seed(0)
    b = _batch()
    net = SAML(SAMLConfig.for_profile("highway", **SMALL_MODEL))
    net.setup_from_data([b])
    net.eval()
    dense = net(b)
    shared = net(share_lane_segments(b.trimmed()))
    for name in ("loc", "scale", "prob", "ti"):
        torch.testing.assert_close(getattr(shared, name), getattr(dense, name), atol=1e-4, rtol=1e-4)


def test_trimmed_keeps_used_slots_and_one_of_each_axis():
    b = _batch()
    t = b.trimmed()
    used_agents = int(b.hist_mask.flatten(2).any(-1).any(0).nonzero().max()) + 1
    assert t.hist.shape[1] == max(2, used_agents)
    assert t.lanes.shape[1] == int(b.lane_mask.any(-1).any(0).nonzero().max()) + 1
    empty = b.index([0])
    empty.hist_mask[:, 1:] = False
    empty.lane_mask[:] = False
    e = empty.trimmed()
    assert e.hist.shape[1] == 2 and e.lanes.shape[1] == 1


def _groups(inverse: torch.Tensor) -> set[tuple[int, ...]]:
    """The partition of rows that ``inverse`` describes, independent of the group numbering."""
    return {tuple(torch.nonzero(inverse == g).flatten().tolist()) for g in inverse.unique().tolist()}


def test_distinct_rows_groups_rows_like_torch_unique():
    gen = torch.Generator().manual_seed(0)
    key = torch.randint(-3, 3, (500, 6), generator=gen)  # many repeats, negative values too
    inverse, first = distinct_rows(key)
    _, expected = torch.unique(key, dim=0, return_inverse=True)
    assert _groups(inverse) == _groups(expected)
    assert torch.equal(key[first][inverse], key)
    assert torch.equal(first, torch.tensor([int(torch.nonzero(inverse == g)[0]) for g in range(first.shape[0])]))


def test_distinct_rows_keeps_rows_apart_when_their_hashes_collide():
    key = torch.tensor([[1, 0], [0, _HASH_BASE], [1, 0]])  # rows 0 and 1 hash alike
    inverse, first = distinct_rows(key)
    assert _groups(inverse) == {(0, 2), (1,)}
    assert torch.equal(key[first][inverse], key)
