"""Masked multi-head attention written with plain tensor ops, and the residual blocks built on it.

Why not ``nn.MultiheadAttention``: its eval fast path exports an op ONNX lacks, and a query
whose keys are all masked gets NaN. Here a masked logit is replaced (``torch.where``) by a large
negative constant, the softmax weights are multiplied by the key mask, and a query row with no
valid key returns exact zeros. A masked key therefore has exactly zero influence on the output,
whatever its value.

Query, key and value are separate inputs so that the callers can write the paper's forms
(appendix B), e.g. ``A_self(G_a + P_a) = softmax(G_a (G_a + P_a)^T / sqrt(d_k)) G_a`` is
``attn(query=G_a, key=G_a + P_a, value=G_a)``.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

MASKED_LOGIT = -1.0e9  # finite, so rows with no valid key stay NaN-free before the re-masking


def as_float_mask(mask: Tensor) -> Tensor:
    """Bool or float mask -> float mask of the same shape (1 = valid)."""
    return mask.to(torch.float32) if mask.dtype == torch.bool else mask


def any_valid(mask: Tensor, dim: int) -> Tensor:
    """Float 1/0: is any entry of ``mask`` valid along ``dim`` (0 for an empty axis)."""
    return (as_float_mask(mask).sum(dim) > 0).to(torch.float32)


class MaskedMultiHeadAttention(nn.Module):
    """Scaled dot-product attention over ``num_heads`` heads with a key-validity mask.

    Shapes: query ``[B, Nq, D]``, key and value ``[B, Nk, D]``, key_mask ``[B, Nk]``
    (bool or float, 1 = valid) -> ``[B, Nq, D]``.
    """

    def __init__(self, d_model: int, num_heads: int, dropout: float = 0.0) -> None:
        super().__init__()
        if d_model % num_heads != 0:
            raise ValueError(f"d_model={d_model} is not divisible by num_heads={num_heads}")
        self.d_model = d_model
        self.num_heads = num_heads
        self.head_dim = d_model // num_heads
        self.q_proj = nn.Linear(d_model, d_model)
        self.k_proj = nn.Linear(d_model, d_model)
        self.v_proj = nn.Linear(d_model, d_model)
        self.out_proj = nn.Linear(d_model, d_model)
        self.dropout = nn.Dropout(dropout)
        # head_mask[h, d] = 1 where feature d belongs to head h: masking the query per head
        # gives every head's logits from one broadcast matmul with no head reshapes (each
        # dynamic-shape reshape costs the exported graph ~8 shape nodes; at batch 1 the CPU
        # time of this graph is mostly per-node overhead).
        head_of_feature = torch.arange(d_model) // self.head_dim
        self.register_buffer("head_mask", (head_of_feature[None, :] == torch.arange(num_heads)[:, None])
                             .to(torch.float32)[:, None, :], persistent=False)  # [H, 1, D]

    def forward(self, query: Tensor, key: Tensor, value: Tensor, key_mask: Tensor) -> Tensor:
        mask = as_float_mask(key_mask)[:, None, None, :]  # [B, 1, 1, Nk]
        head_mask = self.head_mask.to(query.dtype)
        q = self.q_proj(query)[:, None] * (head_mask / math.sqrt(self.head_dim))  # [B, H, Nq, D]
        k = self.k_proj(key)[:, None]  # [B, 1, Nk, D]
        v = self.v_proj(value)[:, None]  # [B, 1, Nk, D]
        logits = q @ k.transpose(-1, -2)  # [B, H, Nq, Nk]
        logits = torch.where(mask > 0.5, logits, MASKED_LOGIT)
        weights = torch.softmax(logits, dim=-1) * mask
        weights = self.dropout(weights)
        out = ((weights @ v) * head_mask).sum(1)  # [B, Nq, D]: head h's weights on its features
        has_key = any_valid(key_mask, dim=-1)[:, None, None]  # [B, 1, 1]
        return self.out_proj(out) * has_key


class FeedForward(nn.Module):
    """Position-wise MLP ``D -> hidden -> D`` with ReLU. ``[..., D] -> [..., D]``."""

    def __init__(self, d_model: int, hidden: int, dropout: float = 0.0) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(d_model, hidden), nn.ReLU(), nn.Dropout(dropout), nn.Linear(hidden, d_model)
        )

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)


class AttentionBlock(nn.Module):
    """Post-norm residual block: ``x = LN(query + attn(query, key, value))``, then
    ``x = LN(x + FFN(x))``.

    The residual keeps the query's information when every key is masked (the attention then
    contributes exact zeros), which is what the no-neighbour and no-lane cases need.

    Shapes: query ``[B, Nq, D]``, key and value ``[B, Nk, D]``, key_mask ``[B, Nk]`` ->
    ``[B, Nq, D]``.
    """

    def __init__(self, d_model: int, num_heads: int, dropout: float = 0.0) -> None:
        super().__init__()
        self.attn = MaskedMultiHeadAttention(d_model, num_heads, dropout)
        self.norm1 = nn.LayerNorm(d_model)
        self.ffn = FeedForward(d_model, 2 * d_model, dropout)
        self.norm2 = nn.LayerNorm(d_model)
        self.dropout = nn.Dropout(dropout)

    def forward(self, query: Tensor, key: Tensor, value: Tensor, key_mask: Tensor) -> Tensor:
        x = self.norm1(query + self.dropout(self.attn(query, key, value, key_mask)))
        return self.norm2(x + self.dropout(self.ffn(x)))
