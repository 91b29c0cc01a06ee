"""``convert``: any recorded source -> canonical shard folders ``OUT/{train,val,test}/``.

Each split is read with the source's ``load_scenes(path, profile, split=..., stride_s=...)``
(loaders are imported lazily by name, so a source's dependencies load only when it is used),
every (scene, target) becomes one padded sample (``model.transforms.build_sample``, via
``model.data.sources.scene_samples``), and the
samples are written with ``model.data.shards.ShardWriter``. Each sample carries the labels
``hard_brake``, ``lane_change`` and ``stop_and_go``, measured from the target's window
kinematics by ``model.data.stats.window_kinematics`` (thresholds documented there), so that
statistics and tail-aware sampling can use them without re-reading the raw data.

The training side runs this once per data set (``python -m model.data.convert SOURCE PATH
--profile P --out DIR``) and then trains from the shards.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Iterable

from model.config import Profile, get_profile
from model.data.shards import MANIFEST, ShardWriter, samples_to_arrays
from model.data.sources import SOURCES, scene_samples
from model.data.stats import window_kinematics
from model.transforms import Sample

LOADERS: dict[str, str] = {name: module for name, module in SOURCES.items() if name != "sim"}
SPLITS = ("train", "val", "test")
LABELS = ("hard_brake", "lane_change", "stop_and_go")
LABEL_CHUNK = 256  # samples labelled together (window_kinematics is vectorised over samples)


def loader(source: str):
    """The loader module of ``source`` (imported on first use)."""
    if source not in LOADERS:
        raise ValueError(f"unknown source {source!r}; convert reads {sorted(LOADERS)} "
                         "(simulation output is already shards)")
    module = importlib.import_module(LOADERS[source])
    if not hasattr(module, "load_scenes"):
        raise ValueError(f"{LOADERS[source]} has no load_scenes(path, profile, split, stride_s)")
    return module


def window_labels(samples: list[Sample], dt: float) -> list[dict[str, int]]:
    """``hard_brake``, ``lane_change``, ``stop_and_go`` (0/1) of each sample's target window."""
    if not samples:
        return []
    flags = window_kinematics(samples_to_arrays(samples), dt)
    return [{k: int(flags[k][i]) for k in LABELS} for i in range(len(samples))]


def _prepare(out_dir: Path, overwrite: bool) -> None:
    if (out_dir / MANIFEST).exists() or any(out_dir.glob("shard-*.npz")):
        if not overwrite:
            raise FileExistsError(f"{out_dir}: already holds shards; pass overwrite=True "
                                  "(--overwrite) to replace them")
        for f in [*out_dir.glob("shard-*.npz"), out_dir / MANIFEST]:
            f.unlink(missing_ok=True)


def convert_split(source: str, path: str | Path, profile: Profile, out_dir: Path, split: str,
                  stride_s: float = 1.0, progress: bool = True, shard_size: int = 4096,
                  overwrite: bool = False) -> dict:
    """Write one split's shard folder; returns its manifest."""
    from tqdm import tqdm

    _prepare(out_dir, overwrite)
    module = loader(source)
    writer = ShardWriter(out_dir, profile.name, source, shard_size=shard_size, meta={
        "split": split, "data_path": str(path), "stride_s": stride_s,
        "profile_config": profile.to_dict(), "labels": list(LABELS),
        "label_rule": "model.data.stats.window_kinematics",
    })
    scenes = module.load_scenes(path, profile, split=split, stride_s=stride_s)
    bar = tqdm(scenes, desc=f"{source} {split}", unit="scene", disable=not progress,
               file=sys.stderr)
    buffer: list[Sample] = []
    for sample in scene_samples(bar, profile):
        buffer.append(sample)
        if len(buffer) >= LABEL_CHUNK:
            for s, lab in zip(buffer, window_labels(buffer, profile.dt)):
                writer.add(s, lab)
            buffer = []
    for s, lab in zip(buffer, window_labels(buffer, profile.dt)):
        writer.add(s, lab)
    bar.close()
    return writer.close()


def convert(source: str, path: str | Path, profile: Profile | str, out: str | Path,
            stride_s: float = 1.0, progress: bool = True, shard_size: int = 4096,
            overwrite: bool = False, splits: Iterable[str] = SPLITS) -> dict[str, int]:
    """Convert ``source`` data at ``path`` into ``out/train``, ``out/val``, ``out/test``.

    Args:
        source: one of ``LOADERS``.
        path: what the source's loader reads (folder, file, or e.g. ``DIR?groups=1-14``).
        profile: profile (or its name) the samples are built for.
        out: output folder; each split gets its own shard set with a manifest.
        stride_s: window stride of the loaders that cut windows.
        progress: show a tqdm bar per split.
        overwrite: replace shard sets already there (otherwise ``FileExistsError``).
        splits: which splits to write.
    Returns:
        ``{split: number of samples}``.
    """
    profile = get_profile(profile) if isinstance(profile, str) else profile
    loader(source)  # fail on an unknown source before creating any folder
    bad = [s for s in splits if s not in SPLITS]
    if bad:
        raise ValueError(f"splits must be among {SPLITS}, got {bad}")
    out = Path(out)
    counts = {}
    for split in splits:
        manifest = convert_split(source, path, profile, out / split, split, stride_s, progress,
                                 shard_size, overwrite)
        counts[split] = int(manifest["num_samples"])
    return counts


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m model.data.convert",
                                description="Convert a recorded data set into shard folders.")
    p.add_argument("source", choices=sorted(LOADERS))
    p.add_argument("path")
    p.add_argument("--profile", default="highway")
    p.add_argument("--out", required=True)
    p.add_argument("--stride", type=float, default=1.0, help="window stride, seconds")
    p.add_argument("--overwrite", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    counts = convert(a.source, a.path, a.profile, a.out, a.stride, not a.no_progress,
                     overwrite=a.overwrite)
    print(json.dumps(counts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
