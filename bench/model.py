"""``saml bench model``: per-backend model latency, each backend in a process of its own.

For every backend (onnx, torchscript, torch) a worker process loads the model, builds the
typical scene of SPEC §6 (per target: 32 neighbours, 64 lanes x 20 points, highway profile)
at batch 1, 8 and 32, and times one forward ``--runs`` times after ``--warmup`` calls:

- ``full``: the whole graph, lanes encoded in the call;
- ``cached``: lane shapes from the per-map cache (static map), the rest in the call -- what the
  service runs for a map it has seen;
- ``predict``: ``Predictor.predict`` end to end on a scene at batch 1 (pre-processing from raw
  tracks, the cached graph, conversion back to the world frame).

The backend is fed what ``Predictor.predict`` feeds it: agent and lane slots that no sample uses
are trimmed (``trim_padding``; a no-op on the typical scene, which fills every slot).

Separate processes matter: PyTorch's idle OpenMP threads slow ONNX Runtime down when both live
in one process. The default backend is the one with the lowest cached p50 at batch 1. For ONNX
the report also gives each graph's node count after ONNX Runtime's optimisation
(``onnx_nodes``): at batch 1 the per-node overhead is a large share of the latency.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

BATCHES = (1, 8, 32)
BACKEND_FILES = {"onnx": "model.onnx", "torchscript": "model.ts", "torch": None}


def typical_scene(profile, neighbours: int = 32, lanes: int = 64, seed: int = 0):
    """One target on a multi-lane road with ``neighbours`` vehicles and ``lanes`` long lane
    polylines, sized so every slot of the padded sample is used (the SPEC §6 scene)."""
    from model.scene import AgentTrack, Lane, Scene

    rng = np.random.default_rng(seed)
    t = np.arange(0, profile.history_seconds + 1e-9, 0.1)
    agents = [AgentTrack("target", "vehicle", t, 25 * t, np.zeros_like(t))]
    for i in range(neighbours):
        x0, lane = rng.uniform(-60, 60), rng.integers(-2, 3)
        v = rng.uniform(18, 32)
        agents.append(AgentTrack(f"n{i}", "vehicle", t, x0 + v * t, np.full_like(t, 3.6 * lane)))
    span = profile.lane_points * profile.lane_spacing  # one segment per lane polyline
    lanes_ = [Lane(f"l{j}", np.stack([np.linspace(-30 + (j // 8) * span * 0.3, span * 0.95 - 30 + (j // 8) * span * 0.3,
                                                  profile.lane_points),
                                      np.full(profile.lane_points, 3.6 * (j % 8 - 4))], -1)) for j in range(lanes)]
    return Scene("typical", agents, lanes_, ["target"], t_now=float(t[-1]))


def _percentiles(samples: list[float]) -> dict[str, float]:
    a = np.asarray(samples) * 1e3
    return {"p50_ms": round(float(np.percentile(a, 50)), 3), "p99_ms": round(float(np.percentile(a, 99)), 3),
            "mean_ms": round(float(a.mean()), 3)}


def _time(fn, runs: int, warmup: int) -> dict[str, float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return _percentiles(out)


def onnx_node_counts(path: str) -> dict[str, int]:
    """Nodes of each graph of an ONNX export after ONNX Runtime's full graph optimisation (what
    runs per call; at batch 1 on the CPU the per-node overhead is a large part of the latency)."""
    import onnx
    import onnxruntime as ort

    from model.inference.manifest import read_manifest

    counts = {}
    with tempfile.TemporaryDirectory() as tmp:
        for role, f in read_manifest(Path(path))["files"].items():
            so = ort.SessionOptions()
            so.log_severity_level = 3  # the "hardware-specific optimised model" warning
            so.optimized_model_filepath = str(Path(tmp) / f"{role}.onnx")
            ort.InferenceSession(str(Path(path).parent / f["file"]), so, providers=["CPUExecutionProvider"])
            counts[role] = len(onnx.load(so.optimized_model_filepath).graph.node)
    return counts


def worker(backend: str, path: str, runs: int, warmup: int, threads: int, scene_spec: str | None,
           device: str = "cpu") -> dict[str, Any]:
    """Measure one backend in this process (called in a subprocess)."""
    import torch

    torch.set_num_threads(threads)
    from model.inference.predictor import OrtOptions, batch_inputs, load_predictor, trim_padding
    from model.transforms import LaneSegments, build_sample, collate

    p = load_predictor(path, backend, ort_options=OrtOptions(intra_op_threads=threads), device=device)
    scene = typical_scene(p.profile) if scene_spec is None else _sim_scene(scene_spec, p.profile)
    target = scene.target_ids[0]
    seg = LaneSegments.of(scene.lanes, p.profile)
    sample = build_sample(scene, target, p.profile, segments=seg)
    _, shapes = p.lane_cache.get(scene.lanes, p.profile, p.backend)
    res: dict[str, Any] = {"full": {}, "cached": {}}
    for b in BATCHES:
        # as Predictor.predict feeds the backend: slots no sample uses trimmed
        inputs, lane_shapes = trim_padding(batch_inputs(collate([sample] * b)),
                                           p._gather_shapes([sample] * b, shapes))
        res["full"][str(b)] = _time(lambda: p.backend.run(inputs, False), runs, warmup)
        res["cached"][str(b)] = _time(lambda: p.backend.run_cached(inputs, lane_shapes), runs, warmup)
    res["predict"] = {"1": _time(lambda: p.predict(scene, [target]), runs, warmup)}
    res["threads"] = {"torch_intra_op": torch.get_num_threads(), "ort_intra_op": threads, "ort_inter_op": 1,
                      "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS")}
    if backend == "onnx":
        res["onnx_nodes"] = onnx_node_counts(path)
    res["scene"] = {"agents": int(sample.hist_mask.any(-1).sum()), "lanes": int(sample.lane_mask.any(-1).sum()),
                    "lane_points": int(sample.lane_mask.shape[1]), "agent_slots": int(inputs["hist"].shape[1]),
                    "lane_slots": int(inputs["lanes"].shape[1])}
    return res


def _sim_scene(spec: str, profile):
    """The densest window of a shard source, as a scene of its target (tracks rebuilt from the
    padded sample in the target frame)."""
    from model.data.sources import open_dataset
    from model.scene import AgentTrack, Lane, Scene

    ds = open_dataset(spec, profile.name, "test")
    best = max((ds[i] for i in range(min(len(ds), 500))), key=lambda s: int(s.hist_mask.any(-1).sum()))
    t = best.t_now - profile.dt * np.arange(profile.history_steps - 1, -1, -1)
    agents = []
    for i in range(best.hist.shape[0]):
        m = best.hist_mask[i].astype(bool)
        if m.any():
            h = best.hist[i][m]
            agents.append(AgentTrack(f"a{i}", "vehicle", t[m], h[:, 0], h[:, 1], h[:, 2], h[:, 3],
                                     np.arctan2(h[:, 5], h[:, 4])))
    lanes = [Lane(f"l{j}", best.lanes[j][best.lane_mask[j]]) for j in range(best.lanes.shape[0]) if best.lane_mask[j].any()]
    return Scene(best.scene_id, agents, lanes, ["a0"], t_now=best.t_now)


def _export_is_current(path: str, checkpoint: str) -> bool:
    """An export in ``--export-dir`` is reused only if it was made from this checkpoint by this
    code version (an export left by older code would measure the older graph)."""
    from model.inference.manifest import ExportError, read_manifest
    from model.inference.checkpoint import code_version, file_sha256

    try:
        m = read_manifest(path)
    except (ExportError, OSError, ValueError, KeyError):
        return False
    return (m["source_checkpoint"]["file_sha256"] == file_sha256(checkpoint)
            and m.get("exporter_version") == code_version())


def run_bench(checkpoint: str, out_json: str | None = None, runs: int = 200, warmup: int = 30,
              threads: int = 1, scene: str | None = None, export_dir: str | None = None,
              backends: tuple[str, ...] = ("onnx", "torchscript", "torch"), device: str = "cpu") -> dict[str, Any]:
    """Export ``checkpoint`` and time each backend in a process of its own on ``device``.

    Raises:
        DeviceUnavailable: ``device`` is cuda and a backend asked for cannot run there.
    """
    from model.export.exporter import export
    from model.inference.device import onnx_providers, torch_device

    if "onnx" in backends:
        onnx_providers(device)
    if {"torch", "torchscript"} & set(backends):
        torch_device(device)

    tmp = Path(export_dir or tempfile.mkdtemp(prefix="saml-bench-"))
    paths = {"torch": checkpoint}
    for b in backends:
        if BACKEND_FILES[b]:
            paths[b] = str(tmp / BACKEND_FILES[b])
            if not _export_is_current(paths[b], checkpoint):
                export(checkpoint, b, paths[b])
    results = {}
    for b in backends:
        cmd = [sys.executable, "-m", "bench.model", "--worker", b, "--model", paths[b],
               "--runs", str(runs), "--warmup", str(warmup), "--threads", str(threads), "--device", device]
        if scene:
            cmd += ["--scene", scene]
        env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            raise RuntimeError(f"benchmark worker {b} failed:\n{proc.stderr[-3000:]}")
        results[b] = json.loads(proc.stdout.strip().splitlines()[-1])
    default = min(results, key=lambda b: results[b]["cached"]["1"]["p50_ms"])
    report = {
        "backends": {b: {n: r["cached"][n] for n in r["cached"]} for b, r in results.items()},
        "default": default,
        "full_graph": {b: r["full"] for b, r in results.items()},
        "predict_end_to_end": {b: r["predict"] for b, r in results.items()},
        "ratio_to_torch": {b: {n: round(r["cached"][n]["p50_ms"] / results["torch"]["cached"][n]["p50_ms"], 3)
                               for n in r["cached"]} for b, r in results.items()} if "torch" in results else {},
        "threads": {b: r["threads"] for b, r in results.items()},
        **({"onnx_nodes": results["onnx"]["onnx_nodes"]} if "onnx" in results else {}),
        "scene": {**next(iter(results.values()))["scene"], "source": scene or "typical (SPEC §6)"},
        "runs": runs, "warmup": warmup, "checkpoint": checkpoint, "device": device,
    }
    print(format_report(report))
    if out_json:
        Path(out_json).parent.mkdir(parents=True, exist_ok=True)
        Path(out_json).write_text(json.dumps(report, indent=2) + "\n")
    return report


def format_report(r: dict[str, Any]) -> str:
    sc = r["scene"]
    lines = [f"scene: {sc['source']} — {sc['agents']} agents, {sc['lanes']} lanes x {sc['lane_points']} points; "
             f"{r['runs']} runs after {r['warmup']} warm-up, each backend in its own process",
             "| backend | path | batch 1 p50/p99 ms | batch 8 p50/p99 ms | batch 32 p50/p99 ms | ratio to torch (b1) |",
             "|---|---|---|---|---|---|"]
    for b in r["backends"]:
        for path, table in (("cached lanes", r["backends"][b]), ("full graph", r["full_graph"][b])):
            cells = [f"{table[n]['p50_ms']:.2f} / {table[n]['p99_ms']:.2f}" for n in ("1", "8", "32")]
            ratio = ""
            if "torch" in r["backends"]:
                base = (r["backends"] if path == "cached lanes" else r["full_graph"])["torch"]["1"]["p50_ms"]
                ratio = f"{table['1']['p50_ms'] / base:.2f}"
            lines.append(f"| {b} | {path} | " + " | ".join(cells) + f" | {ratio} |")
    for b, e in r["predict_end_to_end"].items():
        lines.append(f"predict() end to end, batch 1, {b}: p50 {e['1']['p50_ms']:.2f} ms, p99 {e['1']['p99_ms']:.2f} ms")
    if "onnx_nodes" in r:
        lines.append("onnx graph nodes after ORT optimisation: "
                     + ", ".join(f"{role} {n}" for role, n in r["onnx_nodes"].items()))
    lines.append(f"default backend: {r['default']} (lowest cached p50 at batch 1); threads: "
                 + json.dumps(next(iter(r["threads"].values()))))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.model")
    ap.add_argument("--worker", choices=list(BACKEND_FILES), required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--warmup", type=int, default=30)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--scene")
    ap.add_argument("--device", default="cpu")
    a = ap.parse_args(argv)
    print(json.dumps(worker(a.worker, a.model, a.runs, a.warmup, a.threads, a.scene, a.device)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
