"""Sharded storage of padded samples with a manifest, loaded lazily.

A shard set is a folder::

    manifest.json        profile, source, shard list (file, count, sha256), extra metadata
    shard-00000.npz      arrays stacked over samples (the fields of ``transforms.Sample``)
    ...

Shards are written with fixed zip timestamps, so the same samples give byte-identical files.
``ShardDataset`` opens a shard only when one of its rows is read and keeps a small LRU of open
shards per process, so many shards (more than memory) can feed several DataLoader workers or
training processes at once.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from collections import OrderedDict
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np
import torch
from torch.utils.data import Dataset

from model.transforms import Sample, SampleBlock

MANIFEST = "manifest.json"
ARRAY_FIELDS = ("hist", "hist_mask", "agent_type", "agent_size", "lanes", "lane_mask",
                "fut", "fut_mask", "origin", "theta", "t_now")
STRING_FIELDS = ("scene_id", "target_id")
LABEL_PREFIX = "label_"


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def write_npz_deterministic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Like ``np.savez`` but byte-identical for identical arrays (fixed zip timestamps)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arrays[name]), allow_pickle=False)
            zf.writestr(info, buf.getvalue())


def samples_to_arrays(samples: list[Sample], labels: list[dict[str, int]] | None = None
                      ) -> dict[str, np.ndarray]:
    """Stack samples (and optional per-sample integer labels) into shard arrays."""
    out = {name: np.stack([np.asarray(getattr(s, name)) for s in samples]) for name in ARRAY_FIELDS}
    for name in STRING_FIELDS:
        out[name] = np.array([getattr(s, name) for s in samples], dtype=np.str_)
    if labels:
        keys = sorted({k for lab in labels for k in lab})
        for k in keys:
            out[LABEL_PREFIX + k] = np.array([int(lab.get(k, 0)) for lab in labels], dtype=np.int8)
    return out


class ShardWriter:
    """Writes samples into shards of ``shard_size`` rows, then the manifest on ``close``."""

    def __init__(self, out_dir: str | Path, profile: str, source: str,
                 shard_size: int = 4096, meta: dict[str, Any] | None = None) -> None:
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.profile, self.source, self.shard_size = profile, source, shard_size
        self.meta = dict(meta or {})
        self._samples: list[Sample] = []
        self._labels: list[dict[str, int]] = []
        self.shards: list[dict[str, Any]] = []

    def add(self, sample: Sample, labels: dict[str, int] | None = None) -> None:
        self._samples.append(sample)
        self._labels.append(labels or {})
        if len(self._samples) >= self.shard_size:
            self.flush()

    def add_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Write an already stacked shard (e.g. produced by a worker process)."""
        n = int(arrays["hist"].shape[0])
        if n == 0:
            return
        name = f"shard-{len(self.shards):05d}.npz"
        path = self.out / name
        write_npz_deterministic(path, arrays)
        self.shards.append({"file": name, "count": n, "sha256": sha256_file(path)})

    def flush(self) -> None:
        if self._samples:
            self.add_arrays(samples_to_arrays(self._samples, self._labels))
        self._samples, self._labels = [], []

    def close(self) -> dict[str, Any]:
        self.flush()
        manifest = {
            "format": "saml-shards/1",
            "profile": self.profile,
            "source": self.source,
            "num_samples": sum(s["count"] for s in self.shards),
            "shards": self.shards,
            **self.meta,
        }
        (self.out / MANIFEST).write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        return manifest


