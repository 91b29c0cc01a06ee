"""Where the server's CPU time goes under load: py-spy samples of the running ``saml serve``
(``py-spy record --pid PID --format raw``: one collapsed stack and its count per line), each
sample charged to the innermost frame that belongs to a known stage.

Stages (first match from the leaf up): the network (``model/saml``, ORT / TorchScript calls),
preprocessing (``model.transforms``: ``build_sample``, resampling, lane segments, collate),
postprocessing (back to the world frame, response objects), request parsing and validation
(pydantic, JSON, ``service.schemas`` / ``dataplane`` checks), stream state (``service.streaming``),
gRPC message conversion, the gRPC runtime, HTTP (uvicorn / h11 / starlette / FastAPI),
metrics (prometheus_client), the asyncio event loop, and everything else. Idle threads are not
sampled, so the shares are of busy time.
"""

from __future__ import annotations

import cProfile
import pstats
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Callable

FRAME = re.compile(r"^(?P<func>.*?) \((?P<file>[^()]*?)(?::(?P<line>\d+))?\)$")

# (stage, file substring, function names or None for any) — checked per frame, leaf first.
STAGES: tuple[tuple[str, str, frozenset[str] | None], ...] = (
    ("network", "model/saml/", None),
    ("network", "onnxruntime/", None),
    ("network", "torch/jit/", None),
    ("network", "model/inference/predictor.py", frozenset({"run", "run_cached", "lane_shapes", "_run"})),
    ("preprocess", "model/transforms.py", None),
    ("preprocess", "model/inference/predictor.py", frozenset({"get", "key", "_gather_shapes", "batch_inputs",
                                                             "trim_padding", "_used_slots"})),
    ("postprocess", "model/inference/predictor.py", frozenset({"_to_world"})),
    ("postprocess", "service/dataplane.py", frozenset({"prediction_out", "_is_finite"})),
    ("stream_state", "service/streaming.py", None),
    ("parse_validate", "pydantic", None),
    ("parse_validate", "service/schemas.py", None),
    ("parse_validate", "json/", None),
    ("parse_validate", "service/dataplane.py", frozenset({"prepare", "check_limits", "check_targets",
                                                        "check_lanes", "build_scene", "history_error",
                                                        "_first_out_of_range"})),
    ("grpc_convert", "service/grpc_server.py", frozenset({"request_dict", "frame_dict", "prediction_message",
                                                         "frame_result_message", "_lane_dict", "parse"})),
    ("grpc_convert", "google/protobuf", None),
    ("metrics", "prometheus_client", None),
    ("grpc_runtime", "grpc/", None),
    ("http", "uvicorn/", None),
    ("http", "h11/", None),
    ("http", "starlette/", None),
    ("http", "fastapi/", None),
    ("event_loop", "asyncio/", None),
)


def frame_stage(frame: str) -> str | None:
    m = FRAME.match(frame.strip())
    if not m:
        return None
    file, func = m.group("file"), m.group("func")
    for stage, needle, funcs in STAGES:
        if needle in file and (funcs is None or func in funcs):
            return stage
    return None


def stack_stage(stack: str) -> str:
    """The stage of one collapsed stack (``root;...;leaf``)."""
    for frame in reversed(stack.split(";")):
        stage = frame_stage(frame)
        if stage is not None:
            return stage
    return "other"


def summarize_raw(text: str) -> dict[str, object]:
    """Samples per stage and each stage's share of the busy samples (percent)."""
    counts: Counter[str] = Counter()
    for line in text.splitlines():
        stack, _, n = line.rstrip().rpartition(" ")
        if not stack or not n.isdigit():
            continue
        counts[stack_stage(stack)] += int(n)
    total = sum(counts.values())
    shares = {k: round(100.0 * v / total, 1) for k, v in counts.most_common()} if total else {}
    return {"samples": total, "share_percent": shares}


def py_spy() -> str | None:
    """The py-spy executable beside this Python or on PATH, if installed."""
    import sys

    here = Path(sys.executable).with_name("py-spy")
    return str(here) if here.is_file() else shutil.which("py-spy")


def start_recording(pid: int, seconds: float, out: Path, rate: int = 200) -> subprocess.Popen:
    """``py-spy record`` of ``pid`` for ``seconds`` into ``out`` (raw collapsed stacks).

    Raises:
        FileNotFoundError: py-spy is not installed (``pip install py-spy``).
    """
    exe = py_spy()
    if exe is None:
        raise FileNotFoundError("py-spy is not installed: pip install py-spy==0.4.1 (or run without "
                                "--profile-server)")
    out.parent.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen([exe, "record", "--pid", str(pid), "--duration", str(max(1, int(seconds))),
                             "--rate", str(rate), "--nonblocking", "--format", "raw", "-o", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def print_cprofile(run: Callable[[], object], sort: str, lines: int = 40) -> None:
    """``run()`` under cProfile; the ``lines`` top entries by ``sort`` to stdout (the offline
    cost tools' ``--profile``)."""
    prof = cProfile.Profile()
    prof.enable()
    run()
    prof.disable()
    pstats.Stats(prof, stream=sys.stdout).sort_stats(sort).print_stats(lines)
