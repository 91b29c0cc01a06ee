"""Semantic tail metrics: hand-computed cases, masking, batching, gradients, degenerate inputs,
the normaliser, and scripting / export."""

import math

import numpy as np
import pytest
import torch

from model.config import PROFILES, RSSConfig, SAMLConfig
from model.saml import tail_metrics as tm
from model.saml.tail_metrics import (
    METRIC_NAMES, NUM_INTERACTIVE, NUM_INTRINSIC, MetricNormalizer, TailMetrics,
)
from model.scene import AgentTrack, Scene
from model.transforms import build_sample, collate

DT = 0.2
T = 15
TIMES = (np.arange(T) - (T - 1)) * DT  # -2.8 ... 0.0 s
IDX = {name: i for i, name in enumerate(METRIC_NAMES)}
RSS = RSSConfig()
VEHICLE, PEDESTRIAN = 0, 1


def agent(pos, vel, heading=None, valid=None):
    """One agent's ``[T, 6]`` features and ``[T]`` mask from per-step arrays."""
    pos = np.broadcast_to(np.asarray(pos, dtype=np.float64), (T, 2))
    vel = np.broadcast_to(np.asarray(vel, dtype=np.float64), (T, 2))
    if heading is None:
        heading = np.arctan2(vel[:, 1], vel[:, 0])
    heading = np.broadcast_to(np.asarray(heading, dtype=np.float64), (T,))
    feats = np.concatenate([pos, vel, np.cos(heading)[:, None], np.sin(heading)[:, None]], -1)
    mask = np.ones(T, bool) if valid is None else np.asarray(valid, bool)
    return feats, mask


def scene(*agents, types=None, dtype=torch.float32):
    """``hist [1, A, T, 6]``, ``mask [1, A, T]``, ``agent_type [1, A]``."""
    hist = torch.tensor(np.stack([a[0] for a in agents]), dtype=dtype)[None]
    mask = torch.tensor(np.stack([a[1] for a in agents]))[None]
    types = [VEHICLE] * len(agents) if types is None else types
    return hist, mask, torch.tensor([types])


def metrics_of(hist, mask, types, cfg=None, agent_size=None):
    module = TailMetrics(cfg or SAMLConfig(), DT)
    return module(hist, mask, types, agent_size)[0]


def straight(speed, direction=(1.0, 0.0), start=(0.0, 0.0)):
    d = np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
    pos = np.asarray(start) + TIMES[:, None] * speed * d
    return agent(pos, np.broadcast_to(speed * d, (T, 2)))


def risk(d_safe, d, alpha, beta):
    return 1.0 - (1.0 + max(d_safe - d, 0.0) / (beta * d_safe)) ** -alpha


# --------------------------------------------------------------------------------------------
# intrinsic metrics


def test_constant_velocity_has_no_intrinsic_complexity():
    m = metrics_of(*scene(straight(12.0, (4.0, 1.0))))
    for name in METRIC_NAMES[:NUM_INTRINSIC]:
        assert abs(float(m[IDX[name]])) < 1e-4, name


def test_constant_acceleration_gives_its_magnitude_as_velocity_volatility():
    a = 2.5 * np.array([0.6, 0.8])
    vel = np.array([5.0, 1.0]) + (TIMES[:, None] - TIMES[0]) * a
    m = metrics_of(*scene(agent(np.zeros((T, 2)), vel)))
    assert float(m[IDX["C_v"]]) == pytest.approx(2.5, rel=1e-4)
    assert abs(float(m[IDX["C_j"]])) < 1e-3


def test_circle_gives_curvature_one_over_radius_and_yaw_rate_speed_over_radius():
    radius, speed = 25.0, 10.0
    omega = speed / radius
    angle = omega * TIMES
    pos = radius * np.stack([np.cos(angle), np.sin(angle)], -1)
    vel = speed * np.stack([-np.sin(angle), np.cos(angle)], -1)
    m = metrics_of(*scene(agent(pos, vel, heading=angle + math.pi / 2)))
    assert float(m[IDX["C_kappa"]]) == pytest.approx(1.0 / radius, rel=0.02)
    assert float(m[IDX["C_omega"]]) == pytest.approx(omega, rel=1e-4)
    assert float(m[IDX["C_vd"]]) == pytest.approx(omega, rel=1e-4)
    assert float(m[IDX["C_v"]]) == pytest.approx(speed * omega, rel=0.01)  # centripetal
    assert abs(float(m[IDX["C_alpha"]])) < 1e-3
    assert abs(float(m[IDX["C_dkappa"]])) < 1e-3


def test_heading_wraps_across_pi():
    """Heading crossing +-pi at a constant 0.5 rad/s reads as 0.5 rad/s, not a 2 pi jump."""
    heading = math.pi - 0.7 + 0.5 * (TIMES - TIMES[0])
    cs = torch.tensor(np.stack([np.cos(heading), np.sin(heading)], -1), dtype=torch.float64)
    mask = torch.ones(T, dtype=torch.bool)
    assert float(tm.heading_volatility(cs, mask, DT)) == pytest.approx(0.5, rel=1e-5)
    assert float(tm.rotational_instability(cs, mask, DT)) < 1e-4


