"""Refit of the decoder's mode head on the trained model's frozen features.

During joint training the mode classifier chases a moving target: which mode is closest to the
truth (the winner-takes-all label) changes as the modes themselves move, so at the end of the
schedule the classifier lags the modes it ranks. This stage keeps every other weight and the
model's objective for the classifier (``losses.mode_classification_loss``: the paper's
cross-entropy against the best mode by ADE, plus ``cfg.cls_expected_ade`` times the expected ADE
under the predicted probabilities, and soft targets where ``cfg.cls_target`` says so): it collects
the eval-mode decoder inputs ``F_v [N, K, D]`` and the per-mode ADEs of up to ``max_windows``
training windows once, then trains ``decoder.mode_head`` alone for ``epochs`` passes over them.
The refit head is kept only if it lowers the validation minADE_1 (the most likely mode's error);
the trajectories are untouched, so minADE_K over all K modes cannot change.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass
from typing import Any

import torch
from torch.utils.data import DataLoader, Dataset, Subset
from tqdm import tqdm

from model.saml import SAML
from model.saml.losses import masked_mode_ade, mode_classification_loss


@dataclass(frozen=True)
class RefitConfig:
    epochs: int = 30
    max_windows: int = 20_000
    batch_size: int = 256
    lr: float = 1e-3
    seed: int = 0


@torch.no_grad()
def decoder_inputs(net: SAML, ds: Dataset, max_windows: int, progress: bool = False,
                   batch_size: int = 256) -> tuple[torch.Tensor, torch.Tensor]:
    """Eval-mode ``F_v [N, K, D]`` and per-mode ADEs ``[N, K]`` of the first ``max_windows`` of
    ``ds`` (the model's train/eval mode is restored)."""
    from model.training.trainer import collate_trimmed

    was_training = net.training
    net.eval()
    if len(ds) > max_windows:
        ds = Subset(ds, range(max_windows))
    feats, ades = [], []
    batches = DataLoader(ds, batch_size=batch_size, collate_fn=collate_trimmed)
    for b in tqdm(batches, desc="mode-head refit: features", disable=not progress, unit="batch"):
        out = net(b)
        feats.append(out.memory.f_v if out.memory is not None else out.f_m)
        ades.append(masked_mode_ade(out.loc, torch.nan_to_num(b.fut), b.fut_mask.to(out.loc.dtype)))
    net.train(was_training)
    return torch.cat(feats), torch.cat(ades)


def top1_ade(logits: torch.Tensor, ade: torch.Tensor) -> float:
    """Mean ADE of the most likely mode (minADE_1) for ``logits``, ``ade`` ``[N, K]``."""
    return float(ade.gather(1, logits.argmax(1, keepdim=True)).mean())


def refit_mode_head(net: SAML, train_ds: Dataset, val_ds: Dataset, rc: RefitConfig = RefitConfig(),
                    progress: bool = False) -> dict[str, Any]:
    """Refit ``net.decoder.mode_head`` in place (see the module docstring); returns
    ``{"kept", "val_minADE_1_before", "val_minADE_1_after", "train_windows", "seconds"}``."""
    t0 = time.time()
    head = net.decoder.mode_head
    f_train, ade_train = decoder_inputs(net, train_ds, rc.max_windows, progress, rc.batch_size)
    f_val, ade_val = decoder_inputs(net, val_ds, rc.max_windows, progress, rc.batch_size)
    best_mode = ade_train.argmin(1)
    with torch.no_grad():
        before = top1_ade(head(f_val)[..., 0], ade_val)

    candidate = copy.deepcopy(head).requires_grad_(True)  # also when training froze it
    opt = torch.optim.Adam(candidate.parameters(), lr=rc.lr)
    generator = torch.Generator().manual_seed(rc.seed)
    with torch.enable_grad():
        for _ in tqdm(range(rc.epochs), desc="mode-head refit: epochs", disable=not progress):
            order = torch.randperm(len(f_train), generator=generator)
            for i in range(0, len(order), rc.batch_size):
                rows = order[i:i + rc.batch_size]
                logits = candidate(f_train[rows])[..., 0]
                loss = mode_classification_loss(logits, ade_train[rows], best_mode[rows], net.cfg)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
    with torch.no_grad():
        after = top1_ade(candidate(f_val)[..., 0], ade_val)
    kept = after < before
    if kept:
        head.load_state_dict(candidate.state_dict())
    return {"kept": kept, "val_minADE_1_before": round(before, 4), "val_minADE_1_after": round(after, 4),
            "train_windows": int(len(f_train)), "val_windows": int(len(f_val)), "epochs": rc.epochs,
            "seconds": round(time.time() - t0, 1)}
