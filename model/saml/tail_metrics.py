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

Implementation: each metric has a function below that computes it on its own. ``TailMetrics``
computes the same 14 values with the same per-step formulas (the private helpers those functions
share), fused into few and cheap nodes for the exported graph, where batch-1 inference on
``[1, A, T]`` tensors is dominated by per-node overhead: shared series are computed once, the
target's intrinsic series are reduced by one masked mean, its pair quantities come from the
all-pairs tensors of ``R_mac``, and masks are 0/1 floats multiplied in (``hist`` is zeroed at
padded entries first, so every masked value is finite). Values agree with the functions to
float rounding (sums run in another order).
"""

import math
from typing import List, Optional, Tuple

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


def _vector(values: List[float], like: Tensor) -> Tensor:
    """A constant 1-D tensor in ``like``'s dtype and device.

    Under tracing (ONNX export) ``torch.tensor`` warns that its result becomes a constant of the
    trace, which is what is meant here; a stack of ``torch.full`` folds into the same constant
    without the warning.
    """
    if torch.jit.is_tracing():
        return torch.stack([torch.full((), v, dtype=like.dtype, device=like.device)
                            for v in values])
    return torch.tensor(values, dtype=like.dtype, device=like.device)


def _matrix(rows: List[List[float]], like: Tensor) -> Tensor:
    """A constant 2-D tensor in ``like``'s dtype and device (see ``_vector``)."""
    if torch.jit.is_tracing():
        return torch.stack([_vector(row, like) for row in rows])
    return torch.tensor(rows, dtype=like.dtype, device=like.device)


