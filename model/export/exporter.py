"""``saml export``: a checkpoint -> ONNX or TorchScript, with a manifest the loader checks.

ONNX (``--out model.onnx``) writes one file per graph of ``model.export.graphs`` --
``model.onnx`` (full), ``model.mc.onnx``, ``model.lane_shapes.onnx``, ``model.cached.onnx`` --
and ``model.onnx.manifest.json``. TorchScript (``--out model.ts``) writes one file whose methods
are the four graphs (``forward``, ``forward_mc``, ``lane_shapes``, ``forward_cached``). The
manifest (also embedded: ONNX ``metadata_props["saml_manifest"]``, TorchScript extra file
``saml_manifest.json``) carries the pre/post-processing constants -- profile, normalisation
statistics, TI percentiles, metric names, Monte Carlo noise seed -- the source checkpoint's
sha256, and the sha256 of every exported file.

ONNX uses the TorchScript-based exporter (``dynamo=False``) with dynamic batch, agent and lane
axes: the dynamo exporter has written GRUs with the wrong ``linear_before_reset`` in other
projects, and the parity tests compare every output against eager PyTorch either way.
"""

from __future__ import annotations

import datetime as _dt
import json
import warnings
from pathlib import Path
from typing import Any

import torch
from torch import nn

from model.config import get_profile
from model.export import graphs
from model.saml.tail_metrics import METRIC_NAMES
from model.inference.checkpoint import code_version, file_sha256, load_checkpoint
from model.inference.manifest import FORMAT, MC_SEED, manifest_path, onnx_paths

OPSET = 17
ONNX_ROLES = ("full", "mc", "lane_shapes", "cached")
TS_METHODS = {"full": "forward", "mc": "forward_mc", "lane_shapes": "lane_shapes", "cached": "forward_cached"}


