"""Where the cached ONNX graph's time goes at a planner's batch: ONNX Runtime's profiler over one
forward of the densest test windows of a source (one intra-op thread), summed by operator type
and by node.

    python -m bench.onnx_profile data/export/highway.onnx sim:data/sim-highway [--batch 20] [--runs 50]
"""
import argparse
import collections
import json
import tempfile
import time
from pathlib import Path

import onnxruntime as ort

from model.data.sources import open_dataset
from model.inference.manifest import onnx_paths
from model.inference.predictor import INPUT_NAMES, OrtOptions, batch_inputs, load_predictor, trim_padding
from model.transforms import collate


def kernel_shares(profile_json: str) -> tuple[collections.Counter, collections.Counter]:
    """Kernel microseconds per operator type and per node name from an ORT profile file."""
    by_op: collections.Counter = collections.Counter()
    by_node: collections.Counter = collections.Counter()
    for event in json.loads(Path(profile_json).read_text()):
        if event.get("cat") == "Node" and event["name"].endswith("_kernel_time"):
            by_op[event["args"]["op_name"]] += event["dur"]
            by_node[event["name"].removesuffix("_kernel_time")] += event["dur"]
    return by_op, by_node


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("export", help="the .onnx of saml export --format onnx")
    ap.add_argument("data", help="SOURCE:PATH whose densest test windows make the batch")
    ap.add_argument("--batch", type=int, default=20)
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args(argv)

    p = load_predictor(args.export, "onnx", ort_options=OrtOptions(intra_op_threads=1))
    ds = open_dataset(args.data, p.profile.name, "test")
    windows = [ds[i] for i in range(min(len(ds), 500))]
    samples = sorted(windows, key=lambda s: -int(s.hist_mask.any(-1).sum()))[:args.batch]
    inputs, _ = trim_padding(batch_inputs(collate(samples)))
    feeds = {k: inputs[k] for k in INPUT_NAMES}
    feeds["lane_shapes"] = p.backend.lane_shapes(inputs["lanes"], inputs["lane_mask"])

    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.enable_profiling = True
    so.profile_file_prefix = str(Path(tempfile.mkdtemp(prefix="saml-ort-profile-")) / "cached")
    cached = str(onnx_paths(args.export)["cached"])
    sess = ort.InferenceSession(cached, so, providers=["CPUExecutionProvider"])
    names = {i.name for i in sess.get_inputs()}
    feeds = {k: v for k, v in feeds.items() if k in names}
    for _ in range(5):
        sess.run(None, feeds)
    t0 = time.perf_counter()
    for _ in range(args.runs):
        sess.run(None, feeds)
    mean_ms = (time.perf_counter() - t0) / args.runs * 1e3
    by_op, by_node = kernel_shares(sess.end_profiling())

    total = sum(by_op.values())
    print(f"batch {len(samples)}: {inputs['hist'].shape[1]} agent slots, {inputs['lanes'].shape[1]} lane slots; "
          f"{mean_ms:.1f} ms per forward with the profiler on ({args.runs} runs)")
    print("share of kernel time by operator type:")
    for op, us in by_op.most_common(args.top):
        print(f"  {op:24s} {100 * us / total:5.1f} %")
    print("by node:")
    for node, us in by_node.most_common(args.top):
        print(f"  {node[:72]:72s} {100 * us / total:5.1f} %")


if __name__ == "__main__":
    main()
