"""Training loop for SAML: one process, or several under ``torchrun`` (DDP, gloo on CPU).

Before the first step the data-driven parts are set up from the training split
(``SAML.setup_from_data``: metric normalisation statistics, Tail-Index category percentiles,
memory initialisation). Then Adam (outer lr ``cfg.lr`` = 5e-4; the MAML inner lr
``cfg.inner_lr`` = 1e-3 lives inside the model), linear warm-up then cosine decay, gradient
clipping at ``cfg.grad_clip``, fixed seeds. Every loss term is logged per step to
``metrics.csv`` (and TensorBoard when installed); ``last.pt`` is written every epoch and
``best.pt`` whenever the validation minADE improves (with ``ema_decay``, validation and
``best.pt`` use the moving average of the weights, ``model.training.ema``); ``--resume``
continues from ``last.pt``.
With ``refit_mode_head_epochs`` the run ends by refitting ``best.pt``'s mode head on frozen
features (``model.training.mode_head_refit``).

Run directory::

    RUN_DIR/last.pt  best.pt  metrics.csv  val.csv  train_summary.json  [tb/]
"""

from __future__ import annotations

import csv
import json
import math
import os
import random
import time
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import ConcatDataset, DataLoader, Dataset, Subset
from tqdm import tqdm

from model.config import SAMLConfig, get_profile
from model.data.shards import ShardBlockSampler, SizeGroupedSampler
from model.data.sources import open_dataset
from model.metrics import compute_metrics, mode_errors
from model.saml import SAML
from model.saml.losses import saml_loss
from model.inference.checkpoint import (LoadedCheckpoint, load_checkpoint, read_checkpoint, save_checkpoint,
                                        state_manifest)
from model.lane_sharing import share_lane_segments
from model.training.ema import WeightEMA
from model.training.mirror import mirror_rows, mirrored
from model.scene import Batch
from model.transforms import SampleBlock, collate

LOSS_TERMS = ("total", "task", "reg", "cls", "ti", "meta", "sep", "maml", "kl")


@dataclass
class TrainConfig:
    """Settings of one training run (the model's hyper-parameters are in ``SAMLConfig``)."""

    data: list[str]
    profile: str = "highway"
    out: str = "runs/highway"
    epochs: int = 20
    batch_size: int | None = None  # None: the profile's (256 highway, 32 urban)
    seed: int = 0
    ablation: str = "none"
    warmup_steps: int = 100
    min_lr_ratio: float = 0.05
    max_steps: int | None = None
    max_minutes: float | None = None
    max_train_samples: int | None = None
    # seconds between training windows of raw (non-shard) sources; validation keeps 1 s so its
    # windows, and best.pt's choice, do not change with it
    train_stride_s: float = 1.0
    val_max_samples: int | None = 2000
    setup_batches: int = 20
    init_from: str | None = None  # fine-tune from this checkpoint's weights
    # parameters left as loaded: module prefixes of the state dict (e.g. "encoder", "perceiver")
    freeze: tuple[str, ...] = ()
    resume: bool = False
    num_workers: int = 0  # DataLoader worker processes (0: batches built on the training thread)
    progress: bool = True
    model_overrides: dict[str, Any] = field(default_factory=dict)
    eval_every_samples: int | None = None  # learning curve: validate every so many samples
    # training-speed levers (``saml bench train --without`` measures each one)
    precompute_tail_metrics: bool = True  # once per run instead of once per step
    trim_padding: bool = True  # batches cut to their largest scene
    share_lanes: bool = True  # each distinct lane segment of a batch encoded once
    skip_padded_rows: bool = True  # the neighbour and lane GRUs run over existing rows only
    factor_gru_input: bool = True  # the decoder GRU's input projection split (step / F_v halves)
    best_mode_decoding: bool = True  # the decoder runs with gradient for the best mode only (one process)
    group_by_size: bool = False  # batches of scenes with similar neighbour counts (less padding)
    # after the schedule: refit the mode head of best.pt on frozen features (0: off); see
    # model.training.mode_head_refit
    refit_mode_head_epochs: int = 0
    # each training row reflected across its target's heading line with this probability
    # (model.training.mirror; 0: off); validation is never mirrored
    mirror_prob: float = 0.0
    # validation, best.pt and the learning curve use an exponential moving average of the
    # weights with this decay per step (model.training.ema; 0: off, the live weights)
    ema_decay: float = 0.0
    # windows the Tail Perceiver's KL weight 1 / N counts: "split" (the training split's) or,
    # fine-tuning, "pooled" (the start's pretraining windows plus the split's: the ELBO over
    # both data sets, so a few hundred real windows do not pull the posterior to the prior)
    kl_windows: str = "split"
    # sources whose val split validates the run (best.pt, the learning curve, the mode-head
    # refit) instead of ``data``'s, e.g. recorded traffic while training on simulation
    val_data: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class BatchCollator:
    """``collate`` plus the training-speed levers that change the work, not the numbers:
    ``trim`` cuts the padding to the batch's largest scene (``Batch.trimmed``), ``share_lanes``
    has the lane segments that several rows see encoded once (``share_lane_segments``).
    One option does change the numbers: ``mirror_prob`` > 0 reflects each row with that
    probability (the augmentation of ``model.training.mirror``; the draw is keyed by the row and
    ``mirror_salt``), before the trim and the sharing."""

    trim: bool = True
    share_lanes: bool = True
    mirror_prob: float = 0.0
    mirror_salt: str = ""

    def __call__(self, samples: list) -> Batch:
        batch = collate(samples)
        if self.mirror_prob > 0:
            batch = mirrored(batch, mirror_rows(batch, self.mirror_prob, self.mirror_salt))
        if self.trim:
            batch = batch.trimmed()
        return share_lane_segments(batch) if self.share_lanes else batch


