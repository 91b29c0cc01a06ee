"""Multimodal decoder (paper section 3.6): GRU + MLP from the augmented features ``F_v`` to K
Laplace trajectories and mode probabilities.

Residual on a physical prior (documented behaviour): every mode's location is a constant-velocity
extrapolation of the target's current velocity plus a learned offset,
``loc[t] = v0 * (t + 1) * dt + offset[t]``, with ``v0 = hist[:, 0, -1, 2:4]`` in the target
frame. On small real data (see the shared data README) predicting a residual on a physical
prior was the only variant that never fell below constant velocity.

With ``cfg.kinematic_prior = "acceleration"`` the prior also carries the target's recent
acceleration ``a0`` (its mean over the last second of history, as the "ca" baseline):
``loc[t] = v0 t + a0 t gain[t] + offset[t]`` with one learned gain per future step, initialised
to an acceleration that decays over ``ACCELERATION_DECAY_S`` (``damped_acceleration_gain``). On
clean simulated kinematics that prior alone is far ahead of constant velocity at every horizon,
while on noisy recorded positions the gains can learn to shrink towards 0 (constant velocity);
figures in ``docs/results/training_recipe.md``.

The head predicts the offset as a velocity residual ``dv`` (m/s) per step, integrated as
``offset[t] = dt * sum_{u <= t} dv[u]``: the outputs stay O(1) while the offsets grow with the
horizon, and the trajectories stay smooth. (On the one-batch overfit test this reached a
best-mode ADE of 1.3 m after 300 steps where regressing metre offsets directly reached 3.1 m.)
The head's last layer starts small (``OFFSET_INIT_STD``, zero bias), so a fresh decoder forecasts
within a few decimetres of constant velocity over 5 s, with slightly different modes; a zeroed
head forecasts it exactly.

The GRU runs over a fixed learned step-embedding sequence (one per future step, concatenated with
``F_v``) from an initial state derived from ``F_v``: one GRU call with static length ``Tf``,
exportable to ONNX / TorchScript with a dynamic batch.

Training speed (``factor_gru_input``, eager training only): the GRU's input projection of
``[e_t ; F_v]`` is ``W_e e_t + W_f F_v``, so it is computed from ``Tf`` step embeddings and ``B*K``
features instead of ``B*K*Tf`` concatenated rows, and the recurrence runs as a loop over the
same weights (``factored_gru``). The same function, less work; traces and eval use ``nn.GRU``.
With ``best_mode_decoding`` (eager training only) every mode's locations are computed without
gradient, to pick the mode the loss reads, and the scale is ``ModeDecoding``: the recurrence and
heads rerun with gradient for that mode only.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from model.config import SAMLConfig

MIN_SCALE = 1e-3  # metres; the Laplace scale is softplus(.) + MIN_SCALE
OFFSET_INIT_STD = 0.01  # init std of the offset head's last layer (near-CV start, modes distinct)
ACCELERATION_WINDOW_S = 1.0  # history the acceleration prior averages over (as the "ca" baseline)
ACCELERATION_DECAY_S = 1.0  # initial decay time of the acceleration prior (see the module docstring)


def recent_acceleration(hist: Tensor, hist_mask: Tensor, dt: float,
                        seconds: float = ACCELERATION_WINDOW_S) -> Tensor:
    """The target's mean acceleration over its last ``seconds`` of history, ``[B, 2]`` m/s^2 in
    the target frame, from the velocity features ``hist[:, 0, :, 2:4]`` of consecutive valid
    steps (0 where fewer than two are valid).

    Args: hist ``[B, N, T, F]``; hist_mask ``[B, N, T]`` bool.
    """
    steps = hist.shape[2]
    n = max(2, min(steps, round(seconds / dt) + 1))
    v = hist[:, 0, steps - n:, 2:4]  # [B, n, 2]
    ok = hist_mask[:, 0, steps - n:].to(v.dtype)
    pair = ok[:, 1:] * ok[:, :-1]  # [B, n - 1]
    dv = torch.where(pair[..., None] > 0, v[:, 1:] - v[:, :-1], torch.zeros_like(v[:, 1:]))
    return dv.sum(1) / pair.sum(1, keepdim=True).clamp(min=1.0) / dt


def damped_acceleration_gain(future_steps: int, dt: float, tau: float = ACCELERATION_DECAY_S) -> Tensor:
    """``[Tf]`` per-step gains ``g(t) / t`` of an acceleration that decays with time constant
    ``tau``: ``x(t) = v0 t + a0 g(t)``, ``g(t) = tau (t - tau (1 - exp(-t / tau)))`` (about
    ``t^2 / 2`` for ``t << tau``, a velocity change of ``a0 tau`` for ``t >> tau``)."""
    t = torch.arange(1, future_steps + 1, dtype=torch.float32) * dt
    return tau * (1.0 - tau * (1.0 - torch.exp(-t / tau)) / t)


def constant_velocity_prior(v0: Tensor, future_steps: int, dt: float) -> Tensor:
    """``v0 [B, 2]`` current velocity (target frame) -> ``[B, 1, Tf, 2]`` positions
    ``v0 * (t + 1) * dt`` for ``t = 0 .. Tf - 1``."""
    steps = torch.arange(1, future_steps + 1, dtype=v0.dtype, device=v0.device) * dt  # [Tf]
    return (v0[:, None, None, :] * steps[None, None, :, None])


class ModeDecoding:
    """The decoder run with gradient on demand, for one mode per sample (eager training, the
    ``best_mode_decoding`` lever). The loss reads every mode's locations only to pick the
    best mode (winner-takes-all, detached), and that mode's locations and scales with gradient;
    no other term reads them. So the forward computes all ``B K`` locations without gradient, and
    :meth:`select` reruns the recurrence and heads with gradient over the ``B`` chosen rows: the
    same loss and gradients, with a sixth of the decoder's graph and backward.

    ``f_v [B, K, D]`` are the decoder's inputs, ``prior [B, 1, Tf, 2]`` the physical prior."""

    def __init__(self, decoder: "MultimodalDecoder", f_v: Tensor, prior: Tensor) -> None:
        self.decoder, self.f_v, self.prior = decoder, f_v, prior

    @property
    def shape(self) -> torch.Size:
        b, k, _ = self.f_v.shape
        return torch.Size((b, k, self.decoder.future_steps, 2))

    def select(self, rows: Tensor, modes: Tensor) -> tuple[Tensor, Tensor]:
        """Locations and scales ``[N, Tf, 2]`` of mode ``modes[i]`` of sample ``rows[i]``."""
        out = self.decoder.recurrence(self.f_v[rows, modes])  # [N, Tf, D]
        loc = self.prior[rows, 0] + self.decoder.offsets(out)
        return loc, self.decoder.scales(out)


