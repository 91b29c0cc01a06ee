"""Exponential moving average of the trained weights (``saml train --ema DECAY``).

Fine-tuning on a few hundred real windows moves the weights by noisy steps, and which epoch's
weights validate best is partly chance (seeds of the same recipe differ by several per cent on
NGSIM). An average of the weights over the last ~``1 / (1 - decay)`` steps is one model that
smooths that noise at no cost at inference. The ``n``-th update (from 0) uses the decay
``min(decay, n / (n + 1))``: the shadow is the plain mean of the weights after every step so far
until that mean spans ``1 / (1 - decay)`` steps, then an exponential average over about as many,
so the weights the run started from do not linger in it.

Only the parameters the optimiser updates are averaged; buffers (the normaliser, the memory bank
and its percentiles) stay the live model's. Validation, ``best.pt`` and the learning curve use
the averaged weights (:meth:`WeightEMA.applied`); ``last.pt`` keeps the live ones and the shadow,
so ``--resume`` continues both.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import torch


class WeightEMA:
    """Shadow copies of ``net``'s trainable parameters, updated after every optimiser step."""

    def __init__(self, net: torch.nn.Module, decay: float) -> None:
        if not 0.0 < decay < 1.0:
            raise ValueError(f"--ema {decay}: a decay in (0, 1), e.g. 0.999")
        self.decay = decay
        self.updates = 0
        self.shadow = {name: p.detach().clone() for name, p in net.named_parameters() if p.requires_grad}

    def current_decay(self) -> float:
        """The decay of the next update: a running mean's until it reaches ``decay``."""
        n = self.updates
        return min(self.decay, n / (n + 1.0))

    @torch.no_grad()
    def update(self, net: torch.nn.Module) -> None:
        """shadow <- d * shadow + (1 - d) * weights."""
        d = self.current_decay()
        params = dict(net.named_parameters())
        for name, s in self.shadow.items():
            s.lerp_(params[name].detach(), 1.0 - d)
        self.updates += 1

    @contextmanager
    def applied(self, net: torch.nn.Module) -> Iterator[torch.nn.Module]:
        """``net`` holding the averaged weights inside the block, its own ones again after."""
        params = dict(net.named_parameters())
        live = {name: params[name].detach().clone() for name in self.shadow}
        with torch.no_grad():
            for name, s in self.shadow.items():
                params[name].copy_(s)
        try:
            yield net
        finally:
            with torch.no_grad():
                for name, v in live.items():
                    params[name].copy_(v)

    def state_dict(self) -> dict[str, Any]:
        return {"decay": self.decay, "updates": self.updates,
                "shadow": {k: v.clone() for k, v in self.shadow.items()}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if set(state["shadow"]) != set(self.shadow):
            raise ValueError("the saved weight average names other parameters than this model's")
        self.decay, self.updates = float(state["decay"]), int(state["updates"])
        for name, v in state["shadow"].items():
            self.shadow[name].copy_(v)