collate_trimmed = BatchCollator()


class WithTailMetrics(Dataset):
    """``ds`` with each sample's raw tail metrics ``[14]`` attached (``Sample.tail_metrics``).

    The metrics depend on the history only, not on the weights: computed once per run
    (:func:`tail_metrics_of`), they leave the training step. Same indices as ``ds``."""

    def __init__(self, ds: Dataset, values: np.ndarray) -> None:
        if len(values) != len(ds):
            raise ValueError(f"{len(values)} metric rows for {len(ds)} samples")
        self.ds, self.values = ds, values

    def __len__(self) -> int:
        return len(self.ds)

    def __getitem__(self, i: int):
        return replace(self.ds[i], tail_metrics=self.values[i])

    def __getitems__(self, items: list[int]):
        """A whole batch: stacked (``SampleBlock``) when ``ds`` reads batches, else samples."""
        if not hasattr(self.ds, "__getitems__"):
            return [self[i] for i in items]
        block = self.ds.__getitems__(items)
        if not isinstance(block, SampleBlock):
            return [replace(s, tail_metrics=self.values[i]) for s, i in zip(block, items)]
        block.arrays["tail_metrics"] = self.values[np.asarray(items, dtype=np.int64)]
        return block


@torch.no_grad()
def tail_metrics_of(net: SAML, ds: Dataset, progress: bool = False,
                    batch_size: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """One pass over ``ds`` in order: ``[N, 14]`` float32 raw tail metrics of every sample, and
    ``[N]`` the agent slots each one uses (target included; for ``SizeGroupedSampler``)."""
    metrics, agents = [], []
    batches = DataLoader(ds, batch_size=batch_size, collate_fn=collate_trimmed)
    for b in tqdm(batches, desc="tail metrics", disable=not progress, leave=False):
        metrics.append(net.tail_metrics(b.hist, b.hist_mask, b.agent_type, b.agent_size).float().numpy())
        used = b.hist_mask.flatten(2).any(-1).numpy()  # [B, A]
        agents.append(np.where(used.any(1), used.shape[1] - np.argmax(used[:, ::-1], 1), 0))
    if not metrics:
        return np.zeros((0, 14), np.float32), np.zeros(0, np.int64)
    return np.concatenate(metrics), np.concatenate(agents)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2 ** 32))
    torch.manual_seed(seed)


def _concat(specs: list[str], profile: str, split: str, stride_s: float = 1.0) -> Dataset:
    parts = [open_dataset(s, profile, split, stride_s=stride_s, progress=False) for s in specs]
    parts = [p for p in parts if len(p)]
    if not parts:
        raise ValueError(f"no {split!r} windows in {specs}")
    return parts[0] if len(parts) == 1 else ConcatDataset(parts)


def seeded_subset(ds: Dataset, n: int | None, seed: int) -> Dataset:
    """``n`` windows of ``ds`` drawn without replacement by ``seed``, in order; all when None."""
    if n is None or len(ds) <= n:
        return ds
    idx = np.random.default_rng(seed).choice(len(ds), n, replace=False)
    return Subset(ds, sorted(idx.tolist()))


