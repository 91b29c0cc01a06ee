"""SAML training objective (appendix D), every term returned separately for logging.

``total = task + lambda1 * L_ti + lambda2 * L_meta + kl`` with

* ``task = reg + lambda_cls * cls`` (winner-take-all on the mode with the smallest masked ADE;
  ``reg`` per ``cfg.reg_loss``: Laplace NLL, squared error, or squared error for the locations
  plus the Laplace NLL of the scales at the detached locations; plus
  ``cfg.mean_mode_weight`` times the squared error of mode 0 on every window (0 by default);
  ``cls`` is the cross-entropy against that mode, or against ``softmax(-ADE / T)`` when
  ``cfg.cls_target == "soft"``, plus ``cfg.cls_expected_ade * sum_k p_k ADE_k`` (0 by default,
  the paper's objective));
* ``L_ti``: 1-Wasserstein distance between the sorted Tail Indices and the sorted (detached)
  best-mode ADEs of the batch;
* ``L_meta = w_sep * L_sep + w_maml * L_maml``;
* ``kl``: the Tail Perceiver's ``KL(q || p)`` scaled by ``1 / num_train`` (the per-sample share
  of the Bayes-by-backprop ELBO; ``cfg.kl_num_train`` replaces ``num_train`` when set), or by
  ``KL_WEIGHT_WITHOUT_NUM_TRAIN`` when the training-set size is not given.

All per-step quantities are averaged over the valid future steps of a sample (``fut_mask``) and
then over the batch, so every sample weighs the same whatever its horizon.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional

import torch
import torch.nn.functional as F
from torch import Tensor

from model.config import SAMLConfig
from model.saml.meta_memory import cosine_similarity
from model.saml.decoder import select_modes

if TYPE_CHECKING:
    from model.saml.saml import SAMLOutput

KL_WEIGHT_WITHOUT_NUM_TRAIN = 1e-6


@dataclass
class LossTerms:
    """Scalars (unweighted terms, so each can be logged on its own scale) and per-sample WTA info.

    Attributes:
        total: ``task + lambda1 * ti + lambda2 * meta + kl`` (the one to back-propagate).
        task: ``reg + lambda_cls * cls``.
        reg: regression loss of the best mode (per ``cfg.reg_loss``).
        cls: ``-log p_{k*}`` (hard target) or ``-sum_k q_k log p_k`` with
            ``q = softmax(-ADE / T)`` (soft target), batch mean (unweighted).
        ti: Tail-Index rank loss ``L_ti``.
        meta: ``w_sep * sep + w_maml * maml``.
        sep: feature-separation loss ``L_sep``.
        maml: ``L_maml`` = ``L_proto`` evaluated with the adapted memory ``M'``.
        kl: the weighted KL term added to ``total``.
        best_mode: ``[B]`` long, ``k*`` per sample.
        ade: ``[B]`` ADE of the best mode (detached).
    """

    total: Tensor
    task: Tensor
    reg: Tensor
    cls: Tensor
    ti: Tensor
    meta: Tensor
    sep: Tensor
    maml: Tensor
    kl: Tensor
    best_mode: Tensor
    ade: Tensor

    def as_floats(self) -> dict[str, float]:
        """The scalar terms as Python floats, for loggers."""
        names = ("total", "task", "reg", "cls", "ti", "meta", "sep", "maml", "kl")
        return {name: float(getattr(self, name).detach()) for name in names}


def masked_mode_ade(loc: Tensor, fut: Tensor, mask: Tensor) -> Tensor:
    """ADE of every mode over the valid steps.

    Args: loc ``[B, K, Tf, 2]``; fut ``[B, Tf, 2]``; mask ``[B, Tf]`` float (1 = valid).

    Returns: ``[B, K]``.
    """
    displacement = torch.linalg.vector_norm(loc - fut.unsqueeze(1), dim=-1)  # [B, K, Tf]
    return (displacement * mask.unsqueeze(1)).sum(-1) / mask.sum(-1, keepdim=True)


def laplace_nll(loc: Tensor, scale: Tensor, fut: Tensor, mask: Tensor) -> Tensor:
    """Per-sample Laplace negative log-likelihood, summed over x and y, averaged over valid steps:
    ``mean_t [ sum_{x,y} log(2 b) + |y - mu| / b ]``.

    Args: loc, scale ``[B, Tf, 2]`` (one mode); fut ``[B, Tf, 2]``; mask ``[B, Tf]``.

    Returns: ``[B]``.
    """
    per_step = (torch.log(2.0 * scale) + (fut - loc).abs() / scale).sum(-1)  # [B, Tf]
    return (per_step * mask).sum(-1) / mask.sum(-1)


def squared_error(loc: Tensor, fut: Tensor, mask: Tensor) -> Tensor:
    """Per-sample mean over valid steps of the squared displacement ``|y - mu|^2``.

    Args: loc ``[B, Tf, 2]`` (one mode); fut ``[B, Tf, 2]``; mask ``[B, Tf]``. Returns ``[B]``.
    """
    per_step = ((fut - loc) ** 2).sum(-1)
    return (per_step * mask).sum(-1) / mask.sum(-1)


def mode_classification_loss(logits: Tensor, mode_ade: Tensor, best_mode: Tensor,
                             cfg: SAMLConfig) -> Tensor:
    """Cross-entropy of the mode logits ``[B, K]`` against the hard best mode ``[B]`` or the
    soft target ``softmax(-mode_ade / cfg.cls_temperature)`` (``mode_ade [B, K]``, detached),
    plus ``cfg.cls_expected_ade`` times the expected ADE under the predicted probabilities.
    Returns the batch mean."""
    log_p = torch.log_softmax(logits, dim=-1)
    if cfg.cls_target == "soft":
        target = torch.softmax(-mode_ade.detach() / cfg.cls_temperature, dim=-1)
        loss = -(target * log_p).sum(-1).mean()
    else:
        loss = -log_p.gather(1, best_mode[:, None]).squeeze(1).mean()
    if cfg.cls_expected_ade:
        loss = loss + cfg.cls_expected_ade * expected_mode_ade(log_p, mode_ade)
    return loss


def expected_mode_ade(log_p: Tensor, mode_ade: Tensor) -> Tensor:
    """``mean_b sum_k p_bk ADE_bk`` with ``p = exp(log_p)`` ``[B, K]`` and the ADEs detached: the
    most likely mode's expected error, smoothed, so its gradient moves only the probabilities."""
    return (log_p.exp() * mode_ade.detach()).sum(-1).mean()


