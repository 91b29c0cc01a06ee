"""Semantic tail metrics of SAML (paper §3.3, appendix A): 8 intrinsic and 6 interactive.

Every metric is computed from the observed history in physical units (metres, seconds), batched
over targets, in plain differentiable tensor ops (no data-dependent Python control flow, no
``.item()``), so that ``TailMetrics`` scripts, traces and exports to ONNX.

Inputs follow ``model.scene.Batch``: ``hist [B, A, T, 6]`` holds x, y, vx, vy, cos h, sin h in
the target's frame; agent 0 is the target, 1..A-1 its neighbours; ``hist_mask [B, A, T]`` marks
observed steps (padding may sit at the start or the end of a row, or fill it).

Conventions shared by all metrics
---------------------------------
- Velocities are the recorded ``vx, vy`` features, not differences of positions.
- ``a(t) = (v(t) - v(t - dt)) / dt`` only where both steps are observed; higher differences
  (jerk, angular acceleration, curvature rate) likewise need both of their operands.
- ``E_t`` is the mean over the steps where the quantity is defined. With no such step a metric
  is 0 (never NaN).
- ``sqrt`` of a mean that can be 0 is ``safe_sqrt(x) = x / sqrt(x + eps)``: exactly 0 at 0,
  finite gradient ``1 / sqrt(eps)`` there, and ``sqrt(x) - eps / (2 sqrt(x))`` for ``x >> eps``.
- ``|x|`` where its kink at 0 matters is ``smooth_abs(x) = x^2 / sqrt(x^2 + eps)`` (the same
  function of ``x^2``): 0 at 0, differentiable everywhere, ``|x|`` to within ``eps / (2 |x|)``.
- Angle differences are ``atan2(u1 x u2, u1 . u2)`` of consecutive unit vectors (wrapped to
  (-pi, pi] by construction); a degenerate pair (a zero vector) gives 0 with a finite gradient.
- Interactive metrics average over the target's observed steps (``R_ni``: over neighbours); a
  step where no neighbour is observed contributes 0. The max over neighbours is the hard max
  (autograd's subgradient) and ``[x]_+`` is ``relu``: both are exact, so hand-computed cases
  match to float precision.

Surrogates (all documented at the function that uses them): a speed gate for the movement
direction and the curvature, a clamp of the squared distance in the ITTC, a sigmoid for the
density's indicator and for choosing which neighbours count in the RSS risks.
"""

import math
from typing import Optional, Tuple

import torch
from torch import Tensor, nn

from model.config import RSSConfig, SAMLConfig
from model.scene import AGENT_TYPE_INDEX

METRIC_NAMES: Tuple[str, ...] = (
    "C_v", "C_j", "C_omega", "C_alpha", "C_vd", "C_kappa", "C_dkappa", "C_dgamma",
    "R_ittc", "R_lon", "R_lat", "R_mac", "R_ad", "R_ni",
)
NUM_INTRINSIC = 8
NUM_INTERACTIVE = 6

SQRT_EPS = 1e-6  # safe_sqrt eps, in the squared unit of the rms'd quantity
ABS_EPS = 1e-10  # smooth_abs eps, in the squared unit of its argument
ANGLE_EPS = 1e-12  # |u1|^2 |u2|^2 below which a direction change is treated as 0
MIN_SPEED = 0.3  # m/s; speed of the half-way point of the speed gate (direction, curvature)
CURVATURE_SPEED_EPS = 0.1  # m/s; added in quadrature to the speed in the curvature denominator
MIN_DIST_SQ = 0.25  # m^2; floor of the squared distance in the ITTC (0.5 m)
DENSITY_SOFTNESS = 0.5  # m; width of the sigmoid indicator at the density radius
LANE_HALF_WIDTH = 2.0  # m; |lateral offset| under which a neighbour ahead is in the target's lane
ALONGSIDE_WINDOW = 5.0  # m; |longitudinal offset| under which a neighbour is beside the target
GATE_SOFTNESS = 0.1  # m; width of the sigmoid gates that choose the neighbours of R_lon / R_lat
MIN_SAFE_DISTANCE = 1e-3  # m; floor of the RSS safe distance in the risk's denominator

# Type indices, spelt as literals inside the functions (TorchScript has no int globals).
VEHICLE = AGENT_TYPE_INDEX["vehicle"]
PEDESTRIAN = AGENT_TYPE_INDEX["pedestrian"]
assert (VEHICLE, PEDESTRIAN) == (0, 1), "tail_metrics hard-codes vehicle = 0, pedestrian = 1"

_RSS = RSSConfig()


# --------------------------------------------------------------------------------------------
# numerics


def safe_sqrt(x: Tensor, eps: float = SQRT_EPS) -> Tensor:
    """``x / sqrt(x + eps)`` for ``x >= 0``: a square root that is 0 at 0 with a finite slope."""
    return x / torch.sqrt(x + eps)


def smooth_abs(x: Tensor, eps: float = ABS_EPS) -> Tensor:
    """``x^2 / sqrt(x^2 + eps)``: ``|x|`` without the kink at 0 (0 at 0, error ``<= sqrt(eps)``)."""
    x2 = x * x
    return x2 / torch.sqrt(x2 + eps)


def masked_mean(x: Tensor, mask: Tensor, dim: int = -1) -> Tensor:
    """Mean of ``x`` over ``dim`` where ``mask``; 0 where nothing is valid.

    Args:
        x: any shape; must be finite where ``mask`` is False too (it is zeroed, not skipped).
        mask: bool, same shape as ``x``.
    """
    total = torch.where(mask, x, 0.0).sum(dim)
    return total / mask.sum(dim).clamp(min=1).to(x.dtype)


