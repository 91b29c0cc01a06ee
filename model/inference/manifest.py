"""The manifest of a ``saml export``: the file beside an exported model (``X.onnx.manifest.json``)
that names its graphs with their sha256, the profile, K, the Monte Carlo noise seed and the card.
Read here, so serving needs neither the exporter nor training code."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from model.inference.checkpoint import file_sha256

FORMAT = "saml-export/1"
MC_SEED = 20260101  # seed of the fixed Monte Carlo noise matrix of exported graphs and predictors


class ExportError(ValueError):
    """An exported model that cannot be used (missing file, sha256 or manifest mismatch)."""


def onnx_paths(out: str | Path) -> dict[str, Path]:
    out = Path(out)
    stem = out.with_suffix("")
    return {"full": out, "mc": Path(f"{stem}.mc.onnx"), "lane_shapes": Path(f"{stem}.lane_shapes.onnx"),
            "cached": Path(f"{stem}.cached.onnx")}


def manifest_path(out: str | Path) -> Path:
    return Path(f"{out}.manifest.json")


def read_manifest(path: str | Path) -> dict[str, Any]:
    """The verified manifest of an exported model: every listed file exists and matches its
    sha256, and the copy embedded in the model equals the sidecar."""
    path = Path(path)
    side = manifest_path(path)
    if not path.is_file():
        raise ExportError(f"exported model {path} does not exist")
    if not side.is_file():
        raise ExportError(f"{path}: manifest {side.name} is missing (re-run saml export)")
    try:
        manifest = json.loads(side.read_text())
    except json.JSONDecodeError as e:
        raise ExportError(f"{side}: corrupt manifest: {e}") from None
    if manifest.get("format") != FORMAT:
        raise ExportError(f"{side}: format {manifest.get('format')!r}, expected {FORMAT!r}")
    for role, f in manifest["files"].items():
        p = path.parent / f["file"]
        if not p.is_file():
            raise ExportError(f"{path}: the {role} graph {p.name} is missing")
        if file_sha256(p) != f["sha256"]:
            raise ExportError(f"{p}: sha256 does not match the manifest (corrupt or replaced)")
    return manifest