class _Logger:
    """Per-step CSV of every loss term, plus TensorBoard when it is installed."""

    def __init__(self, run: Path, append: bool) -> None:
        self.f = open(run / "metrics.csv", "a" if append else "w", newline="")
        self.w = csv.writer(self.f)
        if not append:
            self.w.writerow(["step", "epoch", "lr", *LOSS_TERMS, "seconds"])
        try:
            from torch.utils.tensorboard import SummaryWriter
            self.tb = SummaryWriter(str(run / "tb"))
        except Exception:  # tensorboard not installed
            self.tb = None

    def log(self, step: int, epoch: int, lr: float, terms: dict[str, float], seconds: float) -> None:
        self.w.writerow([step, epoch, f"{lr:.6g}", *(f"{terms[k]:.6g}" for k in LOSS_TERMS), f"{seconds:.2f}"])
        if self.tb is not None:
            for k, v in terms.items():
                self.tb.add_scalar(f"loss/{k}", v, step)
            self.tb.add_scalar("lr", lr, step)

    def close(self) -> None:
        self.f.close()
        if self.tb is not None:
            self.tb.close()


def _dist_info() -> tuple[int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("gloo")
    return (dist.get_rank(), dist.get_world_size()) if world > 1 else (0, 1)


@torch.no_grad()
def predict(net: SAML, ds: Dataset, batch_size: int = 256,
            collate_fn: Callable[[list], Batch] = collate_trimmed) -> dict[str, np.ndarray]:
    """Eval-mode forecasts over ``ds``: loc, prob, ti, category, metrics, fut, fut_mask
    (``collate_fn`` builds each batch)."""
    net.eval()
    keys = ("loc", "prob", "ti", "category", "metrics")
    out: dict[str, list[np.ndarray]] = {k: [] for k in keys + ("fut", "fut_mask")}
    for b in DataLoader(ds, batch_size=batch_size, collate_fn=collate_fn):
        o = net(b)
        for k in keys:
            out[k].append(getattr(o, k).float().numpy())
        out["fut"].append(b.fut.numpy())
        out["fut_mask"].append(b.fut_mask.numpy())
    return {k: np.concatenate(v) for k, v in out.items()}


def validate(net: SAML, ds: Dataset, dt: float) -> dict[str, Any]:
    """Eval-mode metrics of ``net`` on ``ds``; the module's train/eval mode is left as it was
    (a learning-curve point is taken in the middle of an epoch)."""
    was_training = net.training
    p = predict(net, ds)
    net.train(was_training)
    return compute_metrics(mode_errors(p["loc"], p["prob"], p["fut"], p["fut_mask"]), dt)


CURVE_METRICS = ("minADE_1", "minADE_5", "minFDE_5", "RMSE_1s", "RMSE_3s", "RMSE_5s", "MR_5")


def curve_row(val: dict[str, Any], cv: dict[str, Any]) -> dict[str, float]:
    """One learning-curve point: the validation metrics, the worst top-1 % minADE_5 and each one's
    ratio to constant velocity on the same windows."""
    row = {k: val[k] for k in CURVE_METRICS if k in val}
    row["worst_top1_minADE_5"] = val["worst_top1"]["minADE_5"]
    cv_flat = {k: cv[k] for k in CURVE_METRICS if k in cv}
    cv_flat["worst_top1_minADE_5"] = cv["worst_top1"]["minADE_5"]
    row.update({f"{k}/cv": row[k] / cv_flat[k] for k in list(row) if cv_flat.get(k)})
    return {k: round(float(v), 4) for k, v in row.items()}


def constant_velocity_metrics(ds: Dataset, profile: str) -> dict[str, Any]:
    """``compute_metrics`` of the constant-velocity baseline on ``ds``."""
    from model.training.evaluate import predict_with_baseline

    p = predict_with_baseline("cv", ds, profile)
    return compute_metrics(mode_errors(p["loc"], p["prob"], p["fut"], p["fut_mask"]),
                           get_profile(profile).dt)


class _Curve:
    """``val.csv``: validation metrics against samples seen, every ``every`` samples."""

    def __init__(self, run: Path, every: int | None, val_ds: Dataset | None, profile: str,
                 samples_done: int = 0) -> None:
        self.every, self.val_ds, self.dt = every, val_ds, get_profile(profile).dt
        self.active = bool(every) and val_ds is not None
        self.path = run / "val.csv"
        self.cv = constant_velocity_metrics(val_ds, profile) if self.active else {}
        self.next = (samples_done // every + 1) * every if every else 0
        if self.active and samples_done == 0:
            self.path.unlink(missing_ok=True)  # a fresh run starts a fresh curve
        self.header_written = self.path.is_file()
        self.rows = ([{k: float(v) for k, v in r.items()} for r in csv.DictReader(open(self.path))]
                     if self.header_written else [])

    def maybe_log(self, net: SAML, samples: int, step: int, seconds: float,
                  ema: WeightEMA | None = None) -> None:
        if not self.active or samples < self.next:
            return
        self.next = (samples // self.every + 1) * self.every
        with ema.applied(net) if ema else nullcontext():
            self.log(net, samples, step, seconds)

    def log(self, net: SAML, samples: int, step: int, seconds: float) -> dict[str, float]:
        row = {"samples": samples, "step": step, "seconds": round(seconds, 1),
               **curve_row(validate(net, self.val_ds, self.dt), self.cv)}
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            if not self.header_written:
                w.writeheader()
                self.header_written = True
            w.writerow(row)
        self.rows.append(row)
        return row

    def summary(self) -> list[dict[str, float]]:
        """The curve as CV ratios against samples seen (what a model card records)."""
        keys = ("samples", "minADE_1/cv", "minADE_5/cv", "worst_top1_minADE_5/cv")
        return [{k: r[k] for k in keys if k in r} for r in self.rows]


def _lr_lambda(tc: TrainConfig, total_steps: int):
    def f(step: int) -> float:
        if step < tc.warmup_steps:
            return (step + 1) / tc.warmup_steps
        prog = min(1.0, (step - tc.warmup_steps) / max(1, total_steps - tc.warmup_steps))
        return tc.min_lr_ratio + (1 - tc.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * prog))
    return f


STAGES = ("forward", "loss", "backward", "optimizer")


def train_step(model: torch.nn.Module, net: SAML, batch, opt: torch.optim.Optimizer,
               sched: torch.optim.lr_scheduler.LRScheduler, cfg: SAMLConfig,
               num_train: int) -> tuple[Any, dict[str, float]]:
    """One optimiser step on ``batch``; returns the loss terms and the seconds of each of
    ``STAGES`` (what ``saml bench train`` reports). ``model`` is ``net`` or its DDP wrapper."""
    t0 = time.perf_counter()
    out = model(batch)
    t1 = time.perf_counter()
    terms = saml_loss(out, batch.fut, batch.fut_mask, cfg, num_train=num_train)
    t2 = time.perf_counter()
    opt.zero_grad(set_to_none=True)
    terms.total.backward()
    t3 = time.perf_counter()
    torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.grad_clip)
    opt.step()
    sched.step()
    t4 = time.perf_counter()
    return terms, dict(zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)))