def safe_atan2(y: Tensor, x: Tensor, eps: float = ANGLE_EPS) -> Tensor:
    """``atan2(y, x)``; 0 with a zero gradient where ``x^2 + y^2 < eps``, where the angle is
    undefined (a standing agent's velocity, a padded heading) and its gradient blows up."""
    degenerate = x * x + y * y < eps
    y_safe = torch.where(degenerate, 0.0, y)
    x_safe = torch.where(degenerate, 1.0, x)
    return torch.where(degenerate, 0.0, torch.atan2(y_safe, x_safe))


def cross2(a: Tensor, b: Tensor) -> Tensor:
    """z-component of ``a x b`` for ``[..., 2]`` vectors."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def dot2(a: Tensor, b: Tensor) -> Tensor:
    return (a * b).sum(-1)


def speed_gate(speed_sq: Tensor, min_speed: float = MIN_SPEED) -> Tensor:
    """``s^4 / (s^4 + s0^4)`` from ``s^2``: ~0 when standing (sensor noise), ~1 when moving.

    At ``s0 = 0.3 m/s`` the gate is 0.5; at 1 m/s 0.992; at 10 m/s ``1 - 8e-7``; at 0.05 m/s
    (noise on a parked car) ``8e-4``.
    """
    q2 = speed_sq * speed_sq
    return q2 / (q2 + min_speed ** 4)


def step_difference(x: Tensor, mask: Tensor, dt: float) -> Tuple[Tensor, Tensor]:
    """Backward difference over consecutive observed steps.

    Args:
        x: ``[..., T, C]`` values.
        mask: ``[..., T]`` bool.
        dt: step in seconds.

    Returns:
        dx: ``[..., T-1, C]`` ``(x[t] - x[t-1]) / dt``, zero where not both steps are observed.
        valid: ``[..., T-1]`` bool, both steps observed.
    """
    valid = mask[..., 1:] & mask[..., :-1]
    dx = (x[..., 1:, :] - x[..., :-1, :]) / dt
    return torch.where(valid.unsqueeze(-1), dx, 0.0), valid


def unit_vectors(v: Tensor) -> Tensor:
    """``[..., 2]`` vectors scaled to unit length (zero vectors stay zero, finite gradient)."""
    return v / torch.sqrt(dot2(v, v).clamp(min=1e-12)).unsqueeze(-1)


# --------------------------------------------------------------------------------------------
# kinematic dynamism


def velocity_volatility(v: Tensor, mask: Tensor, dt: float) -> Tensor:
    """``C_v = sqrt(E_t ||a(t)||^2)``, m/s^2.

    Args:
        v: ``[..., T, 2]`` velocity, m/s.
        mask: ``[..., T]`` bool.

    Returns:
        ``[...]``.
    """
    a, valid = step_difference(v, mask, dt)
    return safe_sqrt(masked_mean(dot2(a, a), valid))


def acceleration_instability(v: Tensor, mask: Tensor, dt: float) -> Tensor:
    """``C_j = sqrt(E_t ||(a(t) - a(t - dt)) / dt||^2)``, m/s^3.

    Shapes as ``velocity_volatility``.
    """
    a, a_valid = step_difference(v, mask, dt)
    jerk, valid = step_difference(a, a_valid, dt)
    return safe_sqrt(masked_mean(dot2(jerk, jerk), valid))


def heading_rate(heading: Tensor, mask: Tensor, dt: float) -> Tuple[Tensor, Tensor]:
    """Angular velocity ``omega(t) = wrap(theta(t) - theta(t - dt)) / dt``, rad/s.

    Args:
        heading: ``[..., T, 2]`` (cos h, sin h).
        mask: ``[..., T]`` bool.

    Returns:
        omega ``[..., T-1]`` and its validity ``[..., T-1]``.
    """
    valid = mask[..., 1:] & mask[..., :-1]
    prev, curr = heading[..., :-1, :], heading[..., 1:, :]
    dtheta = safe_atan2(cross2(prev, curr), dot2(prev, curr))
    omega = dtheta / dt
    return torch.where(valid, omega, 0.0), valid


def heading_volatility(heading: Tensor, mask: Tensor, dt: float) -> Tensor:
    """``C_omega = sqrt(E_t omega(t)^2)``, rad/s.

    ``heading [..., T, 2]`` (cos, sin), ``mask [..., T]`` -> ``[...]``.
    """
    omega, valid = heading_rate(heading, mask, dt)
    return safe_sqrt(masked_mean(omega * omega, valid))


def rotational_instability(heading: Tensor, mask: Tensor, dt: float) -> Tensor:
    """``C_alpha = sqrt(E_t ((omega(t) - omega(t - dt)) / dt)^2)``, rad/s^2. Shapes as above."""
    omega, omega_valid = heading_rate(heading, mask, dt)
    alpha, valid = step_difference(omega.unsqueeze(-1), omega_valid, dt)
    alpha = alpha.squeeze(-1)
    return safe_sqrt(masked_mean(alpha * alpha, valid))


def direction_volatility(v: Tensor, mask: Tensor, dt: float,
                         min_speed: float = MIN_SPEED) -> Tensor:
    """``C_vd = sqrt(E_t (dphi(t) / dt)^2)`` with ``phi = atan2(vy, vx)``, rad/s.

    ``phi`` is undefined at zero speed, so the per-step change is the angle between consecutive
    velocity vectors, ``atan2(v1 x v2, v1 . v2)``, multiplied by the speed gates of both steps
    (``speed_gate``, half-way at ``min_speed``): noise on a standing agent gives ~0 instead of
    random jumps of up to pi, and the value is NaN-free (a zero vector gives 0).

    Args:
        v: ``[..., T, 2]`` velocity, m/s.
        mask: ``[..., T]`` bool.

    Returns:
        ``[...]``.
    """
    valid = mask[..., 1:] & mask[..., :-1]
    prev, curr = v[..., :-1, :], v[..., 1:, :]
    dphi = safe_atan2(cross2(prev, curr), dot2(prev, curr))
    gate = speed_gate(dot2(prev, prev), min_speed) * speed_gate(dot2(curr, curr), min_speed)
    rate = dphi * gate / dt
    return safe_sqrt(masked_mean(rate * rate, valid))


# --------------------------------------------------------------------------------------------
# geometric complexity


def curvature(v: Tensor, mask: Tensor, dt: float, min_speed: float = MIN_SPEED,
              speed_eps: float = CURVATURE_SPEED_EPS) -> Tuple[Tensor, Tensor]:
    """``kappa(t) = |vx ay - vy ax| / (vx^2 + vy^2)^{3/2}``, 1/m, with ``a(t)`` the backward
    difference and ``v(t)`` the velocity at the same step.

    Standing agents: the denominator is ``(s^2 + speed_eps^2)^{3/2}`` (finite at s = 0), and
    ``kappa`` is multiplied by ``speed_gate(s^2)`` so velocity noise on a parked car does not
    read as a tight turn. On a circle of radius r driven at speed s this gives
    ``sin(s dt / r) / (s dt)`` (within 0.2 % of 1/r for s dt / r <= 0.1).

    Args:
        v: ``[..., T, 2]`` velocity, m/s.
        mask: ``[..., T]`` bool.

    Returns:
        kappa ``[..., T-1]`` (>= 0) and its validity ``[..., T-1]``.
    """
    a, valid = step_difference(v, mask, dt)
    vel = v[..., 1:, :]
    speed_sq = dot2(vel, vel)
    numerator = smooth_abs(cross2(vel, a))
    kappa = numerator / (speed_sq + speed_eps ** 2) ** 1.5 * speed_gate(speed_sq, min_speed)
    return torch.where(valid, kappa, 0.0), valid


def curvature_intensity(v: Tensor, mask: Tensor, dt: float,
                        min_speed: float = MIN_SPEED) -> Tensor:
    """``C_kappa = E_t |kappa(t)|``, 1/m. ``v [..., T, 2]``, ``mask [..., T]`` -> ``[...]``."""
    kappa, valid = curvature(v, mask, dt, min_speed)
    return masked_mean(kappa, valid)


def curvature_volatility(v: Tensor, mask: Tensor, dt: float,
                         min_speed: float = MIN_SPEED) -> Tensor:
    """``C_dkappa = E_t |(kappa(t) - kappa(t - dt)) / dt|``, 1/(m s); ``|.|`` is ``smooth_abs``.

    Shapes as ``curvature_intensity``.
    """
    kappa, kappa_valid = curvature(v, mask, dt, min_speed)
    dkappa, valid = step_difference(kappa.unsqueeze(-1), kappa_valid, dt)
    return masked_mean(smooth_abs(dkappa.squeeze(-1)), valid)


# --------------------------------------------------------------------------------------------
# temporal irregularity


def lag_selector(num_steps: int, dtype: torch.dtype, device: torch.device) -> Tensor:
    """``[T, T*T]`` with row tau selecting the entries ``(t, t + tau)`` of a flattened T x T."""
    idx = torch.arange(num_steps, device=device)
    lag = idx.unsqueeze(0) - idx.unsqueeze(1)  # [t, s] -> s - t
    taus = torch.arange(num_steps, device=device).view(-1, 1, 1)
    return (lag.unsqueeze(0) == taus).to(dtype).flatten(1)


def velocity_autocovariance(v: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor]:
    """``gamma(tau) = E_t[(v(t) - vbar) . (v(t + tau) - vbar)]`` over the observed steps.

    ``vbar`` is the mean over the observed steps; ``E_t`` averages over the pairs
    ``(t, t + tau)`` with both steps observed (``T_h - tau`` pairs for a contiguous history
    of ``T_h`` steps).

    Args:
        v: ``[..., T, 2]`` velocity, m/s.
        mask: ``[..., T]`` bool.

    Returns:
        gamma ``[..., T]`` (m^2/s^2, index tau = 0..T-1) and its validity ``[..., T]``
        (at least one pair).
    """
    num_steps = v.shape[-2]
    w = mask.to(v.dtype)
    count = w.sum(-1, keepdim=True).clamp(min=1.0)
    vbar = (v * w.unsqueeze(-1)).sum(-2) / count
    centred = (v - vbar.unsqueeze(-2)) * w.unsqueeze(-1)
    gram = centred @ centred.transpose(-1, -2)  # [..., T, T]: u_t . u_s
    pairs = w.unsqueeze(-1) * w.unsqueeze(-2)
    selector = lag_selector(num_steps, v.dtype, v.device).transpose(0, 1)  # [T*T, T]
    pair_count = pairs.flatten(-2) @ selector
    gamma = (gram.flatten(-2) @ selector) / pair_count.clamp(min=1.0)
    return gamma, pair_count > 0.5


def autocovariance_fluctuation(v: Tensor, mask: Tensor) -> Tensor:
    """``C_dgamma = 1/(T_h - 1) sum_{tau=1}^{T_h-1} |gamma(tau) - gamma(tau - 1)|``, m^2/s^2.

    ``T_h`` is each row's number of observed steps; ``|.|`` is ``smooth_abs``.
    ``v [..., T, 2]``, ``mask [..., T]`` -> ``[...]``.
    """
    gamma, valid = velocity_autocovariance(v, mask)
    change = gamma[..., 1:] - gamma[..., :-1]
    return masked_mean(smooth_abs(change), valid[..., 1:] & valid[..., :-1])


# --------------------------------------------------------------------------------------------
# local interaction risk


def pairwise_inverse_ttc(rel_pos: Tensor, rel_vel: Tensor,
                         min_dist_sq: float = MIN_DIST_SQ) -> Tensor:
    """``[-(v_j - v_i) . (p_j - p_i)]_+ / max(||p_j - p_i||^2, min_dist_sq)``, 1/s.

    The floor (0.5 m by default) keeps coincident agents finite.

    Args:
        rel_pos: ``[..., 2]`` ``p_j - p_i``, m.
        rel_vel: ``[..., 2]`` ``v_j - v_i``, m/s.

    Returns:
        ``[...]`` (>= 0).
    """
    return _inverse_ttc_xy(rel_pos[..., 0], rel_pos[..., 1], rel_vel[..., 0], rel_vel[..., 1],
                           min_dist_sq)


def _inverse_ttc_xy(dx: Tensor, dy: Tensor, dvx: Tensor, dvy: Tensor,
                    min_dist_sq: float) -> Tensor:
    """``pairwise_inverse_ttc`` on separate components (no trailing size-2 dimension, which
    is what makes the all-pairs ``[B, A, A, T]`` version of ``R_mac`` affordable)."""
    closing = torch.relu(-(dvx * dx + dvy * dy))
    return closing / (dx * dx + dy * dy).clamp(min=min_dist_sq)


def _max_over_neighbours(x: Tensor) -> Tensor:
    """``[B, N, T]`` (>= 0, 0 where invalid) -> ``[B, T]`` max over N; 0 for N = 0."""
    zero = torch.zeros_like(x.sum(dim=1, keepdim=True))  # [B, 1, T], also for N = 0
    return torch.cat([zero, x], dim=1).amax(dim=1)


def inverse_ttc(pos: Tensor, vel: Tensor, mask: Tensor,
                min_dist_sq: float = MIN_DIST_SQ) -> Tensor:
    """``R_ittc = E_t max_j ITTC_{0j}(t)`` for target 0, 1/s.

    Args:
        pos: ``[B, A, T, 2]`` positions, m.
        vel: ``[B, A, T, 2]`` velocities, m/s.
        mask: ``[B, A, T]`` bool.

    Returns:
        ``[B]``; 0 without neighbours.
    """
    both = mask[:, 1:] & mask[:, :1]
    ittc = pairwise_inverse_ttc(pos[:, 1:] - pos[:, :1], vel[:, 1:] - vel[:, :1], min_dist_sq)
    ittc = torch.where(both, ittc, 0.0)
    return masked_mean(_max_over_neighbours(ittc), mask[:, 0])


def rss_risk(safe_distance: Tensor, distance: Tensor, alpha: float, beta: float,
             min_safe_distance: float = MIN_SAFE_DISTANCE) -> Tensor:
    """``1 - (1 + [d_safe - d]_+ / (beta d_safe))^-alpha`` in [0, 1).

    ``d_safe`` is floored at ``min_safe_distance`` (m) in the denominator only: ``d_safe = 0``
    gives 0 for any non-negative distance and ~1 for overlapping agents (``d < 0``).
    """
    deficit = torch.relu(safe_distance - distance)
    ratio = deficit / (beta * safe_distance.clamp(min=min_safe_distance))
    return 1.0 - torch.pow(1.0 + ratio, -alpha)


def _target_heading_frame(pos: Tensor, heading: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
    """Neighbour offsets in the target's heading frame at each step.

    Args:
        pos: ``[B, A, T, 2]``.
        heading: ``[B, A, T, 2]`` (cos, sin).

    Returns:
        lon, lat: ``[B, A-1, T]`` offsets of each neighbour along / left of the target's heading.
        forward, left: ``[B, 1, T, 2]`` the target's unit heading and its left normal.
    """
    forward = unit_vectors(heading[:, :1])
    left = torch.stack([-forward[..., 1], forward[..., 0]], dim=-1)
    rel = pos[:, 1:] - pos[:, :1]
    return dot2(rel, forward), dot2(rel, left), forward, left


def _half_extent_sum(agent_size: Optional[Tensor], column: int, like: Tensor) -> Tensor:
    """``(s_0 + s_j) / 2`` of size column 0 (length) or 1 (width) as ``[B, A-1, 1]``; zeros
    (centre distances) without sizes."""
    if agent_size is None:
        return torch.zeros_like(like[:, :, :1])
    size = agent_size[..., column].to(like.dtype)
    return (0.5 * (size[:, :1] + size[:, 1:])).unsqueeze(-1)


def longitudinal_safe_distance(v_rear: Tensor, v_front: Tensor, reaction_time: float,
                               a_max: float, b_min: float, b_max: float) -> Tensor:
    """RSS ``d_x = [v_r rho + a_max rho^2 / 2 + (v_r + rho a_max)^2 / (2 b_min)
    - v_f^2 / (2 b_max)]_+``, m (any broadcastable shapes, m/s)."""
    rho = reaction_time
    v_after = v_rear + rho * a_max
    d = (v_rear * rho + 0.5 * a_max * rho * rho + v_after * v_after / (2.0 * b_min)
         - v_front * v_front / (2.0 * b_max))
    return torch.relu(d)


def longitudinal_risk(pos: Tensor, vel: Tensor, heading: Tensor, mask: Tensor,
                      agent_type: Tensor, agent_size: Optional[Tensor] = None,
                      reaction_time: float = _RSS.reaction_time, a_max: float = _RSS.a_max,
                      b_min: float = _RSS.b_min, b_max: float = _RSS.b_max,
                      alpha: float = _RSS.alpha, beta: float = _RSS.beta,
                      lane_half_width: float = LANE_HALF_WIDTH,
                      softness: float = GATE_SOFTNESS) -> Tensor:
    """``R_lon = E_t max_j gate_j(t) (1 - (1 + [d_x - d_lon]_+ / (beta d_x))^-alpha)``.

    Frame: at each step, the target's own heading (longitudinal) and its left normal (lateral).
    Which neighbours count: those ahead in the target's lane, through the smooth gate
    ``sigmoid(lon / w) * sigmoid((H - |lat|) / w)`` with ``H = lane_half_width`` and
    ``w = softness`` (1 - 2e-9 at 2 m inside, 0.5 on the boundary; ``|.|`` is ``smooth_abs``).
    Speeds: ``v_i`` is the target's longitudinal speed, ``v_j^veh`` the neighbour's
    longitudinal speed if it is a vehicle (type 0), else 0; both ``[.]_+`` (RSS assumes forward
    driving; an oncoming car brakes like a standing obstacle).
    Distance: ``d_lon`` is the longitudinal centre offset minus half the two lengths when
    ``agent_size`` is given, else the centre offset.
    Limitation (no map here): the lane is the straight line along the target's heading, so on a
    curve of radius r a leader d metres ahead sits ``~d^2 / (2 r)`` to the side and leaves the
    gate beyond ``d ~ sqrt(2 r H)`` (11 m at r = 30 m).

    Args:
        pos, vel, heading: ``[B, A, T, 2]`` (m, m/s, (cos, sin)).
        mask: ``[B, A, T]`` bool.
        agent_type: ``[B, A]`` int.
        agent_size: ``[B, A, 2]`` (length, width) in m, optional.

    Returns:
        ``[B]`` in [0, 1).
    """
    lon, lat, forward, _ = _target_heading_frame(pos, heading)
    v_target = torch.relu(dot2(vel[:, :1], forward))  # [B, 1, T]
    v_front = torch.relu(dot2(vel[:, 1:], forward))  # [B, A-1, T]
    is_vehicle = (agent_type[:, 1:] == 0).unsqueeze(-1)  # VEHICLE
    v_front = torch.where(is_vehicle, v_front, 0.0)
    safe = longitudinal_safe_distance(v_target, v_front, reaction_time, a_max, b_min, b_max)
    gap = lon - _half_extent_sum(agent_size, 0, lon)
    risk = rss_risk(safe, gap, alpha, beta)
    half = lane_half_width
    ahead = torch.sigmoid(lon / softness)
    in_lane = torch.sigmoid((half - smooth_abs(lat)) / softness)
    gate = ahead * in_lane
    both = mask[:, 1:] & mask[:, :1]
    risk = torch.where(both, gate * risk, 0.0)
    return masked_mean(_max_over_neighbours(risk), mask[:, 0])


def lateral_safe_distance(v_i: Tensor, v_j: Tensor, rho_j: Tensor, j_is_vehicle: Tensor,
                          reaction_time: float, a_lat_max: float, b_lat_min: float,
                          margin: float) -> Tensor:
    """RSS lateral ``d_y`` of appendix A, m.

    ``d_y = mu' + [((v_i + v_i,rho) / 2 rho + v_i,rho^2 / (2 b'))
                 - ((v_j + v_j,rho_eff) / 2 rho_eff - (v^veh_j,rho)^2 / (2 b'))]_+``
    with ``v_i,rho = v_i + a' rho``, ``v_j,rho_eff = v_j - a' rho_eff`` and ``v^veh_j,rho`` the
    latter for vehicles, 0 otherwise. Velocities are along the axis pointing from i to j (RSS's
    convention with i = c1, j = c2): ``v_i > 0`` and ``v_j < 0`` mean moving toward each other.

    Args:
        v_i, v_j: lateral velocities, m/s (broadcastable).
        rho_j: neighbour's reaction time ``rho_eff`` (s), broadcastable.
        j_is_vehicle: bool, broadcastable.
    """
    rho = reaction_time
    v_i_after = v_i + a_lat_max * rho
    v_j_after = v_j - a_lat_max * rho_j
    v_j_after_veh = torch.where(j_is_vehicle, v_j_after, 0.0)
    target_term = 0.5 * (v_i + v_i_after) * rho + v_i_after * v_i_after / (2.0 * b_lat_min)
    neighbour_term = (0.5 * (v_j + v_j_after) * rho_j
                      - v_j_after_veh * v_j_after_veh / (2.0 * b_lat_min))
    return margin + torch.relu(target_term - neighbour_term)


def lateral_risk(pos: Tensor, vel: Tensor, heading: Tensor, mask: Tensor,
                 agent_type: Tensor, agent_size: Optional[Tensor] = None,
                 reaction_time: float = _RSS.reaction_time,
                 reaction_time_ped: float = _RSS.reaction_time_ped,
                 a_lat_max: float = _RSS.a_lat_max, b_lat_min: float = _RSS.b_lat_min,
                 margin: float = _RSS.lat_margin, alpha: float = _RSS.alpha_lat,
                 beta: float = _RSS.beta_lat, alongside_window: float = ALONGSIDE_WINDOW,
                 softness: float = GATE_SOFTNESS) -> Tensor:
    """``R_lat = E_t max_j gate_j(t) (1 - (1 + [d_y - d_lat]_+ / (beta' d_y))^-alpha')``.

    Frame as ``longitudinal_risk``. The lateral axis of a pair points from the target toward the
    neighbour (``sign(lat)``; 0 when exactly in line), so ``v'_i`` is the target's lateral speed
    toward j and ``v'_j`` the neighbour's along the same axis (negative = toward the target).
    ``rho_eff`` is ``reaction_time_ped`` for pedestrians (type 1), else ``reaction_time``.
    Which neighbours count: those beside the target,
    ``sigmoid((W - |lon|) / w)`` with ``W = alongside_window``; a car ahead in the same
    lane would otherwise read as a lateral conflict at zero lateral distance.
    Distance: ``d_lat = smooth_abs(lat)`` minus half the two widths when ``agent_size`` is given.

    Shapes as ``longitudinal_risk``; returns ``[B]`` in [0, 1).
    """
    lon, lat, _, left = _target_heading_frame(pos, heading)
    side = torch.sign(lat)
    v_i = side * dot2(vel[:, :1], left)
    v_j = side * dot2(vel[:, 1:], left)
    neighbour_type = agent_type[:, 1:].unsqueeze(-1)
    is_pedestrian = neighbour_type == 1  # PEDESTRIAN
    is_vehicle = neighbour_type == 0  # VEHICLE
    rho_j = torch.where(is_pedestrian, torch.full_like(v_j, reaction_time_ped),
                        torch.full_like(v_j, reaction_time))
    safe = lateral_safe_distance(v_i, v_j, rho_j, is_vehicle, reaction_time, a_lat_max,
                                 b_lat_min, margin)
    gap = smooth_abs(lat) - _half_extent_sum(agent_size, 1, lat)
    risk = rss_risk(safe, gap, alpha, beta)
    window = alongside_window
    gate = torch.sigmoid((window - smooth_abs(lon)) / softness)
    both = mask[:, 1:] & mask[:, :1]
    risk = torch.where(both, gate * risk, 0.0)
    return masked_mean(_max_over_neighbours(risk), mask[:, 0])


# --------------------------------------------------------------------------------------------
# global scene risk


def _pair_difference(values: Tensor) -> Tensor:
    """``[B, A, T]`` -> ``[B, A, A, T]`` with entry ``[i, j] = values_j - values_i``."""
    return values.unsqueeze(1) - values.unsqueeze(2)


def multi_agent_conflict(pos: Tensor, vel: Tensor, mask: Tensor,
                         min_dist_sq: float = MIN_DIST_SQ) -> Tensor:
    """``R_mac = E_t [2 / (N(N-1)) sum_{i<j} ITTC_ij(t)]``, 1/s.

    ``N`` is the number of agents observed at t (target and neighbours); a step with N < 2
    contributes 0. ``E_t`` runs over the target's observed steps.

    Args:
        pos, vel: ``[B, A, T, 2]``.
        mask: ``[B, A, T]`` bool.

    Returns:
        ``[B]``.
    """
    idx = torch.arange(pos.shape[1], device=pos.device)
    upper = (idx.unsqueeze(1) < idx.unsqueeze(0)).unsqueeze(0).unsqueeze(-1)  # [1, A, A, 1]
    ittc = _inverse_ttc_xy(_pair_difference(pos[..., 0]), _pair_difference(pos[..., 1]),
                           _pair_difference(vel[..., 0]), _pair_difference(vel[..., 1]),
                           min_dist_sq)  # each unordered pair once through ``upper``
    both = mask.unsqueeze(1) & mask.unsqueeze(2) & upper
    pair_count = both.sum([1, 2]).clamp(min=1).to(ittc.dtype)
    per_step = torch.where(both, ittc, 0.0).sum([1, 2]) / pair_count  # [B, T]
    return masked_mean(per_step, mask[:, 0])


def agent_density(pos: Tensor, mask: Tensor, radius: float,
                  softness: float = DENSITY_SOFTNESS) -> Tensor:
    """``R_ad = E_t [(1 / (pi R^2)) sum_j I(||p_0 - p_j|| <= R)]``, agents per m^2.

    The indicator is ``sigmoid((R^2 - d^2) / (2 R w))``: a sigmoid of width ``w`` (m) at the
    radius, written in ``d^2`` so that coincident agents have a finite gradient.

    Args:
        pos: ``[B, A, T, 2]``.
        mask: ``[B, A, T]`` bool.

    Returns:
        ``[B]``.
    """
    rel = pos[:, 1:] - pos[:, :1]
    inside = torch.sigmoid((radius * radius - dot2(rel, rel)) / (2.0 * radius * softness))
    both = mask[:, 1:] & mask[:, :1]
    count = torch.where(both, inside, 0.0).sum(dim=1)  # [B, T]
    return masked_mean(count / (math.pi * radius * radius), mask[:, 0])


def mean_over_neighbours(per_agent: Tensor, defined: Tensor) -> Tensor:
    """Mean of ``per_agent [B, A]`` over neighbours 1..A-1 where ``defined [B, A]``; 0 if none."""
    return masked_mean(per_agent[:, 1:], defined[:, 1:])


def neighborhood_instability(vel: Tensor, mask: Tensor, dt: float) -> Tensor:
    """``R_ni = E_j C_v(j)`` over the neighbours whose ``C_v`` is defined (>= 2 consecutive
    observed steps), m/s^2; 0 without such a neighbour.

    Args:
        vel: ``[B, A, T, 2]``.
        mask: ``[B, A, T]`` bool.

    Returns:
        ``[B]``.
    """
    defined = (mask[..., 1:] & mask[..., :-1]).any(dim=-1)
    return mean_over_neighbours(velocity_volatility(vel, mask, dt), defined)


# --------------------------------------------------------------------------------------------
# modules


def _check_inputs(hist: Tensor, hist_mask: Tensor, agent_type: Tensor,
                  agent_size: Optional[Tensor]) -> None:
    if hist.dim() != 4 or hist.shape[-1] != 6:
        raise ValueError("TailMetrics: hist must be [B, A, T, 6], got " + str(list(hist.shape)))
    if not hist.is_floating_point():
        raise ValueError("TailMetrics: hist must be a floating-point tensor")
    if hist.shape[1] < 1 or hist.shape[2] < 1:
        raise ValueError("TailMetrics: hist needs A >= 1 agents and T >= 1 steps, got "
                         + str(list(hist.shape)))
    if list(hist_mask.shape) != list(hist.shape[:3]):
        raise ValueError("TailMetrics: hist_mask must be [B, A, T] = " + str(list(hist.shape[:3]))
                         + ", got " + str(list(hist_mask.shape)))
    if list(agent_type.shape) != list(hist.shape[:2]):
        raise ValueError("TailMetrics: agent_type must be [B, A] = " + str(list(hist.shape[:2]))
                         + ", got " + str(list(agent_type.shape)))
    if agent_size is not None:
        expected = [hist.shape[0], hist.shape[1], 2]
        if list(agent_size.shape) != expected:
            raise ValueError("TailMetrics: agent_size must be [B, A, 2] = " + str(expected)
                             + ", got " + str(list(agent_size.shape)))


class TailMetrics(nn.Module):
    """The 14 raw semantic tail metrics of each target, in ``METRIC_NAMES`` order.

    No learnable parameters. Constants: ``cfg.neighbor_radius`` (R of ``R_ad``) and ``cfg.rss``
    (RSS distances and risk functions); the surrogate constants are keyword arguments with the
    module-level defaults documented above.
    """

    def __init__(self, cfg: SAMLConfig, dt: float, min_speed: float = MIN_SPEED,
                 min_dist_sq: float = MIN_DIST_SQ, density_softness: float = DENSITY_SOFTNESS,
                 lane_half_width: float = LANE_HALF_WIDTH,
                 alongside_window: float = ALONGSIDE_WINDOW,
                 gate_softness: float = GATE_SOFTNESS) -> None:
        super().__init__()
        if not dt > 0:
            raise ValueError(f"TailMetrics: dt must be > 0 seconds, got {dt}")
        if not cfg.neighbor_radius > 0:
            raise ValueError(f"SAMLConfig.neighbor_radius must be > 0 m, got {cfg.neighbor_radius}")
        rss = cfg.rss
        for name in ("reaction_time", "reaction_time_ped", "b_min", "b_max", "b_lat_min", "beta",
                     "beta_lat"):
            if not getattr(rss, name) > 0:
                raise ValueError(f"RSSConfig.{name} must be > 0, got {getattr(rss, name)}")
        self.dt = float(dt)
        self.radius = float(cfg.neighbor_radius)
        self.reaction_time = float(rss.reaction_time)
        self.reaction_time_ped = float(rss.reaction_time_ped)
        self.a_max = float(rss.a_max)
        self.b_min = float(rss.b_min)
        self.b_max = float(rss.b_max)
        self.a_lat_max = float(rss.a_lat_max)
        self.b_lat_min = float(rss.b_lat_min)
        self.lat_margin = float(rss.lat_margin)
        self.alpha = float(rss.alpha)
        self.beta = float(rss.beta)
        self.alpha_lat = float(rss.alpha_lat)
        self.beta_lat = float(rss.beta_lat)
        self.min_speed = float(min_speed)
        self.min_dist_sq = float(min_dist_sq)
        self.density_softness = float(density_softness)
        self.lane_half_width = float(lane_half_width)
        self.alongside_window = float(alongside_window)
        self.gate_softness = float(gate_softness)

    def forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor,
                agent_size: Optional[Tensor] = None) -> Tensor:
        """Raw metrics.

        Args:
            hist: ``[B, A, T, 6]`` x, y, vx, vy, cos h, sin h in the target's frame.
            hist_mask: ``[B, A, T]`` bool or 0/1 float, True where observed.
            agent_type: ``[B, A]`` int, index into ``AGENT_TYPES``.
            agent_size: ``[B, A, 2]`` length, width in m (optional; RSS gaps use centre
                distances without it).

        Returns:
            ``[B, 14]`` in ``hist``'s dtype, physical units, in ``METRIC_NAMES`` order.
        """
        if not torch.jit.is_tracing():  # shapes are fixed in a trace; checks would only warn
            _check_inputs(hist, hist_mask, agent_type, agent_size)
        mask = hist_mask != 0
        # Padded entries may hold anything (zeros by contract); zeroing them keeps every
        # function's value and gradient finite.
        hist = torch.where(mask.unsqueeze(-1), hist, 0.0)
        pos, vel, heading = hist[..., 0:2], hist[..., 2:4], hist[..., 4:6]
        v0, m0, h0 = vel[:, 0], mask[:, 0], heading[:, 0]
        dt = self.dt

        c_v_all = velocity_volatility(vel, mask, dt)  # [B, A]
        cv_defined = (mask[..., 1:] & mask[..., :-1]).any(dim=-1)
        metrics = [
            c_v_all[:, 0],
            acceleration_instability(v0, m0, dt),
            heading_volatility(h0, m0, dt),
            rotational_instability(h0, m0, dt),
            direction_volatility(v0, m0, dt, self.min_speed),
            curvature_intensity(v0, m0, dt, self.min_speed),
            curvature_volatility(v0, m0, dt, self.min_speed),
            autocovariance_fluctuation(v0, m0),
            inverse_ttc(pos, vel, mask, self.min_dist_sq),
            longitudinal_risk(pos, vel, heading, mask, agent_type, agent_size,
                              self.reaction_time, self.a_max, self.b_min, self.b_max,
                              self.alpha, self.beta, self.lane_half_width, self.gate_softness),
            lateral_risk(pos, vel, heading, mask, agent_type, agent_size,
                         self.reaction_time, self.reaction_time_ped, self.a_lat_max,
                         self.b_lat_min, self.lat_margin, self.alpha_lat, self.beta_lat,
                         self.alongside_window, self.gate_softness),
            multi_agent_conflict(pos, vel, mask, self.min_dist_sq),
            agent_density(pos, mask, self.radius, self.density_softness),
            mean_over_neighbours(c_v_all, cv_defined),
        ]
        return torch.stack(metrics, dim=-1)


class MetricNormalizer(nn.Module):
    """``(log1p(m) - mean) / std`` per metric, fitted on the training split.

    The metrics are >= 0 and heavy-tailed, hence the log1p. ``mean``, ``std`` and ``fitted``
    are buffers, so they travel in the state_dict with the checkpoint. Before ``fit`` the buffers
    are the identity (mean 0, std 1); eager ``forward`` refuses to run unfitted, scripted or
    traced graphs do not check (they are built from fitted modules).
    """

    def __init__(self, num_metrics: int = len(METRIC_NAMES), std_floor: float = 1e-3) -> None:
        super().__init__()
        if num_metrics < 1:
            raise ValueError(f"MetricNormalizer: num_metrics must be >= 1, got {num_metrics}")
        if not std_floor > 0:
            raise ValueError(f"MetricNormalizer: std_floor must be > 0, got {std_floor}")
        self.num_metrics = int(num_metrics)
        self.std_floor = float(std_floor)
        self.register_buffer("mean", torch.zeros(num_metrics))
        self.register_buffer("std", torch.ones(num_metrics))
        self.register_buffer("fitted", torch.zeros((), dtype=torch.bool))

    @torch.jit.unused
    def fit(self, metrics: Tensor) -> None:
        """Fit mean and (population) std of ``log1p(metrics)``; ``metrics [N, num_metrics]``."""
        if metrics.dim() != 2 or metrics.shape[1] != self.num_metrics:
            raise ValueError(f"MetricNormalizer.fit: metrics must be [N, {self.num_metrics}], "
                             f"got {list(metrics.shape)}")
        if metrics.shape[0] < 1:
            raise ValueError("MetricNormalizer.fit: metrics has no rows")
        m = metrics.detach().to(torch.float64)
        for col in range(self.num_metrics):
            name = METRIC_NAMES[col] if self.num_metrics == len(METRIC_NAMES) else str(col)
            column = m[:, col]
            bad = ~torch.isfinite(column)
            if bool(bad.any()):
                row = int(torch.nonzero(bad)[0, 0])
                raise ValueError(f"MetricNormalizer.fit: metric {name} (column {col}) is not "
                                 f"finite at row {row}: {float(column[row])}")
            if bool((column < 0).any()):
                row = int(torch.nonzero(column < 0)[0, 0])
                raise ValueError(f"MetricNormalizer.fit: metric {name} (column {col}) is "
                                 f"negative at row {row}: {float(column[row])}")
        logged = torch.log1p(m)
        mean = logged.mean(dim=0)
        std = logged.std(dim=0, unbiased=False).clamp(min=self.std_floor)
        with torch.no_grad():
            self.mean.copy_(mean.to(self.mean.dtype))
            self.std.copy_(std.to(self.std.dtype))
            self.fitted.fill_(True)

    def forward(self, metrics: Tensor) -> Tensor:
        """``metrics [B, num_metrics]`` (>= 0; negatives are clamped to 0) -> normalised, same
        shape."""
        if not torch.jit.is_scripting() and not torch.jit.is_tracing():
            if not bool(self.fitted):
                raise RuntimeError("MetricNormalizer used before fit() (or before loading a "
                                   "checkpoint's state_dict)")
        logged = torch.log1p(metrics.clamp(min=0.0))
        return (logged - self.mean.to(metrics.dtype)) / self.std.to(metrics.dtype)