def read_manifest(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    mf = p / MANIFEST
    if not mf.is_file():
        raise FileNotFoundError(f"{p}: no {MANIFEST}; is this a shard folder (saml simulate --out)?")
    try:
        return json.loads(mf.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{mf}: corrupt manifest: {e}") from None


class ShardDataset(Dataset):
    """Lazily loaded rows of a shard set; each item is a ``Sample`` (labels in ``.labels``).

    Args:
        path: shard folder.
        indices: optional subset of global row indices (e.g. a split).
        verify: check every shard's sha256 against the manifest when first opened.
        cache_shards: open shards kept per process (read rows through ``ShardBlockSampler``
            so that a shuffled epoch does not reload a shard per row).
    """

    def __init__(self, path: str | Path, indices: Iterable[int] | None = None,
                 verify: bool = False, cache_shards: int = 8) -> None:
        self.path = Path(path)
        self.manifest = read_manifest(self.path)
        self.profile = self.manifest["profile"]
        counts = [s["count"] for s in self.manifest["shards"]]
        self._starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        total = int(self._starts[-1])
        self.indices = np.arange(total) if indices is None else np.asarray(list(indices), np.int64)
        self.verify = verify
        self._cache: OrderedDict[int, dict[str, np.ndarray]] = OrderedDict()
        self._cache_size = cache_shards

    def __len__(self) -> int:
        return int(self.indices.shape[0])

    @property
    def num_total(self) -> int:
        return int(self._starts[-1])

    def _shard(self, k: int) -> dict[str, np.ndarray]:
        if k in self._cache:
            self._cache.move_to_end(k)
            return self._cache[k]
        info = self.manifest["shards"][k]
        path = self.path / info["file"]
        if self.verify and sha256_file(path) != info["sha256"]:
            raise ValueError(f"{path}: sha256 does not match the manifest (corrupt or replaced)")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {name: z[name] for name in z.files}
        except Exception as e:  # zipfile.BadZipFile, ValueError, OSError ...
            raise ValueError(f"{path}: cannot read shard: {e}") from None
        self._cache[k] = arrays
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return arrays

    def locate(self, row: int) -> tuple[int, int]:
        k = int(np.searchsorted(self._starts, row, side="right") - 1)
        return k, int(row - self._starts[k])

    def __getitem__(self, i: int) -> Sample:
        k, j = self.locate(int(self.indices[i]))
        a = self._shard(k)
        s = Sample(**{n: a[n][j] for n in ARRAY_FIELDS if n not in ("theta", "t_now")},
                   theta=float(a["theta"][j]), t_now=float(a["t_now"][j]),
                   scene_id=str(a["scene_id"][j]), target_id=str(a["target_id"][j]),
                   labels={n[len(LABEL_PREFIX):]: int(a[n][j]) for n in a if n.startswith(LABEL_PREFIX)})
        return s

    def __getitems__(self, items: list[int]) -> SampleBlock:
        """Rows ``items`` stacked, one fancy index per field and shard (``DataLoader`` calls
        this for a whole batch instead of ``__getitem__`` per row; ``collate`` takes either)."""
        rows = self.indices[np.asarray(items, dtype=np.int64)]
        shard = np.searchsorted(self._starts, rows, side="right") - 1
        names = ARRAY_FIELDS + STRING_FIELDS
        parts: dict[str, list[np.ndarray]] = {n: [] for n in names}
        order = []
        for k in dict.fromkeys(shard.tolist()):  # shards in order of first appearance
            at = np.flatnonzero(shard == k)
            a = self._shard(k)
            local = rows[at] - self._starts[k]
            for n in names:
                parts[n].append(a[n][local])
            order.append(at)
        back = np.argsort(np.concatenate(order), kind="stable")  # rows back in ``items`` order
        arrays = {n: np.concatenate(v)[back] for n, v in parts.items()}
        return SampleBlock({n: arrays[n] for n in ARRAY_FIELDS},
                           [str(x) for x in arrays["scene_id"]], [str(x) for x in arrays["target_id"]])

    def iter_arrays(self) -> Iterator[dict[str, np.ndarray]]:
        """Whole shards in order (fast path for statistics), restricted to ``indices``."""
        sel = set(self.indices.tolist()) if len(self.indices) != self.num_total else None
        for k in range(len(self.manifest["shards"])):
            a = self._shard(k)
            if sel is None:
                yield a
                continue
            rows = [r - int(self._starts[k]) for r in range(int(self._starts[k]), int(self._starts[k + 1]))
                    if r in sel]
            if rows:
                yield {n: v[rows] for n, v in a.items()}


def shard_groups(ds: Dataset) -> list[np.ndarray]:
    """Dataset indices grouped by the shard that stores them (one group for in-memory data).

    Understands ``ShardDataset``, ``torch.utils.data.Subset`` and ``ConcatDataset`` nesting.
    """
    from torch.utils.data import ConcatDataset, Subset

    if isinstance(ds, ShardDataset):
        shard_of = np.searchsorted(ds._starts, ds.indices, side="right") - 1
        return [np.flatnonzero(shard_of == k) for k in np.unique(shard_of)]
    if isinstance(ds, Subset):
        inner = shard_groups(ds.dataset)
        pos = {int(j): i for i, j in enumerate(ds.indices)}
        groups = [np.array([pos[int(j)] for j in g if int(j) in pos], dtype=np.int64) for g in inner]
        return [g for g in groups if g.size]
    if isinstance(ds, ConcatDataset):
        out, offset = [], 0
        for part, end in zip(ds.datasets, ds.cumulative_sizes):
            out += [g + offset for g in shard_groups(part)]
            offset = end
        return out
    return [np.arange(len(ds))]


class ShardBlockSampler(torch.utils.data.Sampler):
    """Shuffles shard-aware: each epoch permutes the shards, takes them ``block`` at a time and
    permutes the rows of each block, so a shard is loaded once per epoch (not once per row) and
    a batch still mixes ``block`` shards (recordings). Under DDP each rank takes every
    ``world``-th row of that order, all ranks the same number.
    """

    def __init__(self, ds: Dataset, seed: int = 0, block: int = 4, rank: int = 0, world: int = 1) -> None:
        self.groups = shard_groups(ds)
        self.seed, self.block, self.rank, self.world = seed, block, rank, world
        self.epoch = 0
        self.total = sum(len(g) for g in self.groups)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.total // self.world

    def __iter__(self):
        rng = np.random.default_rng((self.seed, self.epoch))
        order = rng.permutation(len(self.groups))
        rows = []
        for b in range(0, len(order), self.block):
            block = np.concatenate([self.groups[k] for k in order[b:b + self.block]])
            rows.append(rng.permutation(block))
        flat = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
        return iter(flat[self.rank::self.world][:len(self)].tolist())


class SizeGroupedSampler(ShardBlockSampler):
    """``ShardBlockSampler`` whose consecutive ``batch_size`` rows are scenes of similar size.

    Within each block of shards the rows are ordered by ``sizes`` (ties broken at random), cut
    into batches, and the batches of the whole epoch shuffled: every row is still seen once an
    epoch, but a batch padded to its largest scene pads little. (Batches are then less mixed in
    scene density; ``saml bench train`` measures what it gives.)

    Args:
        sizes: ``[N]`` a size per dataset row (e.g. the neighbour slots it uses).
        batch_size: rows per batch (the DataLoader's, per process).
    """

    def __init__(self, ds: Dataset, sizes: np.ndarray, batch_size: int, seed: int = 0,
                 block: int = 4, rank: int = 0, world: int = 1) -> None:
        super().__init__(ds, seed=seed, block=block, rank=rank, world=world)
        if len(sizes) != self.total:
            raise ValueError(f"{len(sizes)} sizes for {self.total} rows")
        self.sizes, self.batch_size = np.asarray(sizes), batch_size

    def __iter__(self):
        rng = np.random.default_rng((self.seed, self.epoch, 1))
        order = rng.permutation(len(self.groups))
        batches = []
        step = self.batch_size * self.world  # one batch for every process
        for b in range(0, len(order), self.block):
            block = np.concatenate([self.groups[k] for k in order[b:b + self.block]])
            block = block[np.lexsort((rng.random(block.size), self.sizes[block]))]
            batches += [block[i:i + step] for i in range(0, block.size, step)]
        batches = [batches[i] for i in rng.permutation(len(batches))]
        flat = np.concatenate(batches) if batches else np.zeros(0, dtype=np.int64)
        return iter(flat[self.rank::self.world][:len(self)].tolist())

