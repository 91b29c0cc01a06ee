"""Train and evaluate the full model and the four ablations of the paper's Table 5 on the same
data and seed, with the constant-velocity baseline as a row, and write Markdown tables in the
layouts of Table 5 (components x models; worst-case and all) and Table 3 (models x top 1-5 %).

Every cell is ``minADE_5 / minFDE_5`` in metres; worst cases are ranked by each model's own
``minFDE_5``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from model.training.evaluate import evaluate
from model.training.trainer import TrainConfig, train

# Table 5's letters: A no BTP, B no IAE, C no CSM, D no MAML, E the full model.
VARIANTS = (("A", "no_btp"), ("B", "no_iae"), ("C", "no_csm"), ("D", "no_maml"), ("E", "none"))
COMPONENTS = (("BTP", "no_btp"), ("IAE", "no_iae"), ("CSM", "no_csm"), ("MAML", "no_maml"))


def _cell(m: dict[str, Any], key: str | None) -> str:
    src = m if key is None else m[key]
    return f"{src['minADE_5']:.2f}/{src['minFDE_5']:.2f}"


def table5(results: dict[str, dict[str, Any]]) -> str:
    """Paper Table 5 layout: component check marks, then Top 1-3 % and All rows."""
    head = "| Comp. | " + " | ".join(letter for letter, _ in VARIANTS) + " |"
    lines = [head, "|---" * (len(VARIANTS) + 1) + "|"]
    for comp, abl in COMPONENTS:
        marks = ["✗" if a == abl else "✓" for _, a in VARIANTS]
        lines.append(f"| {comp} | " + " | ".join(marks) + " |")
    for p in (1, 2, 3):
        lines.append(f"| Top {p}% | " + " | ".join(_cell(results[a], f"worst_top{p}") for _, a in VARIANTS) + " |")
    lines.append("| All | " + " | ".join(_cell(results[a], None) for _, a in VARIANTS) + " |")
    return "\n".join(lines)


def table3(results: dict[str, dict[str, Any]], baseline: dict[str, Any]) -> str:
    """Paper Table 3 layout: one row per model, columns Top 1..5 % and All."""
    lines = ["| Model | Top 1% | Top 2% | Top 3% | Top 4% | Top 5% | All |", "|---" * 7 + "|"]
    rows = [("CV (baseline)", baseline)] + [(f"{letter}: {abl}" if abl != "none" else "E: SAML (full)", results[abl])
                                            for letter, abl in VARIANTS]
    for name, m in rows:
        cells = [_cell(m, f"worst_top{p}") for p in range(1, 6)] + [_cell(m, None)]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run_ablations(data: list[str], profile: str, epochs: int, out: str | Path, seed: int = 0,
                  max_minutes: float | None = None, max_train_samples: int | None = None,
                  test_data: str | None = None, **train_kw: Any) -> str:
    """Train the five variants into ``out/<ablation>/`` and write ``out/ablation.{md,json}``."""
    out = Path(out)
    test = test_data or data[0]
    results: dict[str, dict[str, Any]] = {}
    seconds: dict[str, float] = {}
    for _, abl in VARIANTS:
        run = out / abl
        summary = train(TrainConfig(data=data, profile=profile, out=str(run), epochs=epochs, seed=seed,
                                    ablation=abl, max_minutes=max_minutes,
                                    max_train_samples=max_train_samples, **train_kw))
        seconds[abl] = summary["train_seconds"]
        results[abl], _, _ = evaluate(test, "test", checkpoint=str(run / "best.pt"))
    baseline, _, _ = evaluate(test, "test", baseline="cv", profile=profile)
    budget = f"{train_kw['max_steps']} steps" if train_kw.get("max_steps") else f"{epochs} epochs"
    md = (f"# Ablations ({profile}; train {', '.join(data)}; test {test} split test; seed {seed}; "
          f"{budget})\n\nminADE_5 / minFDE_5 in metres; worst cases ranked by each model's own "
          f"minFDE_5; n = {baseline['num_samples']} test windows.\n\n## Table 5 layout\n\n{table5(results)}\n\n"
          f"## Table 3 layout\n\n{table3(results, baseline)}\n\nTraining seconds: "
          + ", ".join(f"{a} {s:.0f}" for a, s in seconds.items()) + "\n")
    out.mkdir(parents=True, exist_ok=True)
    (out / "ablation.md").write_text(md)
    (out / "ablation.json").write_text(json.dumps({"results": results, "cv": baseline, "train_seconds": seconds},
                                                  indent=2) + "\n")
    return md
