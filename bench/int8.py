"""Dynamic int8 quantisation of the cached ONNX graph against the float32 export it comes from.

ONNX Runtime's ``quantize_dynamic`` stores the MatMul weights as int8 and quantises their
activations per call (its GRU kernels have no int8 form, so the recurrences stay float32). This
script measures whether that pays on the CPU and what it costs in accuracy:

- p50 / p99 of the cached graph at batch 1 and 20 on the typical scene (SPEC §6), float32 and
  int8 interleaved, one intra-op thread;
- minADE_K (all modes), minADE_1 and each output's largest difference on the first simulated
  test windows.

    python -m bench.int8 data/export/highway.onnx sim:data/sim-highway [--windows 300]
"""
import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort
from onnxruntime.quantization import QuantType, quantize_dynamic

from bench.model import typical_scene
from model.data.sources import open_dataset
from model.inference.manifest import onnx_paths
from model.inference.predictor import INPUT_NAMES, OUTPUT_NAMES, OrtOptions, batch_inputs, load_predictor
from model.transforms import LaneSegments, build_sample, collate


def _session(path: str) -> ort.InferenceSession:
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    return ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])


def _p50_p99(sess: ort.InferenceSession, feeds: dict[str, np.ndarray], runs: int = 200, warmup: int = 30
             ) -> tuple[float, float]:
    for _ in range(warmup):
        sess.run(None, feeds)
    ms = []
    for _ in range(runs):
        t0 = time.perf_counter()
        sess.run(None, feeds)
        ms.append((time.perf_counter() - t0) * 1e3)
    return float(np.percentile(ms, 50)), float(np.percentile(ms, 99))


def _ade(out: dict[str, np.ndarray], fut: np.ndarray, fut_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per window: minADE over all modes and the ADE of the most likely mode. ``loc`` [B, K, T, 2]."""
    d = np.linalg.norm(out["loc"] - fut[:, None], axis=-1)
    d = (d * fut_mask[:, None]).sum(-1) / fut_mask.sum(-1)[:, None]
    return d.min(1), d[np.arange(len(d)), out["prob"].argmax(1)]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("export", help="the .onnx of saml export --format onnx")
    ap.add_argument("data", help="SOURCE:PATH whose test windows score the accuracy")
    ap.add_argument("--windows", type=int, default=300)
    args = ap.parse_args(argv)

    cached = str(onnx_paths(args.export)["cached"])
    int8 = str(Path(tempfile.mkdtemp(prefix="saml-int8-")) / "cached.int8.onnx")
    quantize_dynamic(cached, int8, weight_type=QuantType.QInt8, op_types_to_quantize=["MatMul"])
    p = load_predictor(args.export, "onnx", ort_options=OrtOptions(intra_op_threads=1))
    sessions = {"float32": _session(cached), "int8": _session(int8)}
    names = {i.name for i in sessions["float32"].get_inputs()}

    def feeds_of(samples) -> dict[str, np.ndarray]:
        inputs = batch_inputs(collate(samples))
        feeds = {k: inputs[k] for k in INPUT_NAMES}
        feeds["lane_shapes"] = p.backend.lane_shapes(inputs["lanes"], inputs["lane_mask"])
        return {k: v for k, v in feeds.items() if k in names}

    scene = typical_scene(p.profile)
    sample = build_sample(scene, scene.target_ids[0], p.profile, segments=LaneSegments.of(scene.lanes, p.profile))
    for batch in (1, 20):
        feeds = feeds_of([sample] * batch)
        for rep in range(2):
            row = "  ".join("%s %.2f / %.2f ms" % (k, *_p50_p99(s, feeds)) for k, s in sessions.items())
            print(f"typical scene, batch {batch}, pass {rep + 1}: {row}")

    ds = open_dataset(args.data, p.profile.name, "test")
    n = min(len(ds), args.windows)
    scores: dict[str, list[np.ndarray]] = {k: [] for k in sessions}
    max_diff = dict.fromkeys(OUTPUT_NAMES, 0.0)
    for i in range(0, n, 20):
        samples = [ds[j] for j in range(i, min(n, i + 20))]
        feeds = feeds_of(samples)
        fut = np.stack([s.fut for s in samples])
        mask = np.stack([s.fut_mask for s in samples]).astype(float)
        outs = {k: dict(zip(OUTPUT_NAMES, s.run(None, feeds))) for k, s in sessions.items()}
        for k, o in outs.items():
            scores[k].append(np.stack(_ade(o, fut, mask)))
        for k in OUTPUT_NAMES:
            max_diff[k] = max(max_diff[k], float(np.abs(outs["float32"][k] - outs["int8"][k]).max()))
    for k, parts in scores.items():
        m = np.concatenate(parts, axis=1).mean(1)
        print(f"{k}: minADE_K {m[0]:.4f} m, minADE_1 {m[1]:.4f} m ({n} test windows)")
    print("largest difference int8 vs float32 per output: "
          + ", ".join(f"{k} {v:.3g}" for k, v in max_diff.items()))


if __name__ == "__main__":
    main()
