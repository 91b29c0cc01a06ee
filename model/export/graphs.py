"""The exported inference graphs: tensor-only wrappers around a trained ``SAML``.

Four entry points, each the whole inference path of its kind (tail metrics, BTP posterior
mean, encoder, cognitive set, closed-form MAML step on the memory, decoder):

=============  =============================================================================
``full``       hist, hist_mask, agent_type, agent_size, lanes, lane_mask -> OUTPUTS
``mc``         the same + ``mc_noise [S, num_noise]`` (the TI's Monte Carlo std; the noise is
               an input, so the graph has no random op)
``lane_shapes``lanes, lane_mask -> ``lane_shapes [B, L, D]`` (frame-invariant; run once per map)
``cached``     hist, ..., lanes, lane_mask, lane_shapes -> OUTPUTS (skips the lane GRU)
=============  =============================================================================

OUTPUTS = loc ``[B, K, Tf, 2]``, scale ``[B, K, Tf, 2]``, prob ``[B, K]``, ti ``[B]``,
ti_std ``[B]``, metrics ``[B, 14]``, category ``[B]``. Masks are bool, agent types int64,
everything else float32. Batch, agent and lane counts are dynamic.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

INPUTS = ("hist", "hist_mask", "agent_type", "agent_size", "lanes", "lane_mask")
OUTPUTS = ("loc", "scale", "prob", "ti", "ti_std", "metrics", "category")
DYNAMIC_AXES = {
    "hist": {0: "batch", 1: "agents"}, "hist_mask": {0: "batch", 1: "agents"},
    "agent_type": {0: "batch", 1: "agents"}, "agent_size": {0: "batch", 1: "agents"},
    "lanes": {0: "batch", 1: "lanes"}, "lane_mask": {0: "batch", 1: "lanes"},
    "lane_shapes": {0: "batch", 1: "lanes"}, "mc_noise": {0: "mc_samples"},
    **{name: {0: "batch"} for name in OUTPUTS},
}


class FullGraph(nn.Module):
    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor, agent_size: Tensor,
                lanes: Tensor, lane_mask: Tensor) -> tuple[Tensor, ...]:
        return self.net.forward_tensors(hist, hist_mask, agent_type, agent_size, lanes, lane_mask)


class MCGraph(FullGraph):
    def forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor, agent_size: Tensor,
                lanes: Tensor, lane_mask: Tensor, mc_noise: Tensor) -> tuple[Tensor, ...]:
        return self.net.forward_tensors(hist, hist_mask, agent_type, agent_size, lanes, lane_mask,
                                        mc_noise)


class LaneShapesGraph(FullGraph):
    def forward(self, lanes: Tensor, lane_mask: Tensor) -> Tensor:  # type: ignore[override]
        return self.net.lane_shapes(lanes, lane_mask)


class CachedGraph(FullGraph):
    def forward(self, hist: Tensor, hist_mask: Tensor, agent_type: Tensor, agent_size: Tensor,
                lanes: Tensor, lane_mask: Tensor, lane_shapes: Tensor) -> tuple[Tensor, ...]:
        return self.net.forward_tensors_cached(hist, hist_mask, agent_type, agent_size, lanes,
                                               lane_mask, lane_shapes)


def example_inputs(profile, num_agents: int = 9, num_lanes: int = 12, batch: int = 2,
                   seed: int = 0) -> dict[str, Tensor]:
    """Random but well-formed inputs of the profile's time and point dimensions (for tracing:
    every agent and lane slot valid, so no branch of the graph is specialised away)."""
    g = torch.Generator().manual_seed(seed)
    T, P = profile.history_steps, profile.lane_points
    hist = torch.randn(batch, num_agents, T, 6, generator=g) * 5
    ang = torch.rand(batch, num_agents, T, generator=g) * 6.28
    hist[..., 4], hist[..., 5] = ang.cos(), ang.sin()
    return {
        "hist": hist,
        "hist_mask": torch.ones(batch, num_agents, T, dtype=torch.bool),
        "agent_type": torch.zeros(batch, num_agents, dtype=torch.int64),
        "agent_size": torch.full((batch, num_agents, 2), 2.0),
        "lanes": torch.cumsum(torch.rand(batch, num_lanes, P, 2, generator=g) * 2, dim=2),
        "lane_mask": torch.ones(batch, num_lanes, P, dtype=torch.bool),
    }