def test_rotational_instability_of_a_yaw_rate_step():
    """omega jumps 0 -> 1 rad/s once: one alpha of 1 / dt among T - 2 angular accelerations."""
    omega = np.where(np.arange(T) >= 8, 1.0, 0.0)
    heading = np.concatenate([[0.0], np.cumsum(omega[1:] * DT)])
    cs = torch.tensor(np.stack([np.cos(heading), np.sin(heading)], -1), dtype=torch.float64)
    got = float(tm.rotational_instability(cs, torch.ones(T, dtype=torch.bool), DT))
    assert got == pytest.approx(math.sqrt((1.0 / DT) ** 2 / (T - 2)), rel=1e-4)


def test_direction_volatility_ignores_velocity_noise_of_a_parked_agent():
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 0.03, size=(T, 2))
    got = float(tm.direction_volatility(torch.tensor(noise), torch.ones(T, dtype=torch.bool), DT))
    raw = np.diff(np.unwrap(np.arctan2(noise[:, 1], noise[:, 0]))) / DT
    assert np.sqrt(np.mean(raw ** 2)) > 3.0  # the ungated definition explodes
    assert got < 0.05
    kappa = float(tm.curvature_intensity(torch.tensor(noise), torch.ones(T, dtype=torch.bool), DT))
    assert kappa < 0.05


def test_curvature_volatility_of_a_turn_onset():
    """Straight, then a circle of radius 20 m from step 8: one jump of 1/r in kappa."""
    speed, radius = 10.0, 20.0
    turn_rate = np.where(np.arange(T) >= 8, speed / radius, 0.0)
    heading = np.concatenate([[0.0], np.cumsum(turn_rate[1:] * DT)])
    vel = speed * np.stack([np.cos(heading), np.sin(heading)], -1)
    kappa, valid = tm.curvature(torch.tensor(vel), torch.ones(T, dtype=torch.bool), DT)
    got = float(tm.curvature_volatility(torch.tensor(vel), torch.ones(T, dtype=torch.bool), DT))
    jump = float(kappa[-1] - kappa[0]) / DT
    assert float(kappa[-1]) == pytest.approx(1.0 / radius, rel=0.01)
    assert got == pytest.approx(abs(jump) / (T - 2), rel=1e-4)


@pytest.mark.parametrize("speeds, expected",
                         [([1.0, 2.0, 3.0], 5.0 / 6.0), ([0.0, 2.0, 0.0, 2.0], 2.0)])
def test_autocovariance_fluctuation_by_hand(speeds, expected):
    """[1, 2, 3]: u = [-1, 0, 1], gamma = [2/3, 0, -1], C = (2/3 + 1) / 2.
    [0, 2, 0, 2]: u = [-1, 1, -1, 1], gamma = [1, -1, 1, -1], C = (2 + 2 + 2) / 3."""
    n = len(speeds)
    v = torch.zeros(8, 2, dtype=torch.float64)
    v[8 - n:, 0] = torch.tensor(speeds)  # start-padded: T_h = n of T = 8
    mask = torch.zeros(8, dtype=torch.bool)
    mask[8 - n:] = True
    assert float(tm.autocovariance_fluctuation(v, mask)) == pytest.approx(expected, rel=1e-6)


def test_autocovariance_uses_the_velocity_vector():
    """Rotating the [0, 2, 0, 2] sequence into 2D (3-4-5 direction) leaves C_dgamma = 2."""
    v = torch.tensor([[0.0, 0.0], [1.2, 1.6], [0.0, 0.0], [1.2, 1.6]], dtype=torch.float64)
    got = float(tm.autocovariance_fluctuation(v, torch.ones(4, dtype=torch.bool)))
    assert got == pytest.approx(2.0, rel=1e-6)


# --------------------------------------------------------------------------------------------
# interactive metrics


def test_head_on_inverse_ttc_by_hand():
    target = straight(10.0)
    oncoming = straight(10.0, (-1.0, 0.0), start=(40.0, 0.0))
    receding = straight(5.0, (-1.0, 0.0), start=(-60.0, 0.0))
    crossing = agent((0.0, 50.0), (0.0, 0.0))
    m = metrics_of(*scene(target, oncoming, receding, crossing))
    expected = []
    for t in TIMES:
        gap = 40.0 - 20.0 * t  # closing at 20 m/s on the x axis
        head_on = 20.0 * gap / gap ** 2
        rel_p, rel_v = np.array([-10.0 * t, 50.0]), np.array([-10.0, 0.0])
        side = max(-rel_v @ rel_p, 0.0) / (rel_p @ rel_p)
        expected.append(max(head_on, side, 0.0))
    assert float(m[IDX["R_ittc"]]) == pytest.approx(np.mean(expected), rel=1e-5)


def test_receding_neighbour_and_no_neighbour_give_zero_ittc():
    receding = straight(5.0, (-1.0, 0.0), start=(-60.0, 0.0))
    assert float(metrics_of(*scene(straight(10.0), receding))[IDX["R_ittc"]]) == 0.0
    assert float(metrics_of(*scene(straight(10.0)))[IDX["R_ittc"]]) == 0.0


def lon_expected(v_rear, v_front, gap):
    rho = RSS.reaction_time
    d_x = max(v_rear * rho + 0.5 * RSS.a_max * rho ** 2 + (v_rear + rho * RSS.a_max) ** 2
              / (2 * RSS.b_min) - v_front ** 2 / (2 * RSS.b_max), 0.0)
    return risk(d_x, gap, RSS.alpha, RSS.beta)


