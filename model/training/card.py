"""Model cards: what a shipped checkpoint was trained on, how long it took, and how it does
against constant velocity on the same test windows. ``python -m model.training.card`` writes
``card.json`` and ``card.md`` beside the checkpoint and stores the card inside it (the weights'
sha256 manifest is unchanged by that)."""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path
from typing import Any

import torch

from model.training.checkpoint import load_checkpoint, read_checkpoint, state_manifest
from model.training.evaluate import evaluate

KEYS = ("minADE_1", "minADE_5", "minFDE_1", "minFDE_5", "MR_5", "RMSE_1s", "RMSE_3s", "RMSE_5s", "RMSE_6s")


def build_card(ckpt: str | Path, data: str, summary: dict[str, Any] | None, datacard: dict[str, Any] | None,
               command: str) -> dict[str, Any]:
    raw = read_checkpoint(ckpt)
    model, _, _ = evaluate(data, "test", checkpoint=str(ckpt))
    cv, _, _ = evaluate(data, "test", baseline="cv", profile=raw["config"]["profile"])
    pick = lambda m: {k: round(m[k], 4) for k in KEYS if k in m} | {  # noqa: E731
        "worst_top1": {k: round(v, 4) for k, v in m["worst_top1"].items()},
        "worst_top5": {k: round(v, 4) for k, v in m["worst_top5"].items()}}
    return {
        "name": "saml", "profile": raw["config"]["profile"], "ablation": raw["config"]["ablation"],
        "code_version": raw["code_version"], "weights_sha256": raw["manifest"]["weights_sha256"],
        "parameters": load_checkpoint(ckpt).model.parameter_count(),
        "data": {"source": data, "num_train": raw["data"].get("num_train"), "num_val": raw["data"].get("num_val"),
                 "num_test": model["num_samples"],
                 "seed": (datacard or {}).get("seed"), "windows": (datacard or {}).get("counts")},
        "training": {"seconds": (summary or {}).get("train_seconds"), "steps": (summary or {}).get("steps"),
                     "epochs": (summary or {}).get("epochs_done"), "batch_size": (summary or {}).get("batch_size"),
                     "machine": f"{platform.machine()}, {torch.get_num_threads()} torch threads"},
        "test": {"saml": pick(model), "cv": pick(cv)},
        "reproduce": command,
    }


def format_card(c: dict[str, Any]) -> str:
    rows = [k for k in KEYS if k in c["test"]["saml"]]
    t = c["training"]
    lines = [f"# SAML model card: {c['profile']}", "",
             f"- weights sha256 `{c['weights_sha256']}`, code {c['code_version']}, {c['parameters']} parameters",
             f"- data: `{c['data']['source']}` (seed {c['data']['seed']}); {c['data']['num_train']} train, "
             f"{c['data']['num_val']} val, {c['data']['num_test']} test windows",
             f"- training: {t['seconds']} s, {t['steps']} steps, {t['epochs']} epochs, batch {t['batch_size']} "
             f"({t['machine']})",
             f"- reproduce: `{c['reproduce']}`", "",
             "| metric (test) | SAML | constant velocity |", "|---|---|---|"]
    for k in rows:
        lines.append(f"| {k} | {c['test']['saml'][k]:.3f} | {c['test']['cv'][k]:.3f} |")
    for k in ("worst_top1", "worst_top5"):
        s, v = c["test"]["saml"][k], c["test"]["cv"][k]
        lines.append(f"| {k} minADE_5/minFDE_5 | {s['minADE_5']:.2f}/{s['minFDE_5']:.2f} | "
                     f"{v['minADE_5']:.2f}/{v['minFDE_5']:.2f} |")
    return "\n".join(lines) + "\n"


def write_card(ckpt: str | Path, data: str, summary_json: str | None, datacard_json: str | None,
               command: str) -> dict[str, Any]:
    ckpt = Path(ckpt)
    summary = json.loads(Path(summary_json).read_text()) if summary_json else None
    datacard = json.loads(Path(datacard_json).read_text()) if datacard_json else None
    card = build_card(ckpt, data, summary, datacard, command)
    (ckpt.parent / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    (ckpt.parent / "card.md").write_text(format_card(card))
    raw = torch.load(ckpt, map_location="cpu", weights_only=False)
    raw["card"] = card
    assert state_manifest(raw["state_dict"], raw["config"])["weights_sha256"] == raw["manifest"]["weights_sha256"]
    torch.save(raw, ckpt)
    return card


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m model.training.card", description=__doc__)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True, help="SOURCE:PATH with a test split")
    ap.add_argument("--summary", help="train_summary.json of the run")
    ap.add_argument("--datacard", help="datacard.json of simulated data")
    ap.add_argument("--command", default="", help="the command that reproduces the checkpoint")
    a = ap.parse_args(argv)
    print(format_card(write_card(a.checkpoint, a.data, a.summary, a.datacard, a.command)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