def select_modes(loc: Tensor, scale: "Tensor | ModeDecoding", rows: Tensor,
                 modes: Tensor) -> tuple[Tensor, Tensor]:
    """``(loc[rows, modes], scale[rows, modes])`` of ``[B, K, Tf, 2]`` tensors, or the same
    computed with gradient by ``ModeDecoding``."""
    if isinstance(scale, ModeDecoding):
        return scale.select(rows, modes)
    return loc[rows, modes], scale[rows, modes]


class MultimodalDecoder(nn.Module):
    """``F_v [B, K, D]``, ``v0 [B, 2]`` and ``a0 [B, 2]`` -> loc ``[B, K, Tf, 2]``, scale ``[B, K, Tf, 2]``
    (> 0), logits ``[B, K]``, prob ``[B, K]`` (softmax over modes)."""

    def __init__(self, cfg: SAMLConfig) -> None:
        super().__init__()
        d = cfg.d_model
        profile = cfg.profile_obj
        self.d_model = d
        self.future_steps = profile.future_steps
        self.num_modes = cfg.num_modes
        self.dt = profile.dt
        self.step_embedding = nn.Parameter(torch.randn(self.future_steps, d) * 0.1)
        self.init_state = nn.Sequential(nn.Linear(d, d), nn.Tanh())
        self.gru = nn.GRU(2 * d, d, batch_first=True)
        self.offset_head = nn.Sequential(nn.Linear(d, d), nn.ReLU(), nn.Linear(d, 2))
        self.scale_head = nn.Sequential(nn.Linear(d, d), nn.ReLU(), nn.Linear(d, 2))
        # No bias on the last layer: softmax over modes ignores a shift shared by all modes.
        self.mode_head = nn.Sequential(nn.Linear(d, d), nn.ReLU(), nn.Linear(d, 1, bias=False))
        nn.init.normal_(self.offset_head[-1].weight, std=OFFSET_INIT_STD)
        nn.init.zeros_(self.offset_head[-1].bias)
        self.kinematic_prior = cfg.kinematic_prior
        if self.kinematic_prior == "acceleration":
            self.acceleration_gain = nn.Parameter(damped_acceleration_gain(self.future_steps, self.dt))
        self.factor_gru_input = True  # eager training only: see the module docstring
        self.best_mode_decoding = False  # eager training only, set by the trainer: see ModeDecoding

    def factored_gru(self, flat: Tensor, h0: Tensor) -> Tensor:
        """``nn.GRU`` over ``[step_embedding[t] ; flat]`` from ``h0``, with the input projection
        split between its two halves: ``flat [N, D]``, ``h0 [N, D]`` -> outputs ``[N, Tf, D]``."""
        d = self.d_model
        w_ih, w_hh = self.gru.weight_ih_l0, self.gru.weight_hh_l0
        gates_step = self.step_embedding @ w_ih[:, :d].t()  # [Tf, 3D]
        gates_flat = torch.addmm(self.gru.bias_ih_l0, flat, w_ih[:, d:].t())  # [N, 3D]
        h, outputs = h0, []
        for t in range(self.future_steps):
            x_r, x_z, x_n = (gates_flat + gates_step[t]).chunk(3, dim=1)
            h_r, h_z, h_n = torch.addmm(self.gru.bias_hh_l0, h, w_hh.t()).chunk(3, dim=1)
            r = torch.sigmoid(x_r + h_r)
            z = torch.sigmoid(x_z + h_z)
            n = torch.tanh(x_n + r * h_n)
            h = n + z * (h - n)  # (1 - z) * n + z * h
            outputs.append(h)
        return torch.stack(outputs, dim=1)

    def _eager_training(self) -> bool:
        return self.training and not torch.jit.is_tracing() and not torch.jit.is_scripting()

    def recurrence(self, flat: Tensor) -> Tensor:
        """The GRU over the step embeddings from ``flat [N, D]`` (rows of ``F_v``) -> its outputs
        ``[N, Tf, D]``."""
        h0 = self.init_state(flat)  # [N, D]
        if self.factor_gru_input and self._eager_training():
            return self.factored_gru(flat, h0)
        tf = self.future_steps  # an int: constant reshapes in the exported graph
        x = torch.cat([self.step_embedding[None].expand(flat.shape[0], tf, self.d_model),
                       flat[:, None].expand(-1, tf, -1)], -1)
        out, _ = self.gru(x, h0[None])
        return out

    def offsets(self, out: Tensor) -> Tensor:
        """GRU outputs ``[..., Tf, D]`` -> offsets ``[..., Tf, 2]`` metres from the prior (the
        integrated velocity residual)."""
        return torch.cumsum(self.offset_head(out), dim=-2) * self.dt

    def scales(self, out: Tensor) -> Tensor:
        """GRU outputs ``[..., Tf, D]`` -> Laplace scales ``[..., Tf, 2]`` metres (> 0)."""
        return F.softplus(self.scale_head(out)) + MIN_SCALE

    def offsets_and_scales(self, f_v: Tensor) -> tuple[Tensor, Tensor]:
        """``F_v [B, K, D]`` -> (offsets ``[B, K, Tf, 2]`` metres from the prior, Laplace scales
        ``[B, K, Tf, 2]`` metres)."""
        k, tf = self.num_modes, self.future_steps  # ints: constant reshapes in the exported graph
        out = self.recurrence(f_v.flatten(0, 1))  # [B*K, Tf, D]
        return self.offsets(out).reshape(-1, k, tf, 2), self.scales(out).reshape(-1, k, tf, 2)

    def prior(self, v0: Tensor, a0: Tensor) -> Tensor:
        """The physical prior ``[B, 1, Tf, 2]`` the modes are offsets from: constant velocity
        ``v0 t``, plus ``a0 t gain[t]`` with the learned per-step gains for ``"acceleration"``."""
        loc = constant_velocity_prior(v0, self.future_steps, self.dt)
        if self.kinematic_prior == "acceleration":
            t = torch.arange(1, self.future_steps + 1, dtype=a0.dtype, device=a0.device) * self.dt
            loc = loc + a0[:, None, None, :] * (t * self.acceleration_gain)[None, None, :, None]
        return loc

    def forward(self, f_v: Tensor, v0: Tensor, a0: Tensor
                ) -> tuple[Tensor, "Tensor | ModeDecoding", Tensor, Tensor]:
        prior = self.prior(v0, a0)
        logits = self.mode_head(f_v)[..., 0]
        prob = torch.softmax(logits, dim=-1)
        if self.best_mode_decoding and self._eager_training():
            with torch.no_grad():
                out = self.recurrence(f_v.flatten(0, 1))  # [B*K, Tf, D]
                loc = prior + self.offsets(out).reshape(-1, self.num_modes, self.future_steps, 2)
            return loc, ModeDecoding(self, f_v, prior), logits, prob
        offsets, scale = self.offsets_and_scales(f_v)
        return prior + offsets, scale, logits, prob