def test_car_following_longitudinal_risk_by_hand():
    target = straight(20.0)
    leader = straight(15.0, start=(30.0, 0.0))
    m = metrics_of(*scene(target, leader))
    expected = np.mean([lon_expected(20.0, 15.0, 30.0 - 5.0 * t) for t in TIMES])
    assert 0.3 < expected < 0.9  # a case inside the risk's range, not at 0 or 1
    assert float(m[IDX["R_lon"]]) == pytest.approx(expected, rel=1e-5)


def test_longitudinal_risk_uses_bumper_gaps_and_leader_type():
    target, leader = straight(20.0), straight(15.0, start=(30.0, 0.0))
    size = torch.tensor([[[4.5, 1.8], [4.0, 1.8]]])
    m = metrics_of(*scene(target, leader), agent_size=size)
    expected = np.mean([lon_expected(20.0, 15.0, 30.0 - 5.0 * t - 4.25) for t in TIMES])
    assert float(m[IDX["R_lon"]]) == pytest.approx(expected, rel=1e-5)
    # A cyclist ahead brakes as a standing obstacle (v_j^veh = 0).
    m = metrics_of(*scene(target, leader, types=[VEHICLE, 2]))
    expected = np.mean([lon_expected(20.0, 0.0, 30.0 - 5.0 * t) for t in TIMES])
    assert float(m[IDX["R_lon"]]) == pytest.approx(expected, rel=1e-5)


def test_longitudinal_risk_ignores_neighbours_behind_and_in_other_lanes():
    target = straight(20.0)
    behind = straight(25.0, start=(-10.0, 0.0))
    next_lane = straight(15.0, start=(10.0, 3.7))
    assert float(metrics_of(*scene(target, behind, next_lane))[IDX["R_lon"]]) < 1e-6


def test_longitudinal_risk_in_the_targets_heading_frame():
    """The same car-following pair driving at 90 degrees to the target frame's x axis."""
    target = straight(20.0, (0.0, 1.0))
    leader = straight(15.0, (0.0, 1.0), start=(0.0, 30.0))
    expected = np.mean([lon_expected(20.0, 15.0, 30.0 - 5.0 * t) for t in TIMES])
    got = metrics_of(*scene(target, leader))[IDX["R_lon"]]
    assert float(got) == pytest.approx(expected, rel=1e-5)


def lat_expected(v_i, v_j, lateral_gap, neighbour_type):
    """Appendix A's d_y with velocities along the axis from the target to the neighbour."""
    rho = RSS.reaction_time
    rho_eff = RSS.reaction_time_ped if neighbour_type == PEDESTRIAN else rho
    v_i_rho = v_i + RSS.a_lat_max * rho
    v_j_rho = v_j - RSS.a_lat_max * rho_eff
    v_j_veh = v_j_rho if neighbour_type == VEHICLE else 0.0
    d_y = RSS.lat_margin + max(
        ((v_i + v_i_rho) / 2 * rho + v_i_rho ** 2 / (2 * RSS.b_lat_min))
        - ((v_j + v_j_rho) / 2 * rho_eff - v_j_veh ** 2 / (2 * RSS.b_lat_min)), 0.0)
    return risk(d_y, lateral_gap, RSS.alpha_lat, RSS.beta_lat)


@pytest.mark.parametrize("neighbour_type", [VEHICLE, PEDESTRIAN])
def test_lateral_approach_risk_by_hand(neighbour_type):
    """Neighbour 1 m to the left, both drifting toward each other at 0.5 m/s."""
    target = agent((0.0, 0.0), (20.0, 0.5), heading=0.0)
    neighbour = agent((0.5, 1.0), (20.0, -0.5), heading=0.0)
    m = metrics_of(*scene(target, neighbour, types=[VEHICLE, neighbour_type]))
    expected = lat_expected(0.5, -0.5, 1.0, neighbour_type)
    assert 0.2 < expected < 0.9
    assert float(m[IDX["R_lat"]]) == pytest.approx(expected, rel=1e-5)


def test_lateral_risk_mirrors_for_a_neighbour_on_the_right_and_uses_widths():
    target = agent((0.0, 0.0), (20.0, -0.5), heading=0.0)
    neighbour = agent((0.0, -2.5), (20.0, 0.5), heading=0.0)
    size = torch.tensor([[[4.5, 1.8], [4.5, 1.8]]])
    m = metrics_of(*scene(target, neighbour), agent_size=size)
    assert float(m[IDX["R_lat"]]) == pytest.approx(lat_expected(0.5, -0.5, 0.7, VEHICLE), rel=1e-5)


def test_lateral_risk_ignores_a_car_ahead_in_lane():
    target, leader = straight(20.0), straight(20.0, start=(30.0, 0.0))
    assert float(metrics_of(*scene(target, leader))[IDX["R_lat"]]) < 1e-6


def test_multi_agent_conflict_three_agents_by_hand():
    """Pairs: (0, 1) head-on 2 m/s at 10 m -> 0.2; (0, 2) perpendicular -> 0;
    (1, 2) closing 10 m^2/s at 200 m^2 -> 0.05. Agent 2 is missing at the first 5 steps, where
    only pair (0, 1) exists."""
    valid2 = np.arange(T) >= 5
    target = agent((0.0, 0.0), (1.0, 0.0))
    a1 = agent((10.0, 0.0), (-1.0, 0.0))
    a2 = agent((0.0, 10.0), (0.0, 0.0), heading=0.0, valid=valid2)
    m = metrics_of(*scene(target, a1, a2))
    per_step = np.where(valid2, (0.2 + 0.0 + 0.05) / 3.0, 0.2)
    assert float(m[IDX["R_mac"]]) == pytest.approx(per_step.mean(), rel=1e-5)
    assert float(metrics_of(*scene(target))[IDX["R_mac"]]) == 0.0


