"""Markdown comparison of ``saml evaluate`` JSON files (one row per model or baseline), in the
units the paper reports: RMSE per second (NGSIM/highD), minADE/minFDE/MR and worst-case subsets.

    python -m model.training.report NAME=run.json [NAME=...] --out results.md
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def results_table(named: dict[str, dict]) -> str:
    first = next(iter(named.values()))
    rmse = sorted((k for k in first if k.startswith("RMSE_")), key=lambda k: int(k[5:-1]))
    head = ["model", *[k.replace("RMSE_", "RMSE ") for k in rmse], "minADE_5", "minFDE_5", "MR_5",
            "top 1 % minADE_5/minFDE_5", "top 5 % minADE_5/minFDE_5"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for name, m in named.items():
        cells = [f"{m[k]:.2f}" for k in rmse] + [f"{m['minADE_5']:.2f}", f"{m['minFDE_5']:.2f}", f"{m['MR_5']:.2f}"]
        cells += [f"{m[w]['minADE_5']:.2f}/{m[w]['minFDE_5']:.2f}" for w in ("worst_top1", "worst_top5")]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append(f"\nn = {first['num_samples']} test windows of `{first.get('data')}` (split {first.get('split')}); "
                 f"worst cases ranked by each model's own {first.get('worst_rank_by', 'minFDE_5')}.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m model.training.report")
    ap.add_argument("runs", nargs="+", help="NAME=path/to/evaluate.json")
    ap.add_argument("--out", help="write the Markdown here")
    a = ap.parse_args(argv)
    named = {}
    for item in a.runs:
        name, _, path = item.partition("=")
        named[name] = json.loads(Path(path).read_text())
    md = results_table(named)
    print(md)
    if a.out:
        Path(a.out).write_text(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
