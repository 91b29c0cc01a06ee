"""Learning curves: validation metrics against training samples seen, as CV ratios.

Reads the ``val.csv`` that ``saml train --eval-every-samples N`` writes in each run folder and
draws one line per run in three panels (minADE_1, minADE_5, worst top-1 % minADE_5, each over
constant velocity on the same validation windows; lower is better, 1 = CV). Reference points
measured elsewhere (e.g. the MLP yardstick of ``../shared/anchors``) are drawn as markers from a
JSON list of ``{"label", "samples", "minADE_1/cv", "minADE_5/cv", "worst_top1_minADE_5/cv"}``::

    python -m model.training.curves runs/highway runs/exp/base --reference mlp.json \\
        --out docs/figures/learning_curves_highway.png
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

PANELS = (("minADE_1/cv", "minADE$_1$ / CV"), ("minADE_5/cv", "minADE$_5$ / CV"),
          ("worst_top1_minADE_5/cv", "worst top-1 % minADE$_5$ / CV"))


def read_curve(run: str | Path) -> list[dict[str, float]]:
    """The rows of ``RUN/val.csv`` (or of the CSV file itself) as floats."""
    path = Path(run)
    path = path / "val.csv" if path.is_dir() else path
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def plot_curves(runs: dict[str, list[dict[str, float]]], out: str | Path,
                references: list[dict] | None = None, title: str = "") -> Path:
    """One PNG with the three panels of ``PANELS``; ``runs`` maps a label to its rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(1, len(PANELS), figsize=(5 * len(PANELS), 5), sharex=True)
    for ax, (key, label) in zip(axes, PANELS):
        for name, rows in runs.items():
            pts = [(r["samples"], r[key]) for r in rows if key in r]
            if pts:
                ax.plot(*zip(*pts), marker=".", label=name)
        for ref in references or []:
            if key in ref:
                ax.scatter([ref["samples"]], [ref[key]], marker="*", s=120, zorder=5,
                           label=ref["label"])
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("training samples seen")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06 + 0.04 * ((len(labels) - 1) // 3), 1, 1))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="run folders (or val.csv files); LABEL=PATH to name one")
    ap.add_argument("--reference", help="JSON list of reference points (module docstring)")
    ap.add_argument("--title", default="")
    ap.add_argument("--out", required=True, help="PNG")
    args = ap.parse_args(argv)
    runs = {}
    for spec in args.runs:
        label, _, path = spec.rpartition("=")
        runs[label or Path(path).name] = read_curve(path)
    refs = json.loads(Path(args.reference).read_text()) if args.reference else None
    print(plot_curves(runs, args.out, refs, args.title))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
