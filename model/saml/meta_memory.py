"""Meta-Memory Adaptation (paper §3.5 and appendix C): prototype bank, cognitive set, MAML step.

Per mode token ``F_m[b, k]`` (``N = B * K`` tokens):

* gate: ``h = [F_m, z_i, z_r, TI]``, ``g = softmax(phi_M(h))``                        ``[B, K, C]``
* similarity: ``s = tau * cos(F_m, M_c)`` (norms clamped at ``eps``)                  ``[B, K, C]``
* vigilance: ``lam = sigmoid(gamma * (max_c s - rho))``                                 ``[B, K]``;
  ``rho`` learnable (the paper's), or with ``csm_rho = "tracked"`` the running median of
  ``max_c s`` plus a learnable offset (:meth:`MetaMemory.vigilance_threshold`)
* adjusted allocation: ``g' = lam * g + (1 - lam) * b_tail``, ``b_tail = softmax(logits)``
* ``L_proto(M; F_m, g') = -(1 / N) sum_n log sigmoid(sum_c g'_nc s_nc - sum_c (1 - g'_nc) s_nc)``
* MAML inner step (``inner_steps`` times): ``M' = M - alpha * dL_proto/dM``; ``maml_task``
  says what one task is: the batch (the paper's ``1/B`` sum, one ``M'`` for all its samples, so a
  forecast depends on the other windows in its batch) or each sample (``M'_b`` from its own
  ``K`` tokens, so a forecast is the same alone or batched, as a service needs)
* augmented feature: ``F_v = F_m + sigmoid(phi_v(h)) * (g' @ M')``                    ``[B, K, D]``

Inner-gradient convention: ``L_proto`` takes ``g'`` as an *input*, a soft category assignment
computed once from ``M`` before the inner loop and held fixed during it (the task's "labels"),
so ``dL_proto/dM`` is the partial derivative at fixed ``g'`` (no term through ``max s -> lam``).
:meth:`MetaMemory.proto_loss_and_grad` returns exactly that gradient in closed form with plain
tensor ops (so the inner step runs inside TorchScript / ONNX graphs and its graph is kept for the
outer loss); it equals ``torch.autograd.grad(L_proto, M)`` with ``g'`` a separate leaf. The
outer loss still back-propagates through ``g'`` (``g'`` is not detached anywhere).

``M`` itself is a buffer: it changes only by :meth:`initialise` and :meth:`momentum_update`.
Gradients reach ``F_m``, ``phi_M``, ``rho`` and ``b_tail`` through ``M'`` and ``g'``.

Ablations: ``no_csm`` ("Model C") -> ``g' = g``, ``lam = 1``; ``no_maml`` ("Model D") ->
``M' = M`` and ``loss_proto_adapted = loss_proto``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from model.config import SAMLConfig

NORM_EPS = 1e-6  # cosine similarity: vector norms are clamped at this value


@dataclass
class MemoryOutput:
    """Attributes:
        f_v: ``[B, K, D]`` augmented feature.
        g: ``[B, K, C]`` base allocation ``softmax(phi_M(h))``.
        g_adj: ``[B, K, C]`` adjusted allocation ``g'`` (rows sum to 1).
        s: ``[B, K, C]`` tau-scaled cosine similarity to ``M`` (before adaptation).
        lam: ``[B, K]`` vigilance gate (1 for ``no_csm``).
        memory_adapted: ``M'`` after the inner steps: ``[C, D]``, or ``[B, C, D]`` (one per
            sample) with ``maml_task = "sample"`` and the MAML step on.
        loss_proto: scalar ``L_proto(M; F_m, g')``.
        loss_proto_adapted: scalar ``L_proto(M'; F_m, g')``.
    """

    f_v: Tensor
    g: Tensor
    g_adj: Tensor
    s: Tensor
    lam: Tensor
    memory_adapted: Tensor
    loss_proto: Tensor
    loss_proto_adapted: Tensor


def _unit_rows(x: Tensor) -> tuple[Tensor, Tensor]:
    """Returns (x / max(|x|, eps), |x|) along the last dimension (norm keeps the dimension)."""
    norm = torch.linalg.vector_norm(x, dim=-1, keepdim=True)
    return x / norm.clamp_min(NORM_EPS), norm


def cosine_similarity(features: Tensor, memory: Tensor, tau: float) -> Tensor:
    """``tau * cos(features, memory_c)``: features ``[..., D]``, memory ``[C, D]`` -> ``[..., C]``
    (or features ``[B, K, D]``, memory ``[B, C, D]`` -> ``[B, K, C]``, one bank per sample).
    """
    unit_f, _ = _unit_rows(features)
    unit_m, _ = _unit_rows(memory)
    return tau * torch.matmul(unit_f, unit_m.transpose(-1, -2))


def _mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, out_dim))


class MetaMemory(nn.Module):
    """Prototype memory with the cognitive-set gate and a closed-form MAML inner step.

    Buffers: ``memory [C, D]`` (bank ``M``), ``percentiles [C-1]`` (TI thresholds between
    categories), ``initialised`` (bool scalar; False until :meth:`initialise`), and with
    ``csm_rho = "tracked"`` ``rho_center`` (scalar, the running median of ``max_c s``). Before
    initialisation ``M`` holds distinct unit basis vectors and the thresholds are
    ``1/C .. (C-1)/C``: placeholders that keep every output finite.

    Args:
        cfg: model configuration (``d_model``, ``btp_latent``, ``num_categories``, ``csm_*``,
            ``memory_momentum``, ``inner_lr``, ``inner_steps``, ``maml_task``, ``csm_rho``,
            ``ablation``).
    """

    def __init__(self, cfg: SAMLConfig) -> None:
        super().__init__()
        if cfg.num_categories < 2:
            raise ValueError(f"num_categories must be >= 2, got {cfg.num_categories}")
        if cfg.csm_tau <= 0:
            raise ValueError(f"csm_tau must be > 0, got {cfg.csm_tau}")
        if not 0.0 <= cfg.memory_momentum <= 1.0:
            raise ValueError(f"memory_momentum must be in [0, 1], got {cfg.memory_momentum}")
        if cfg.inner_steps < 0:
            raise ValueError(f"inner_steps must be >= 0, got {cfg.inner_steps}")
        d, c = cfg.d_model, cfg.num_categories
        self.d_model = d
        self.num_categories = c
        self.tau = float(cfg.csm_tau)
        self.gamma = float(cfg.csm_gamma)
        self.momentum = float(cfg.memory_momentum)
        self.inner_lr = float(cfg.inner_lr)
        self.inner_steps = int(cfg.inner_steps)
        self.use_csm = cfg.ablation != "no_csm"
        self.use_maml = cfg.ablation != "no_maml"
        self.per_sample = cfg.maml_task == "sample"

        h_dim = d + 2 * cfg.btp_latent + 1
        self.phi_m = _mlp(h_dim, d, c)  # gate logits
        self.phi_v = _mlp(h_dim, d, d)  # feature gate of F_v
        self.tracked_rho = cfg.csm_rho == "tracked"
        if self.tracked_rho:
            # rho = rho_center (running median of max_c s) + the learnable offset self.rho
            self.register_buffer("rho_center", torch.tensor(float(cfg.csm_rho_init)))
            self.rho = nn.Parameter(torch.tensor(0.0))
        else:
            self.rho = nn.Parameter(torch.tensor(float(cfg.csm_rho_init)))
        # Increasing logits: the tail bias gives the rarer categories more mass.
        self.b_tail_logits = nn.Parameter(torch.linspace(0.0, 1.0, c))

        basis = torch.zeros(c, d)
        basis[torch.arange(c), torch.arange(c) % d] = 1.0
        self.register_buffer("memory", basis)
        self.register_buffer("percentiles", torch.arange(1, c, dtype=torch.float32) / c)
        self.register_buffer("initialised", torch.tensor(False))

    # ----------------------------------------------------------------------------- categories
    def categories(self, ti: Tensor) -> Tensor:
        """Tail category per sample: ``[B]`` TI -> ``[B]`` long in ``0 .. C-1`` (C-1 = tail).

        Same as ``torch.bucketize(ti, percentiles)`` (category c holds
        ``percentiles[c-1] < ti <= percentiles[c]``), written as a comparison count so it exports.
        """
        return (ti.unsqueeze(-1) > self.percentiles.to(ti.dtype)).sum(dim=-1)

    def quantile_thresholds(self, ti: Tensor) -> Tensor:
        """``[C-1]`` quantiles ``1/C .. (C-1)/C`` of ``ti [N]``: thresholds that make the
        categories the TI's percentiles (appendix C), in the thresholds' dtype."""
        c = self.num_categories
        ti = ti.to(self.percentiles.dtype)
        return torch.quantile(ti, torch.arange(1, c, dtype=ti.dtype, device=ti.device) / c)

    @staticmethod
    def _check_features(features: Tensor, ti: Tensor, d: int, where: str) -> None:
        if features.dim() != 2 or features.shape[1] != d:
            raise ValueError(f"{where}: features must be [N, {d}], got {tuple(features.shape)}")
        if ti.shape != features.shape[:1]:
            raise ValueError(f"{where}: ti must be [N] = [{features.shape[0]}], "
                             f"got {tuple(ti.shape)}")
        if features.shape[0] == 0:
            raise ValueError(f"{where}: empty batch (N = 0)")
        if not bool(torch.isfinite(features).all()) or not bool(torch.isfinite(ti).all()):
            raise ValueError(f"{where}: features and ti must be finite")

    @torch.no_grad()
    def initialise(self, features: Tensor, ti: Tensor) -> None:
        """Set the TI thresholds to the quantiles ``1/C .. (C-1)/C`` of ``ti`` and ``M_c`` to the
        class means of ``features``. An empty class gets the global mean plus a small
        deterministic offset along basis vector ``c mod D`` (``0.01 * max(|mean|, 1)``).

        Args:
            features: ``[N, D]`` (mean over modes of ``F_m``); ti: ``[N]``.
        """
        self._check_features(features, ti, self.d_model, "MetaMemory.initialise")
        c = self.num_categories
        features = features.to(self.memory.dtype)
        ti = ti.to(self.percentiles.dtype)
        self.percentiles.copy_(self.quantile_thresholds(ti))
        one_hot = nn.functional.one_hot(self.categories(ti), c).to(features.dtype)  # [N, C]
        counts = one_hot.sum(dim=0)  # [C]
        class_mean = one_hot.transpose(0, 1) @ features / counts.clamp_min(1.0).unsqueeze(-1)
        global_mean = features.mean(dim=0)
        scale = 0.01 * torch.linalg.vector_norm(global_mean).clamp_min(1.0)
        offsets = torch.zeros_like(self.memory)
        offsets[torch.arange(c), torch.arange(c) % self.d_model] = scale
        fallback = global_mean.unsqueeze(0) + offsets
        self.memory.copy_(torch.where(counts.unsqueeze(-1) > 0, class_mean, fallback))
        self.initialised.fill_(True)

    @torch.no_grad()
    def momentum_update(self, features: Tensor, ti: Tensor) -> None:
        """TI-weighted momentum update (appendix C), in place, for classes present in the batch:
        ``M_c <- eta M_c + (1 - eta) sum_{f in B_c} exp(TI_f) f / sum_{f in B_c} exp(TI_f)``,
        then the TI thresholds follow the batch's quantiles with the same momentum:
        ``thr <- eta thr + (1 - eta) quantile(TI, (1 .. C-1) / C)``.

        The categories are the TI's percentiles (appendix C), and the TI moves while ``L_ti``
        trains it: thresholds fixed at :meth:`initialise` would leave the middle categories
        empty, their prototypes frozen at the untrained model's class means, and the service's
        tail categories skewed. A sample joins the prototype of the category it was given with
        the thresholds before this update (the one its forward pass and ``L_sep`` used).

        The weights are computed as ``exp(TI - max_{B_c} TI)`` (same ratio, no overflow).
        Classes absent from the batch keep their prototype. Training mode only.

        Args:
            features: ``[N, D]`` (mean over modes of ``F_m``); ti: ``[N]``.
        """
        if not self.training:
            raise RuntimeError("MetaMemory.momentum_update is a training-time update; "
                               "the module is in eval mode")
        self._check_features(features, ti, self.d_model, "MetaMemory.momentum_update")
        c = self.num_categories
        features = features.detach().to(self.memory.dtype)
        ti = ti.detach().to(self.memory.dtype)
        member = nn.functional.one_hot(self.categories(ti), c).bool()  # [N, C]
        masked_ti = torch.where(member, ti.unsqueeze(-1), torch.full_like(member, float("-inf"),
                                                                          dtype=ti.dtype))
        class_max = masked_ti.amax(dim=0)  # [C], -inf for absent classes
        weights = torch.where(member, torch.exp(masked_ti - class_max.clamp_min(-1e30)),
                              torch.zeros_like(masked_ti))  # [N, C]
        weight_sum = weights.sum(dim=0)  # [C]
        weighted_sum = weights.transpose(0, 1) @ features  # [C, D]
        weighted_mean = weighted_sum / weight_sum.clamp_min(1e-30).unsqueeze(-1)
        updated = self.momentum * self.memory + (1.0 - self.momentum) * weighted_mean
        present = member.any(dim=0).unsqueeze(-1)
        self.memory.copy_(torch.where(present, updated, self.memory))
        self.percentiles.mul_(self.momentum).add_((1.0 - self.momentum) * self.quantile_thresholds(ti))

    def vigilance_threshold(self) -> Tensor:
        """``rho`` of ``lam = sigmoid(gamma (max_c s - rho))``: the learnable threshold, or with
        ``csm_rho = "tracked"`` the running median of ``max_c s`` plus the learnable offset."""
        if self.tracked_rho:
            return self.rho_center.clone() + self.rho  # cloned: track_vigilance edits it in place
        return self.rho

    @torch.no_grad()
    def track_vigilance(self, s: Tensor) -> None:
        """``csm_rho = "tracked"``: ``rho_center <- eta rho_center + (1 - eta) median(max_c s)``
        over the batch's tokens (``s [B, K, C]``), in place; nothing otherwise. Training only."""
        if not self.tracked_rho:
            return
        if not self.training:
            raise RuntimeError("MetaMemory.track_vigilance is a training-time update; "
                               "the module is in eval mode")
        median = s.detach().amax(dim=-1).flatten().median().to(self.rho_center.dtype)
        self.rho_center.mul_(self.momentum).add_((1.0 - self.momentum) * median)

    # ----------------------------------------------------------------------------- L_proto
    @staticmethod
    def proto_loss(memory: Tensor, f_m: Tensor, g_adj: Tensor, tau: float) -> Tensor:
        """``L_proto`` (scalar, the mean over every token) with ``g'`` given.

        Args: memory ``[C, D]`` (one bank) or ``[B, C, D]`` (one per sample, f_m ``[B, K, D]``);
        f_m ``[..., D]``; g_adj ``[..., C]``; tau > 0.
        """
        s = cosine_similarity(f_m, memory, tau)
        margin = ((2.0 * g_adj - 1.0) * s).sum(dim=-1)  # sum g' s - sum (1 - g') s
        return nn.functional.softplus(-margin).mean()  # -log sigmoid(margin)

    @staticmethod
    def proto_loss_and_grad(memory: Tensor, f_m: Tensor, g_adj: Tensor, tau: float,
                            per_sample: bool = False) -> tuple[Tensor, Tensor]:
        """``L_proto`` and its closed-form gradient w.r.t. ``memory`` at fixed ``g'``.

        With ``u_n = f_n / max(|f_n|, eps)``, ``r_c = max(|M_c|, eps)``, ``m_c = M_c / r_c``,
        ``s_nc = tau u_n . m_c``, ``x_n = sum_c (2 g'_nc - 1) s_nc`` and ``N`` tokens:
        ``dL/ds_nc = -sigmoid(-x_n) (2 g'_nc - 1) / N`` and
        ``dL/dM_c = tau / r_c * (P_c - [|M_c| > eps] m_c (m_c . P_c))`` where
        ``P_c = sum_n dL/ds_nc u_n``.

        ``per_sample``: each sample ``b`` is its own task, ``L_proto`` over its ``K`` tokens and
        the gradient of that w.r.t. its own bank (``N = K``); otherwise one task, the batch.

        Args: memory ``[C, D]``, or ``[B, C, D]`` with ``per_sample``; f_m ``[B, K, D]``
        (``[..., D]`` without ``per_sample``); g_adj ``[..., C]`` alike; tau > 0.

        Returns: (loss scalar, the mean over every token either way; grad ``[C, D]``, or
        ``[B, C, D]`` with ``per_sample``).
        """
        d = f_m.shape[-1]
        c = g_adj.shape[-1]
        groups = f_m.shape[0] if per_sample else 1
        unit_f, _ = _unit_rows(f_m.reshape(groups, -1, d))  # [G, N, D]
        unit_m, norm_m = _unit_rows(memory.reshape(-1, c, d))  # [G or 1, C, D], [G or 1, C, 1]
        g_tokens = g_adj.reshape(groups, -1, c)  # [G, N, C]
        s = tau * torch.matmul(unit_f, unit_m.transpose(-1, -2))  # [G, N, C]
        sign = 2.0 * g_tokens - 1.0
        margin = (sign * s).sum(dim=-1)  # [G, N]
        loss = nn.functional.softplus(-margin).mean()
        d_s = -torch.sigmoid(-margin).unsqueeze(-1) * sign / unit_f.shape[1]  # [G, N, C]
        p = torch.matmul(d_s.transpose(-1, -2), unit_f)  # [G, C, D]
        radial = unit_m * (unit_m * p).sum(dim=-1, keepdim=True)
        radial = torch.where(norm_m > NORM_EPS, radial, torch.zeros_like(radial))
        grad = tau / norm_m.clamp_min(NORM_EPS) * (p - radial)  # [G, C, D]
        return loss, (grad if per_sample else grad.reshape(c, d))

    # ----------------------------------------------------------------------------- forward
    def _check_forward_inputs(self, f_m: Tensor, z_i: Tensor, z_r: Tensor, ti: Tensor) -> None:
        if f_m.dim() != 3 or f_m.shape[-1] != self.d_model:
            raise ValueError(f"f_m: expected [B, K, {self.d_model}], got {tuple(f_m.shape)}")
        b = f_m.shape[0]
        for name, z in (("z_i", z_i), ("z_r", z_r)):
            if z.dim() != 2 or z.shape[0] != b:
                raise ValueError(f"{name}: expected [{b}, Dl], got {tuple(z.shape)}")
        if ti.shape != (b,):
            raise ValueError(f"ti: expected [{b}], got {tuple(ti.shape)}")

    def forward(self, f_m: Tensor, z_i: Tensor, z_r: Tensor, ti: Tensor) -> MemoryOutput:
        """Args:
            f_m: ``[B, K, D]`` mode features.
            z_i: ``[B, Dl]``, z_r: ``[B, Dl]`` BTP latents.
            ti: ``[B]`` Tail Index.
        """
        if not torch.jit.is_tracing():  # a trace fixes the shapes of its example inputs
            self._check_forward_inputs(f_m, z_i, z_r, ti)
        k = f_m.shape[1]

        # Cloned so that an in-place momentum_update before backward leaves this graph intact.
        memory = self.memory.to(f_m.dtype).clone()
        h = torch.cat([f_m, z_i.unsqueeze(1).expand(-1, k, -1), z_r.unsqueeze(1).expand(-1, k, -1),
                       ti[:, None, None].expand(-1, k, 1)], dim=-1)  # [B, K, D + 2 Dl + 1]
        g = torch.softmax(self.phi_m(h), dim=-1)  # [B, K, C]
        s = cosine_similarity(f_m, memory, self.tau)  # [B, K, C]
        if self.use_csm:
            lam = torch.sigmoid(self.gamma * (s.amax(dim=-1) - self.vigilance_threshold()))  # [B, K]
            b_tail = torch.softmax(self.b_tail_logits, dim=0).to(f_m.dtype)
            g_adj = lam.unsqueeze(-1) * g + (1.0 - lam.unsqueeze(-1)) * b_tail
        else:
            lam = torch.ones_like(s[..., 0])
            g_adj = g

        loss_proto, grad = self.proto_loss_and_grad(memory, f_m, g_adj, self.tau, self.per_sample)
        adapted = memory
        loss_adapted = loss_proto
        if self.use_maml and self.inner_steps > 0:
            for step in range(self.inner_steps):
                if step > 0:
                    _, grad = self.proto_loss_and_grad(adapted, f_m, g_adj, self.tau, self.per_sample)
                adapted = adapted - self.inner_lr * grad
            loss_adapted = self.proto_loss(adapted, f_m, g_adj, self.tau)

        f_v = f_m + torch.sigmoid(self.phi_v(h)) * torch.matmul(g_adj, adapted)
        return MemoryOutput(f_v=f_v, g=g, g_adj=g_adj, s=s, lam=lam, memory_adapted=adapted,
                            loss_proto=loss_proto, loss_proto_adapted=loss_adapted)
