import torch

from model.config import SAMLConfig
from model.saml.encoder import InteractionAwareEncoder, PlainGRUEncoder, lane_point_features
from model.scene import Batch


def synthetic_batch(batch_size: int = 4, neighbours: int = 5, lanes: int = 6,
                    profile: str = "highway", seed: int = 0) -> Batch:
    """Smooth random traffic in each target's frame: every agent drives with its own speed,
    acceleration and yaw rate; the target ends its history at the origin heading +x. Some
    neighbours appear late (masked early steps); lanes are straight lines at y = -3.5, 0, 3.5..."""
    from model.config import get_profile

    p = get_profile(profile)
    g = torch.Generator().manual_seed(seed)
    T, Tf, dt = p.history_steps, p.future_steps, p.dt
    A = 1 + neighbours
    steps = T + Tf

    def rand(*shape, lo=0.0, hi=1.0):
        return lo + (hi - lo) * torch.rand(*shape, generator=g)

    speed0 = rand(batch_size, A, lo=5.0, hi=25.0)
    accel = rand(batch_size, A, lo=-1.5, hi=1.5)
    yaw_rate = rand(batch_size, A, lo=-0.15, hi=0.15)
    heading0 = rand(batch_size, A, lo=-0.2, hi=0.2)
    start = torch.stack([rand(batch_size, A, lo=-40.0, hi=20.0),
                         rand(batch_size, A, lo=-8.0, hi=8.0)], -1)
    t = torch.arange(steps, dtype=torch.float32) * dt
    speed = (speed0[..., None] + accel[..., None] * t).clamp(min=0.5)  # [B, A, S]
    heading = heading0[..., None] + yaw_rate[..., None] * t
    vel = torch.stack([speed * torch.cos(heading), speed * torch.sin(heading)], -1)
    pos = start[:, :, None] + torch.cumsum(vel * dt, dim=2)

    # Target frame: target's current position -> origin, its heading -> +x.
    origin = pos[:, 0, T - 1]
    theta = heading[:, 0, T - 1]
    c, s = torch.cos(theta)[:, None, None], torch.sin(theta)[:, None, None]
    d = pos - origin[:, None, None]
    pos_f = torch.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)
    vel_f = torch.stack([c * vel[..., 0] + s * vel[..., 1], -s * vel[..., 0] + c * vel[..., 1]], -1)
    h_f = heading - theta[:, None, None]
    feat = torch.cat([pos_f, vel_f, torch.cos(h_f)[..., None], torch.sin(h_f)[..., None]], -1)

    hist_mask = torch.ones(batch_size, A, T, dtype=torch.bool)
    late = rand(batch_size, A) < 0.3
    late[:, 0] = False
    hist_mask[:, :, : T // 2] &= ~late[..., None]
    hist = feat[:, :, :T] * hist_mask[..., None]

    P = p.lane_points
    xs = torch.arange(P, dtype=torch.float32) * p.lane_spacing - 20.0
    lane_y = (torch.arange(lanes, dtype=torch.float32) - lanes // 2) * 3.5
    lane_pts = torch.stack([xs[None].expand(lanes, P), lane_y[:, None].expand(lanes, P)], -1)
    lane_pts = lane_pts[None].expand(batch_size, lanes, P, 2).clone()
    lane_pts[..., 1] += rand(batch_size, 1, 1, lo=-0.5, hi=0.5)
    lane_mask = torch.ones(batch_size, lanes, P, dtype=torch.bool)
    lane_mask[:, -1, P // 2:] = False  # one shorter lane
    lane_pts = lane_pts * lane_mask[..., None]

    agent_type = torch.zeros(batch_size, A, dtype=torch.long)
    agent_size = torch.tensor([4.5, 1.8]).expand(batch_size, A, 2).clone()
    return Batch(
        hist=hist, hist_mask=hist_mask, agent_type=agent_type, agent_size=agent_size,
        lanes=lane_pts, lane_mask=lane_mask, fut=pos_f[:, 0, T:].contiguous(),
        fut_mask=torch.ones(batch_size, Tf, dtype=torch.bool), origin=origin.double(),
        theta=theta.double(), t_now=torch.zeros(batch_size, dtype=torch.float64),
    )


def _encode(enc, b: Batch):
    lane_feat, lane_valid = enc.encode_lanes(b.lanes, b.lane_mask)
    return enc(b.hist, b.hist_mask, b.agent_type, b.agent_size, lane_feat, lane_valid)


def _encoder(seed=0, **kw) -> InteractionAwareEncoder:
    torch.manual_seed(seed)
    return InteractionAwareEncoder(SAMLConfig(**kw)).eval()


def test_output_shapes_and_mode_features_differ():
    enc = _encoder()
    b = synthetic_batch(3, 4, 5)
    f_m, f_t = _encode(enc, b)
    assert f_m.shape == (3, 6, 64) and f_t.shape == (3, 64)
    assert torch.isfinite(f_m).all()
    assert (f_m[:, 0] - f_m[:, 1]).abs().max() > 1e-3  # the K queries give K distinct features


def test_neighbour_permutation_leaves_output_unchanged():
    enc = _encoder(1)
    b = synthetic_batch(3, 6, 4, seed=1)
    f_m, f_t = _encode(enc, b)
    perm = torch.tensor([0, 4, 2, 6, 1, 5, 3])  # target stays in slot 0
    pb = Batch(**{**b.__dict__, "hist": b.hist[:, perm], "hist_mask": b.hist_mask[:, perm],
                  "agent_type": b.agent_type[:, perm], "agent_size": b.agent_size[:, perm]})
    f_m2, f_t2 = _encode(enc, pb)
    assert torch.allclose(f_m, f_m2, atol=1e-5)
    assert torch.allclose(f_t, f_t2, atol=1e-5)
    # ...while moving a neighbour does change it (the test can fail).
    moved = b.hist.clone()
    moved[:, 1, :, 0:2] += 5.0
    f_m3, _ = _encode(enc, Batch(**{**b.__dict__, "hist": moved}))
    assert (f_m3 - f_m).abs().max() > 1e-4


def test_padding_empty_neighbours_and_lanes_changes_nothing():
    enc = _encoder(2)
    b = synthetic_batch(2, 3, 4, seed=2)
    f_m, f_t = _encode(enc, b)
    B, A, T, F = b.hist.shape
    P = b.lanes.shape[2]
    padded = Batch(**{
        **b.__dict__,
        "hist": torch.cat([b.hist, torch.zeros(B, 4, T, F)], 1),
        "hist_mask": torch.cat([b.hist_mask, torch.zeros(B, 4, T, dtype=torch.bool)], 1),
        "agent_type": torch.cat([b.agent_type, torch.full((B, 4), 3)], 1),
        "agent_size": torch.cat([b.agent_size, torch.zeros(B, 4, 2)], 1),
        "lanes": torch.cat([b.lanes, torch.zeros(B, 7, P, 2)], 1),
        "lane_mask": torch.cat([b.lane_mask, torch.zeros(B, 7, P, dtype=torch.bool)], 1),
    })
    f_m2, f_t2 = _encode(enc, padded)
    assert torch.allclose(f_m, f_m2, atol=1e-5)
    assert torch.allclose(f_t, f_t2, atol=1e-5)


def test_values_at_padded_steps_have_no_influence():
    enc = _encoder(3)
    b = synthetic_batch(2, 4, 3, seed=3)
    b.hist_mask[:, 2, :5] = False
    b.hist_mask[:, 3, -3:] = False  # a neighbour that left before t_now
    b.lane_mask[:, 0, -4:] = False
    f_m, _ = _encode(enc, b)
    garbage_hist = b.hist.clone()
    garbage_hist[~b.hist_mask] = 1e3
    garbage_lanes = b.lanes.clone()
    garbage_lanes[~b.lane_mask] = -1e3
    f_m2, _ = _encode(enc, Batch(**{**b.__dict__, "hist": garbage_hist, "lanes": garbage_lanes}))
    assert torch.allclose(f_m, f_m2, atol=1e-5)


def test_empty_neighbour_and_lane_sets_give_finite_output_that_depends_on_the_target():
    enc = _encoder(4)
    b = synthetic_batch(2, 3, 3, seed=4)
    b.hist_mask[:, 1:] = False
    b.hist[:, 1:] = 0.0
    b.lane_mask[:] = False
    b.lanes[:] = 0.0
    f_m, f_t = _encode(enc, b)
    assert torch.isfinite(f_m).all() and torch.isfinite(f_t).all()
    assert (f_m[0] - f_m[1]).abs().max() > 1e-3  # two different targets stay distinguishable
    # Zero neighbour slots and zero lanes at all: the same numbers as fully masked ones.
    none = Batch(**{**b.__dict__, "hist": b.hist[:, :1], "hist_mask": b.hist_mask[:, :1],
                    "agent_type": b.agent_type[:, :1], "agent_size": b.agent_size[:, :1],
                    "lanes": b.lanes[:, :0], "lane_mask": b.lane_mask[:, :0]})
    f_m2, _ = _encode(enc, none)
    assert torch.allclose(f_m, f_m2, atol=1e-5)


def test_cached_lane_encoding_equals_the_full_path():
    enc = _encoder(5)
    b = synthetic_batch(2, 3, 5, seed=5)
    shapes = enc.lane_shapes(b.lanes, b.lane_mask)
    for frame_seed in (6, 7):  # the same map reused for two frames of agent histories
        frame = synthetic_batch(2, 3, 5, seed=frame_seed)
        frame = Batch(**{**frame.__dict__, "lanes": b.lanes, "lane_mask": b.lane_mask})
        cache = enc.encode_lanes(b.lanes, b.lane_mask, shapes)
        cached = enc(frame.hist, frame.hist_mask, frame.agent_type, frame.agent_size, *cache)
        full = _encode(enc, frame)
        assert torch.equal(cached[0], full[0]) and torch.equal(cached[1], full[1])


def test_lane_shapes_do_not_depend_on_the_frame():
    """A static map's segments can be encoded once in any frame (the cache relies on it)."""
    enc = _encoder(8)
    b = synthetic_batch(2, 3, 5, seed=8)
    ang = torch.tensor(0.9)
    rot = torch.stack([torch.stack([ang.cos(), -ang.sin()]), torch.stack([ang.sin(), ang.cos()])])
    moved = b.lanes @ rot.T + torch.tensor([120.0, -45.0])
    moved = moved * b.lane_mask[..., None]
    torch.testing.assert_close(enc.lane_shapes(moved, b.lane_mask), enc.lane_shapes(b.lanes, b.lane_mask),
                               atol=2e-5, rtol=0)
    # the pose part does depend on the frame, so F_l differs
    assert not torch.allclose(enc.encode_lanes(moved, b.lane_mask)[0], enc.encode_lanes(b.lanes, b.lane_mask)[0])


def test_lane_point_features_are_unit_directions_and_zero_when_padded():
    lanes = torch.tensor([[[[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [0.0, 0.0]]]])
    mask = torch.tensor([[[True, True, True, False]]])
    f = lane_point_features(lanes, mask)
    assert f.shape == (1, 1, 4, 5)
    assert torch.allclose(f[0, 0, 0, 2:4], torch.tensor([0.6, 0.8]), atol=1e-6)
    assert torch.allclose(f[0, 0, 1, 2:4], torch.zeros(2), atol=1e-3)  # coincident points
    assert torch.equal(f[0, 0, 3], torch.zeros(5))  # padded point
    assert torch.equal(f[0, 0, 2, 2:4], torch.zeros(2))  # last valid point has no successor
    assert torch.equal(f[0, 0, :3, 4], torch.ones(3))


def test_gradients_reach_every_encoder_parameter():
    torch.manual_seed(6)
    enc = InteractionAwareEncoder(SAMLConfig())
    b = synthetic_batch(3, 3, 3, seed=6)
    f_m, f_t = _encode(enc, b)
    (f_m.square().mean() + f_t.square().mean()).backward()
    missing = [n for n, p in enc.named_parameters()
               if p.grad is None or not torch.isfinite(p.grad).all() or p.grad.abs().sum() == 0]
    assert missing == []


def test_plain_gru_encoder_ignores_neighbours_and_lanes():
    torch.manual_seed(7)
    enc = PlainGRUEncoder(SAMLConfig(num_modes=3)).eval()
    b = synthetic_batch(2, 3, 3, seed=7)
    f_m, f_t = _encode(enc, b)
    assert f_m.shape == (2, 3, 64) and f_t.shape == (2, 64)
    other = synthetic_batch(2, 3, 3, seed=8)
    hist = other.hist.clone()
    hist[:, 0] = b.hist[:, 0]
    f_m2, _ = _encode(enc, Batch(**{**b.__dict__, "hist": hist, "lanes": other.lanes}))
    assert torch.equal(f_m, f_m2)
    assert torch.isfinite(f_m).all()
