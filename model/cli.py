"""The ``saml`` console script (thin: parses arguments and calls the modules that do the work).

Commands::

    saml simulate --profile highway|urban | --preset NAME --scenes N --seed S --out DIR
    saml data stats SOURCE:PATH [--profile P] [--split S] [--json OUT]
    saml data plot  SOURCE:PATH [--index I] [--out PNG]
    saml data convert SOURCE:PATH --profile P --out DIR
    saml data compare SOURCE:A SOURCE:B [--profile P] [--json OUT] [--plot PNG]
    saml train    --data SOURCE:PATH [--data ...] --profile P --epochs E --out RUN_DIR
                  [--ablation none|no_btp|no_iae|no_csm|no_maml] [--seed S] [--resume]
    saml evaluate --checkpoint CKPT | --baseline cv|ca|ctrv  --data SOURCE:PATH [--split test] --json OUT
    saml plot     --checkpoint CKPT --data SOURCE:PATH --out DIR
    saml ablate   --data SOURCE:PATH --profile P --epochs E --out DIR
    saml export   --checkpoint CKPT --format onnx|torchscript --out FILE

(``saml bench ...`` is the ``bench`` package's, ``saml serve`` the service's: ``service.cli``.)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Callable

from model.config import PROFILES, get_profile

Command = Callable[[argparse.Namespace], int]


def _write_json(obj: dict, path: str | None) -> None:
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(obj, indent=2) + "\n")
        print(f"wrote {path}")


def cmd_simulate(args: argparse.Namespace) -> int:
    from model.data.sim import simulate
    from model.data.sim.presets import load_preset

    preset = load_preset(args.preset) if args.preset else None
    if preset and args.profile and args.profile != preset.profile:
        raise ValueError(f"--preset {preset.name} is a {preset.profile} preset, not --profile {args.profile}")
    profile = preset.profile if preset else (args.profile or "highway")
    card = simulate(profile, args.scenes, args.seed, args.out, workers=args.workers,
                    progress=not args.quiet, rates=preset.rates if preset else None,
                    traffic=preset.traffic if preset else None, preset=preset.name if preset else None,
                    sensor=preset.sensor if preset else None)
    md = Path(args.out) / "datacard.md"
    print(md.read_text() if md.is_file() else json.dumps(card, indent=2))
    return 0


def _resolve_profile(spec: str, profile: str | None) -> str:
    from model.data.sources import dataset_profile

    recorded = dataset_profile(spec)
    return profile or recorded or "highway"


def cmd_data_stats(args: argparse.Namespace) -> int:
    from model.data.sources import open_dataset
    from model.data.stats import dataset_stats, format_stats

    profile = _resolve_profile(args.source, args.profile)
    ds = open_dataset(args.source, profile, args.split, progress=True)
    stats = {"source": args.source, "profile": profile, "split": args.split or "all",
             **dataset_stats(ds, get_profile(profile).dt)}
    print(f"{args.source}  profile={profile}  split={stats['split']}")
    print(format_stats(stats))
    _write_json(stats, args.json)
    return 0


def cmd_data_plot(args: argparse.Namespace) -> int:
    from model.data.sources import open_dataset
    from model.plotting import plot_sample

    profile = _resolve_profile(args.source, args.profile)
    ds = open_dataset(args.source, profile, args.split)
    if not 0 <= args.index < len(ds):
        raise ValueError(f"--index {args.index} out of range: {args.source} has {len(ds)} windows")
    print(f"wrote {plot_sample(ds[args.index], args.out)}")
    return 0


def cmd_data_convert(args: argparse.Namespace) -> int:
    from model.data.convert import convert

    counts = convert(args.source.partition(":")[0], args.source.partition(":")[2],
                     get_profile(args.profile), args.out, stride_s=args.stride)
    print(json.dumps(counts, indent=2))
    return 0


def cmd_data_compare(args: argparse.Namespace) -> int:
    from model.data.compare import compare_datasets, format_comparison, plot_comparison
    from model.data.sources import open_dataset

    profile = _resolve_profile(args.a, args.profile)
    sets = [open_dataset(spec, profile, args.split, progress=True) for spec in (args.a, args.b)]
    result = compare_datasets(*sets, get_profile(profile).dt, max_windows=args.max_windows)
    print(format_comparison(result, args.a, args.b))
    if args.plot:
        print(f"wrote {plot_comparison(result, args.a, args.b, args.plot)}")
    result.pop("_values")
    _write_json({"a": args.a, "b": args.b, "profile": profile, "split": args.split or "all", **result},
                args.json)
    return 0


def add_data_commands(sub: argparse._SubParsersAction) -> None:
    data = sub.add_parser("data", help="inspect, plot and convert data sources")
    dsub = data.add_subparsers(dest="data_command", required=True)
    src_help = "SOURCE:PATH with SOURCE in sim, ngsim, highd, commonroad, nuscenes, av2, ethucy"

    st = dsub.add_parser("stats", help="counts and long-tail statistics of a source")
    st.add_argument("source", help=src_help)
    st.add_argument("--profile", choices=sorted(PROFILES), help="default: the shards' profile, else highway")
    st.add_argument("--split", choices=["train", "val", "test"], help="default: all windows")
    st.add_argument("--json", help="also write the statistics to this JSON file")
    st.set_defaults(func=cmd_data_stats)

    pl = dsub.add_parser("plot", help="draw one window (lanes, agents, histories) to a PNG")
    pl.add_argument("source", help=src_help)
    pl.add_argument("--index", type=int, default=0, help="window index (default 0)")
    pl.add_argument("--profile", choices=sorted(PROFILES))
    pl.add_argument("--split", choices=["train", "val", "test"])
    pl.add_argument("--out", default="scene.png", help="PNG path (default scene.png)")
    pl.set_defaults(func=cmd_data_plot)

    cv = dsub.add_parser("convert", help="read a raw source once and write train/val/test shards")
    cv.add_argument("source", help=src_help)
    cv.add_argument("--profile", choices=sorted(PROFILES), required=True)
    cv.add_argument("--out", required=True, help="output folder (gets train/ val/ test/)")
    cv.add_argument("--stride", type=float, default=1.0, help="window stride in seconds (default 1)")
    cv.set_defaults(func=cmd_data_convert)

    cmp = dsub.add_parser("compare", help="distance between two sources' traffic: W1 and KS of speed, "
                                          "accelerations, jerk, yaw rate, headway, gaps, TTC, lane changes, stop-and-go")
    cmp.add_argument("a", help=src_help)
    cmp.add_argument("b", help=src_help)
    cmp.add_argument("--profile", choices=sorted(PROFILES), help="default: A's shards' profile, else highway")
    cmp.add_argument("--split", choices=["train", "val", "test"], help="the same split of both (default: all windows)")
    cmp.add_argument("--max-windows", type=int, help="use at most this many windows of each")
    cmp.add_argument("--json", help="write the distances to this JSON file")
    cmp.add_argument("--plot", help="write the overlaid histograms to this PNG")
    cmp.set_defaults(func=cmd_data_compare)


def cmd_train(args: argparse.Namespace) -> int:
    from model.training.trainer import TrainConfig, train

    overrides = json.loads(args.model_config) if args.model_config else {}
    tc = TrainConfig(data=args.data, profile=args.profile, out=args.out, epochs=args.epochs,
                     batch_size=args.batch_size, seed=args.seed, ablation=args.ablation,
                     max_steps=args.max_steps, max_minutes=args.max_minutes,
                     max_train_samples=args.max_train_samples, train_stride_s=args.stride,
                     init_from=args.init_from, freeze=tuple(args.freeze.split(",")) if args.freeze else (),
                     resume=args.resume, progress=not args.quiet, model_overrides=overrides,
                     eval_every_samples=args.eval_every_samples,
                     refit_mode_head_epochs=args.refit_mode_head, mirror_prob=args.mirror,
                     ema_decay=args.ema, kl_windows=args.kl_windows, val_data=args.val_data or [])
    summary = train(tc)
    print(f"trained {summary['steps']} steps in {summary['train_seconds']} s -> {args.out}/best.pt")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from model.training.evaluate import evaluate, format_metrics

    metrics, _, _ = evaluate(args.data, args.split, checkpoint=args.checkpoint, baseline=args.baseline,
                             profile=args.profile, rank_by=args.rank_by, max_samples=args.max_samples)
    print(format_metrics(metrics))
    _write_json(metrics, args.json)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from model.training.evaluate import plot_forecasts

    idx = [int(i) for i in args.indices.split(",")] if args.indices else None
    if args.out is None and args.html is None:
        print("saml plot: error: give --out FOLDER (PNGs) and/or --html FILE", file=sys.stderr)
        return 2
    for p in plot_forecasts(args.checkpoint, args.data, args.out, args.split, idx, args.worst, args.max_samples,
                            html=args.html):
        print(f"wrote {p}")
    return 0


def cmd_ablate(args: argparse.Namespace) -> int:
    from model.training.ablate import run_ablations

    report = run_ablations(args.data, args.profile, args.epochs, args.out, seed=args.seed,
                           max_minutes=args.max_minutes, max_train_samples=args.max_train_samples,
                           test_data=args.test_data, max_steps=args.max_steps)
    print(report)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from model.export.exporter import export

    m = export(args.checkpoint, args.format, args.out)
    for role, f in m["files"].items():
        print(f"wrote {f['file']}  ({role}, sha256 {f['sha256'][:12]}…)")
    print(f"manifest {args.out}.manifest.json (profile {m['profile']['name']}, source sha256 "
          f"{m['source_checkpoint']['weights_sha256'][:12]}…)")
    return 0


def add_training_commands(sub: argparse._SubParsersAction) -> None:
    from model.config import ABLATIONS

    tr = sub.add_parser("train", help="train a SAML checkpoint")
    tr.add_argument("--data", action="append", required=True, help="SOURCE:PATH (repeatable)")
    tr.add_argument("--profile", choices=sorted(PROFILES), required=True)
    tr.add_argument("--epochs", type=int, default=20)
    tr.add_argument("--out", required=True, help="run folder (last.pt, best.pt, metrics.csv)")
    tr.add_argument("--ablation", choices=ABLATIONS, default="none")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--batch-size", type=int, help="default: the profile's (256 highway, 32 urban)")
    tr.add_argument("--max-steps", type=int, help="stop after this many optimiser steps")
    tr.add_argument("--max-minutes", type=float, help="stop (after checkpointing) past this wall time")
    tr.add_argument("--max-train-samples", type=int, help="random subset of the training split")
    tr.add_argument("--stride", type=float, default=1.0, metavar="SECONDS",
                    help="seconds between training windows of raw sources (recorded data; shard "
                         "folders are cut when simulated); validation stays at 1 (default 1)")
    tr.add_argument("--init-from", help="start from this checkpoint's weights (fine-tuning)")
    tr.add_argument("--freeze", default="", metavar="MODULES",
                    help="comma-separated module prefixes left as loaded, e.g. encoder,perceiver "
                         "(fine-tuning on little data; default: train everything)")
    tr.add_argument("--resume", action="store_true", help="continue from RUN_DIR/last.pt")
    tr.add_argument("--model-config", help='JSON of SAMLConfig overrides, e.g. \'{"d_model": 32}\'')
    tr.add_argument("--eval-every-samples", type=int,
                    help="learning curve: validate every so many training samples (RUN_DIR/val.csv)")
    tr.add_argument("--refit-mode-head", type=int, default=0, metavar="EPOCHS",
                    help="after training, refit best.pt's mode head on frozen features for EPOCHS "
                         "passes; kept if the validation minADE_1 improves (default 0: off)")
    tr.add_argument("--mirror", type=float, default=0.0, metavar="P",
                    help="reflect each training window across its target's heading line with "
                         "probability P (augmentation for small real data sets; default 0: off)")
    tr.add_argument("--ema", type=float, default=0.0, metavar="DECAY",
                    help="validate and write best.pt with an exponential moving average of the "
                         "weights, DECAY per step, e.g. 0.999 (default 0: off)")
    tr.add_argument("--kl-windows", choices=["split", "pooled"], default="split",
                    help="windows the Tail Perceiver's KL weight 1/N counts: the training split's "
                         "(default) or, with --init-from, the start's pretraining windows plus "
                         "the split's (the ELBO over both data sets)")
    tr.add_argument("--val-data", action="append", metavar="SOURCE:PATH",
                    help="validate on the val split of this source instead of --data's (best.pt, "
                         "the learning curve, the mode-head refit), e.g. recorded traffic while "
                         "training on simulation (repeatable)")
    tr.add_argument("--quiet", action="store_true")
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser("evaluate", help="metrics of a checkpoint or a physics baseline (JSON)")
    who = ev.add_mutually_exclusive_group(required=True)
    who.add_argument("--checkpoint")
    who.add_argument("--baseline", choices=["cv", "ca", "ctrv"])
    ev.add_argument("--data", required=True, help="SOURCE:PATH")
    ev.add_argument("--split", default="test", choices=["train", "val", "test"])
    ev.add_argument("--profile", choices=sorted(PROFILES), help="baselines: default highway")
    ev.add_argument("--rank-by", choices=["minFDE_5", "minADE_5"], default="minFDE_5",
                    help="worst-case ranking (default minFDE_5, the paper's Table 3 caption)")
    ev.add_argument("--max-samples", type=int)
    ev.add_argument("--json", help="write the metrics here")
    ev.set_defaults(func=cmd_evaluate)

    pl = sub.add_parser("plot", help="PNG forecasts (red most likely, pink others) incl. worst cases, "
                                     "or one self-contained HTML page of them (--html)")
    pl.add_argument("--checkpoint", required=True)
    pl.add_argument("--data", required=True)
    pl.add_argument("--out", help="folder of PNGs")
    pl.add_argument("--html", help="one self-contained HTML file with every chosen window (the /viz view)")
    pl.add_argument("--split", default="test", choices=["train", "val", "test"])
    pl.add_argument("--indices", help="comma-separated sample indices (default 0)")
    pl.add_argument("--worst", type=int, default=5, help="also plot this many worst cases")
    pl.add_argument("--max-samples", type=int)
    pl.set_defaults(func=cmd_plot)

    ex = sub.add_parser("export", help="export a checkpoint to ONNX or TorchScript (+ manifest)")
    ex.add_argument("--checkpoint", required=True)
    ex.add_argument("--format", choices=["onnx", "torchscript"], required=True)
    ex.add_argument("--out", required=True, help="model.onnx or model.ts (graphs and manifest beside it)")
    ex.set_defaults(func=cmd_export)

    ab = sub.add_parser("ablate", help="train + evaluate the full model and the four ablations")
    ab.add_argument("--data", action="append", required=True)
    ab.add_argument("--test-data", help="evaluate on this SOURCE:PATH (default: --data's test split)")
    ab.add_argument("--profile", choices=sorted(PROFILES), required=True)
    ab.add_argument("--epochs", type=int, default=5)
    ab.add_argument("--out", required=True)
    ab.add_argument("--seed", type=int, default=0)
    ab.add_argument("--max-minutes", type=float, help="per model")
    ab.add_argument("--max-steps", type=int, help="per model: stop after this many optimiser steps")
    ab.add_argument("--max-train-samples", type=int)
    ab.set_defaults(func=cmd_ablate)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="saml", description="SAML long-tail motion forecasting")
    sub = p.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="generate SUMO long-tail traffic windows as shards")
    sim.add_argument("--profile", choices=["highway", "urban"], help="default: the preset's, else highway")
    sim.add_argument("--preset", help="calibrated traffic (model/data/sim/presets/NAME.json), e.g. highway-us101")
    sim.add_argument("--scenes", type=int, required=True, help="number of target windows to write")
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--out", required=True, help="output shard folder")
    sim.add_argument("--workers", type=int, default=2, help="simulation processes (default 2)")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(func=cmd_simulate)

    add_data_commands(sub)
    add_training_commands(sub)
    return p


# Packages outside the serving install (pyproject's core dependencies) and the extra that has them.
EXTRA_OF_MODULE = {"pyarrow": "train", "lxml": "train", "matplotlib": "train", "scipy": "train",
                   "libsumo": "sim", "sumolib": "sim", "optuna": "sim"}


def run(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen command; bad input is a one-line error, exit code 2."""
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ModuleNotFoundError as e:
        extra = EXTRA_OF_MODULE.get((e.name or "").split(".")[0])
        if extra is None:
            raise
        print(f"saml {args.command}: error: this command needs {e.name}, in the [{extra}] extra: "
              f"pip install 'saml[{extra}]' (from a checkout: pip install -e '.[{extra}]')", file=sys.stderr)
        return 2
    except (ValueError, FileNotFoundError) as e:
        print(f"saml {args.command}: error: {e}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
