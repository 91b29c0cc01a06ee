"""Interaction-Aware Encoder (paper section 3.4, appendix B) and the plain-GRU ablation.

``InteractionAwareEncoder``:

1. Every agent step is embedded from its 6 target-frame features (scaled to O(1), zeroed where
   padded) and a validity flag; agent type and size embeddings are added per agent.
2. Target: GRU over its history, then a temporal Transformer (``cfg.temporal_layers`` x
   ``cfg.temporal_heads``, masked by the history mask) -> ``F_t`` read at the current frame.
   Neighbours: a separate GRU -> ``F_n`` read at each neighbour's last observed step.
   Lanes: a GRU over each segment's points in the segment's own frame (xy, unit direction to
   the next point, validity) read at the last valid point -> shape features, plus ``P_l`` from
   the segment's pose relative to the target -> ``F_l``. The shape part is frame-invariant, so
   a static map is encoded once (``lane_shapes``) and reused for every target.
3. Agent graph ``G_a = [F_t, F_n]``; ``G'_a = A_self(G_a + P_a)`` (query ``G_a``, key
   ``G_a + P_a``, value ``G_a``) masked by agent validity; ``F'_t`` = masked mean of ``G'_a``.
4. ``F_a = A_cross(Q + F'_t, G'_a + P'_a, G'_a)`` with ``K`` learnable mode queries ``Q``;
   ``F_m = A_cross(F_a, F_l + P_l, F_l)``.

Positional encodings: neighbours are a *set* (the model must not depend on their order), so
``P_a`` is a learned role embedding (target vs neighbour) plus a linear map of the agent's last
observed position, ``P'_a`` a second role embedding, and ``P_l`` an MLP of the lane's pose
(anchor, centroid, direction; folded into ``F_l``, see ``encode_lanes``). The temporal Transformer gets a learned
per-step time embedding (``T <= profile.history_steps``, aligned to the current frame). Every
attention sits in a residual + LayerNorm block, so empty neighbour or lane sets leave the query
features intact.

GRUs start from an explicit zero state sized from the input (dynamic batch in export) and run
over zeroed padded steps with the validity flag as an input (no ``pack_padded_sequence``); the
output is read at the last valid step with a gather, so anything after it has no influence.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from model.config import SAMLConfig
from model.saml.attention import (
    AttentionBlock, FeedForward, MaskedMultiHeadAttention, any_valid, as_float_mask,
)

POSITION_SCALE = 10.0  # metres per unit of network input
VELOCITY_SCALE = 10.0  # m/s per unit of network input
SIZE_SCALE = 5.0  # metres per unit of agent length / width
DIRECTION_EPS = 1e-6  # keeps the unit-direction gradient finite for coincident points


def scale_agent_features(hist: Tensor, hist_mask: Tensor) -> Tensor:
    """``[..., T, 6]`` target-frame states + ``[..., T]`` mask -> ``[..., T, 7]`` network input:
    (x, y) / POSITION_SCALE, (vx, vy) / VELOCITY_SCALE, cos h, sin h, validity; zeros where
    padded."""
    m = as_float_mask(hist_mask)[..., None]
    scale = hist.new_tensor(
        [POSITION_SCALE, POSITION_SCALE, VELOCITY_SCALE, VELOCITY_SCALE, 1.0, 1.0])
    return torch.cat([hist / scale * m, m], dim=-1)


def lane_point_features(lanes: Tensor, lane_mask: Tensor) -> Tensor:
    """``[B, L, P, 2]`` lane points + ``[B, L, P]`` mask -> ``[B, L, P, 5]``: xy / POSITION_SCALE,
    unit direction to the next point (zero at the last valid point), validity."""
    m = as_float_mask(lane_mask)
    delta = lanes[:, :, 1:] - lanes[:, :, :-1]  # [B, L, P-1, 2]
    pair_valid = (m[:, :, 1:] * m[:, :, :-1])[..., None]
    direction = delta / torch.sqrt((delta * delta).sum(-1, keepdim=True) + DIRECTION_EPS)
    direction = torch.cat([direction * pair_valid, torch.zeros_like(lanes[:, :, :1])], dim=2)
    return torch.cat([lanes / POSITION_SCALE * m[..., None], direction, m[..., None]], dim=-1)


LANE_POSE_DIM = 6  # anchor xy, centroid xy (both / POSITION_SCALE), cos and sin of the direction


def lane_local_frame(lanes: Tensor, lane_mask: Tensor) -> tuple[Tensor, Tensor]:
    """Each segment in its own frame, and its pose in the given frame.

    The segment frame has its origin at the first point (segments are packed from index 0) and
    its x axis from the first to the last valid point (``(1, 0)`` for a single point).

    Args:
        lanes: ``[B, L, P, 2]`` points; lane_mask ``[B, L, P]``.
    Returns:
        local ``[B, L, P, 2]`` points in the segment frame (zeros where padded) and
        pose ``[B, L, LANE_POSE_DIM]`` = (anchor xy, centroid xy) / POSITION_SCALE, cos, sin.
    """
    m = as_float_mask(lane_mask)
    anchor = lanes[:, :, 0]  # [B, L, 2]
    last = last_valid(lanes, lane_mask)  # [B, L, 2]
    d = last - anchor
    norm = torch.sqrt((d * d).sum(-1, keepdim=True) + DIRECTION_EPS)
    degenerate = (norm < 1e-2).to(lanes.dtype)
    u = d / norm * (1 - degenerate) + torch.cat([torch.ones_like(norm), torch.zeros_like(norm)], -1) * degenerate
    cos, sin = u[..., 0:1], u[..., 1:2]
    rel = lanes - anchor[:, :, None]
    local = torch.stack([cos * rel[..., 0] + sin * rel[..., 1], -sin * rel[..., 0] + cos * rel[..., 1]], -1)
    centroid = masked_mean(lanes, lane_mask, dim=2)
    pose = torch.cat([anchor / POSITION_SCALE, centroid / POSITION_SCALE, cos, sin], -1)
    return local * m[..., None], pose * any_valid(lane_mask, dim=-1)[..., None]


def last_valid(x: Tensor, mask: Tensor) -> Tensor:
    """``x [..., T, H]`` at each row's last valid step of ``mask [..., T]`` -> ``[..., H]``;
    zeros for a row with no valid step (those rows are masked wherever they are used).

    A one-hot product rather than an index gather: the exported graph then has no index
    arithmetic on dynamic shapes (at batch 1 its CPU time is mostly per-node overhead), and the
    selected value is exact (``x`` is finite: padded entries are zeros).
    """
    m = as_float_mask(mask)
    later = m.sum(-1, keepdim=True) - m.cumsum(-1)  # valid steps after t
    one_hot = m * (later < 0.5).to(m.dtype)
    return (x * one_hot[..., None]).sum(-2)


def masked_mean(x: Tensor, mask: Tensor, dim: int) -> Tensor:
    """Mean of ``x`` over ``dim`` where ``mask`` (shape of ``x`` without the last axis) is valid;
    zero where nothing is valid."""
    m = as_float_mask(mask)[..., None]
    return (x * m).sum(dim) / m.sum(dim).clamp(min=1.0)


class SequenceGRU(nn.Module):
    """Single-layer GRU over padded sequences, read at each sequence's last valid step.

    Shapes: x ``[N, T, in]``, mask ``[N, T]`` -> (outputs ``[N, T, H]``, last ``[N, H]``).
    """

    def __init__(self, in_dim: int, hidden: int) -> None:
        super().__init__()
        self.hidden = hidden
        self.gru = nn.GRU(in_dim, hidden, batch_first=True)

    def forward(self, x: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
        h0 = torch.zeros(1, x.shape[0], self.hidden, dtype=x.dtype, device=x.device)
        out, _ = self.gru(x, h0)
        return out, last_valid(out, mask)


def packing_rows(mask: Tensor, enabled: bool = True) -> Tensor | None:
    """Indices of the rows of ``mask [N, T]`` with a valid step, or None where every row has one,
    where ``enabled`` is False, or where the graph is being traced for export (an export keeps
    the dense, shape-static path; eager training and evaluation skip the padded rows)."""
    if not enabled or torch.jit.is_tracing() or torch.jit.is_scripting():
        return None
    rows = mask.any(-1).nonzero().flatten()
    return None if rows.numel() == mask.shape[0] else rows


def scatter_rows(values: Tensor, rows: Tensor | None, num_rows: int) -> Tensor:
    """``values [n, H]`` computed for ``rows`` -> ``[num_rows, H]`` with zeros elsewhere (what
    the dense path gives a row with no valid step)."""
    if rows is None:
        return values
    out = values.new_zeros(num_rows, values.shape[-1])
    return out.index_copy(0, rows, values)


class TemporalTransformerLayer(nn.Module):
    """Pre-norm self-attention + FFN over time steps, masked by the history mask.

    Shapes: x ``[B, T, D]``, mask ``[B, T]`` -> ``[B, T, D]``.
    """

    def __init__(self, d_model: int, num_heads: int, dropout: float = 0.0) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(d_model)
        self.attn = MaskedMultiHeadAttention(d_model, num_heads, dropout)
        self.norm2 = nn.LayerNorm(d_model)
        self.ffn = FeedForward(d_model, 2 * d_model, dropout)

    def forward(self, x: Tensor, mask: Tensor) -> Tensor:
        y = self.norm1(x)
        x = x + self.attn(y, y, y, mask)
        return x + self.ffn(self.norm2(x))


class AgentEmbedding(nn.Module):
    """Per-step embedding of agent states plus per-agent type and size embeddings.

    Shapes: hist ``[B, A, T, 6]``, hist_mask ``[B, A, T]``, agent_type ``[B, A]``,
    agent_size ``[B, A, 2]`` -> ``[B, A, T, D]``.
    """

    def __init__(self, cfg: SAMLConfig) -> None:
        super().__init__()
        d = cfg.d_model
        self.step = nn.Sequential(nn.Linear(cfg.input_dim + 1, d), nn.ReLU(), nn.Linear(d, d))
        self.type_embedding = nn.Embedding(cfg.num_agent_types, d)
        self.size = nn.Linear(2, d)

    def forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor,
                agent_size: Tensor) -> Tensor:
        steps = self.step(scale_agent_features(hist, hist_mask))
        per_agent = self.type_embedding(agent_type) + self.size(agent_size / SIZE_SCALE)
        return steps + per_agent[:, :, None, :]


class InteractionAwareEncoder(nn.Module):
    """The paper's Interaction-Aware Encoder (see the module docstring).

    ``forward`` returns ``F_m [B, K, D]`` (K = ``cfg.num_modes``) and ``F'_t [B, D]``.
    """

    def __init__(self, cfg: SAMLConfig) -> None:
        super().__init__()
        d = cfg.d_model
        self.d_model = d
        self.num_modes = cfg.num_modes
        history_steps = cfg.profile_obj.history_steps

        self.agent_embedding = AgentEmbedding(cfg)
        self.target_gru = SequenceGRU(d, d)
        self.time_embedding = nn.Parameter(torch.zeros(history_steps, d))
        self.temporal = nn.ModuleList(
            TemporalTransformerLayer(d, cfg.temporal_heads, cfg.dropout)
            for _ in range(cfg.temporal_layers)
        )
        self.temporal_norm = nn.LayerNorm(d)
        self.neighbour_gru = SequenceGRU(d, d)
        self.lane_input = nn.Sequential(nn.Linear(5, d), nn.ReLU(), nn.Linear(d, d))
        self.lane_gru = SequenceGRU(d, d)

        self.role_embedding = nn.Parameter(torch.randn(2, d) * 0.02)  # P_a: target, neighbour
        self.agent_position = nn.Linear(2, d)  # P_a: last observed position
        self.role_embedding_cross = nn.Parameter(torch.randn(2, d) * 0.02)  # P'_a
        self.lane_position = nn.Sequential(nn.Linear(LANE_POSE_DIM, d), nn.ReLU(), nn.Linear(d, d))  # P_l
        self.agent_self_attention = AttentionBlock(d, cfg.attn_heads, cfg.dropout)
        self.mode_queries = nn.Parameter(torch.randn(cfg.num_modes, d) * 0.5)  # Q
        self.agent_cross_attention = AttentionBlock(d, cfg.attn_heads, cfg.dropout)
        self.lane_cross_attention = AttentionBlock(d, cfg.attn_heads, cfg.dropout)
        self.skip_padded_rows = True  # eager only: the GRUs skip rows with no valid step

    def lane_shapes(self, lanes: Tensor, lane_mask: Tensor) -> Tensor:
        """``lanes [B, L, P, 2]``, ``lane_mask [B, L, P]`` -> shape features ``[B, L, D]``.

        The lane GRU reads each segment in its own frame (``lane_local_frame``), so the result
        does not depend on the frame the points are given in: a static map's segments can be
        encoded once, in any frame, and reused for every target and frame (``lane_shapes`` is
        the expensive part of the lane path; the per-target pose encoding is cheap)."""
        rows = packing_rows(lane_mask.flatten(0, 1), self.skip_padded_rows)
        if rows is None:
            x = self._lane_point_embedding(lanes, lane_mask)
            _, last = self.lane_gru(x.flatten(0, 1), lane_mask.flatten(0, 1))
            return last.reshape_as(x[:, :, 0])
        # eager: only the segments that exist, as one row of segments (same values, less work)
        packed_mask = lane_mask.flatten(0, 1)[rows]  # [n, P]
        x = self._lane_point_embedding(lanes.flatten(0, 1)[rows][None], packed_mask[None])[0]
        _, last = self.lane_gru(x, packed_mask)
        last = scatter_rows(last, rows, lanes.shape[0] * lanes.shape[1])
        return last.reshape(lanes.shape[0], lanes.shape[1], self.d_model)

    def _lane_point_embedding(self, lanes: Tensor, lane_mask: Tensor) -> Tensor:
        """``[B, L, P, 2]``, ``[B, L, P]`` -> per-point inputs of the lane GRU ``[B, L, P, D]``."""
        local, _ = lane_local_frame(lanes, lane_mask)
        return self.lane_input(lane_point_features(local, lane_mask))

    def encode_lanes(self, lanes: Tensor, lane_mask: Tensor,
                     shapes: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """``lanes [B, L, P, 2]`` (target frame), ``lane_mask [B, L, P]`` and optional cached
        ``shapes [B, L, D]`` from ``lane_shapes`` -> (``F_l [B, L, D]``, ``lane_valid [B, L]``).

        ``F_l`` = shape features + ``P_l``, the lane's pose relative to the target (anchor and
        centroid positions, direction) through a small MLP. ``P_l`` is folded into ``F_l``
        rather than added to the keys only: a pose-free ``F_l`` could not tell the attention
        where a lane is. Padded lanes give zero features."""
        if shapes is None:
            shapes = self.lane_shapes(lanes, lane_mask)
        lane_valid = any_valid(lane_mask, dim=-1)
        _, pose = lane_local_frame(lanes, lane_mask)
        f_l = shapes + self.lane_position(pose)
        return f_l * lane_valid[..., None], lane_valid

    def _encode_target(self, emb: Tensor, mask: Tensor) -> Tensor:
        """``[B, T, D]`` target step embeddings, ``[B, T]`` mask -> ``F_t [B, D]``."""
        out, _ = self.target_gru(emb, mask)
        x = out + self.time_embedding[None, -out.shape[1]:]
        for layer in self.temporal:
            x = layer(x, mask)
        x = self.temporal_norm(x)
        return last_valid(x, mask)

    def _encode_agents(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor,
                       agent_size: Tensor) -> tuple[Tensor, Tensor]:
        """-> (``F_t [B, D]``, ``F_n [B, N, D]``) for the target and its ``N = A - 1`` neighbour
        slots. In eager mode only the neighbour slots with an observed step are embedded and run
        through the GRU (the same values: an empty slot's ``F_n`` is zero either way)."""
        nb_mask = hist_mask[:, 1:].flatten(0, 1)  # [B*N, T]
        rows = packing_rows(nb_mask, self.skip_padded_rows)
        if rows is None:
            emb = self.agent_embedding(hist, hist_mask, agent_type, agent_size)
            f_t = self._encode_target(emb[:, 0], hist_mask[:, 0])
            # flatten / reshape_as export to fewer shape nodes than reshapes to computed sizes
            _, last = self.neighbour_gru(emb[:, 1:].flatten(0, 1), nb_mask)
            return f_t, last.reshape_as(emb[:, 1:, 0])
        target = self.agent_embedding(hist[:, :1], hist_mask[:, :1], agent_type[:, :1],
                                      agent_size[:, :1])
        f_t = self._encode_target(target[:, 0], hist_mask[:, 0])
        packed = [x[:, 1:].flatten(0, 1)[rows][None] for x in (hist, hist_mask, agent_type, agent_size)]
        _, last = self.neighbour_gru(self.agent_embedding(*packed)[0], nb_mask[rows])
        num_slots = hist.shape[1] - 1
        f_n = scatter_rows(last, rows, nb_mask.shape[0]).reshape(hist.shape[0], num_slots, -1)
        return f_t, f_n

    def forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor, agent_size: Tensor,
                lane_feat: Tensor, lane_valid: Tensor) -> tuple[Tensor, Tensor]:
        """hist ``[B, A, T, 6]``, hist_mask ``[B, A, T]``, agent_type ``[B, A]``, agent_size
        ``[B, A, 2]``, lane_feat ``[B, L, D]`` and lane_valid ``[B, L]`` from ``encode_lanes``
        -> (``F_m [B, K, D]``, ``F'_t [B, D]``)."""
        f_t, f_n = self._encode_agents(hist, hist_mask, agent_type, agent_size)
        g_a = torch.cat([f_t[:, None], f_n], dim=1)  # [B, A, D]

        agent_valid = any_valid(hist_mask, dim=-1)  # [B, A]
        # The target row is always a valid key (its current frame is observed by construction).
        agent_valid = torch.cat([torch.ones_like(agent_valid[:, :1]), agent_valid[:, 1:]], dim=1)
        is_neighbour = torch.cat([torch.zeros_like(agent_valid[:, :1]),
                                  torch.ones_like(agent_valid[:, 1:])], dim=1)  # [B, A]
        p_a = self._role(self.role_embedding, is_neighbour) + self.agent_position(
            self._last_position(hist, hist_mask))
        g_a_prime = self.agent_self_attention(g_a, g_a + p_a, g_a, agent_valid)
        g_a_prime = g_a_prime * agent_valid[..., None]
        f_t_prime = masked_mean(g_a_prime, agent_valid, dim=1)  # [B, D]

        queries = self.mode_queries[None] + f_t_prime[:, None]  # [B, K, D]
        p_a_cross = self._role(self.role_embedding_cross, is_neighbour)
        f_a = self.agent_cross_attention(queries, g_a_prime + p_a_cross, g_a_prime, agent_valid)
        f_m = self.lane_cross_attention(f_a, lane_feat, lane_feat, lane_valid)
        return f_m, f_t_prime

    @staticmethod
    def _last_position(hist: Tensor, hist_mask: Tensor) -> Tensor:
        """``[B, A, T, 6]``, ``[B, A, T]`` -> ``[B, A, 2]`` scaled xy at each agent's last
        observed step (zeros for an empty slot)."""
        return last_valid(hist[..., 0:2], hist_mask) / POSITION_SCALE

    @staticmethod
    def _role(table: Tensor, is_neighbour: Tensor) -> Tensor:
        """``[2, D]`` role table, ``[B, A]`` 0/1 -> ``[B, A, D]``."""
        w = is_neighbour[..., None]
        return (1.0 - w) * table[0] + w * table[1]


