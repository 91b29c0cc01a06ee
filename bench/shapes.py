"""Static vs dynamic ONNX shapes: the cached graph exported for the typical scene at batch 1
with fixed shapes, against the dynamic-axes export of `saml export` (given as argv[1], default
/tmp/bench_hw/model.onnx from `saml bench model --export-dir /tmp/bench_hw`).

    python -m bench.shapes [path/to/model.onnx]
"""
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from model.export import graphs
from bench.model import typical_scene
from model.inference.checkpoint import load_checkpoint
from model.inference.predictor import batch_inputs
from model.transforms import build_sample, collate


def main(argv: list[str]) -> None:
    torch.set_num_threads(1)
    src = Path(argv[0] if argv else "/tmp/bench_hw/model.onnx")
    dynamic = str(src.with_suffix("")) + ".cached.onnx"
    static = str(Path(tempfile.mkdtemp()) / "static_cached.onnx")
    ck = load_checkpoint("models/highway/model.pt")
    net = ck.model.eval()
    profile = ck.cfg.profile_obj
    inp = batch_inputs(collate([build_sample(typical_scene(profile), "target", profile)]))
    with torch.no_grad():
        shapes = net.lane_shapes(torch.from_numpy(inp["lanes"]), torch.from_numpy(inp["lane_mask"])).numpy()
    args = tuple(torch.from_numpy(inp[k]) for k in graphs.INPUTS) + (torch.from_numpy(shapes),)
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")
        torch.onnx.export(graphs.CachedGraph(net).eval(), args, static, dynamo=False, opset_version=17,
                          input_names=[*graphs.INPUTS, "lane_shapes"], output_names=list(graphs.OUTPUTS))
    so = ort.SessionOptions()
    so.intra_op_num_threads = so.inter_op_num_threads = 1
    feeds = {**{k: inp[k] for k in graphs.INPUTS}, "lane_shapes": shapes}
    for path in (static, dynamic):
        sess = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
        names_in = {i.name for i in sess.get_inputs()}
        f = {k: v for k, v in feeds.items() if k in names_in}
        for _ in range(30):
            sess.run(None, f)
        times = []
        for _ in range(300):
            t0 = time.perf_counter()
            sess.run(None, f)
            times.append(time.perf_counter() - t0)
        print(f"{path} p50 {np.percentile(times, 50) * 1e3:.3f} ms p99 {np.percentile(times, 99) * 1e3:.3f} ms")


if __name__ == "__main__":
    main(sys.argv[1:])