def base_manifest(ckpt_path: str | Path, loaded) -> dict[str, Any]:
    cfg = loaded.cfg
    state = loaded.raw["state_dict"]
    return {
        "format": FORMAT,
        "name": "saml",
        "version": loaded.raw.get("code_version", code_version()),
        "exporter_version": code_version(),
        "profile": get_profile(cfg.profile).to_dict(),
        "config": cfg.to_dict(),
        "num_modes": cfg.num_modes,
        "num_noise": int(loaded.model.num_noise),
        "mc_samples": cfg.btp_mc_samples,
        "mc_seed": MC_SEED,
        "normalization": {"mean": state["normalizer.mean"].tolist(), "std": state["normalizer.std"].tolist()},
        "percentiles": state["memory.percentiles"].tolist(),
        "metric_names": list(METRIC_NAMES),
        "inputs": list(graphs.INPUTS),
        "outputs": list(graphs.OUTPUTS),
        "dynamic_axes": ["batch", "agents", "lanes", "mc_samples"],
        "source_checkpoint": {"path": str(ckpt_path), "file_sha256": file_sha256(ckpt_path),
                              "weights_sha256": loaded.sha256},
        "card": loaded.raw.get("card", {}),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


def _graph_inputs(net: nn.Module, profile) -> dict[str, tuple]:
    ex = graphs.example_inputs(profile)
    base = tuple(ex[k] for k in graphs.INPUTS)
    noise = torch.randn(3, net.num_noise, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        shapes = net.lane_shapes(ex["lanes"], ex["lane_mask"])
    return {"full": base, "mc": base + (noise,), "lane_shapes": (ex["lanes"], ex["lane_mask"]),
            "cached": base + (shapes,)}


def _graph_module(role: str, net: nn.Module) -> nn.Module:
    cls = {"full": graphs.FullGraph, "mc": graphs.MCGraph, "lane_shapes": graphs.LaneShapesGraph,
           "cached": graphs.CachedGraph}[role]
    return cls(net).eval()


def _io_names(role: str) -> tuple[list[str], list[str]]:
    if role == "lane_shapes":
        return ["lanes", "lane_mask"], ["lane_shapes"]
    extra = {"full": [], "mc": ["mc_noise"], "cached": ["lane_shapes"]}[role]
    return list(graphs.INPUTS) + extra, list(graphs.OUTPUTS)


def export_onnx(ckpt: str | Path, out: str | Path, roles: tuple[str, ...] = ONNX_ROLES) -> dict[str, Any]:
    """Export ``roles`` (default: every graph) of checkpoint ``ckpt`` to ONNX files at ``out``."""
    import onnx

    loaded = load_checkpoint(ckpt)
    net = loaded.model.eval()
    manifest = base_manifest(ckpt, loaded)
    manifest["backend_format"] = "onnx"
    manifest["opset"] = OPSET
    inputs = _graph_inputs(net, get_profile(loaded.cfg.profile))
    files = {}
    paths = onnx_paths(out)
    paths["full"].parent.mkdir(parents=True, exist_ok=True)
    for role in roles:
        names_in, names_out = _io_names(role)
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")
            torch.onnx.export(_graph_module(role, net), inputs[role], str(paths[role]), dynamo=False,
                              opset_version=OPSET, input_names=names_in, output_names=names_out,
                              dynamic_axes={n: graphs.DYNAMIC_AXES[n] for n in names_in + names_out
                                            if n in graphs.DYNAMIC_AXES})
        files[role] = paths[role]
    embedded = json.dumps({**manifest, "files": {r: p.name for r, p in files.items()}}, sort_keys=True)
    for role, path in files.items():
        model = onnx.load(str(path))
        meta = model.metadata_props.add()
        meta.key, meta.value = "saml_manifest", embedded
        model.producer_name = "saml"
        onnx.save(model, str(path))
    manifest["files"] = {r: {"file": p.name, "sha256": file_sha256(p)} for r, p in files.items()}
    manifest_path(out).write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return manifest


class _TorchScriptModule(nn.Module):
    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, hist, hist_mask, agent_type, agent_size, lanes, lane_mask):
        return self.net.forward_tensors(hist, hist_mask, agent_type, agent_size, lanes, lane_mask)

    def forward_mc(self, hist, hist_mask, agent_type, agent_size, lanes, lane_mask, mc_noise):
        return self.net.forward_tensors(hist, hist_mask, agent_type, agent_size, lanes, lane_mask, mc_noise)

    def lane_shapes(self, lanes, lane_mask):
        return self.net.lane_shapes(lanes, lane_mask)

    def forward_cached(self, hist, hist_mask, agent_type, agent_size, lanes, lane_mask, lane_shapes):
        return self.net.forward_tensors_cached(hist, hist_mask, agent_type, agent_size, lanes,
                                               lane_mask, lane_shapes)


def export_torchscript(ckpt: str | Path, out: str | Path) -> dict[str, Any]:
    loaded = load_checkpoint(ckpt)
    net = loaded.model.eval()
    manifest = base_manifest(ckpt, loaded)
    manifest["backend_format"] = "torchscript"
    inputs = _graph_inputs(net, get_profile(loaded.cfg.profile))
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")
        traced = torch.jit.trace_module(_TorchScriptModule(net).eval(),
                                        {TS_METHODS[r]: inputs[r] for r in TS_METHODS}, check_trace=False)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    manifest["methods"] = TS_METHODS
    torch.jit.save(traced, str(out), _extra_files={"saml_manifest.json": json.dumps(manifest, sort_keys=True)})
    manifest["files"] = {"torchscript": {"file": out.name, "sha256": file_sha256(out)}}
    manifest_path(out).write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return manifest


def export(ckpt: str | Path, fmt: str, out: str | Path) -> dict[str, Any]:
    if fmt == "onnx":
        return export_onnx(ckpt, out)
    if fmt == "torchscript":
        return export_torchscript(ckpt, out)
    raise ValueError(f"--format must be onnx or torchscript, got {fmt!r}")
