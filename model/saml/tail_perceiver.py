"""Bayesian Tail Perceiver (paper §3.4): semantic tail metrics -> Tail Index with uncertainty.

Two Bayes-by-backprop MLPs encode the intrinsic metrics (8) and the interactive metrics (6) into
latents ``z_i`` and ``z_r``. Their fusion weights come from the paths' KL divergences,
``alpha_m = softmax_m(lambda * KL(q(theta_m) || p(theta_m)))``, and the Tail Index is
``TI = softplus(w_o^T (alpha_i z_i + alpha_r z_r) + b_o) >= 0``.

Sampling convention (export-friendly): weight noise is an *input*. A flat vector of standard
normals of length ``num_noise`` holds, path by path (intrinsic, then interactive) and layer by
layer, the row-major weight noise ``[out * in]`` followed by the bias noise ``[out]``. In eval
mode with no noise the posterior means are used; in training mode with no noise the layers draw
``torch.randn`` themselves (reparameterisation ``w = mu + softplus(rho) * eps``).

Ablation ``no_btp`` ("Model A: without BTP"): the same MLP shapes built from ordinary
``nn.Linear`` layers, fusion weights fixed at 0.5 / 0.5, KL = 0, and Monte Carlo std = 0.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Optional

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from model.config import SAMLConfig


def _gaussian_kl(mu: Tensor, rho: Tensor, prior_sigma: float) -> Tensor:
    """KL(N(mu, softplus(rho)^2) || N(0, prior_sigma^2)) summed over all elements: a float64
    scalar. The sum runs over thousands of weights and ``alpha`` is a softmax of
    ``lambda * KL`` with KL ~ 1.1e5 per path on the shipped models, so float32 sums in
    different orders moved the exported graphs' Tail Index by up to 1e-3 (on TI ~ 11) against
    eager PyTorch; in float64 every backend gets the same float32 ``alpha``."""
    var_ratio = (F.softplus(rho.double()) / prior_sigma) ** 2
    return 0.5 * (var_ratio + (mu.double() / prior_sigma) ** 2 - 1.0 - torch.log(var_ratio)).sum()


class BayesianLinear(nn.Module):
    """Linear layer with a diagonal Gaussian posterior over weights and biases.

    ``sigma = softplus(rho)``; prior ``N(0, prior_sigma^2)`` on every weight and bias.

    Args:
        in_features: input width.
        out_features: output width.
        prior_sigma: prior standard deviation.
        init_rho: initial ``rho`` of every posterior (``softplus(init_rho)`` is the initial std).
    """

    def __init__(self, in_features: int, out_features: int, prior_sigma: float = 1.0,
                 init_rho: float = -5.0) -> None:
        super().__init__()
        if prior_sigma <= 0:
            raise ValueError(f"prior_sigma must be > 0, got {prior_sigma}")
        self.in_features = in_features
        self.out_features = out_features
        self.prior_sigma = float(prior_sigma)
        self.weight_mu = nn.Parameter(torch.empty(out_features, in_features))
        self.weight_rho = nn.Parameter(torch.full((out_features, in_features), float(init_rho)))
        self.bias_mu = nn.Parameter(torch.empty(out_features))
        self.bias_rho = nn.Parameter(torch.full((out_features,), float(init_rho)))
        # Same initialisation of the means as nn.Linear.
        nn.init.kaiming_uniform_(self.weight_mu, a=math.sqrt(5))
        bound = 1.0 / math.sqrt(in_features)
        nn.init.uniform_(self.bias_mu, -bound, bound)

    @property
    def num_noise(self) -> int:
        return self.out_features * self.in_features + self.out_features

    def forward(self, x: Tensor, eps_w: Optional[Tensor] = None,
                eps_b: Optional[Tensor] = None) -> Tensor:
        """Apply the layer with weights ``mu + sigma * eps``.

        Args:
            x: ``[..., B, in]``.
            eps_w: ``[out, in]`` or ``[S, out, in]`` standard normals; None -> posterior mean in
                eval mode, fresh ``torch.randn`` in training mode.
            eps_b: ``[out]`` or ``[S, out]``; same convention as ``eps_w``.

        Returns:
            ``[..., B, out]`` (with a leading ``S`` when the noise has one).
        """
        weight = self.weight_mu
        bias = self.bias_mu
        if eps_w is None and self.training:
            eps_w = torch.randn_like(self.weight_mu)
        if eps_b is None and self.training:
            eps_b = torch.randn_like(self.bias_mu)
        if eps_w is not None:
            weight = weight + F.softplus(self.weight_rho) * eps_w
        if eps_b is not None:
            bias = bias + F.softplus(self.bias_rho) * eps_b
        return torch.matmul(x, weight.transpose(-1, -2)) + bias.unsqueeze(-2)

    def kl(self) -> Tensor:
        """Closed-form ``KL(q || p)`` over all weights and biases (scalar)."""
        return (_gaussian_kl(self.weight_mu, self.weight_rho, self.prior_sigma)
                + _gaussian_kl(self.bias_mu, self.bias_rho, self.prior_sigma))


class BayesianMLP(nn.Module):
    """``in -> hidden -> hidden -> out`` with ReLU, every layer a :class:`BayesianLinear`.

    Attributes:
        num_noise: length of the flat noise vector (all weights and biases, layer by layer).
    """

    def __init__(self, in_dim: int, hidden: int, out_dim: int, prior_sigma: float = 1.0,
                 init_rho: float = -5.0) -> None:
        super().__init__()
        dims = [in_dim, hidden, hidden, out_dim]
        self.layers = nn.ModuleList(
            BayesianLinear(a, b, prior_sigma, init_rho) for a, b in zip(dims[:-1], dims[1:]))
        self.num_noise = sum(layer.num_noise for layer in self.layers)

    def forward(self, x: Tensor, noise: Optional[Tensor] = None) -> Tensor:
        """Args: x ``[B, in]``; noise ``[num_noise]`` or ``[S, num_noise]`` or None.

        Returns: ``[B, out]`` (``[S, B, out]`` for batched noise).
        """
        if noise is not None and not torch.jit.is_tracing() and noise.shape[-1] != self.num_noise:
            raise ValueError(f"noise: last dimension must be {self.num_noise}, "
                             f"got shape {tuple(noise.shape)}")
        offset = 0
        num_layers = len(self.layers)
        for index, layer in enumerate(self.layers):
            eps_w: Optional[Tensor] = None
            eps_b: Optional[Tensor] = None
            if noise is not None:
                lead = list(noise.shape[:-1])
                n_w = layer.out_features * layer.in_features
                eps_w = noise[..., offset:offset + n_w].reshape(
                    lead + [layer.out_features, layer.in_features])
                offset += n_w
                eps_b = noise[..., offset:offset + layer.out_features]
                offset += layer.out_features
            x = layer(x, eps_w, eps_b)
            if index < num_layers - 1:
                x = torch.relu(x)
        return x

    def kl(self) -> Tensor:
        total = self.layers[0].kl()
        for layer in self.layers[1:]:
            total = total + layer.kl()
        return total


class DeterministicMLP(nn.Module):
    """The ``no_btp`` stand-in for :class:`BayesianMLP`: same shape, ordinary ``nn.Linear``."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                                 nn.ReLU(), nn.Linear(hidden, out_dim))
        self.num_noise = 0

    def forward(self, x: Tensor, noise: Optional[Tensor] = None) -> Tensor:
        """Args: x ``[B, in]``; noise ignored. Returns ``[B, out]``."""
        return self.net(x)

    def kl(self) -> Tensor:
        return self.net[0].weight.new_zeros(())