def tail_index_rank_loss(ti: Tensor, ade: Tensor) -> Tensor:
    """``L_ti = (1/B) sum_i |sort(TI)_i - sort(ADE)_i|``; ``ade`` is detached here.

    Args: ti ``[B]``; ade ``[B]``. Returns a scalar.
    """
    return (torch.sort(ti).values - torch.sort(ade.detach()).values).abs().mean()


def separation_loss(pooled: Tensor, memory_bank: Tensor, category: Tensor, tau: float,
                    margin: float) -> Tensor:
    """``L_sep``: cross-entropy of the tau-scaled cosine similarities of each sample's
    mode-pooled feature to the prototypes, against the sample's Tail-Index category, with an
    additive cosine margin on the true class (CosFace): logits ``tau * (cos_c - margin [c = y])``.

    It pulls a sample towards its own category's prototype and away from the others; the
    prototypes are buffers, so the gradient reaches the features only. ``margin = 0`` gives the
    plain cross-entropy.

    Args: pooled ``[B, D]``; memory_bank ``[C, D]``; category ``[B]`` long. Returns a scalar.
    """
    logits = cosine_similarity(pooled, memory_bank.to(pooled.dtype), tau)  # [B, C]
    one_hot = F.one_hot(category, memory_bank.shape[0]).to(logits.dtype)
    return F.cross_entropy(logits - tau * margin * one_hot, category)


