"""Checkpoint I/O with a sha256 manifest.

A checkpoint (``torch.save`` of a dict) holds the weights and buffers (the metric normaliser's
statistics and the memory bank's TI percentiles and prototypes are buffers), the config, the
profile, the data source and split, training metrics, the code version and a manifest::

    {"format": "saml-checkpoint/1", "state_dict": ..., "config": {...}, "profile": {...},
     "data": {"sources": [...], "train_split": "train", ...}, "metrics": {...},
     "normalization": {"mean": [...], "std": [...]}, "percentiles": [...],
     "code_version": "0.1.0+<git sha>", "created": "...",
     "manifest": {"weights_sha256": ..., "config_sha256": ..., "tensors": {name: sha256}}}

``load_checkpoint`` recomputes the manifest and refuses a file whose weights or config do not
match it, or whose profile is not the one asked for, with a message that says which.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

import model as _pkg
from model.config import SAMLConfig, get_profile

FORMAT = "saml-checkpoint/1"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: corrupt, edited, or for another profile/format."""


def code_version() -> str:
    """Package version plus the git commit when run from a checkout."""
    try:
        sha = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        sha = ""
    return f"{_pkg.__version__}+{sha}" if sha else _pkg.__version__


def _tensor_sha(t: torch.Tensor) -> str:
    header = f"{t.dtype}{tuple(t.shape)}".encode()
    t = t.detach().cpu().contiguous().reshape(-1)
    return hashlib.sha256(header + (t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")).hexdigest()


def state_manifest(state_dict: dict[str, torch.Tensor], config: dict[str, Any]) -> dict[str, Any]:
    tensors = {k: _tensor_sha(v) for k, v in sorted(state_dict.items())}
    weights = hashlib.sha256(json.dumps(tensors, sort_keys=True).encode()).hexdigest()
    cfg = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()
    return {"weights_sha256": weights, "config_sha256": cfg, "tensors": tensors}


def save_checkpoint(path: str | Path, model: torch.nn.Module, cfg: SAMLConfig, *,
                    data: dict[str, Any], metrics: dict[str, Any] | None = None,
                    extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Write ``model`` (a ``SAML``) and its provenance to ``path``; returns the manifest."""
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    config = cfg.to_dict()
    ckpt = {
        "format": FORMAT,
        "state_dict": state,
        "config": config,
        "profile": get_profile(cfg.profile).to_dict(),
        "data": data,
        "metrics": metrics or {},
        "normalization": {"mean": state["normalizer.mean"].tolist(), "std": state["normalizer.std"].tolist()}
        if "normalizer.mean" in state else {},
        "percentiles": state["memory.percentiles"].tolist() if "memory.percentiles" in state else [],
        "code_version": code_version(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "manifest": state_manifest(state, config),
        **(extra or {}),
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(ckpt, tmp)
    tmp.replace(path)  # atomic: a crash never leaves half a checkpoint under the real name
    return ckpt["manifest"]


@dataclass
class LoadedCheckpoint:
    model: torch.nn.Module
    cfg: SAMLConfig
    raw: dict[str, Any]
    path: Path

    @property
    def sha256(self) -> str:
        return self.raw["manifest"]["weights_sha256"]


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The verified checkpoint dict (no model built)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        raw = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # truncated zip, pickle errors ...
        raise CheckpointError(f"checkpoint {path} cannot be read (corrupt or not a checkpoint): {e}") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        got = raw.get("format") if isinstance(raw, dict) else type(raw).__name__
        raise CheckpointError(f"checkpoint {path}: format {got!r}, expected {FORMAT!r}")
    want = raw.get("manifest", {})
    have = state_manifest(raw["state_dict"], raw["config"])
    if want.get("config_sha256") != have["config_sha256"]:
        raise CheckpointError(f"checkpoint {path}: config does not match its sha256 manifest (edited?)")
    if want.get("weights_sha256") != have["weights_sha256"]:
        bad = [k for k, v in have["tensors"].items() if want.get("tensors", {}).get(k) != v]
        raise CheckpointError(f"checkpoint {path}: weights do not match the sha256 manifest "
                              f"(corrupt or edited); first differing tensors: {bad[:3]}")
    return raw


def load_checkpoint(path: str | Path, profile: str | None = None) -> LoadedCheckpoint:
    """Verify and load a checkpoint into a ``SAML`` in eval mode.

    Args:
        path: checkpoint file.
        profile: if given, the checkpoint must have been trained for this profile.
    """
    from model.saml import SAML

    raw = read_checkpoint(path)
    cfg = SAMLConfig.from_dict(raw["config"])
    if profile is not None and cfg.profile != profile:
        raise CheckpointError(f"checkpoint {path} is for profile {cfg.profile!r}, not {profile!r}")
    net = SAML(cfg)
    missing, unexpected = net.load_state_dict(raw["state_dict"], strict=False)
    if missing or unexpected:
        raise CheckpointError(f"checkpoint {path} does not fit the model built from its config "
                              f"(missing {missing[:3]}, unexpected {unexpected[:3]}); code version "
                              f"{raw.get('code_version')} vs {code_version()}")
    net.eval()
    return LoadedCheckpoint(net, cfg, raw, Path(path))