@dataclass
class TailPerceiverOutput:
    """Attributes:
        ti: ``[B]`` Tail Index, >= 0.
        z_i: ``[B, Dl]`` intrinsic latent.
        z_r: ``[B, Dl]`` interactive latent.
        alpha: ``[2]`` fusion weights (intrinsic, interactive), summing to 1.
        kl: scalar ``KL_i + KL_r`` (0 for ``no_btp``).
    """

    ti: Tensor
    z_i: Tensor
    z_r: Tensor
    alpha: Tensor
    kl: Tensor


class BayesianTailPerceiver(nn.Module):
    """Dual-path Bayesian MLPs fused by KL-guided weights into the Softplus Tail Index.

    Args:
        cfg: model configuration (``btp_*`` fields; ``ablation == "no_btp"`` -> Model A).
        n_intrinsic: number of intrinsic metrics (8).
        n_interactive: number of interactive metrics (6).

    Attributes:
        num_noise: noise length of one Monte Carlo sample, intrinsic path first (0 for no_btp).
    """

    def __init__(self, cfg: SAMLConfig, n_intrinsic: int = 8, n_interactive: int = 6) -> None:
        super().__init__()
        self.n_intrinsic = n_intrinsic
        self.n_interactive = n_interactive
        self.bayesian = cfg.ablation != "no_btp"
        self.kl_temperature = float(cfg.btp_kl_temperature)
        if self.bayesian:
            self.intrinsic_mlp: nn.Module = BayesianMLP(
                n_intrinsic, cfg.btp_hidden, cfg.btp_latent, cfg.btp_prior_sigma, cfg.btp_init_rho)
            self.interactive_mlp: nn.Module = BayesianMLP(
                n_interactive, cfg.btp_hidden, cfg.btp_latent, cfg.btp_prior_sigma,
                cfg.btp_init_rho)
        else:
            self.intrinsic_mlp = DeterministicMLP(n_intrinsic, cfg.btp_hidden, cfg.btp_latent)
            self.interactive_mlp = DeterministicMLP(n_interactive, cfg.btp_hidden, cfg.btp_latent)
        self.num_noise_intrinsic = int(self.intrinsic_mlp.num_noise)
        self.num_noise = self.num_noise_intrinsic + int(self.interactive_mlp.num_noise)
        self.head = nn.Linear(cfg.btp_latent, 1)  # w_o, b_o

    def _check_inputs(self, m_intr: Tensor, m_inter: Tensor) -> None:
        if torch.jit.is_tracing():  # shapes are fixed by the example inputs of the trace
            return
        if m_intr.dim() != 2 or m_intr.shape[1] != self.n_intrinsic:
            raise ValueError(f"m_intr: expected [B, {self.n_intrinsic}], got {tuple(m_intr.shape)}")
        if m_inter.dim() != 2 or m_inter.shape[1] != self.n_interactive:
            raise ValueError(
                f"m_inter: expected [B, {self.n_interactive}], got {tuple(m_inter.shape)}")
        if m_intr.shape[0] != m_inter.shape[0]:
            raise ValueError(f"m_intr and m_inter batch sizes differ: {m_intr.shape[0]} vs "
                             f"{m_inter.shape[0]}")

    def fusion_weights(self) -> tuple[Tensor, Tensor]:
        """Returns (alpha ``[2]``, kl scalar), in the head's dtype. Depends only on the
        posteriors, not the input: an exported (traced) graph holds ``alpha`` as a constant
        computed in float64 (``_gaussian_kl``), as eager PyTorch computes it."""
        dtype = self.head.weight.dtype
        kl_i = self.intrinsic_mlp.kl()
        kl_r = self.interactive_mlp.kl()
        if not self.bayesian:
            return torch.full((2,), 0.5, dtype=dtype, device=kl_i.device), (kl_i + kl_r).to(dtype)
        alpha = torch.softmax(self.kl_temperature * torch.stack([kl_i, kl_r]), dim=0).to(dtype)
        if torch.jit.is_tracing():  # a constant by design: it depends on no input
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", torch.jit.TracerWarning)
                alpha = torch.tensor(alpha.tolist(), dtype=dtype, device=kl_i.device)
        return alpha, (kl_i + kl_r).to(dtype)

    def _latents(self, m_intr: Tensor, m_inter: Tensor,
                 noise: Optional[Tensor]) -> tuple[Tensor, Tensor]:
        noise_i: Optional[Tensor] = None
        noise_r: Optional[Tensor] = None
        if noise is not None:
            if not torch.jit.is_tracing() and noise.shape[-1] != self.num_noise:
                raise ValueError(f"noise: last dimension must be num_noise={self.num_noise}, "
                                 f"got shape {tuple(noise.shape)}")
            noise_i = noise[..., :self.num_noise_intrinsic]
            noise_r = noise[..., self.num_noise_intrinsic:]
        return self.intrinsic_mlp(m_intr, noise_i), self.interactive_mlp(m_inter, noise_r)

    def _tail_index(self, z_i: Tensor, z_r: Tensor, alpha: Tensor) -> Tensor:
        return F.softplus(self.head(alpha[0] * z_i + alpha[1] * z_r))[..., 0]

    def forward(self, m_intr: Tensor, m_inter: Tensor,
                noise: Optional[Tensor] = None) -> TailPerceiverOutput:
        """Args:
            m_intr: ``[B, 8]`` normalised intrinsic metrics.
            m_inter: ``[B, 6]`` normalised interactive metrics.
            noise: ``[num_noise]`` standard normals, or None (posterior mean in eval,
                internal sampling in training).
        """
        self._check_inputs(m_intr, m_inter)
        if noise is not None and not torch.jit.is_tracing() and noise.dim() != 1:
            raise ValueError(f"noise: expected [num_noise], got {tuple(noise.shape)}; "
                             "use monte_carlo for [S, num_noise]")
        alpha, kl = self.fusion_weights()
        z_i, z_r = self._latents(m_intr, m_inter, noise)
        return TailPerceiverOutput(self._tail_index(z_i, z_r, alpha), z_i, z_r, alpha, kl)

    def monte_carlo(self, m_intr: Tensor, m_inter: Tensor, noise: Tensor) -> tuple[Tensor, Tensor]:
        """Tail Index mean and standard deviation over ``S`` posterior samples, vectorised.

        Args:
            m_intr: ``[B, 8]``; m_inter: ``[B, 6]``.
            noise: ``[S, num_noise]`` standard normals (zeros -> every sample is the mean net).

        Returns:
            (ti_mean ``[B]``, ti_std ``[B]``); the std is the population std over the S samples
            (0 for S = 1 and for ``no_btp``).
        """
        self._check_inputs(m_intr, m_inter)
        if not torch.jit.is_tracing() and noise.dim() != 2:
            raise ValueError(f"noise: expected [S, num_noise], got {tuple(noise.shape)}")
        alpha, _ = self.fusion_weights()
        if not self.bayesian:
            z_i, z_r = self._latents(m_intr, m_inter, None)
            ti = self._tail_index(z_i, z_r, alpha)
            return ti, torch.zeros_like(ti)
        z_i, z_r = self._latents(m_intr, m_inter, noise)  # [S, B, Dl]
        ti = self._tail_index(z_i, z_r, alpha)  # [S, B]
        # Moments shifted by the first sample: exact zeros when all samples coincide.
        shifted = ti - ti[:1]
        mean_shift = shifted.mean(dim=0)
        var = ((shifted - mean_shift) ** 2).mean(dim=0)
        positive = var > 0
        std = torch.where(positive, torch.sqrt(torch.where(positive, var, torch.ones_like(var))),
                          torch.zeros_like(var))
        return ti[0] + mean_shift, std