def _check_targets(out: "SAMLOutput", fut: Tensor, fut_mask: Tensor) -> Tensor:
    """Validates shapes and returns the mask as a float tensor ``[B, Tf]``."""
    b, k, tf, _ = out.loc.shape
    if fut.shape != (b, tf, 2):
        raise ValueError(f"fut: expected [{b}, {tf}, 2] to match loc {tuple(out.loc.shape)}, "
                         f"got {tuple(fut.shape)}")
    if fut_mask.shape != (b, tf):
        raise ValueError(f"fut_mask: expected [{b}, {tf}], got {tuple(fut_mask.shape)}")
    if out.scale.shape != out.loc.shape:
        raise ValueError(f"scale: expected {tuple(out.loc.shape)}, got {tuple(out.scale.shape)}")
    if out.logits.shape != (b, k):
        raise ValueError(f"logits: expected [{b}, {k}], got {tuple(out.logits.shape)}")
    if out.ti.shape != (b,):
        raise ValueError(f"ti: expected [{b}], got {tuple(out.ti.shape)}")
    mask = fut_mask.to(out.loc.dtype)
    empty = (mask.sum(-1) <= 0).nonzero().flatten()
    if empty.numel() > 0:
        raise ValueError(f"fut_mask: sample(s) {empty.tolist()[:10]} have no valid future step")
    bad = (~torch.isfinite(fut).all(-1) & (mask > 0)).nonzero()
    if bad.numel() > 0:
        raise ValueError(f"fut: non-finite value at valid (sample, step) {bad[0].tolist()}")
    return mask


def saml_loss(out: "SAMLOutput", fut: Tensor, fut_mask: Tensor, cfg: SAMLConfig,
              num_train: Optional[int] = None) -> LossTerms:
    """The full SAML loss.

    Args:
        out: the model's output (uses ``loc, scale, logits, ti, category, kl, memory,
            pooled_feature, memory_bank, tau``).
        fut: ``[B, Tf, 2]`` ground-truth future in the target frame (values at masked steps are
            ignored, NaN allowed there).
        fut_mask: ``[B, Tf]`` bool or float, 1 = valid step; every sample needs one valid step.
        cfg: ``reg_loss, lambda_cls, lambda1, lambda2, w_sep, w_maml, sep_margin``.
        num_train: training-set size for the ELBO's KL weight ``1 / num_train``.

    Returns:
        :class:`LossTerms`. Without a memory (``out.memory is None``) ``sep`` and ``maml`` are 0.
    """
    if num_train is not None and num_train <= 0:
        raise ValueError(f"num_train must be a positive integer, got {num_train}")
    mask = _check_targets(out, fut, fut_mask)
    fut = torch.where(mask.unsqueeze(-1) > 0, fut, torch.zeros_like(fut))

    mode_ade = masked_mode_ade(out.loc, fut, mask)  # [B, K]
    best_mode = mode_ade.argmin(dim=-1)  # [B]
    rows = torch.arange(best_mode.shape[0], device=best_mode.device)
    best_loc, best_scale = select_modes(out.loc, out.scale, rows, best_mode)  # [B, Tf, 2] each
    if cfg.reg_loss == "laplace_nll":
        reg = laplace_nll(best_loc, best_scale, fut, mask).mean()
    elif cfg.reg_loss == "mse_laplace":
        reg = (squared_error(best_loc, fut, mask)
               + laplace_nll(best_loc.detach(), best_scale, fut, mask)).mean()
    else:
        reg = squared_error(best_loc, fut, mask).mean()
    if cfg.mean_mode_weight:
        mean_loc, _ = select_modes(out.loc, out.scale, rows, torch.zeros_like(best_mode))
        reg = reg + cfg.mean_mode_weight * squared_error(mean_loc, fut, mask).mean()
    cls = mode_classification_loss(out.logits, mode_ade, best_mode, cfg)
    task = reg + cfg.lambda_cls * cls

    ade = mode_ade[rows, best_mode].detach()
    ti_loss = tail_index_rank_loss(out.ti, ade)

    zero = reg.new_zeros(())
    if out.memory is None:
        sep, maml = zero, zero
    else:
        sep = separation_loss(out.pooled_feature, out.memory_bank, out.category, out.tau,
                              cfg.sep_margin)
        maml = out.memory.loss_proto_adapted
    meta = cfg.w_sep * sep + cfg.w_maml * maml

    num_train = cfg.kl_num_train or num_train
    kl_weight = KL_WEIGHT_WITHOUT_NUM_TRAIN if num_train is None else 1.0 / num_train
    kl = out.kl * kl_weight

    total = task + cfg.lambda1 * ti_loss + cfg.lambda2 * meta + kl
    return LossTerms(total=total, task=task, reg=reg, cls=cls, ti=ti_loss, meta=meta, sep=sep,
                     maml=maml, kl=kl, best_mode=best_mode, ade=ade)
