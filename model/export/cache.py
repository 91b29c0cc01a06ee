"""Exports of a checkpoint kept in a cache, so ``saml serve --checkpoint X.pt --backend onnx``
exports once and serves the same files on every later start.

An entry is ``CACHE/<format>-<sha256 of the checkpoint file, 16 hex>/model.<onnx|ts>`` with its
manifest. It is reused while the manifest verifies (every graph matches its sha256), names that
checkpoint file and was written by this code version (``exporter_version``); otherwise it is exported again, into a
temporary folder renamed into place, so a crash or a concurrent start never leaves half an entry.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from model.export.exporter import export
from model.inference.checkpoint import code_version, file_sha256
from model.inference.manifest import ExportError, read_manifest

SUFFIX = {"onnx": ".onnx", "torchscript": ".ts"}


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/saml/exports`` (``~/.cache/saml/exports``); ``saml serve`` takes another
    from ``--export-cache`` / ``SAML_EXPORT_CACHE``."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "saml" / "exports"


def cached_export(checkpoint: str | Path, fmt: str, cache_dir: str | Path | None = None) -> tuple[Path, bool]:
    """The exported model of ``checkpoint`` in ``fmt`` (``onnx`` or ``torchscript``) and whether
    it was exported now (False: taken from the cache)."""
    if fmt not in SUFFIX:
        raise ValueError(f"format must be one of {sorted(SUFFIX)}, got {fmt!r}")
    checkpoint = Path(checkpoint)
    sha = file_sha256(checkpoint)
    entry = Path(cache_dir or default_cache_dir()) / f"{fmt}-{sha[:16]}"
    model = entry / f"model{SUFFIX[fmt]}"
    if _usable(model, sha):
        return model, False
    entry.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{entry.name}-", dir=entry.parent))
    try:
        export(checkpoint, fmt, tmp / model.name)
        shutil.rmtree(entry, ignore_errors=True)
        os.replace(tmp, entry)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return model, True


def _usable(model: Path, checkpoint_sha: str) -> bool:
    try:
        manifest = read_manifest(model)
    except ExportError:
        return False
    return (manifest["source_checkpoint"]["file_sha256"] == checkpoint_sha
            and manifest.get("exporter_version") == code_version())