class PlainGRUEncoder(nn.Module):
    """Model B of the ablation ("without IAE"): a plain GRU on the target's history only and an
    MLP to K mode features; neighbours and lanes are ignored. Same signatures as
    ``InteractionAwareEncoder``."""

    def __init__(self, cfg: SAMLConfig) -> None:
        super().__init__()
        d = cfg.d_model
        self.d_model = d
        self.num_modes = cfg.num_modes
        self.step = nn.Linear(cfg.input_dim + 1, d)
        self.gru = SequenceGRU(d, d)
        self.to_modes = nn.Sequential(
            nn.Linear(d, 2 * d), nn.ReLU(), nn.Linear(2 * d, cfg.num_modes * d))

    def lane_shapes(self, lanes: Tensor, lane_mask: Tensor) -> Tensor:
        """Lanes are unused: zeros ``[B, L, D]``."""
        return lanes.new_zeros(lanes.shape[0], lanes.shape[1], self.d_model)

    def encode_lanes(self, lanes: Tensor, lane_mask: Tensor,
                     shapes: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """Lanes are unused: zeros ``[B, L, D]`` and the lane validity ``[B, L]``."""
        lane_valid = any_valid(lane_mask, dim=-1)
        return lanes.new_zeros(lanes.shape[0], lanes.shape[1], self.d_model), lane_valid

    def forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor, agent_size: Tensor,
                lane_feat: Tensor, lane_valid: Tensor) -> tuple[Tensor, Tensor]:
        """Same inputs as ``InteractionAwareEncoder.forward``; only the target row of ``hist`` is
        read. -> (``F_m [B, K, D]``, ``F'_t [B, D]``)."""
        x = self.step(scale_agent_features(hist[:, 0], hist_mask[:, 0]))
        _, last = self.gru(x, hist_mask[:, 0])
        f_m = self.to_modes(last).reshape(hist.shape[0], self.num_modes, self.d_model)
        return f_m, last