def test_density_counts_the_neighbours_in_the_radius():
    target = agent((0.0, 0.0), (0.0, 0.0), heading=0.0)
    near = agent((3.0, 4.0), (0.0, 0.0), heading=0.0)
    far = agent((50.0, 0.0), (0.0, 0.0), heading=0.0)
    padded = agent((1.0, 0.0), (0.0, 0.0), heading=0.0, valid=np.zeros(T, bool))
    hist, mask, types = scene(target, near, far, padded)
    m = metrics_of(hist, mask, types, SAMLConfig(neighbor_radius=30.0))
    assert float(m[IDX["R_ad"]]) == pytest.approx(1.0 / (math.pi * 30.0 ** 2), rel=1e-5)
    m = metrics_of(hist, mask, types, SAMLConfig(neighbor_radius=60.0))
    assert float(m[IDX["R_ad"]]) == pytest.approx(2.0 / (math.pi * 60.0 ** 2), rel=1e-5)


def test_neighbourhood_instability_is_the_mean_of_neighbour_velocity_volatility():
    accelerating = agent(np.zeros((T, 2)), np.stack([2.0 * (TIMES - TIMES[0]), np.zeros(T)], -1))
    cruising = straight(10.0, start=(20.0, 0.0))
    absent = agent((5.0, 5.0), (1.0, 0.0), valid=np.zeros(T, bool))
    single = agent((5.0, 5.0), (3.0, 0.0), valid=np.arange(T) == T - 1)
    hist, mask, types = scene(straight(10.0), accelerating, cruising, absent, single)
    m = metrics_of(hist, mask, types)
    assert float(m[IDX["R_ni"]]) == pytest.approx(1.0, rel=1e-4)  # (2 + 0) / 2
    direct = tm.neighborhood_instability(hist[..., 2:4], mask, DT)
    assert float(direct[0]) == pytest.approx(1.0, rel=1e-4)
    assert float(metrics_of(*scene(straight(10.0)))[IDX["R_ni"]]) == 0.0


# --------------------------------------------------------------------------------------------
# masking and batching