@dataclass
class TrainingRun:
    """Everything one run trains with, built by :func:`build_training` (shared by ``train`` and
    ``saml bench train``, so the benchmark times the real step)."""

    tc: TrainConfig
    cfg: SAMLConfig
    net: SAML
    model: torch.nn.Module  # net, or its DDP wrapper
    opt: torch.optim.Optimizer
    sched: torch.optim.lr_scheduler.LRScheduler
    train_ds: Dataset
    val_ds: Dataset | None
    batch_size: int
    sampler: ShardBlockSampler  # or its SizeGroupedSampler
    rank: int
    world: int

    def loader(self, epoch: int) -> DataLoader:
        """The training batches of ``epoch`` (shard-aware shuffle, incomplete last batch dropped)."""
        self.sampler.set_epoch(epoch)
        return DataLoader(self.train_ds, batch_size=self.batch_size, sampler=self.sampler,
                          collate_fn=BatchCollator(self.tc.trim_padding, self.tc.share_lanes,
                                                   self.tc.mirror_prob, f"{self.tc.seed}:{epoch}"),
                          drop_last=True, num_workers=self.tc.num_workers)

    def step(self, batch) -> tuple[Any, dict[str, float]]:
        """One optimiser step (see :func:`train_step`)."""
        return train_step(self.model, self.net, batch, self.opt, self.sched, self.cfg,
                          len(self.train_ds))


