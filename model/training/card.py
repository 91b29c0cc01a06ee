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

from model.inference.checkpoint import load_checkpoint, read_checkpoint, state_manifest
from model.training.evaluate import evaluate

KEYS = ("minADE_1", "minADE_5", "minFDE_1", "minFDE_5", "MR_5", "RMSE_1s", "RMSE_3s", "RMSE_5s", "RMSE_6s")


def _pick(m: dict[str, Any]) -> dict[str, Any]:
    return {k: round(m[k], 4) for k in KEYS if k in m} | {
        "worst_top1": {k: round(v, 4) for k, v in m["worst_top1"].items()},
        "worst_top5": {k: round(v, 4) for k, v in m["worst_top5"].items()}}


def _ratios(model: dict[str, Any], cv: dict[str, Any]) -> dict[str, float]:
    """SAML over constant velocity per card metric (worst top-1 % by its minADE_5)."""
    out = {k: round(model[k] / cv[k], 4) for k in model if k in cv and isinstance(model[k], float) and cv[k]}
    out["worst_top1_minADE_5"] = round(model["worst_top1"]["minADE_5"] / cv["worst_top1"]["minADE_5"], 4)
    return out


def compare_with_cv(ckpt: str | Path, data: str, split: str | None, profile: str) -> dict[str, Any]:
    """SAML and constant velocity on the same windows of ``data``'s ``split``, and their ratios."""
    model, _, _ = evaluate(data, split, checkpoint=str(ckpt))
    cv, _, _ = evaluate(data, split, baseline="cv", profile=profile)
    return {"split": split or "all", "num_samples": model["num_samples"], "saml": _pick(model),
            "cv": _pick(cv), "ratio": _ratios(_pick(model), _pick(cv)),
            "mode_calibration": model["mode_calibration"]}


def build_card(ckpt: str | Path, data: str, summary: dict[str, Any] | None, datacard: dict[str, Any] | None,
               command: str, real: list[str] = (), heldout: list[str] = (),
               compare: list[str] = ()) -> dict[str, Any]:
    """The card of ``ckpt``: its test split of ``data`` beside CV, and every ``real``
    ``SOURCE:PATH[@SPLIT]`` (default split ``test``, ``all`` for every window) the same way.
    ``heldout`` entries ``CKPT=SOURCE:PATH`` score another checkpoint of the same recipe on its
    data's test split (e.g. trained without the groups that split holds); ``compare`` entries
    ``LABEL=CKPT`` score another checkpoint (e.g. the one fine-tuned from) on ``data``'s test
    split, for a side-by-side comparison on the same windows."""
    raw = read_checkpoint(ckpt)
    profile = raw["config"]["profile"]
    test = compare_with_cv(ckpt, data, "test", profile)
    real_data = {}
    for spec in real:
        source, _, split = spec.partition("@")
        split = None if split == "all" else (split or "test")
        real_data[spec] = compare_with_cv(ckpt, source, split, profile)
    for spec in heldout:
        other, _, source = spec.partition("=")
        real_data[f"{source} (recipe held out: {other})"] = compare_with_cv(other, source, "test", profile)
    for spec in compare:
        label, _, other = spec.partition("=")
        real_data[f"{data} (test split), {label}: {other}"] = compare_with_cv(other, data, "test", profile)
    return {
        "name": "saml", "profile": raw["config"]["profile"], "ablation": raw["config"]["ablation"],
        "code_version": raw["code_version"], "weights_sha256": raw["manifest"]["weights_sha256"],
        "parameters": load_checkpoint(ckpt).model.parameter_count(),
        "data": {"source": data, "num_train": raw["data"].get("num_train"), "num_val": raw["data"].get("num_val"),
                 "num_test": test["num_samples"],
                 "seed": (datacard or {}).get("seed"), "windows": (datacard or {}).get("counts")},
        "training": {"seconds": (summary or {}).get("train_seconds"), "steps": (summary or {}).get("steps"),
                     "epochs": (summary or {}).get("epochs_done"), "batch_size": (summary or {}).get("batch_size"),
                     "samples_seen": (summary or {}).get("samples_seen"),
                     "curve": (summary or {}).get("curve"),
                     "machine": f"{platform.machine()}, {(summary or {}).get('threads', '?')} torch threads"},
        "test": {"saml": test["saml"], "cv": test["cv"], "ratio": test["ratio"],
                 "mode_calibration": test["mode_calibration"]},
        "real_data": real_data,
        "reproduce": command,
    }