def random_scene(seed, num_agents=5, steps=10):
    """Smooth random trajectories: ``hist [1, A, steps, 6]``, mask, types."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * DT
    hist = np.zeros((num_agents, steps, 6))
    for a in range(num_agents):
        start = rng.normal(0.0, 15.0, 2)
        speed = rng.uniform(2.0, 15.0)
        heading = (rng.uniform(-math.pi, math.pi) + rng.normal(0.0, 0.3) * t
                   + rng.normal(0.0, 0.05, steps))
        accel = rng.normal(0.0, 1.0)
        s = speed + accel * t + rng.normal(0.0, 0.2, steps)
        vel = s[:, None] * np.stack([np.cos(heading), np.sin(heading)], -1)
        pos = start + np.cumsum(vel * DT, axis=0)
        hist[a] = np.concatenate([pos, vel, np.cos(heading)[:, None], np.sin(heading)[:, None]], -1)
    mask = np.ones((num_agents, steps), bool)
    mask[2, 6:] = False  # a neighbour that disappeared
    if num_agents > 3:
        mask[3, :3] = False  # one that appeared late
    types = rng.integers(0, 4, num_agents)
    types[0] = VEHICLE
    return (torch.tensor(hist, dtype=torch.float32)[None], torch.tensor(mask)[None],
            torch.tensor(types)[None])


@pytest.mark.parametrize("where", ["start", "end"])
def test_padding_does_not_change_metrics(where):
    hist, mask, types = random_scene(0)
    base = metrics_of(hist, mask, types)
    pad = 5
    garbage = torch.full((1, hist.shape[1], pad, 6), float("nan"))
    garbage[..., :3] = 1e6  # padded entries may hold anything
    no = torch.zeros((1, hist.shape[1], pad), dtype=torch.bool)
    if where == "start":
        hist_p, mask_p = torch.cat([garbage, hist], 2), torch.cat([no, mask], 2)
    else:
        hist_p, mask_p = torch.cat([hist, garbage], 2), torch.cat([mask, no], 2)
    padded = metrics_of(hist_p, mask_p, types)
    assert torch.isfinite(padded).all()
    torch.testing.assert_close(padded, base, rtol=1e-5, atol=1e-6)
    assert (base[:NUM_INTRINSIC] > 0).sum() >= 6 and (base[NUM_INTRINSIC:] > 0).sum() >= 3


def test_float_mask_equals_bool_mask_and_padded_agent_slots_change_nothing():
    hist, mask, types = random_scene(1)
    base = metrics_of(hist, mask, types)
    torch.testing.assert_close(metrics_of(hist, mask.float(), types), base)
    extra = torch.randn(1, 2, hist.shape[2], 6)
    hist_e = torch.cat([hist, extra], 1)
    mask_e = torch.cat([mask, torch.zeros(1, 2, hist.shape[2], dtype=torch.bool)], 1)
    types_e = torch.cat([types, torch.zeros(1, 2, dtype=torch.long)], 1)
    torch.testing.assert_close(metrics_of(hist_e, mask_e, types_e), base, rtol=1e-5, atol=1e-6)


def test_batch_of_two_equals_two_batches_of_one():
    scenes = [random_scene(2), random_scene(3)]
    module = TailMetrics(SAMLConfig(), DT)
    together = module(*(torch.cat(x, 0) for x in zip(*scenes)))
    assert together.shape == (2, len(METRIC_NAMES)) and together.dtype == torch.float32
    for i, s in enumerate(scenes):
        torch.testing.assert_close(together[i], module(*s)[0], rtol=1e-5, atol=1e-6)
    assert not torch.allclose(together[0], together[1])


def circle_scene(rotation, shift):
    """Target and a leader 25 m of arc ahead on a circle of radius 30 m at 12 m/s, recorded at
    10 Hz, in a world frame rotated by ``rotation`` and shifted by ``shift``."""
    radius, speed = 30.0, 12.0
    t = np.arange(0.0, 3.01, 0.1)
    c, s = math.cos(rotation), math.sin(rotation)

    def track(agent_id, arc_offset):
        angle = (speed * t + arc_offset) / radius
        x, y = radius * np.cos(angle), radius * np.sin(angle)
        vx, vy = -speed * np.sin(angle), speed * np.cos(angle)
        world_x, world_y = c * x - s * y + shift[0], s * x + c * y + shift[1]
        return AgentTrack(agent_id, "vehicle", t, world_x, world_y, c * vx - s * vy,
                          s * vx + c * vy, angle + math.pi / 2 + rotation)

    return Scene("circle", [track("ego", 0.0), track("lead", 25.0)], [], ["ego"], t_now=3.0)


def test_metrics_of_a_pipeline_batch_are_physical_and_frame_invariant():
    """Through build_sample/collate (target frame, 10 Hz -> 5 Hz, agent sizes): C_kappa = 1/r,
    C_omega = v/r, and the same numbers in any world frame."""
    profile = PROFILES["highway"]
    module = TailMetrics(SAMLConfig(), profile.dt)
    rows = []
    for rotation, shift in ((0.0, (0.0, 0.0)), (2.0, (1234.0, -567.0))):
        batch = collate([build_sample(circle_scene(rotation, shift), "ego", profile)])
        rows.append(module(batch.hist, batch.hist_mask, batch.agent_type, batch.agent_size)[0])
    m = rows[0]
    assert float(m[IDX["C_kappa"]]) == pytest.approx(1.0 / 30.0, rel=0.02)
    assert float(m[IDX["C_omega"]]) == pytest.approx(12.0 / 30.0, rel=0.01)
    assert float(m[IDX["R_ad"]]) == pytest.approx(1.0 / (math.pi * 30.0 ** 2), rel=1e-4)
    assert float(m[IDX["R_ittc"]]) < 1e-3  # same speed on the same circle: constant distance
    assert float(m[IDX["R_lat"]]) < 1e-6  # 24 m ahead is not alongside
    torch.testing.assert_close(rows[1], rows[0], rtol=1e-3, atol=1e-5)


# --------------------------------------------------------------------------------------------
# gradients


def _rand(*shape, scale=1.0, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(*shape, generator=g, dtype=torch.float64) * scale)


def _mask(b, a, steps):
    m = torch.ones(b, a, steps, dtype=torch.bool)
    m[0, 1, 0] = False  # a start-padded neighbour
    if a > 2:
        m[1, 2, -1] = False  # an end-padded one
    return m


def _vel(b, a, steps, seed):
    return (_rand(b, a, steps, 2, seed=seed) + torch.tensor([6.0, 2.0], dtype=torch.float64))


def _gradcheck(fn, *inputs):
    inputs = tuple(x.detach().requires_grad_(True) for x in inputs)
    assert torch.autograd.gradcheck(fn, inputs, eps=1e-6, atol=1e-5, rtol=1e-3)


INTRINSIC_FUNCTIONS = [
    tm.velocity_volatility, tm.acceleration_instability, tm.direction_volatility,
    tm.curvature_intensity, tm.curvature_volatility,
]


@pytest.mark.parametrize("fn", INTRINSIC_FUNCTIONS, ids=lambda f: f.__name__)
def test_gradcheck_velocity_metrics(fn):
    mask = _mask(2, 3, 6)
    _gradcheck(lambda v: fn(v, mask, DT), _vel(2, 3, 6, seed=1))


@pytest.mark.parametrize("fn", [tm.heading_volatility, tm.rotational_instability],
                         ids=lambda f: f.__name__)
def test_gradcheck_heading_metrics(fn):
    angle = _rand(2, 3, 6, scale=0.5, seed=2).cumsum(-1)
    cs = torch.stack([angle.cos(), angle.sin()], -1)
    _gradcheck(lambda h: fn(h, _mask(2, 3, 6), DT), cs)


def test_gradcheck_autocovariance_fluctuation():
    _gradcheck(lambda v: tm.autocovariance_fluctuation(v, _mask(2, 3, 6)), _vel(2, 3, 6, seed=3))


@pytest.mark.parametrize("fn", [tm.inverse_ttc, tm.multi_agent_conflict], ids=lambda f: f.__name__)
def test_gradcheck_ittc_metrics(fn):
    pos = _rand(2, 4, 5, 2, scale=10.0, seed=4)
    vel = _rand(2, 4, 5, 2, scale=5.0, seed=5)
    _gradcheck(lambda p, v: fn(p, v, _mask(2, 4, 5)), pos, vel)


def test_gradcheck_density_and_neighbourhood_instability():
    pos = _rand(2, 4, 5, 2, scale=20.0, seed=6)
    _gradcheck(lambda p: tm.agent_density(p, _mask(2, 4, 5), 30.0, 5.0), pos)
    _gradcheck(lambda v: tm.neighborhood_instability(v, _mask(2, 4, 5), DT), _vel(2, 4, 5, seed=7))


def _rss_inputs(lateral):
    """Neighbours close ahead in lane (lateral=False) or beside the target (lateral=True)."""
    b, a, steps = 2, 4, 5
    pos = _rand(b, a, steps, 2, scale=0.3, seed=8)
    if lateral:
        pos[:, 1:, :, 0] += torch.tensor([-2.0, 0.5, 2.5], dtype=torch.float64).view(1, 3, 1)
        pos[:, 1:, :, 1] += torch.tensor([1.0, -1.3, 0.8], dtype=torch.float64).view(1, 3, 1)
    else:
        pos[:, 1:, :, 0] += torch.tensor([8.0, 14.0, 20.0], dtype=torch.float64).view(1, 3, 1)
    vel = _rand(b, a, steps, 2, scale=0.5, seed=9)
    vel[..., 0] += 15.0
    heading = torch.stack([torch.ones(b, a, steps), 0.1 * torch.randn(b, a, steps)], -1).double()
    types = torch.tensor([[0, 0, 1, 0], [0, 2, 0, 1]])
    size = torch.tensor([4.5, 1.8], dtype=torch.float64).expand(b, a, 2)
    return pos, vel, heading, _mask(b, a, steps), types, size


def test_gradcheck_longitudinal_risk():
    pos, vel, heading, mask, types, size = _rss_inputs(lateral=False)
    assert float(tm.longitudinal_risk(pos, vel, heading, mask, types, size).min()) > 0.05
    _gradcheck(lambda p, v, h: tm.longitudinal_risk(p, v, h, mask, types, size), pos, vel, heading)


def test_gradcheck_lateral_risk():
    pos, vel, heading, mask, types, _ = _rss_inputs(lateral=True)
    assert float(tm.lateral_risk(pos, vel, heading, mask, types).min()) > 0.01
    _gradcheck(lambda p, v, h: tm.lateral_risk(p, v, h, mask, types), pos, vel, heading)


def test_gradcheck_full_module():
    hist, mask, types = random_scene(4, num_agents=3, steps=6)
    module = TailMetrics(SAMLConfig(), DT)
    _gradcheck(lambda h: module(h, mask, types), hist.double())


# --------------------------------------------------------------------------------------------
# degenerate inputs


def _degenerate_cases():
    still = agent((0.0, 0.0), (0.0, 0.0), heading=0.0)
    parked = agent((5.0, 2.0), (0.0, 0.0), heading=1.0)
    last_only = np.arange(T) == T - 1
    cases = {
        "stationary": scene(still, parked),
        "single_point": scene(agent((0.0, 0.0), (10.0, 0.0), valid=last_only),
                              agent((4.0, 0.0), (0.0, 0.0), heading=0.0, valid=last_only)),
        "all_padded": scene(agent((0.0, 0.0), (0.0, 0.0), valid=np.zeros(T, bool)),
                            agent((1.0, 0.0), (1.0, 0.0), valid=np.zeros(T, bool))),
        "no_neighbours": scene(straight(10.0)),
        "masked_neighbours": scene(straight(10.0),
                                   agent((3.0, 0.0), (1.0, 0.0), valid=np.zeros(T, bool))),
        "coincident_moving": scene(straight(10.0), agent(straight(10.0)[0][:, :2], (12.0, 0.0)),
                                   agent(straight(10.0)[0][:, :2], (0.0, 12.0))),
        "coincident_still": scene(still, still, types=[VEHICLE, PEDESTRIAN]),
    }
    return cases


@pytest.mark.parametrize("case", list(_degenerate_cases()))
def test_degenerate_inputs_give_finite_values_and_gradients(case):
    hist, mask, types = _degenerate_cases()[case]
    hist = hist.clone().requires_grad_(True)
    size = torch.tensor([4.5, 1.8]).expand(hist.shape[0], hist.shape[1], 2)
    for agent_size in (None, size):
        out = TailMetrics(SAMLConfig(), DT)(hist, mask, types, agent_size)[0]
        assert torch.isfinite(out).all(), (case, out)
        for k, name in enumerate(METRIC_NAMES):
            (grad,) = torch.autograd.grad(out[k], hist, retain_graph=True)
            assert torch.isfinite(grad).all(), (case, name)
    if case in ("stationary", "single_point", "all_padded"):
        assert float(out[:NUM_INTRINSIC].detach().abs().max()) < 1e-6
    if case == "all_padded":
        assert float(out.detach().abs().max()) == 0.0
    if case in ("no_neighbours", "masked_neighbours"):
        assert float(out[NUM_INTRINSIC:].detach().abs().max()) == 0.0
    if case == "coincident_moving":  # zero offset: no closing speed, both inside the radius
        assert float(out[IDX["R_ittc"]].detach()) == 0.0
        density = float(out[IDX["R_ad"]].detach())
        assert density == pytest.approx(2.0 / (math.pi * 30.0 ** 2), rel=1e-5)


# --------------------------------------------------------------------------------------------
# module contract


def test_module_contract_and_input_errors():
    assert len(METRIC_NAMES) == NUM_INTRINSIC + NUM_INTERACTIVE == 14
    module = TailMetrics(SAMLConfig(), DT)
    assert list(module.parameters()) == []
    hist, mask, types = random_scene(5)
    assert module(hist.double(), mask, types).dtype == torch.float64
    with pytest.raises(ValueError, match="hist must be"):
        module(hist[..., :5], mask, types)
    with pytest.raises(ValueError, match="hist_mask"):
        module(hist, mask[:, :, 1:], types)
    with pytest.raises(ValueError, match="agent_type"):
        module(hist, mask, types[:, 1:])
    with pytest.raises(ValueError, match="agent_size"):
        module(hist, mask, types, torch.ones(1, 2, 2))
    with pytest.raises(ValueError, match="dt"):
        TailMetrics(SAMLConfig(), 0.0)
    with pytest.raises(ValueError, match="neighbor_radius"):
        TailMetrics(SAMLConfig(neighbor_radius=-1.0), DT)


def test_scripted_traced_and_onnx_match_eager(tmp_path):
    ort = pytest.importorskip("onnxruntime")
    module = TailMetrics(SAMLConfig(), DT).eval()
    hist, mask, types = (torch.cat(x, 0) for x in zip(random_scene(6), random_scene(7)))
    expected = module(hist, mask, types)
    torch.testing.assert_close(torch.jit.script(module)(hist, mask, types), expected)
    traced = torch.jit.trace(module, (hist, mask, types))
    torch.testing.assert_close(traced(hist, mask, types), expected)
    path = tmp_path / "tail_metrics.onnx"
    axes = {name: {0: "batch"} for name in ("hist", "hist_mask", "agent_type")}
    torch.onnx.export(module, (hist, mask, types), str(path), dynamo=False, opset_version=17,
                      input_names=["hist", "hist_mask", "agent_type"], output_names=["metrics"],
                      dynamic_axes=axes)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    three = [torch.cat(x, 0) for x in zip(random_scene(6), random_scene(7), random_scene(8))]
    got = session.run(None, {"hist": three[0].numpy(), "hist_mask": three[1].numpy(),
                             "agent_type": three[2].numpy()})[0]
    torch.testing.assert_close(torch.from_numpy(got), module(*three), rtol=1e-4, atol=1e-4)


def _fused_cases():
    """Random scenes with every kind of padding, a one-step agent, an all-padded neighbour,
    standing agents and no neighbours, float64, with and without agent sizes."""
    rng = np.random.default_rng(11)
    cases = []
    for num_agents, steps in ((1, T), (2, T), (6, T), (6, 8)):
        hist = random_scene(int(rng.integers(100)), max(num_agents, 3), steps)[0]
        hist = hist[:, :num_agents].double()
        mask = torch.ones(1, num_agents, steps, dtype=torch.bool)
        if num_agents > 1:
            mask[0, 0, :2] = False  # target appears late
            mask[0, 1, -3:] = False
        if num_agents > 2:
            mask[0, 2] = False  # all padded
            mask[0, 3, 4] = False  # a hole
            mask[0, 4] = False
            mask[0, 4, 5] = True  # one step
            hist[0, 5, :, 2:4] = 0.0  # standing
        types = torch.tensor([[VEHICLE, PEDESTRIAN, 2, VEHICLE, PEDESTRIAN, 2][:num_agents]])
        size = torch.tensor(rng.uniform(1.0, 5.0, (1, num_agents, 2)))
        cases += [(hist, mask, types, None), (hist, mask, types, size)]
    return cases


def _metrics_by_function(hist, mask, types, size):
    """The 14 metrics from the per-metric functions, on ``hist`` zeroed at padded entries."""
    hist = torch.where(mask.unsqueeze(-1), hist, 0.0)
    pos, vel, heading = hist[..., 0:2], hist[..., 2:4], hist[..., 4:6]
    v0, m0, h0 = vel[:, 0], mask[:, 0], heading[:, 0]
    return torch.stack([
        tm.velocity_volatility(v0, m0, DT), tm.acceleration_instability(v0, m0, DT),
        tm.heading_volatility(h0, m0, DT), tm.rotational_instability(h0, m0, DT),
        tm.direction_volatility(v0, m0, DT), tm.curvature_intensity(v0, m0, DT),
        tm.curvature_volatility(v0, m0, DT), tm.autocovariance_fluctuation(v0, m0),
        tm.inverse_ttc(pos, vel, mask), tm.longitudinal_risk(pos, vel, heading, mask, types, size),
        tm.lateral_risk(pos, vel, heading, mask, types, size),
        tm.multi_agent_conflict(pos, vel, mask), tm.agent_density(pos, mask, 30.0),
        tm.neighborhood_instability(vel, mask, DT),
    ], -1)


@pytest.mark.parametrize("case", range(8))
def test_fused_module_equals_the_per_metric_functions(case):
    """TailMetrics.forward fuses the metrics for a small exported graph; values and gradients
    are those of the per-metric functions (to float64 rounding: sums run in another order)."""
    hist, mask, types, size = _fused_cases()[case]
    module = TailMetrics(SAMLConfig(), DT)
    weights = torch.linspace(0.5, 2.0, len(METRIC_NAMES), dtype=torch.float64)
    results = []
    for fn in (lambda h: module(h, mask, types, size),
               lambda h: _metrics_by_function(h, mask, types, size)):
        h = hist.clone().requires_grad_(True)
        out = fn(h)
        (grad,) = torch.autograd.grad((out * weights).sum(), h)
        results.append((out.detach(), grad))
    (fused, fused_grad), (ref, ref_grad) = results
    torch.testing.assert_close(fused, ref, rtol=1e-9, atol=1e-12)
    torch.testing.assert_close(fused_grad, ref_grad, rtol=1e-9, atol=1e-9)
    if mask.shape[1] > 2:
        assert (ref[0, :NUM_INTRINSIC] > 0).all() and (ref[0, NUM_INTRINSIC:] > 0).sum() >= 4


def test_exported_graph_is_small_and_runs_for_any_agent_count(tmp_path):
    """Batch-1 ORT latency of the metrics is dominated by per-node overhead: keep the optimised
    graph small (508 nodes before the fused forward; the per-component slabs of the pair metrics
    added ~50 small nodes, which cost less at batch 1 than the trailing-axis broadcasts they
    replaced), in the standard ONNX domain, and valid for a target alone (A = 1: no neighbour
    slot to take the max over)."""
    ort = pytest.importorskip("onnxruntime")
    onnx = pytest.importorskip("onnx")
    module = TailMetrics(SAMLConfig(), DT).eval()
    hist, mask, types = random_scene(9, num_agents=5, steps=T)
    size = torch.full((1, 5, 2), 2.0)
    path, optimised = tmp_path / "tail_metrics.onnx", tmp_path / "tail_metrics.opt.onnx"
    names = ["hist", "hist_mask", "agent_type", "agent_size"]
    torch.onnx.export(module, (hist, mask, types, size), str(path), dynamo=False, opset_version=17,
                      input_names=names, output_names=["metrics"],
                      dynamic_axes={**{n: {0: "batch", 1: "agents"} for n in names},
                                    "metrics": {0: "batch"}})
    options = ort.SessionOptions()
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.optimized_model_filepath = str(optimised)
    options.log_severity_level = 3  # not the warning that the saved graph is machine-specific
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    assert {n.domain for n in onnx.load(str(path)).graph.node} <= {""}
    num_nodes = len(onnx.load(str(optimised)).graph.node)
    assert num_nodes < 340, f"TailMetrics exports to {num_nodes} nodes after ORT optimisation"
    for num_agents in (1, 2):
        h, m, t = (x[:, :num_agents] for x in random_scene(10, num_agents=3, steps=T))
        z = torch.full((1, num_agents, 2), 2.0)
        feeds = {"hist": h.numpy(), "hist_mask": m.numpy(), "agent_type": t.numpy(),
                 "agent_size": z.numpy()}
        got = session.run(None, feeds)[0]
        torch.testing.assert_close(torch.from_numpy(got), module(h, m, t, z), rtol=1e-4, atol=1e-4)


# --------------------------------------------------------------------------------------------
# normaliser


def heavy_tailed_metrics(n=500, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.exp(torch.randn(n, 14, generator=g) * 1.5) * torch.linspace(0.01, 10.0, 14)


def test_normalizer_fits_to_zero_mean_unit_std():
    data = heavy_tailed_metrics()
    norm = MetricNormalizer()
    with pytest.raises(RuntimeError, match="before fit"):
        norm(data)
    norm.fit(data)
    out = norm(data)
    torch.testing.assert_close(out.mean(0), torch.zeros(14), atol=1e-4, rtol=0)
    torch.testing.assert_close(out.std(0, unbiased=False), torch.ones(14), atol=1e-4, rtol=0)
    torch.testing.assert_close(norm.mean, torch.log1p(data.double()).mean(0).float())


def test_normalizer_floors_the_std_of_a_constant_metric():
    data = heavy_tailed_metrics(50)
    data[:, 3] = 2.0
    norm = MetricNormalizer()
    norm.fit(data)
    assert float(norm.std[3]) == pytest.approx(1e-3)
    assert float(norm(data)[:, 3].abs().max()) < 1e-3


def test_normalizer_state_dict_round_trip():
    data = heavy_tailed_metrics()
    norm = MetricNormalizer()
    norm.fit(data)
    state = norm.state_dict()
    assert set(state) == {"mean", "std", "fitted"}
    restored = MetricNormalizer()
    restored.load_state_dict(state)
    assert bool(restored.fitted)
    torch.testing.assert_close(restored(data[:7]), norm(data[:7]))
    torch.testing.assert_close(torch.jit.script(restored)(data[:7]), norm(data[:7]))


def test_normalizer_rejects_bad_training_metrics():
    norm = MetricNormalizer()
    with pytest.raises(ValueError, match=r"\[N, 14\]"):
        norm.fit(torch.ones(10, 13))
    bad = heavy_tailed_metrics(10)
    bad[4, 9] = float("nan")
    with pytest.raises(ValueError, match="R_lon .*row 4"):
        norm.fit(bad)
    bad = heavy_tailed_metrics(10)
    bad[2, 0] = -1.0
    with pytest.raises(ValueError, match="C_v .*negative at row 2"):
        norm.fit(bad)
    assert not bool(norm.fitted)


def test_accurate_log1p_keeps_small_metrics_exact():
    """What the normaliser takes the log of: ``log(1 + x)`` loses small x in float32 (and is
    what ONNX exports for log1p); the formula keeps ~2 ulp over 36 decades."""
    from model.saml.tail_metrics import accurate_log1p

    x = torch.cat([torch.zeros(1), torch.logspace(-30, 6, 2000)]).float()
    ref = torch.log1p(x.double())
    rel = (accurate_log1p(x).double() - ref).abs() / ref.clamp(min=1e-300)
    assert float(rel.max()) < 3e-7
    assert float(((torch.log(1 + x).double() - ref).abs() / ref.clamp(min=1e-300))[1:].max()) > 0.5
    assert accurate_log1p(torch.zeros(3)).eq(0).all()