def pretraining_windows(loaded: LoadedCheckpoint) -> int:
    """The windows a checkpoint's KL weight counted: its own ``kl_num_train`` (a fine-tuning
    with pooled windows), else its training split's size."""
    n = loaded.cfg.kl_num_train or loaded.raw.get("data", {}).get("num_train", 0)
    if not n:
        raise ValueError(f"--kl-windows pooled: {loaded.path} does not record its training windows")
    return int(n)


def _build_model(tc: TrainConfig, num_train: int) -> tuple[SAMLConfig, SAML]:
    if not tc.init_from:
        cfg = SAMLConfig.for_profile(tc.profile, ablation=tc.ablation, **tc.model_overrides)
        return cfg, SAML(cfg)
    loaded = load_checkpoint(tc.init_from, profile=tc.profile)
    cfg, net = loaded.cfg, loaded.model
    overrides = dict(tc.model_overrides)
    if tc.kl_windows == "pooled":
        overrides["kl_num_train"] = pretraining_windows(loaded) + num_train
    if tc.ablation != cfg.ablation or overrides:
        # e.g. fine-tune a full model's weights without the CSM, or with other loss weights;
        # overrides that change the architecture fail the strict load below
        cfg = cfg.replace(ablation=tc.ablation, **overrides)
        net = SAML(cfg)
        try:
            net.load_state_dict(loaded.model.state_dict(), strict=True)
        except RuntimeError as e:
            raise ValueError(f"--init-from {tc.init_from} ({loaded.cfg.ablation}) has no weights for "
                             f"ablation {tc.ablation!r}: {str(e)[:200]}") from None
    return cfg, net


def trainable_parameters(net: torch.nn.Module, freeze: Iterable[str]) -> list[torch.nn.Parameter]:
    """The parameters the optimiser updates: every one but those under a ``freeze`` prefix
    (a module path of the state dict), which stop requiring gradients. Fine-tuning on a few
    hundred real windows can keep what the simulation taught (e.g. the encoder) as it is."""
    prefixes = [p.strip().strip(".") for p in freeze if p.strip()]
    named = list(net.named_parameters())

    def under(name: str, prefix: str) -> bool:
        return name == prefix or name.startswith(prefix + ".")

    for prefix in prefixes:
        if not any(under(name, prefix) for name, _ in named):
            modules = sorted({name.split(".")[0] for name, _ in named})
            raise ValueError(f"--freeze {prefix!r} names no parameter (modules: {', '.join(modules)})")
    trainable = []
    for name, param in named:
        frozen = any(under(name, p) for p in prefixes)
        param.requires_grad_(not frozen)
        if not frozen:
            trainable.append(param)
    if not trainable:
        raise ValueError(f"--freeze {','.join(prefixes)} leaves no parameter to train")
    return trainable


