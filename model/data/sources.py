"""One interface over every data source: ``SOURCE:PATH`` -> a dataset of padded samples.

Sources and how each is read (no dataset devkit lives in the service environment):

=============  ==========================================================================
``sim``        shard folder written by ``saml simulate`` (SUMO, the default source)
``ngsim``      US DOT raw trajectory CSV, read directly
``highd``      ``XX_tracks.csv`` + meta CSVs, read directly
``commonroad`` CommonRoad 2020a XML, read directly with lxml
``av2``        Argoverse 2 scenario parquet + map JSON, read directly with pyarrow
``nuscenes``   intermediate written by ``tools/nuscenes_convert.py`` in its own venv
``ethucy``     ETH/UCY text files, read directly
=============  ==========================================================================

Any PATH that is a shard folder (``manifest.json``) or holds ``train``/``val``/``test`` shard
folders (``saml data convert``) is read from shards whatever the source name.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Iterator

import numpy as np
from torch.utils.data import ConcatDataset, Dataset

from model.config import Profile, get_profile
from model.data.shards import MANIFEST, ShardDataset, read_manifest
from model.scene import Scene
from model.transforms import Sample, build_samples

SOURCES: dict[str, str] = {
    "sim": "model.data.sim",
    "ngsim": "model.data.ngsim",
    "highd": "model.data.highd",
    "commonroad": "model.data.commonroad",
    "nuscenes": "model.data.nuscenes",
    "av2": "model.data.av2",
    "ethucy": "model.data.ethucy",
}
SPLITS: dict[str, int] = {"train": 0, "val": 1, "test": 2}


def parse_spec(spec: str) -> tuple[str, Path]:
    """``"commonroad:../data"`` -> ``("commonroad", Path("../data"))``."""
    name, sep, path = spec.partition(":")
    if not sep or not path:
        raise ValueError(f"data spec {spec!r} must be SOURCE:PATH with SOURCE in {sorted(SOURCES)}")
    if name not in SOURCES:
        raise ValueError(f"unknown data source {name!r} in {spec!r}; choose one of {sorted(SOURCES)}")
    return name, Path(path)


def _check_split(split: str | None) -> None:
    if split is not None and split not in SPLITS:
        raise ValueError(f"split must be one of {sorted(SPLITS)} or None, got {split!r}")


def is_shard_root(path: Path) -> bool:
    return (path / MANIFEST).is_file() or any((path / s / MANIFEST).is_file() for s in SPLITS)


def open_shards(path: Path, split: str | None = None) -> Dataset:
    """Shard folder, or a folder of per-split shard folders, restricted to ``split``."""
    _check_split(split)
    if not (path / MANIFEST).is_file():
        parts = [s for s in SPLITS if (path / s / MANIFEST).is_file() and split in (None, s)]
        if not parts:
            raise FileNotFoundError(f"{path}: no shard folder for split {split!r}")
        sets = [ShardDataset(path / s) for s in parts]
        return sets[0] if len(sets) == 1 else ConcatDataset(sets)
    ds = ShardDataset(path)
    if split is None:
        return ds
    labels = [a["label_split"] for a in ds.iter_arrays() if "label_split" in a]
    if not labels:
        raise ValueError(f"{path}: samples carry no split label; cannot select split {split!r}")
    rows = np.flatnonzero(np.concatenate(labels) == SPLITS[split])
    return ShardDataset(path, indices=rows)


class SampleList(Dataset):
    """Samples held in memory (real data sets here are small; convert large ones to shards)."""

    def __init__(self, samples: list[Sample], profile: str) -> None:
        self.samples, self.profile = samples, profile

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int) -> Sample:
        return self.samples[i]


def iter_scenes(spec: str, profile: Profile, split: str | None = None,
                stride_s: float = 1.0) -> Iterator[Scene]:
    """Canonical scenes of a raw (non-shard) source."""
    _check_split(split)
    name, path = parse_spec(spec)
    if not Path(str(path).partition("?")[0]).exists():  # PATH may carry a query: DIR?groups=1-14
        raise FileNotFoundError(f"{spec}: {path} does not exist")
    module = importlib.import_module(SOURCES[name])
    if not hasattr(module, "load_scenes"):
        raise ValueError(f"source {name!r} is read from shards only; {path} holds none")
    yield from module.load_scenes(path, profile, split=split, stride_s=stride_s)


def scene_samples(scenes: Iterator[Scene], profile: Profile) -> Iterator[Sample]:
    for scene in scenes:  # a scene's history and lane segments, once for all its targets
        yield from build_samples(scene, scene.target_ids, profile)


def dataset_profile(spec: str) -> str | None:
    """Profile recorded in a shard source, or None for raw sources."""
    _, path = parse_spec(spec)
    if (path / MANIFEST).is_file():
        return read_manifest(path)["profile"]
    for s in SPLITS:
        if (path / s / MANIFEST).is_file():
            return read_manifest(path / s)["profile"]
    return None


def open_dataset(spec: str, profile: str | Profile | None = None, split: str | None = None,
                 stride_s: float = 1.0, progress: bool = False) -> Dataset:
    """Dataset of ``Sample`` for ``SOURCE:PATH``.

    Args:
        spec: ``SOURCE:PATH``.
        profile: profile name; for shard folders it must match the recorded one (or be None).
        split: ``train``, ``val``, ``test`` or None for everything.
        stride_s: window stride for raw sources.
    """
    name, path = parse_spec(spec)
    if is_shard_root(path):
        recorded = dataset_profile(spec)
        wanted = profile.name if isinstance(profile, Profile) else profile
        if wanted is not None and recorded != wanted:
            raise ValueError(f"{spec}: shards were built for profile {recorded!r}, not {wanted!r}")
        return open_shards(path, split)
    if name == "sim":
        raise FileNotFoundError(f"{spec}: not a shard folder; create one with `saml simulate --out {path}`")
    prof = profile if isinstance(profile, Profile) else get_profile(profile or "highway")
    scenes = iter_scenes(spec, prof, split, stride_s)
    if progress:
        from tqdm import tqdm
        scenes = tqdm(scenes, desc=f"reading {name}", unit="scene")
    return SampleList(list(scene_samples(scenes, prof)), prof.name)
