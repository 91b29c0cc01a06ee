"""SAML: the composition of tail metrics, Bayesian Tail Perceiver, encoder, meta-memory and
decoder (paper section 3, figure 2).

Forward pass, per target (all in the target frame; the caller converts back to the world):

1. ``metrics = TailMetrics(hist)`` ``[B, 14]`` from the raw history in physical units, then
   ``MetricNormalizer`` (statistics fitted by :meth:`SAML.setup_from_data`).
2. ``BayesianTailPerceiver`` on the intrinsic ``[B, 8]`` / interactive ``[B, 6]`` split ->
   ``TI [B]``, latents ``z_i, z_r``, KL. Eval without noise uses the posterior means; with
   ``mc_noise [S, num_noise]`` it also returns the Monte Carlo std of TI (the reported TI stays
   the posterior-mean one, which is also what feeds the memory).
3. Encoder (``InteractionAwareEncoder``, or ``PlainGRUEncoder`` for ``no_iae``) ->
   ``F_m [B, K, D]``.
4. ``MetaMemory`` -> ``F_v`` (cognitive set + MAML-adapted prototypes), categories from the TI
   percentiles.
5. ``MultimodalDecoder(F_v, v0)`` -> Laplace ``loc, scale [B, K, Tf, 2]`` as a residual on the
   constant-velocity prior, mode ``logits, prob [B, K]``.
6. Training mode only: the prototype bank gets its TI-weighted momentum update from the detached
   mode-pooled features (after its use in this pass, so this pass's graph is unaffected).

Everything in the inference path is plain tensor ops with no data-dependent Python control flow
and no random ops in eval, so :meth:`SAML.forward_tensors` traces to TorchScript and exports to
ONNX.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Optional

import torch
from torch import Tensor, nn

from model.config import SAMLConfig
from model.lane_sharing import gather_shared_shapes
from model.saml.decoder import ModeDecoding, MultimodalDecoder, recent_acceleration
from model.saml.encoder import InteractionAwareEncoder, PlainGRUEncoder
from model.saml.meta_memory import MemoryOutput, MetaMemory
from model.saml.tail_metrics import NUM_INTRINSIC, MetricNormalizer, TailMetrics
from model.saml.tail_perceiver import BayesianTailPerceiver
from model.scene import Batch


@dataclass
class SAMLOutput:
    """Everything one forward pass produces (target frame, metres).

    Attributes:
        loc: ``[B, K, Tf, 2]`` Laplace locations (without gradient in eager training with the
            decoder's ``best_mode_decoding`` lever).
        scale: ``[B, K, Tf, 2]`` Laplace scales (> 0); with that lever, ``ModeDecoding``, which
            computes the best mode's locations and scales with gradient on demand.
        logits: ``[B, K]`` mode logits.
        prob: ``[B, K]`` mode probabilities (softmax of ``logits``).
        ti: ``[B]`` Tail Index (posterior mean in eval, one posterior sample in training).
        ti_std: ``[B]`` Monte Carlo std of TI, or None when no ``mc_noise`` was given.
        metrics: ``[B, 14]`` raw semantic metrics (physical units), ``METRIC_NAMES`` order.
        metrics_normalized: ``[B, 14]`` the BTP's input.
        category: ``[B]`` long tail category, 0 (most common) .. C-1 (tail).
        kl: scalar ``KL_i + KL_r`` of the BTP posteriors (0 for ``no_btp``).
        alpha: ``[2]`` BTP fusion weights (intrinsic, interactive).
        memory: the meta-memory's outputs (``g``, ``g_adj``, ``s``, ``lam``, ``M'``, ``L_proto``).
        f_m: ``[B, K, D]`` encoder mode features.
        pooled_feature: ``[B, D]`` mean over modes of ``F_m`` (for ``L_sep`` and the momentum
            update).
        memory_bank: ``[C, D]`` the prototype bank ``M`` before adaptation and before this
            pass's momentum update (a copy).
        tau: the cosine-similarity temperature ``cfg.csm_tau``.
    """

    loc: Tensor
    scale: "Tensor | ModeDecoding"
    logits: Tensor
    prob: Tensor
    ti: Tensor
    ti_std: Optional[Tensor]
    metrics: Tensor
    metrics_normalized: Tensor
    category: Tensor
    kl: Tensor
    alpha: Tensor
    memory: Optional[MemoryOutput]
    f_m: Tensor
    pooled_feature: Tensor
    memory_bank: Tensor
    tau: float


class SAML(nn.Module):
    """Semantic-Aware Meta-Learning motion forecaster.

    ``cfg.ablation`` selects the paper's Table 5 variants: ``no_btp`` (Model A, deterministic
    perceiver), ``no_iae`` (Model B, plain GRU encoder), ``no_csm`` (Model C, no cognitive set),
    ``no_maml`` (Model D, no inner step).

    The metric normaliser and the memory bank are fitted from data: call
    :meth:`setup_from_data` (or load a checkpoint's ``state_dict``) before the first forward;
    an unfitted normaliser raises a ``RuntimeError`` saying so.
    """

    def __init__(self, cfg: SAMLConfig) -> None:
        super().__init__()
        self.cfg = cfg
        profile = cfg.profile_obj
        self.tail_metrics = TailMetrics(cfg, profile.dt)
        self.normalizer = MetricNormalizer()
        self.perceiver = BayesianTailPerceiver(cfg)
        if cfg.ablation == "no_iae":
            self.encoder: nn.Module = PlainGRUEncoder(cfg)
        else:
            self.encoder = InteractionAwareEncoder(cfg)
        self.memory = MetaMemory(cfg)
        self.decoder = MultimodalDecoder(cfg)

    # ------------------------------------------------------------------------------ helpers
    @property
    def num_noise(self) -> int:
        """Length of one Monte Carlo noise row for ``mc_noise [S, num_noise]``."""
        return int(self.perceiver.num_noise)

    def sample_mc_noise(self, samples: Optional[int] = None,
                        generator: Optional[torch.Generator] = None) -> Tensor:
        """``[S, num_noise]`` standard normals (``S = cfg.btp_mc_samples`` by default) on the
        model's device, for ``mc_noise``."""
        s = self.cfg.btp_mc_samples if samples is None else samples
        device = next(self.parameters()).device
        return torch.randn(s, self.num_noise, generator=generator).to(device)

    def parameter_count(self) -> int:
        """Number of trainable scalars."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    def lane_shapes(self, lanes: Tensor, lane_mask: Tensor) -> Tensor:
        """``lanes [B, L, P, 2]``, ``lane_mask [B, L, P]`` -> frame-invariant lane shape features
        ``[B, L, D]`` (the lane GRU), reusable as ``lane_cache`` for any target: a static map is
        encoded once. The points may be given in any frame (the map's, centred for precision)."""
        return self.encoder.lane_shapes(lanes, lane_mask)

    def shared_lane_shapes(self, batch: Batch) -> Tensor:
        """Lane shape features ``[B, L, D]`` from the batch's distinct segments
        (``batch.lane_shape_points``), each encoded once and gathered to every slot."""
        points, mask = batch.lane_shape_points, batch.lane_shape_mask
        if points.shape[0] == 0:
            shapes = points.new_zeros(0, self.cfg.d_model)
        else:
            shapes = self.lane_shapes(points[None], mask[None])[0]
        return gather_shared_shapes(shapes, batch.lane_shape_index)

    def encode_lanes(self, lanes: Tensor, lane_mask: Tensor,
                     shapes: Optional[Tensor] = None) -> tuple[Tensor, Tensor]:
        """Target-frame ``lanes``/``lane_mask`` (+ optional cached ``shapes``) -> (``F_l [B, L, D]``,
        ``lane_valid [B, L]``)."""
        return self.encoder.encode_lanes(lanes, lane_mask, shapes)

    # ------------------------------------------------------------------------------ forward
    def forward(self, batch: Batch, lane_cache: Optional[Tensor] = None,
                mc_noise: Optional[Tensor] = None) -> SAMLOutput:
        """Forecast every row of ``batch``. ``lane_cache [B, L, D]`` from :meth:`lane_shapes` (of
        the same segments as ``batch.lanes``) skips the lane GRU; ``batch.tail_metrics`` (computed
        ahead, e.g. by the trainer) skips the tail metrics; ``mc_noise [S, num_noise]``
        adds the TI's Monte Carlo std. A batch with shared lane segments
        (``model.lane_sharing``) has each distinct segment's shape encoded once."""
        if lane_cache is None and batch.has_shared_lanes:
            lane_cache = self.shared_lane_shapes(batch)
        lane_feat, lane_valid = self.encode_lanes(batch.lanes, batch.lane_mask, lane_cache)
        return self._forward(batch.hist, batch.hist_mask, batch.agent_type, batch.agent_size,
                             lane_feat, lane_valid, mc_noise, batch.tail_metrics)

    def forward_tensors(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor,
                        agent_size: Tensor, lanes: Tensor, lane_mask: Tensor,
                        mc_noise: Optional[Tensor] = None) -> tuple[Tensor, ...]:
        """Tensor-only entry point for export. Inputs as the ``Batch`` fields of the same names.

        Returns:
            (loc ``[B, K, Tf, 2]``, scale ``[B, K, Tf, 2]``, prob ``[B, K]``, ti ``[B]``,
            ti_std ``[B]`` (zeros without ``mc_noise``), metrics ``[B, 14]`` raw,
            category ``[B]`` long).
        """
        return self.forward_tensors_cached(hist, hist_mask, agent_type, agent_size, lanes,
                                           lane_mask, self.lane_shapes(lanes, lane_mask), mc_noise)

    def forward_tensors_cached(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor,
                               agent_size: Tensor, lanes: Tensor, lane_mask: Tensor,
                               lane_shapes: Tensor, mc_noise: Optional[Tensor] = None) -> tuple[Tensor, ...]:
        """:meth:`forward_tensors` with the lane shapes ``[B, L, D]`` already computed by
        :meth:`lane_shapes` (the lanes' target-frame points still give their poses)."""
        lane_feat, lane_valid = self.encode_lanes(lanes, lane_mask, lane_shapes)
        out = self._forward(hist, hist_mask, agent_type, agent_size, lane_feat, lane_valid,
                            mc_noise)
        ti_std = out.ti_std if out.ti_std is not None else torch.zeros_like(out.ti)
        return out.loc, out.scale, out.prob, out.ti, ti_std, out.metrics, out.category

    def _forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor, agent_size: Tensor,
                 lane_feat: Tensor, lane_valid: Tensor, mc_noise: Optional[Tensor],
                 metrics: Optional[Tensor] = None) -> SAMLOutput:
        if metrics is None:
            # The metrics depend on the inputs only (no parameters): skip their backward graph
            # unless a caller differentiates with respect to the history itself.
            with torch.set_grad_enabled(torch.is_grad_enabled() and hist.requires_grad):
                metrics = self.tail_metrics(hist, hist_mask, agent_type, agent_size)
        metrics_norm = self.normalizer(metrics)
        m_intr, m_inter = metrics_norm[:, :NUM_INTRINSIC], metrics_norm[:, NUM_INTRINSIC:]
        btp = self.perceiver(m_intr, m_inter)
        ti_std: Optional[Tensor] = None
        if mc_noise is not None:
            _, ti_std = self.perceiver.monte_carlo(m_intr, m_inter, mc_noise)

        f_m, _ = self.encoder(hist, hist_mask, agent_type, agent_size, lane_feat, lane_valid)
        memory_bank = self.memory.memory.to(f_m.dtype).clone()
        mem = self.memory(f_m, btp.z_i, btp.z_r, btp.ti)
        category = self.memory.categories(btp.ti)
        v0 = hist[:, 0, -1, 2:4]
        a0 = recent_acceleration(hist, hist_mask, self.decoder.dt)
        loc, scale, logits, prob = self.decoder(mem.f_v, v0, a0)
        pooled = f_m.mean(dim=1)
        if self.training:
            self.memory.momentum_update(pooled.detach(), btp.ti.detach())
            self.memory.track_vigilance(mem.s)
        return SAMLOutput(
            loc=loc, scale=scale, logits=logits, prob=prob, ti=btp.ti, ti_std=ti_std,
            metrics=metrics, metrics_normalized=metrics_norm, category=category, kl=btp.kl,
            alpha=btp.alpha, memory=mem, f_m=f_m, pooled_feature=pooled,
            memory_bank=memory_bank, tau=self.memory.tau,
        )

    # ------------------------------------------------------------------------------ setup
    def tail_index(self, metrics: Tensor) -> Tensor:
        """``[N]`` TI of raw tail metrics ``[N, 14]`` (normalised, then the perceiver; in eval
        mode its posterior mean, as served)."""
        norm = self.normalizer(metrics)
        return self.perceiver(norm[:, :NUM_INTRINSIC], norm[:, NUM_INTRINSIC:]).ti

    @torch.no_grad()
    def setup_from_data(self, batches: Iterable[Batch], max_batches: Optional[int] = None) -> int:
        """Fit the metric normaliser and initialise the memory bank from training data.

        One pass over ``batches`` (each a ``Batch``; moved to the model's device) collects the
        raw metrics ``[N, 14]`` and the mode-pooled encoder features ``[N, D]`` (the encoder
        does not depend on the metrics). The normaliser is fitted on the metrics, the TI of
        every sample is computed with the posterior-mean BTP, and ``MetaMemory.initialise``
        sets the TI percentiles and class-mean prototypes. Returns N.
        """
        was_training = self.training
        self.eval()
        device = next(self.parameters()).device
        metrics, pooled = [], []
        for i, batch in enumerate(batches):
            if max_batches is not None and i >= max_batches:
                break
            b = batch.to(device)
            metrics.append(self.tail_metrics(b.hist, b.hist_mask, b.agent_type, b.agent_size))
            lane_feat, lane_valid = self.encode_lanes(b.lanes, b.lane_mask)
            f_m, _ = self.encoder(b.hist, b.hist_mask, b.agent_type, b.agent_size, lane_feat,
                                  lane_valid)
            pooled.append(f_m.mean(dim=1))
        if not metrics:
            raise ValueError("SAML.setup_from_data: no batches given")
        all_metrics = torch.cat(metrics)
        self.normalizer.fit(all_metrics)
        self.memory.initialise(torch.cat(pooled), self.tail_index(all_metrics))
        self.train(was_training)
        return int(all_metrics.shape[0])