def build_training(tc: TrainConfig, fit_data_parts: bool = True) -> TrainingRun:
    """Data sets, model, optimiser and schedule of a run; with ``fit_data_parts`` a fresh model
    (not fine-tuned) gets its normaliser, TI percentiles and memory from the training split."""
    if not 0.0 <= tc.mirror_prob <= 1.0:
        raise ValueError(f"--mirror {tc.mirror_prob}: a probability in [0, 1]")
    if not 0.0 <= tc.ema_decay < 1.0:
        raise ValueError(f"--ema {tc.ema_decay}: a decay in [0, 1) (0: off)")
    if tc.kl_windows not in ("split", "pooled"):
        raise ValueError(f"--kl-windows {tc.kl_windows!r}: 'split' or 'pooled'")
    if tc.kl_windows == "pooled" and not tc.init_from:
        raise ValueError("--kl-windows pooled counts the start's windows: it needs --init-from")
    rank, world = _dist_info()
    seed_everything(tc.seed)
    profile = get_profile(tc.profile)
    train_ds = seeded_subset(_concat(tc.data, tc.profile, "train", tc.train_stride_s), tc.max_train_samples, tc.seed)
    val_ds = None  # sources without a validation split: best.pt tracks the training loss
    if tc.val_max_samples != 0:
        try:
            val_ds = seeded_subset(_concat(tc.val_data or tc.data, tc.profile, "val"), tc.val_max_samples,
                                   tc.seed + 1)
        except ValueError as e:
            if tc.val_data:  # asked for by name: its missing val split is an error
                raise ValueError(f"--val-data {', '.join(tc.val_data)}: {e}") from None
    batch_size = tc.batch_size or profile.batch_size
    batch_size = max(1, min(batch_size, len(train_ds) // world))

    cfg, net = _build_model(tc, len(train_ds))
    net.encoder.skip_padded_rows = tc.skip_padded_rows
    net.decoder.factor_gru_input = tc.factor_gru_input
    # the loss runs the decoder's best mode after the forward: DistributedDataParallel's gradient
    # hooks only allow parameters used inside it, so the lever is single-process only
    net.decoder.best_mode_decoding = tc.best_mode_decoding and world == 1
    opt = torch.optim.Adam(trainable_parameters(net, tc.freeze), lr=cfg.lr,
                           weight_decay=cfg.weight_decay, fused=True)
    steps_per_epoch = max(1, len(train_ds) // (batch_size * world))
    total_steps = tc.max_steps or steps_per_epoch * tc.epochs
    sched = torch.optim.lr_scheduler.LambdaLR(opt, _lr_lambda(tc, total_steps))
    if fit_data_parts and not tc.init_from:
        setup_loader = DataLoader(train_ds, batch_size=batch_size, collate_fn=collate,
                                  sampler=ShardBlockSampler(train_ds, seed=tc.seed))
        n_setup = net.setup_from_data(setup_loader, max_batches=tc.setup_batches)
        if rank == 0 and tc.progress:
            print(f"setup from {n_setup} training windows: normaliser, TI percentiles "
                  f"{[round(x, 3) for x in net.memory.percentiles.tolist()]}, memory bank")
    model: torch.nn.Module = net
    if world > 1:
        model = torch.nn.parallel.DistributedDataParallel(net, find_unused_parameters=True)
    sampler = ShardBlockSampler(train_ds, seed=tc.seed, rank=rank, world=world)
    if tc.precompute_tail_metrics or tc.group_by_size:
        metrics, agents = tail_metrics_of(net, train_ds, tc.progress and rank == 0)
        if tc.group_by_size:
            sampler = SizeGroupedSampler(train_ds, agents, batch_size, seed=tc.seed, rank=rank,
                                         world=world)
        if tc.precompute_tail_metrics:
            train_ds = WithTailMetrics(train_ds, metrics)
    net.train()
    return TrainingRun(tc, cfg, net, model, opt, sched, train_ds, val_ds, batch_size, sampler,
                       rank, world)


def _refit_best(run: TrainingRun, run_dir: Path, data_info: dict[str, Any]) -> dict[str, Any] | None:
    """Refit the mode head of ``best.pt`` (``TrainConfig.refit_mode_head_epochs``) and rewrite
    it when the validation minADE_1 improves; None without a validation split or a best.pt."""
    from model.training.mode_head_refit import RefitConfig, refit_mode_head

    best_path = run_dir / "best.pt"
    if run.val_ds is None or not best_path.is_file():
        return None
    raw = read_checkpoint(best_path)
    run.net.load_state_dict(raw["state_dict"])
    result = refit_mode_head(run.net, run.train_ds, run.val_ds,
                             RefitConfig(epochs=run.tc.refit_mode_head_epochs, seed=run.tc.seed),
                             progress=run.tc.progress)
    if run.tc.progress:
        print(json.dumps({"mode_head_refit": result}))
    if result["kept"]:
        metrics = {**raw.get("metrics", {}), "mode_head_refit": result}
        save_checkpoint(best_path, run.net, run.cfg, data=data_info, metrics=metrics)
    return result


def train(tc: TrainConfig) -> dict[str, Any]:
    """Train one model; returns the summary written to ``train_summary.json``."""
    run_dir = Path(tc.out)
    run_dir.mkdir(parents=True, exist_ok=True)
    last_path = run_dir / "last.pt"
    resuming = tc.resume and last_path.is_file()
    run = build_training(tc, fit_data_parts=not resuming)
    net, cfg, opt, sched, rank, world = run.net, run.cfg, run.opt, run.sched, run.rank, run.world
    profile = get_profile(tc.profile)
    train_ds, val_ds = run.train_ds, run.val_ds
    ema = WeightEMA(net, tc.ema_decay) if tc.ema_decay else None

    start_epoch, step, best, history = 0, 0, math.inf, []
    if resuming:
        raw = read_checkpoint(last_path)
        net.load_state_dict(raw["state_dict"])
        opt.load_state_dict(raw["optimizer"])
        sched.load_state_dict(raw["scheduler"])
        if ema:
            if "ema" not in raw:
                raise ValueError(f"{last_path} was written without --ema: resume without it")
            ema.load_state_dict(raw["ema"])
        start_epoch, step, best = raw["epoch"] + 1, raw["step"], raw["best"]
        history = raw["metrics"].get("history", [])
        torch.set_rng_state(raw["rng"])

    data_info = {"sources": tc.data, "train_split": "train", "val_split": "val" if val_ds else None,
                 "num_train": len(train_ds), "num_val": len(val_ds) if val_ds else 0}
    if tc.val_data:
        data_info["val_sources"] = tc.val_data
    logger = _Logger(run_dir, append=tc.resume and start_epoch > 0) if rank == 0 else None
    curve = _Curve(run_dir, tc.eval_every_samples if rank == 0 else None, val_ds, tc.profile,
                   samples_done=step * run.batch_size * world)
    t0 = time.time()
    stop = False
    for epoch in range(start_epoch, tc.epochs):
        loader = run.loader(epoch)
        net.train()
        bar = tqdm(loader, desc=f"epoch {epoch + 1}/{tc.epochs}", disable=rank != 0 or not tc.progress,
                   dynamic_ncols=True)
        running: dict[str, float] = {}
        for batch in bar:
            terms, _ = run.step(batch)
            step += 1
            if ema:
                ema.update(net)
            vals = {k: float(getattr(terms, k).detach()) for k in LOSS_TERMS}
            running = {k: 0.9 * running.get(k, v) + 0.1 * v for k, v in vals.items()}
            if logger:
                logger.log(step, epoch, sched.get_last_lr()[0], vals, time.time() - t0)
            bar.set_postfix({k: f"{running[k]:.3f}" for k in ("total", "reg", "cls", "ti", "meta")})
            curve.maybe_log(net, step * run.batch_size * world, step, time.time() - t0, ema)
            if (tc.max_steps and step >= tc.max_steps) or \
               (tc.max_minutes and time.time() - t0 > 60 * tc.max_minutes):
                stop = True
                break
        if world > 1:  # buffers (memory bank) were updated per rank: take rank 0's
            for b in net.buffers():
                dist.broadcast(b, 0)
        if rank == 0:
            with ema.applied(net) if ema else nullcontext():
                val = validate(net, val_ds, profile.dt) if val_ds is not None else {}
            score = val.get("minADE_5", running.get("total", math.inf))
            history.append({"epoch": epoch + 1, "step": step, "seconds": round(time.time() - t0, 1),
                            **{k: round(v, 4) for k, v in running.items()},
                            **{f"val_{k}": val[k] for k in ("minADE_1", "minADE_5", "minFDE_5", "MR_5") if k in val}})
            if tc.progress:
                print(json.dumps(history[-1]))
            extra = {"optimizer": opt.state_dict(), "scheduler": sched.state_dict(), "epoch": epoch,
                     "step": step, "best": min(best, score), "rng": torch.get_rng_state()}
            if ema:
                extra["ema"] = ema.state_dict()
            metrics = {"history": history, "val": val}
            save_checkpoint(last_path, net, cfg, data=data_info, metrics=metrics, extra=extra)
            if score < best:
                best = score
                with ema.applied(net) if ema else nullcontext():
                    save_checkpoint(run_dir / "best.pt", net, cfg, data=data_info, metrics=metrics)
        if stop:
            break
    refit = _refit_best(run, run_dir, data_info) if rank == 0 and tc.refit_mode_head_epochs else None
    summary = {"run": str(run_dir), "profile": tc.profile, "ablation": tc.ablation, "steps": step,
               "epochs_done": len(history), "train_seconds": round(time.time() - t0, 1),
               "best_val_minADE_5": best, "world_size": world, "batch_size": run.batch_size,
               "threads": torch.get_num_threads(),
               "samples_seen": step * run.batch_size * world,
               "cv_val": curve_row(curve.cv, curve.cv) if curve.cv else {}, "curve": curve.summary(),
               "data": data_info, "history": history, "train_config": asdict(tc)}
    if refit is not None:
        summary["mode_head_refit"] = refit
    if rank == 0:
        (run_dir / "train_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if logger:
        logger.close()
    if world > 1:  # lets a user (and the DDP test) check that every rank holds the same weights
        sha = state_manifest(net.state_dict(), cfg.to_dict())["weights_sha256"]
        (run_dir / f"rank{rank}_weights.sha256").write_text(sha + "\n")
        dist.barrier()
    return summary