def _selection(entries: List[Tuple[int, int]], rows: int, cols: int) -> List[List[float]]:
    """``rows x cols`` 0/1 matrix with a 1 at each ``(row, col)`` of ``entries`` (plain Python,
    for the constant tables of ``TailMetrics``). ``x @ m`` with such a matrix only adds entries
    of ``x`` (and zeros), so it is exact."""
    m = [[0.0] * cols for _ in range(rows)]
    for i, j in entries:
        m[i][j] = 1.0
    return m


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
        x: any shape; must be finite where ``mask`` is False too (it is multiplied by 0, not
            skipped).
        mask: bool or 0/1 float, the shape of ``x`` or broadcastable to it with the full size
            along ``dim``.
    """
    w = mask.to(x.dtype)
    return (x * w).sum(dim) / w.sum(dim).clamp(min=1.0)


def safe_atan2(y: Tensor, x: Tensor, eps: float = ANGLE_EPS) -> Tensor:
    """``atan2(y, x)``; 0 with a zero gradient where ``x^2 + y^2 < eps``, where the angle is
    undefined (a standing agent's velocity, a padded heading) and its gradient blows up."""
    degenerate = x * x + y * y < eps
    # atan2(0, 1) = 0, and the wheres pass no gradient to the degenerate entries.
    return torch.atan2(torch.where(degenerate, 0.0, y), torch.where(degenerate, 1.0, x))


def cross2(a: Tensor, b: Tensor, keepdim: bool = False) -> Tensor:
    """z-component of ``a x b`` for ``[..., 2]`` vectors: ``a_x b_y - a_y b_x``, ``[...]``
    (``[..., 1]`` with ``keepdim``)."""
    if keepdim:
        return (a * b.flip(-1)) @ _matrix([[1.0], [-1.0]], a)
    return (a * b.flip(-1)) @ _vector([1.0, -1.0], a)


def dot2(a: Tensor, b: Tensor, keepdim: bool = False) -> Tensor:
    return (a * b).sum(-1, keepdim=keepdim)


def speed_gate(speed_sq: Tensor, min_speed: float = MIN_SPEED) -> Tensor:
    """``s^4 / (s^4 + s0^4)`` from ``s^2``: ~0 when standing (sensor noise), ~1 when moving.

    At ``s0 = 0.3 m/s`` the gate is 0.5; at 1 m/s 0.992; at 10 m/s ``1 - 8e-7``; at 0.05 m/s
    (noise on a parked car) ``8e-4``.
    """
    q2 = speed_sq * speed_sq
    return q2 / (q2 + min_speed ** 4)


def _difference(x: Tensor, dt: float) -> Tensor:
    """``(x[t] - x[t-1]) / dt`` over dim -2 of ``x [..., T, C]`` -> ``[..., T-1, C]``, unmasked."""
    return (x[..., 1:, :] - x[..., :-1, :]) / dt


def _both_observed(w: Tensor, time_dim: int = -1) -> Tensor:
    """0/1 float ``[..., T]`` (``time_dim`` -1) or ``[..., T, C]`` (-2) -> T-1 along
    ``time_dim``: 1 where steps t-1 and t are both 1."""
    if time_dim == -1:
        return w[..., 1:] * w[..., :-1]
    return w[..., 1:, :] * w[..., :-1, :]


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
    return torch.where(valid.unsqueeze(-1), _difference(x, dt), 0.0), valid


def _turn_angles(u: Tensor, num_vectors: int = 1) -> Tensor:
    """Signed angle from each vector to the same vector at the next step,
    ``safe_atan2(u1 x u2, u1 . u2)`` (0 for a degenerate pair).

    Args:
        u: ``[..., T, 2K]``, K = ``num_vectors`` 2-vectors per step packed as
            ``(x_1, y_1, ..., x_K, y_K)`` (the fused ``TailMetrics.forward`` turns the target's
            velocity and heading in one call).

    Returns:
        ``[..., T-1, K]`` in (-pi, pi].
    """
    k = num_vectors
    pair_sum = _matrix(_selection([(i, i // 2) for i in range(2 * k)], 2 * k, k), u)
    # perp maps each (x, y) to (-y, x): the pair sums of (perp u1) * u2 are the cross products.
    perp = [[(1.0 if j == i + 1 else 0.0) if i % 2 == 0 else (-1.0 if j == i - 1 else 0.0)
             for j in range(2 * k)] for i in range(2 * k)]
    prev, curr = u[..., :-1, :], u[..., 1:, :]
    dot = (prev * curr) @ pair_sum
    cross = ((prev @ _matrix(perp, u)) * curr) @ pair_sum
    return safe_atan2(cross, dot)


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
    a = _difference(v, dt)
    return safe_sqrt(masked_mean(dot2(a, a), _both_observed(mask.to(v.dtype))))


def acceleration_instability(v: Tensor, mask: Tensor, dt: float) -> Tensor:
    """``C_j = sqrt(E_t ||(a(t) - a(t - dt)) / dt||^2)``, m/s^3.

    Shapes as ``velocity_volatility``.
    """
    jerk = _difference(_difference(v, dt), dt)
    valid = _both_observed(_both_observed(mask.to(v.dtype)))
    return safe_sqrt(masked_mean(dot2(jerk, jerk), valid))


def _angular_rates(u: Tensor, speed_gates: Tensor, dt: float, num_vectors: int = 1) -> Tensor:
    """Turn rates ``_turn_angles(u) / dt``, rad/s, of K packed vectors; the first is a velocity,
    whose turn is multiplied by the speed gates of both steps (see ``direction_volatility``),
    the others are headings (not gated).

    Args:
        u: ``[..., T, 2K]`` as ``_turn_angles``.
        speed_gates: ``[..., T, 1]`` ``speed_gate`` of the first vector.

    Returns:
        ``[..., T-1, K]``.
    """
    gate = speed_gates[..., :-1, :] * speed_gates[..., 1:, :]
    if num_vectors > 1:  # (gate, 1, ..., 1)
        k = num_vectors
        gate = (gate @ _matrix([[1.0] + [0.0] * (k - 1)], u)
                + _vector([0.0] + [1.0] * (k - 1), u))
    return _turn_angles(u, num_vectors) * gate / dt


def heading_rate(heading: Tensor, mask: Tensor, dt: float) -> Tuple[Tensor, Tensor]:
    """Angular velocity ``omega(t) = wrap(theta(t) - theta(t - dt)) / dt``, rad/s.

    Args:
        heading: ``[..., T, 2]`` (cos h, sin h).
        mask: ``[..., T]`` bool.

    Returns:
        omega ``[..., T-1]`` (0 where not both steps are observed) and its validity
        ``[..., T-1]`` (bool).
    """
    valid = mask[..., 1:] & mask[..., :-1]
    omega = _turn_angles(heading)[..., 0] / dt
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
    alpha = _difference(omega.unsqueeze(-1), dt).squeeze(-1)
    return safe_sqrt(masked_mean(alpha * alpha, _both_observed(omega_valid.to(alpha.dtype))))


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
    rate = _angular_rates(v, speed_gate(dot2(v, v, keepdim=True), min_speed), dt)[..., 0]
    return safe_sqrt(masked_mean(rate * rate, _both_observed(mask.to(v.dtype))))


# --------------------------------------------------------------------------------------------
# geometric complexity


def _curvature(vel: Tensor, acc: Tensor, speed_sq: Tensor, gate: Tensor,
               speed_eps: float = CURVATURE_SPEED_EPS) -> Tensor:
    """``kappa`` of ``curvature`` from the velocity ``vel [..., 2]`` and acceleration
    ``acc [..., 2]`` of the same steps, ``speed_sq = |vel|^2`` and ``gate = speed_gate(speed_sq)``
    (``[..., 1]``) -> ``[..., 1]``, unmasked."""
    return smooth_abs(cross2(vel, acc, keepdim=True)) / (speed_sq + speed_eps ** 2) ** 1.5 * gate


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
        kappa ``[..., T-1]`` (>= 0, 0 where not both steps are observed) and its validity
        ``[..., T-1]`` (bool).
    """
    a, valid = step_difference(v, mask, dt)
    vel = v[..., 1:, :]
    speed_sq = dot2(vel, vel, keepdim=True)
    kappa = _curvature(vel, a, speed_sq, speed_gate(speed_sq, min_speed), speed_eps)[..., 0]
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
    dkappa = _difference(kappa.unsqueeze(-1), dt).squeeze(-1)
    return masked_mean(smooth_abs(dkappa), _both_observed(kappa_valid.to(v.dtype)))


# --------------------------------------------------------------------------------------------
# temporal irregularity


def _lag_selector(steps: Tensor) -> Tensor:
    """``lag_selector`` from ``steps = [0., 1., ..., T-1]``."""
    lag = steps.unsqueeze(0) - steps.unsqueeze(1)  # [t, s] -> s - t
    return (lag.unsqueeze(0) == steps.view(-1, 1, 1)).to(steps.dtype).flatten(1)


def lag_selector(num_steps: int, dtype: torch.dtype, device: torch.device) -> Tensor:
    """``[T, T*T]`` with row tau selecting the entries ``(t, t + tau)`` of a flattened T x T."""
    return _lag_selector(torch.arange(num_steps, dtype=dtype, device=device))


def _step_indices(x: Tensor) -> Tensor:
    """``[0., 1., ..., T-1]`` in ``x``'s dtype for ``x [..., T, 1]``.

    Taken from the shape of a reduction of ``x`` to ``[T]``, not from ``x.shape``: in an exported
    graph (dynamic batch and agent axes, static T) only a fully static shape folds into a
    constant, while ``arange(x.shape[-1])`` would stay a Shape -> Range chain.
    """
    x = x.sum(-1)
    while x.dim() > 1:
        x = x.sum(0)
    return torch.ones_like(x).cumsum(0) - 1.0


def _previous_step(x: Tensor) -> Tensor:
    """``x [..., L, C]`` shifted one step later along L: ``x[t-1]`` at t, 0 at t = 0 (an exact
    copy through a constant ``[L, L]`` matrix)."""
    steps = _step_indices(x[..., :1])
    shift = (steps.unsqueeze(1) == steps.unsqueeze(0) + 1.0).to(x.dtype)  # [t, t-1] = 1
    return shift @ x


def _autocovariance(v: Tensor, w: Tensor) -> Tuple[Tensor, Tensor]:
    """``velocity_autocovariance`` with the mask as a 0/1 float column ``w [..., T, 1]``:
    gamma ``[..., T]`` and the number of pairs ``[..., T]`` of each lag."""
    count = w.sum(-2).clamp(min=1.0)  # [..., 1]
    vbar = (v * w).sum(-2) / count
    centred = (v - vbar.unsqueeze(-2)) * w
    gram = centred @ centred.transpose(-1, -2)  # [..., T, T]: u_t . u_s
    pairs = w @ w.transpose(-1, -2)  # w_t w_s
    selector = _lag_selector(_step_indices(w)).transpose(0, 1)  # [T*T, T]
    first = gram.dim() - 2  # a positive dim: flatten(1) of a 3-D tensor is one ONNX Flatten
    pair_count = pairs.flatten(first) @ selector
    gamma = (gram.flatten(first) @ selector) / pair_count.clamp(min=1.0)
    return gamma, pair_count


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
        (bool: at least one pair).
    """
    gamma, pair_count = _autocovariance(v, mask.to(v.dtype).unsqueeze(-1))
    return gamma, pair_count > 0.5


def _autocovariance_change(gamma: Tensor, pair_count: Tensor) -> Tuple[Tensor, Tensor]:
    """``gamma(tau) - gamma(tau - 1)`` for tau = 1..T-1 and its 0/1 float validity (both lags
    have a pair), ``[..., T-1]`` each."""
    defined = (pair_count > 0.5).to(gamma.dtype)
    return gamma[..., 1:] - gamma[..., :-1], _both_observed(defined)


def autocovariance_fluctuation(v: Tensor, mask: Tensor) -> Tensor:
    """``C_dgamma = 1/(T_h - 1) sum_{tau=1}^{T_h-1} |gamma(tau) - gamma(tau - 1)|``, m^2/s^2.

    ``T_h`` is each row's number of observed steps; ``|.|`` is ``smooth_abs``.
    ``v [..., T, 2]``, ``mask [..., T]`` -> ``[...]``.
    """
    gamma, pair_count = _autocovariance(v, mask.to(v.dtype).unsqueeze(-1))
    change, valid = _autocovariance_change(gamma, pair_count)
    return masked_mean(smooth_abs(change), valid)


# --------------------------------------------------------------------------------------------
# local interaction risk
#
# The pair helpers below work time-major with the agents last, on ``[B, T, A]`` slabs, one per
# component (``_components``), and stack their channels on a leading axis. ONNX Runtime
# broadcasts an operand over the trailing span the two shapes share, so ``[B, T, 1]`` against
# ``[B, T, A]`` runs in spans of A values, and a mask ``[B, T, A]`` against channels ``[C, B, T,
# A]`` in one span; ``[B, T, A, 1]`` operands (a trailing size-1 axis) run one value at a time
# and took most of the metrics' time in the exported graph. The target's pair quantities are kept
# over all A agent slots, its own slot j = 0 included (offset 0, finite values), and
# ``_target_pair_mask`` zeroes that slot: the zero then doubles as the 0 of an empty neighbour
# set in the max over neighbours (A = 1 included).


def _time_major(x: Tensor) -> Tensor:
    """``[B, A, T, ...]`` -> ``[B, T, A, ...]``."""
    return x.transpose(1, 2)


def _components(x: Tensor) -> Tensor:
    """``[B, A, T, C]`` -> ``[C, B, T, A]``: one time-major slab per component."""
    return x.permute(3, 0, 2, 1)


def _target_pair_mask(w: Tensor) -> Tensor:
    """0/1 float ``[B, T, A]`` -> ``[B, T, A]``: ``w_0 w_j`` for the neighbours j >= 1, 0 in the
    target's own slot j = 0."""
    target = w[..., :1]
    return target * torch.cat([0.0 * target, w[..., 1:]], -1)


def _pair_difference(values: Tensor) -> Tensor:
    """``[..., A]`` -> ``[..., A, A]`` with entry ``[i, j] = values_j - values_i``."""
    return values.unsqueeze(-2) - values.unsqueeze(-1)


def _inverse_ttc_xy(dx: Tensor, dy: Tensor, dvx: Tensor, dvy: Tensor,
                    min_dist_sq: float) -> Tuple[Tensor, Tensor]:
    """``pairwise_inverse_ttc`` on separate components (no reduction over a trailing size-2
    dimension, slow on the all-pairs tensors of ``R_mac``), and the squared distance."""
    dist_sq = dx * dx + dy * dy
    closing = torch.relu(-(dvx * dx + dvy * dy))
    return closing / dist_sq.clamp(min=min_dist_sq), dist_sq


def _pair_inverse_ttc(state: Tensor, min_dist_sq: float) -> Tuple[Tensor, Tensor]:
    """ITTC and squared distance of every ordered pair of agents.

    Args:
        state: ``[4, B, T, A]`` (x, y, vx, vy) slabs (``_components``).

    Returns:
        ``[B, T, A, A]`` each, entry ``[t, i, j]`` for the offset of j from i (0 for i = j).
        Both are exactly symmetric in (i, j) (the offsets only change sign), so row 0 holds
        the target's pairs, ``[B, T, A]``.

    Each component's pair differences are their own slab, broadcast along rows of A agents, and
    nothing is reduced over a short axis: on these, the largest tensors of the metrics, the
    alternatives are several times slower in ONNX Runtime.
    """
    dx, dy, dvx, dvy = (_pair_difference(state[k]) for k in range(4))
    return _inverse_ttc_xy(dx, dy, dvx, dvy, min_dist_sq)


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
                           min_dist_sq)[0]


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
    ittc = _time_major(pairwise_inverse_ttc(pos - pos[:, :1], vel - vel[:, :1], min_dist_sq))
    pair_mask = _target_pair_mask(_time_major(mask.to(pos.dtype)))
    return masked_mean((ittc * pair_mask).amax(dim=-1), mask[:, 0])


def _rss_risk(safe_distance: Tensor, distance: Tensor, alpha: Tensor, beta: Tensor,
              min_safe_distance: float = MIN_SAFE_DISTANCE) -> Tensor:
    """``rss_risk`` with ``alpha`` and ``beta`` tensors broadcastable to the distances (the
    fused R_lon / R_lat stacks both risks on a leading axis of size 2)."""
    deficit = torch.relu(safe_distance - distance)
    ratio = deficit / (beta * safe_distance.clamp(min=min_safe_distance))
    return 1.0 - torch.pow(1.0 + ratio, -alpha)


def rss_risk(safe_distance: Tensor, distance: Tensor, alpha: float, beta: float,
             min_safe_distance: float = MIN_SAFE_DISTANCE) -> Tensor:
    """``1 - (1 + [d_safe - d]_+ / (beta d_safe))^-alpha`` in [0, 1).

    ``d_safe`` is floored at ``min_safe_distance`` (m) in the denominator only: ``d_safe = 0``
    gives 0 for any non-negative distance and ~1 for overlapping agents (``d < 0``).
    """
    return _rss_risk(safe_distance, distance, _vector([alpha], distance),
                     _vector([beta], distance), min_safe_distance)


def _in_heading_frame(x: Tensor, y: Tensor, fx: Tensor, fy: Tensor) -> Tuple[Tensor, Tensor]:
    """Vectors ``(x, y)`` (``[B, T, A]`` slabs) along and left of the unit heading ``f = (fx,
    fy)`` (``[B, T, 1]``): ``(v . f, v . l)`` with ``l = (-f_y, f_x)`` the left normal."""
    return x * fx + y * fy, y * fx - x * fy


def _half_extents(agent_size: Tensor, dtype: torch.dtype) -> Tuple[Tensor, Tensor]:
    """``[B, A, 2]`` (length, width) -> ``(s_0 + s_j) / 2`` of the lengths and of the widths,
    ``[B, 1, A]`` each."""
    size = agent_size.to(dtype)
    half = (0.5 * (size[:, :1] + size)).unsqueeze(1)  # [B, 1, A, 2]
    return half[..., 0], half[..., 1]


def longitudinal_safe_distance(v_rear: Tensor, v_front: Tensor, reaction_time: float,
                               a_max: float, b_min: float, b_max: float) -> Tensor:
    """RSS ``d_x = [v_r rho + a_max rho^2 / 2 + (v_r + rho a_max)^2 / (2 b_min)
    - v_f^2 / (2 b_max)]_+``, m (any broadcastable shapes, m/s)."""
    rho = reaction_time
    v_after = v_rear + rho * a_max
    d = (v_rear * rho + 0.5 * a_max * rho * rho + v_after * v_after / (2.0 * b_min)
         - v_front * v_front / (2.0 * b_max))
    return torch.relu(d)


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
        j_is_vehicle: bool or 0/1 float, broadcastable.
    """
    rho = reaction_time
    v_i_after = v_i + a_lat_max * rho
    v_j_after = v_j - a_lat_max * rho_j
    v_j_after_veh = v_j_after * j_is_vehicle.to(v_j_after.dtype)
    target_term = (v_i + v_i_after) * (0.5 * rho) + v_i_after * v_i_after / (2.0 * b_lat_min)
    neighbour_term = (0.5 * (v_j + v_j_after) * rho_j
                      - v_j_after_veh * v_j_after_veh / (2.0 * b_lat_min))
    return margin + torch.relu(target_term - neighbour_term)


def _rss_risks(rel_x: Tensor, rel_y: Tensor, vel_x: Tensor, vel_y: Tensor, cos: Tensor,
               sin: Tensor, agent_type: Tensor, agent_size: Optional[Tensor],
               reaction_time: float = _RSS.reaction_time,
               reaction_time_ped: float = _RSS.reaction_time_ped, a_max: float = _RSS.a_max,
               b_min: float = _RSS.b_min, b_max: float = _RSS.b_max,
               alpha: float = _RSS.alpha, beta: float = _RSS.beta,
               a_lat_max: float = _RSS.a_lat_max, b_lat_min: float = _RSS.b_lat_min,
               lat_margin: float = _RSS.lat_margin, alpha_lat: float = _RSS.alpha_lat,
               beta_lat: float = _RSS.beta_lat, lane_half_width: float = LANE_HALF_WIDTH,
               alongside_window: float = ALONGSIDE_WINDOW,
               softness: float = GATE_SOFTNESS) -> Tensor:
    """The gated RSS risks ``gate_j(t) risk_j(t)`` of ``longitudinal_risk`` (channel 0) and
    ``lateral_risk`` (channel 1) of the target against every agent slot, unmasked.

    Args:
        rel_x, rel_y: ``[B, T, A]`` ``p_j - p_0`` (0 in the target's own slot j = 0).
        vel_x, vel_y: ``[B, T, A]``.
        cos, sin: ``[B, T, 1]`` the target's heading.
        agent_type: ``[B, A]`` int.
        agent_size: ``[B, A, 2]`` (length, width) in m, optional.

    Returns:
        ``[2, B, T, A]`` in [0, 1); slot j = 0 (the target against itself) is finite, for the
        caller to mask.
    """
    norm = torch.sqrt((cos * cos + sin * sin).clamp(min=1e-12))  # a zero heading gives 0
    fx, fy = cos / norm, sin / norm
    lon, lat = _in_heading_frame(rel_x, rel_y, fx, fy)  # offsets in the target's heading frame
    speed_lon, speed_lat = _in_heading_frame(vel_x, vel_y, fx, fy)
    abs_lon, abs_lat = smooth_abs(lon), smooth_abs(lat)
    # Gates: R_lon's ahead and in lane, R_lat's alongside.
    ahead = torch.sigmoid(lon / softness)
    in_lane = torch.sigmoid((lane_half_width - abs_lat) / softness)
    alongside = torch.sigmoid((alongside_window - abs_lon) / softness)
    gate = torch.stack([ahead * in_lane, alongside])
    # Distances: (lon, |lat|), minus half the two lengths / widths when sizes are given.
    if agent_size is not None:
        half_length, half_width = _half_extents(agent_size, rel_x.dtype)
        distance = torch.stack([lon - half_length, abs_lat - half_width])
    else:
        distance = torch.stack([lon, abs_lat])
    kind = agent_type.unsqueeze(1)  # [B, 1, A]
    is_vehicle = (kind == 0).to(rel_x.dtype)  # VEHICLE
    forward_speed = torch.relu(speed_lon)  # [B, T, A]; the target's is slot 0
    safe_lon = longitudinal_safe_distance(forward_speed[..., :1], forward_speed * is_vehicle,
                                          reaction_time, a_max, b_min, b_max)
    side = torch.sign(lat)
    rho_j = torch.where(kind == 1, _vector([reaction_time_ped], rel_x),  # PEDESTRIAN
                        _vector([reaction_time], rel_x))
    safe_lat = lateral_safe_distance(side * speed_lat[..., :1], side * speed_lat, rho_j,
                                     is_vehicle, reaction_time, a_lat_max, b_lat_min, lat_margin)
    # One alpha / beta for both risks when they agree (the defaults): a scalar broadcasts fast.
    alphas = [alpha] if alpha == alpha_lat else [alpha, alpha_lat]
    betas = [beta] if beta == beta_lat else [beta, beta_lat]
    risk = _rss_risk(torch.stack([safe_lon, safe_lat]), distance,
                     _vector(alphas, rel_x).reshape(-1, 1, 1, 1),
                     _vector(betas, rel_x).reshape(-1, 1, 1, 1))
    return gate * risk


def _target_rss_risk(pos: Tensor, vel: Tensor, heading: Tensor, mask: Tensor,
                     agent_type: Tensor, agent_size: Optional[Tensor], channel: int,
                     **constants: float) -> Tensor:
    """``E_t max_j`` of ``_rss_risks``' channel over the target's neighbours, from ``[B, A, T,
    2]`` positions, velocities and headings and the ``[B, A, T]`` mask -> ``[B]``."""
    x, y = _components(pos)
    vx, vy = _components(vel)
    cos, sin = _components(heading[:, :1])
    risk = _rss_risks(x - x[..., :1], y - y[..., :1], vx, vy, cos, sin, agent_type, agent_size,
                      **constants)[channel]  # [B, T, A]
    pair_mask = _target_pair_mask(_time_major(mask.to(pos.dtype)))
    return masked_mean((risk * pair_mask).amax(dim=-1), mask[:, 0])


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
    return _target_rss_risk(pos, vel, heading, mask, agent_type, agent_size, 0,
                            reaction_time=reaction_time, a_max=a_max, b_min=b_min, b_max=b_max,
                            alpha=alpha, beta=beta, lane_half_width=lane_half_width,
                            softness=softness)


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
    return _target_rss_risk(pos, vel, heading, mask, agent_type, agent_size, 1,
                            reaction_time=reaction_time, reaction_time_ped=reaction_time_ped,
                            a_lat_max=a_lat_max, b_lat_min=b_lat_min, lat_margin=margin,
                            alpha_lat=alpha, beta_lat=beta, alongside_window=alongside_window,
                            softness=softness)


# --------------------------------------------------------------------------------------------
# global scene risk


def _conflict_per_step(ittc: Tensor, w: Tensor) -> Tensor:
    """``R_mac``'s mean ITTC over the unordered pairs observed at each step: ``[B, T, A, A]``
    ITTC of all ordered pairs (``_pair_inverse_ttc``), ``w [B, T, A]`` 0/1 -> ``[B, T]``.

    ITTC is symmetric in (i, j) and 0 for i = j, so the sum over the ordered pairs of the
    ``N`` observed agents is twice the sum over the unordered ones, divided by
    ``2 * N (N - 1) / 2``; 0 for N < 2.
    """
    observed = w.sum(-1)  # N, [B, T]
    # sum_i w_i sum_j ITTC_ij w_j, the inner sum a batched matrix-vector product
    total = ((ittc @ w.unsqueeze(-1)).squeeze(-1) * w).sum(-1)
    return total / (observed * (observed - 1.0)).clamp(min=2.0)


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
    ittc, _ = _pair_inverse_ttc(_components(torch.cat([pos, vel], -1)), min_dist_sq)
    per_step = _conflict_per_step(ittc, _time_major(mask.to(pos.dtype)))
    return masked_mean(per_step, mask[:, 0])


def _density_per_step(dist_sq: Tensor, pair_mask: Tensor, radius: float,
                      softness: float) -> Tensor:
    """``R_ad``'s soft count per area at each step: squared distances to the target and
    ``_target_pair_mask`` ``[B, T, A]`` -> ``[B, T]``."""
    inside = torch.sigmoid((radius * radius - dist_sq) / (2.0 * radius * softness))
    return (inside * pair_mask).sum(dim=-1) / (math.pi * radius * radius)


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
    rel = pos - pos[:, :1]
    pair_mask = _target_pair_mask(_time_major(mask.to(pos.dtype)))
    per_step = _density_per_step(_time_major(dot2(rel, rel)), pair_mask, radius, softness)
    return masked_mean(per_step, mask[:, 0])


def mean_over_neighbours(per_agent: Tensor, defined: Tensor) -> Tensor:
    """Mean of ``per_agent [B, A, ...]`` over neighbours 1..A-1 where ``defined`` (same shape);
    0 if none. ``[B, ...]``."""
    return masked_mean(per_agent[:, 1:], defined[:, 1:], dim=1)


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

# The fused intrinsic metrics of ``TailMetrics.forward``. The target's per-step series share one
# ``[B, T-1, 11]`` tensor over the step pairs (t-1, t) (the T-2 second differences are padded to
# T-1 with an unobserved first entry); each channel has one of three validities: 0, steps t-1
# and t observed; 1, steps t-2, t-1 and t; 2, lags tau-1 and tau both have a pair.
_STEP_CHANNELS = (
    ("a_x", 0), ("a_y", 0), ("rate_vd", 0), ("omega", 0), ("kappa", 0),
    ("jerk_x", 1), ("jerk_y", 1), ("rate_vd_change", 1), ("alpha", 1), ("kappa_change", 1),
    ("gamma_change", 2),
)  # rate_vd_change is unused: the second differences are taken of all five first channels
# Each metric in METRIC_NAMES order: its per-step quantity from the channels (``square``: sum of
# squares; ``smooth_abs``: smooth_abs of the one channel; ``value``: the channel as is) and whether
# its masked mean is then ``safe_sqrt``'d (an rms).
_INTRINSIC_METRICS = (
    ("C_v", "square", ("a_x", "a_y"), True),
    ("C_j", "square", ("jerk_x", "jerk_y"), True),
    ("C_omega", "square", ("omega",), True),
    ("C_alpha", "square", ("alpha",), True),
    ("C_vd", "square", ("rate_vd",), True),
    ("C_kappa", "value", ("kappa",), False),
    ("C_dkappa", "smooth_abs", ("kappa_change",), False),
    ("C_dgamma", "smooth_abs", ("gamma_change",), False),
)
assert tuple(m[0] for m in _INTRINSIC_METRICS) == METRIC_NAMES[:NUM_INTRINSIC]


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

    ``forward`` computes the same values as the per-metric functions, fused for an exported
    graph of few nodes (see the module docstring): the shared per-step series are computed
    once, the intrinsic metrics' series are reduced by one masked mean (``_STEP_CHANNELS``,
    ``_INTRINSIC_METRICS``), the target's ITTC and distances are row 0 of ``R_mac``'s
    all-pairs tensors, R_lon and R_lat share their frame and risk function, and the per-step
    interactive series share one masked mean.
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
        # Constant tables of the fused intrinsic metrics (plain lists; tensors are made in
        # forward, in the input's dtype).
        channel = {name: i for i, (name, _) in enumerate(_STEP_CHANNELS)}
        n_ch, n_m = len(_STEP_CHANNELS), len(_INTRINSIC_METRICS)
        plan = [(kind, [channel[c] for c in chans], rms)
                for _, kind, chans, rms in _INTRINSIC_METRICS]
        self.squares = _selection([(c, m) for m, (kind, chans, _) in enumerate(plan)
                                   if kind != "value" for c in chans], n_ch, n_m)
        self.values = _selection([(c, m) for m, (kind, chans, _) in enumerate(plan)
                                  if kind == "value" for c in chans], n_ch, n_m)
        validity = [{_STEP_CHANNELS[c][1] for c in chans} for _, chans, _ in plan]
        assert all(len(v) == 1 for v in validity), "a metric's channels share one validity"
        self.metric_validity = _selection([(min(v), m) for m, v in enumerate(validity)], 3, n_m)
        # x / sqrt(scale x + eps): smooth_abs from the square (1, ABS_EPS), safe_sqrt
        # (1, SQRT_EPS), or the identity (0, 1).
        self.step_scale = [1.0 if kind == "smooth_abs" else 0.0 for kind, _, _ in plan]
        self.step_eps = [ABS_EPS if kind == "smooth_abs" else 1.0 for kind, _, _ in plan]
        self.mean_scale = [1.0 if rms else 0.0 for _, _, rms in plan]
        self.mean_eps = [SQRT_EPS if rms else 1.0 for _, _, rms in plan]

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
        mask = hist_mask if hist_mask.dtype == torch.bool else hist_mask != 0
        mask_t = _time_major(mask)  # [B, T, A]
        # Padded entries may hold anything (zeros by contract); zeroing them keeps every
        # function's value and gradient finite, so that masks can be multiplied in.
        components = torch.where(mask_t, _components(hist), 0.0)  # [6, B, T, A]
        w_t = mask_t.to(hist.dtype)  # [B, T, A] 0/1
        dt = self.dt

        # R_ni: every agent's C_v.
        ax, ay = (_difference(components[k], dt) for k in (2, 3))  # [B, T-1, A]
        pairs_t = _both_observed(w_t, time_dim=-2)  # [B, T-1, A]
        c_v = safe_sqrt(masked_mean(ax * ax + ay * ay, pairs_t, dim=1))  # [B, A]
        r_ni = mean_over_neighbours(c_v, pairs_t.sum(1) > 0.5).unsqueeze(-1)  # [B, 1]

        # Intrinsic: the target's per-step series (_STEP_CHANNELS), one masked mean.
        target = components[..., 0].permute(1, 2, 0)  # [B, T, 6]
        w0 = w_t[..., :1]  # [B, T, 1]
        v0 = target[..., 2:4]
        acc = _difference(v0, dt)  # [B, T-1, 2]
        speed_sq = dot2(v0, v0, keepdim=True)  # [B, T, 1]
        gates = speed_gate(speed_sq, self.min_speed)
        rates = _angular_rates(target[..., 2:6], gates, dt, 2)  # [B, T-1, 2] C_vd's, omega
        kappa = _curvature(v0[:, 1:], acc, speed_sq[:, 1:], gates[:, 1:])  # [B, T-1, 1]
        steps = torch.cat([acc, rates, kappa], -1)  # [B, T-1, 5]
        # (x[t] - x[t-1]) / dt, the second differences; the first entry is never valid.
        changes = (steps - _previous_step(steps)) / dt  # [B, T-1, 5]
        gamma, pair_count = _autocovariance(v0, w0)
        gamma_change, gamma_valid = _autocovariance_change(gamma, pair_count)  # [B, T-1]
        valid = _both_observed(w0, time_dim=-2)  # [B, T-1, 1]
        validity = torch.cat([valid, valid * _previous_step(valid), gamma_valid.unsqueeze(-1)],
                             -1)  # [B, T-1, 3]
        series = torch.cat([steps, changes, gamma_change.unsqueeze(-1)], -1)  # [B, T-1, 11]
        per_step = (series * series) @ _matrix(self.squares, hist) + series @ _matrix(self.values, hist)
        per_step = per_step / torch.sqrt(per_step * _vector(self.step_scale, hist)
                                         + _vector(self.step_eps, hist))  # [B, T-1, 8]
        per_step_valid = validity @ _matrix(self.metric_validity, hist)  # [B, T-1, 8]
        means = masked_mean(per_step, per_step_valid, dim=1)  # [B, 8]
        intrinsic = means / torch.sqrt(means * _vector(self.mean_scale, hist)
                                       + _vector(self.mean_eps, hist))

        # Interactive: the target's pair ITTC and distance are row 0 of R_mac's all pairs.
        x, y, vx, vy, cos, sin = (components[k] for k in range(6))
        ittc, dist_sq = _pair_inverse_ttc(components[:4], self.min_dist_sq)
        target_pairs = _target_pair_mask(w_t)
        risks = _rss_risks(x - x[..., :1], y - y[..., :1], vx, vy, cos[..., :1], sin[..., :1],
                           agent_type, agent_size, reaction_time=self.reaction_time,
                           reaction_time_ped=self.reaction_time_ped, a_max=self.a_max,
                           b_min=self.b_min, b_max=self.b_max, alpha=self.alpha,
                           beta=self.beta, a_lat_max=self.a_lat_max, b_lat_min=self.b_lat_min,
                           lat_margin=self.lat_margin, alpha_lat=self.alpha_lat,
                           beta_lat=self.beta_lat, lane_half_width=self.lane_half_width,
                           alongside_window=self.alongside_window, softness=self.gate_softness)
        pair_risks = torch.cat([ittc[:, :, 0].unsqueeze(0), risks], 0) * target_pairs
        density = _density_per_step(dist_sq[:, :, 0], target_pairs, self.radius,
                                    self.density_softness)
        per_step = torch.cat([pair_risks.amax(dim=-1),  # R_ittc, R_lon, R_lat: [3, B, T]
                              torch.stack([_conflict_per_step(ittc, w_t), density])], 0)
        interactive = masked_mean(per_step, w0[..., 0], dim=-1).transpose(0, 1)  # [B, 5]
        return torch.cat([intrinsic, interactive, r_ni], -1)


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
        logged = accurate_log1p(metrics.clamp(min=0.0))
        return (logged - self.mean.to(metrics.dtype)) / self.std.to(metrics.dtype)


def accurate_log1p(x: Tensor) -> Tensor:
    """``log1p(x)`` from ops every backend has, to a few ulp: ONNX has no Log1p and exports
    ``log(1 + x)``, whose float32 rounding of ``1 + x`` (~6e-8 absolute) divided by a metric's
    std of ~1e-3 moved the exported urban model's Tail Index by 1.6e-4. With ``u = 1 + x``,
    ``log(u) * x / (u - 1)`` cancels that rounding (Goldberg's formula); ``x`` itself where
    ``u == 1``."""
    u = x + 1.0
    d = u - 1.0
    exact = d == 0
    return torch.where(exact, x, torch.log(u) * (x / torch.where(exact, torch.ones_like(d), d)))