def write_card_files(folder: Path, card: dict[str, Any]) -> None:
    """``card.json`` and its rendering ``card.md`` in ``folder``."""
    (folder / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    (folder / "card.md").write_text(format_card(card))


def format_card(c: dict[str, Any]) -> str:
    t = c["training"]
    lines = [f"# SAML model card: {c['profile']}", "",
             f"- weights sha256 `{c['weights_sha256']}`, code {c['code_version']}, {c['parameters']} parameters",
             f"- data: `{c['data']['source']}` (seed {c['data']['seed']}); {c['data']['num_train']} train, "
             f"{c['data']['num_val']} val, {c['data']['num_test']} test windows",
             f"- training: {t['seconds']} s, {t['steps']} steps, {t['epochs']} epochs, batch {t['batch_size']} "
             f"({t['machine']})",
             f"- reproduce: `{c['reproduce']}`"]
    if t.get("samples_seen"):
        lines.append(f"- samples seen: {t['samples_seen']}")
    if c.get("tail_thresholds_refit"):
        r = c["tail_thresholds_refit"]
        lines.append(f"- tail-category thresholds refit to the TI's quintiles on {r['windows']} training "
                     f"windows of `{r['data']}` (`python -m model.training.tail_thresholds`): "
                     f"{', '.join(f'{x:.3f}' for x in r['after']['thresholds'])}; the shares of categories "
                     f"0..{len(r['before']['shares']) - 1} were {', '.join(f'{x:.1%}' for x in r['before']['shares'])}")
    lines += ["", *_comparison_table("test", c["test"])]
    if t.get("curve"):
        lines += ["", "Learning curve (validation split, ratios to constant velocity):", "",
                  "| samples seen | minADE_1 / CV | minADE_5 / CV | worst top-1 % minADE_5 / CV |",
                  "|---|---|---|---|"]
        lines += [f"| {int(r['samples'])} | {r.get('minADE_1/cv', float('nan')):.2f} | "
                  f"{r.get('minADE_5/cv', float('nan')):.2f} | "
                  f"{r.get('worst_top1_minADE_5/cv', float('nan')):.2f} |" for r in t["curve"]]
    for spec, block in c.get("real_data", {}).items():
        lines += ["", f"Real data `{spec}` ({block['num_samples']} windows):", "",
                  *_comparison_table(block["split"], block)]
    return "\n".join(lines) + "\n"


def _comparison_table(split: str, block: dict[str, Any]) -> list[str]:
    saml, cv = block["saml"], block["cv"]
    ratio = block.get("ratio") or _ratios(saml, cv)
    lines = [f"| metric ({split}) | SAML | constant velocity | SAML / CV |", "|---|---|---|---|"]
    for k in (k for k in KEYS if k in saml):
        lines.append(f"| {k} | {saml[k]:.3f} | {cv[k]:.3f} | {ratio[k]:.2f} |")
    for k in ("worst_top1", "worst_top5"):
        s, v = saml[k], cv[k]
        lines.append(f"| {k} minADE_5/minFDE_5 | {s['minADE_5']:.2f}/{s['minFDE_5']:.2f} | "
                     f"{v['minADE_5']:.2f}/{v['minFDE_5']:.2f} | {s['minADE_5'] / v['minADE_5']:.2f} |")
    cal = block.get("mode_calibration")
    if cal:
        lines.append(f"\nMode calibration: std of log p between windows {cal['log_prob_std_windows']:.2f}, "
                     f"top-mode share {cal['top_mode_share']}")
    return lines


def write_card(ckpt: str | Path, data: str, summary_json: str | None, datacard_json: str | None,
               command: str, real: list[str] = (), heldout: list[str] = (),
               compare: list[str] = ()) -> dict[str, Any]:
    ckpt = Path(ckpt)
    summary = json.loads(Path(summary_json).read_text()) if summary_json else None
    datacard = json.loads(Path(datacard_json).read_text()) if datacard_json else None
    card = build_card(ckpt, data, summary, datacard, command, real, heldout, compare)
    write_card_files(ckpt.parent, card)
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
    ap.add_argument("--real", action="append", default=[],
                    help="SOURCE:PATH[@SPLIT] of real data to score beside CV too (repeatable; "
                         "split test by default, @all for every window)")
    ap.add_argument("--heldout", action="append", default=[],
                    help="CKPT=SOURCE:PATH: the same recipe's checkpoint scored on that data's test split")
    ap.add_argument("--compare", action="append", default=[],
                    help="LABEL=CKPT: another checkpoint scored on --data's test split, side by side")
    a = ap.parse_args(argv)
    print(format_card(write_card(a.checkpoint, a.data, a.summary, a.datacard, a.command, a.real,
                                 a.heldout, a.compare)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
