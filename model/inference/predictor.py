"""One ``Predictor`` (scene in, predictions out) over three backends: eager PyTorch, TorchScript
and ONNX Runtime. REST, gRPC and the benchmarks all call it.

The pipeline per call: ``transforms.build_samples`` over the targets (each in its frame,
resampled to the profile, padded; ``Predictor.prepare``) -> ``collate`` -> agent and lane slots no target uses
trimmed (``trim_padding``) -> backend -> outputs back to the caller's frame (positions and
absolute future times) with modes sorted by probability (``Predictor.run_prepared``).

Laplace scales: the model predicts them along the target frame's axes (along and across the
target's heading); ``scale_along``/``scale_across`` are those. ``scale_x``/``scale_y`` are the
world-axis scales of the same per-axis deviations, ``|cos h| s_along + |sin h| s_across`` and
``|sin h| s_along + |cos h| s_across`` (an axis-aligned bound; exact when h is a multiple of 90°).
"""

from __future__ import annotations

import time
import hashlib
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from model.inference.device import check_device, onnx_providers, torch_device
from model.config import Profile, get_profile
from model.saml.tail_metrics import METRIC_NAMES
from model.scene import Batch, Lane, Scene
from model.transforms import LaneSegments, Sample, build_samples, collate, from_target_frame, future_times

OUTPUT_NAMES = ("loc", "scale", "prob", "ti", "ti_std", "metrics", "category")
INPUT_NAMES = ("hist", "hist_mask", "agent_type", "agent_size", "lanes", "lane_mask")
BACKENDS = ("onnx", "torchscript", "torch")


@dataclass
class ModePrediction:
    probability: float
    x: np.ndarray  # [Tf] world frame
    y: np.ndarray
    scale_x: np.ndarray
    scale_y: np.ndarray
    scale_along: np.ndarray  # [Tf] along the target's heading at t_now
    scale_across: np.ndarray


@dataclass
class TargetPrediction:
    agent_id: str
    t: np.ndarray  # [Tf] absolute future times
    modes: list[ModePrediction]  # sorted by descending probability
    tail_index: float
    tail_index_std: float | None
    tail_category: int
    metrics: dict[str, float]


@dataclass
class Timing:
    """Seconds spent per stage of one ``Predictor.predict`` call (of one shared forward for
    ``run_prepared``: inference and postprocess cover every call of the batch)."""

    preprocess: float = 0.0
    inference: float = 0.0
    postprocess: float = 0.0


@dataclass
class PreparedCall:
    """One call's targets pre-processed (``Predictor.prepare``), ready for a forward that
    ``Predictor.run_prepared`` may share with other calls.

    Attributes:
        samples: one padded target-centric sample per target.
        targets: the target ids, in ``samples`` order.
        num_modes: modes to return per target (1..K).
        mc: whether the Tail Index's Monte Carlo std is wanted (such calls run alone).
        lane_shapes: ``[len(samples), L, D]`` cached lane shape features, or None to encode
            the lanes in the forward.
        preprocess_s: seconds ``prepare`` took.
    """

    samples: list[Sample]
    targets: list[str]
    num_modes: int
    mc: bool
    lane_shapes: np.ndarray | None
    preprocess_s: float


class Backend(Protocol):
    """What a backend runs: the graphs of ``model.export.graphs`` on numpy inputs."""

    name: str

    def run(self, inputs: dict[str, np.ndarray], mc: bool) -> dict[str, np.ndarray]: ...

    def lane_shapes(self, lanes: np.ndarray, lane_mask: np.ndarray) -> np.ndarray: ...

    def run_cached(self, inputs: dict[str, np.ndarray], lane_shapes: np.ndarray) -> dict[str, np.ndarray]: ...


def mc_noise_matrix(samples: int, num_noise: int, seed: int) -> np.ndarray:
    """The fixed ``[S, num_noise]`` standard normals every backend feeds to the MC graph."""
    g = torch.Generator().manual_seed(seed)
    return torch.randn(samples, num_noise, generator=g).numpy()


class TorchBackend:
    """Eager PyTorch on a loaded checkpoint, on the CPU or a CUDA device (``model.inference.device``)."""

    name = "torch"

    def __init__(self, net: torch.nn.Module, mc_noise: np.ndarray, device: str = "cpu") -> None:
        self.device = torch_device(device)
        # SAML: forward_tensors(_cached) and lane_shapes are its own methods, not nn.Module's
        self.net: Any = net.eval().to(self.device)
        self.mc_noise = self._on(mc_noise)

    def _on(self, array: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(array).to(self.device)

    def _t(self, inputs: dict[str, np.ndarray]) -> list[torch.Tensor]:
        return [self._on(inputs[k]) for k in INPUT_NAMES]

    @staticmethod
    def _out(out) -> dict[str, np.ndarray]:
        return {k: v.cpu().numpy() for k, v in zip(OUTPUT_NAMES, out)}

    @torch.inference_mode()
    def run(self, inputs: dict[str, np.ndarray], mc: bool) -> dict[str, np.ndarray]:
        return self._out(self.net.forward_tensors(*self._t(inputs), self.mc_noise if mc else None))

    @torch.inference_mode()
    def lane_shapes(self, lanes: np.ndarray, lane_mask: np.ndarray) -> np.ndarray:
        return self.net.lane_shapes(self._on(lanes), self._on(lane_mask)).cpu().numpy()

    @torch.inference_mode()
    def run_cached(self, inputs: dict[str, np.ndarray], lane_shapes: np.ndarray) -> dict[str, np.ndarray]:
        return self._out(self.net.forward_tensors_cached(*self._t(inputs), self._on(lane_shapes)))


class TorchScriptBackend(TorchBackend):
    """A ``saml export --format torchscript`` file (methods forward, forward_mc, lane_shapes,
    forward_cached), on the CPU or a CUDA device."""

    name = "torchscript"

    def __init__(self, path: Path, mc_noise: np.ndarray, device: str = "cpu") -> None:
        self.device = torch_device(device)
        self.module = torch.jit.load(str(path), map_location=self.device).eval()
        self.mc_noise = self._on(mc_noise)

    @torch.inference_mode()
    def run(self, inputs: dict[str, np.ndarray], mc: bool) -> dict[str, np.ndarray]:
        t = self._t(inputs)
        return self._out(self.module.forward_mc(*t, self.mc_noise) if mc else self.module(*t))

    @torch.inference_mode()
    def lane_shapes(self, lanes: np.ndarray, lane_mask: np.ndarray) -> np.ndarray:
        return self.module.lane_shapes(self._on(lanes), self._on(lane_mask)).cpu().numpy()

    @torch.inference_mode()
    def run_cached(self, inputs: dict[str, np.ndarray], lane_shapes: np.ndarray) -> dict[str, np.ndarray]:
        return self._out(self.module.forward_cached(*self._t(inputs), self._on(lane_shapes)))


@dataclass
class OrtOptions:
    """ONNX Runtime session settings (measured by ``saml bench model``)."""

    intra_op_threads: int = 1
    inter_op_threads: int = 1
    allow_spinning: bool = True
    optimization: str = "all"  # all | extended | basic | disabled


class OnnxBackend:
    """The ONNX files of ``saml export --format onnx`` on ONNX Runtime: its CPU provider, or with
    ``device="cuda"`` its CUDA provider (TensorRT's first where installed)."""

    name = "onnx"

    def __init__(self, files: dict[str, Path], mc_noise: np.ndarray, options: OrtOptions | None = None,
                 device: str = "cpu") -> None:
        import onnxruntime as ort

        providers = onnx_providers(device)

        o = options or OrtOptions()
        so = ort.SessionOptions()
        so.intra_op_num_threads = o.intra_op_threads
        so.inter_op_num_threads = o.inter_op_threads
        so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        so.graph_optimization_level = {
            "all": ort.GraphOptimizationLevel.ORT_ENABLE_ALL,
            "extended": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED,
            "basic": ort.GraphOptimizationLevel.ORT_ENABLE_BASIC,
            "disabled": ort.GraphOptimizationLevel.ORT_DISABLE_ALL}[o.optimization]
        so.add_session_config_entry("session.intra_op.allow_spinning", "1" if o.allow_spinning else "0")
        self.sessions = {role: ort.InferenceSession(str(p), so, providers=providers)
                         for role, p in files.items()}
        # the exporter drops inputs a graph never reads (e.g. lanes in the no_iae ablation)
        self.input_names = {role: {i.name for i in sess.get_inputs()} for role, sess in self.sessions.items()}
        self.mc_noise = mc_noise.astype(np.float32)

    def _run(self, role: str, feeds: dict[str, np.ndarray]) -> list[np.ndarray]:
        _check_gru_batches(role, feeds)
        names = self.input_names[role]
        return self.sessions[role].run(None, {k: v for k, v in feeds.items() if k in names})

    def run(self, inputs: dict[str, np.ndarray], mc: bool) -> dict[str, np.ndarray]:
        feeds = {k: inputs[k] for k in INPUT_NAMES}
        if mc:
            feeds["mc_noise"] = self.mc_noise
        return dict(zip(OUTPUT_NAMES, self._run("mc" if mc else "full", feeds)))

    def lane_shapes(self, lanes: np.ndarray, lane_mask: np.ndarray) -> np.ndarray:
        return self._run("lane_shapes", {"lanes": lanes, "lane_mask": lane_mask})[0]

    def run_cached(self, inputs: dict[str, np.ndarray], lane_shapes: np.ndarray) -> dict[str, np.ndarray]:
        feeds = {k: inputs[k] for k in INPUT_NAMES}
        feeds["lane_shapes"] = lane_shapes
        return dict(zip(OUTPUT_NAMES, self._run("cached", feeds)))


def _check_gru_batches(role: str, feeds: dict[str, np.ndarray]) -> None:
    """ONNX Runtime aborts the whole process (no Python exception) on a GRU over zero
    sequences: refuse the inputs that would give one, naming the axis.

    Raises:
        ValueError: an empty batch, fewer than ``MIN_AGENT_SLOTS`` agent slots, or (in the
            graphs that encode lanes) fewer than ``MIN_LANE_SLOTS`` lane slots.
    """
    if "hist" in feeds and (feeds["hist"].shape[0] < 1 or feeds["hist"].shape[1] < MIN_AGENT_SLOTS):
        raise ValueError(f"hist: shape {feeds['hist'].shape}: the graph needs a batch of >= 1 and >= "
                         f"{MIN_AGENT_SLOTS} agent slots (the target and one neighbour slot, masked if empty)")
    if role != "cached" and "lanes" in feeds and (feeds["lanes"].shape[0] < 1
                                                  or feeds["lanes"].shape[1] < MIN_LANE_SLOTS):
        raise ValueError(f"lanes: shape {feeds['lanes'].shape}: the {role} graph needs a batch of >= 1 and >= "
                         f"{MIN_LANE_SLOTS} lane slot (masked if the map has none)")


class LaneCache:
    """Frame-invariant lane shape features per map, keyed by the map's content (LRU).

    A map is the scene's lane list; its key hashes every lane id and point, so a changed map is
    a new entry. Shapes are computed on segments centred at their own first point, in float64
    before the float32 cast, so large world coordinates (UTM) lose no precision.

    Bounded in bytes (``max_bytes``: segment points, masks and shape features of every entry),
    and optionally in entries (``capacity``); the least recently used maps go first, and a map
    larger than ``max_bytes`` on its own is computed but not kept.
    """

    def __init__(self, capacity: int | None = None, max_bytes: int = 64 * 1024 * 1024) -> None:
        self.capacity = capacity
        self.max_bytes = max_bytes
        self._items: "OrderedDict[str, tuple[LaneSegments, np.ndarray]]" = OrderedDict()
        self._lock = threading.Lock()  # the service may call from several worker threads
        self.hits = self.misses = 0
        self.nbytes = 0

    @staticmethod
    def key(lanes: list[Lane]) -> str:
        h = hashlib.blake2b(digest_size=16)
        for lane in lanes:
            h.update(lane.id.encode())
            h.update(np.ascontiguousarray(lane.points, dtype=np.float64).tobytes())
        return h.hexdigest()

    @staticmethod
    def entry_bytes(entry: tuple[LaneSegments, np.ndarray]) -> int:
        seg, shapes = entry
        return int(seg.points.nbytes + seg.mask.nbytes + shapes.nbytes)

    def __len__(self) -> int:
        return len(self._items)

    def get(self, lanes: list[Lane], profile: Profile, backend: Backend) -> tuple[LaneSegments, np.ndarray]:
        k = self.key(lanes)
        with self._lock:
            if k in self._items:
                self.hits += 1
                self._items.move_to_end(k)
                return self._items[k]
            self.misses += 1
        seg = LaneSegments.of(lanes, profile)
        if len(seg):
            centred = np.where(seg.mask[..., None], seg.points - seg.points[:, :1], 0.0)
            shapes = backend.lane_shapes(centred[None].astype(np.float32), seg.mask[None])[0]
        else:  # a map without lanes: probe the feature width once
            probe = backend.lane_shapes(np.zeros((1, 1, profile.lane_points, 2), np.float32),
                                        np.ones((1, 1, profile.lane_points), bool))
            shapes = np.zeros((0, probe.shape[-1]), dtype=np.float32)
        self._put(k, (seg, shapes))
        return seg, shapes

    def _put(self, k: str, entry: tuple[LaneSegments, np.ndarray]) -> None:
        size = self.entry_bytes(entry)
        if size > self.max_bytes:
            return
        with self._lock:
            if k in self._items:  # another thread computed it meanwhile
                return
            self._items[k] = entry
            self.nbytes += size
            while self.nbytes > self.max_bytes or (self.capacity is not None and len(self._items) > self.capacity):
                _, old = self._items.popitem(last=False)
                self.nbytes -= self.entry_bytes(old)


def batch_inputs(batch: Batch) -> dict[str, np.ndarray]:
    """The backend inputs of a ``Batch`` (float32, bool masks, int64 types)."""
    return {k: getattr(batch, k).numpy() for k in INPUT_NAMES}


AGENT_INPUTS = ("hist", "hist_mask", "agent_type", "agent_size")
LANE_INPUTS = ("lanes", "lane_mask")
# ONNX Runtime aborts the process (no Python exception) on a GRU over zero sequences: the
# neighbour GRU needs one agent slot besides the target, the lane GRU one lane slot.
MIN_AGENT_SLOTS, MIN_LANE_SLOTS = 2, 1


def _used_slots(valid: np.ndarray, minimum: int) -> int:
    """``[B, S]`` slot validity -> slots to keep: up to the last slot any sample uses."""
    used = np.flatnonzero(valid.any(0))
    return max(int(used[-1]) + 1 if used.size else 0, minimum)


def trim_padding(inputs: dict[str, np.ndarray], lane_shapes: np.ndarray | None = None
                 ) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """Drop the agent and lane slots that no sample of the batch uses (``build_sample`` pads to
    the profile's maxima; padded slots are masked, so the outputs do not change, measured
    bit-identical on ONNX Runtime, but every slot costs time: ~25 us per agent slot at batch 1).
    Keeps at least ``MIN_AGENT_SLOTS`` and ``MIN_LANE_SLOTS`` slots."""
    agents = _used_slots(np.asarray(inputs["hist_mask"].any(-1)), MIN_AGENT_SLOTS)
    lanes = _used_slots(np.asarray(inputs["lane_mask"].any(-1)), MIN_LANE_SLOTS)
    out = {k: v[:, :agents] if k in AGENT_INPUTS else v[:, :lanes] if k in LANE_INPUTS else v
           for k, v in inputs.items()}
    return out, None if lane_shapes is None else lane_shapes[:, :lanes]


@dataclass
class Predictor:
    """Forecasts for the targets of a scene with one backend.

    Attributes:
        backend: the backend that runs the network.
        profile: the model's profile (input is resampled to it).
        num_modes: K of the model.
        info: model name, version, profile, backend, sha256, card.
        lane_cache: per-map lane shape features, or None to encode lanes on every call.
        max_neighbours: neighbours each target's sample keeps, nearest first (None: the
            profile's ``max_agents``, what the model trained with); see :meth:`limit_neighbours`.
    """

    backend: Backend
    profile: Profile
    num_modes: int
    info: dict[str, Any] = field(default_factory=dict)
    lane_cache: LaneCache | None = field(default_factory=LaneCache)
    max_neighbours: int | None = None

    def limit_neighbours(self, n: int | None) -> None:
        """Keep at most ``n`` neighbours per target (None: the profile's). The forward's cost over
        many targets grows with the agent slots (the neighbour GRU encodes every neighbour in each
        target's frame), so a planner's frame of 20 targets runs faster with fewer; the forecasts
        and the Tail Index then see only the nearest ``n`` (the README measures what it costs).

        Raises:
            ValueError: ``n`` outside 1..``profile.max_agents``.
        """
        if n is not None and not 1 <= n <= self.profile.max_agents:
            raise ValueError(f"max_neighbours must be in 1..{self.profile.max_agents} (the {self.profile.name} "
                             f"profile's), got {n}")
        self.max_neighbours = n

    @classmethod
    def from_checkpoint(cls, path: str | Path, mc_samples: int | None = None,
                        lane_cache: bool = True, device: str = "cpu") -> "Predictor":
        """A predictor on a training checkpoint (eager PyTorch backend)."""
        from model.inference.manifest import MC_SEED
        from model.inference.checkpoint import load_checkpoint

        ck = load_checkpoint(path)
        cfg = ck.cfg
        model: Any = ck.model  # SAML (its normalizer and num_noise)
        info = {"name": "saml", "version": ck.raw.get("code_version", "unknown"), "profile": cfg.profile,
                "backend": "torch", "sha256": ck.sha256, "ablation": cfg.ablation,
                "num_modes": cfg.num_modes, "num_categories": cfg.num_categories, "source": str(path),
                "metric_normalization": {"mean": model.normalizer.mean.tolist(),
                                         "std": model.normalizer.std.tolist()},
                "card": ck.raw.get("card") or {"data": ck.raw.get("data"),
                                               "metrics": ck.raw.get("metrics", {}).get("val")}}
        noise = mc_noise_matrix(mc_samples or cfg.btp_mc_samples, model.num_noise, MC_SEED)
        return cls(TorchBackend(model, noise, device), get_profile(cfg.profile), cfg.num_modes, info,
                   LaneCache() if lane_cache else None)

    @classmethod
    def from_export(cls, path: str | Path, backend: str, mc_samples: int | None = None,
                    lane_cache: bool = True, ort_options: OrtOptions | None = None,
                    device: str = "cpu") -> "Predictor":
        """A predictor on a ``saml export`` file (``.onnx`` or TorchScript ``.ts``)."""
        from model.inference.manifest import ExportError, read_manifest

        path = Path(path)
        m = read_manifest(path)
        if m["backend_format"] != backend:
            raise ExportError(f"{path} is a {m['backend_format']} export, not {backend}")
        noise = mc_noise_matrix(mc_samples or m["mc_samples"], m["num_noise"], m["mc_seed"])
        if backend == "onnx":
            impl: Backend = OnnxBackend({r: path.parent / f["file"] for r, f in m["files"].items()},
                                        noise, ort_options, device)
        else:
            impl = TorchScriptBackend(path, noise, device)
        info = {"name": m["name"], "version": m["version"], "profile": m["profile"]["name"],
                "backend": backend, "sha256": m["source_checkpoint"]["weights_sha256"],
                "ablation": m["config"]["ablation"], "num_modes": m["num_modes"],
                "num_categories": m["config"]["num_categories"], "source": str(path),
                "metric_normalization": m["normalization"], "card": m.get("card", {})}
        return cls(impl, get_profile(m["profile"]["name"]), m["num_modes"], info,
                   LaneCache() if lane_cache else None)

    # ---------------------------------------------------------------------------------------
    def required_history(self) -> float:
        """Seconds of history a target needs (the profile's, current frame included)."""
        return self.profile.history_seconds

    def run_batch(self, batch: Batch, mc: bool = False) -> dict[str, np.ndarray]:
        """Raw backend outputs (target frame) for a collated batch (full path, no cache)."""
        return self.backend.run(batch_inputs(batch), mc)

    def predict(self, scene: Scene, targets: list[str], num_modes: int | None = None,
                mc: bool = False, timing: Timing | None = None) -> list[TargetPrediction]:
        """Forecast ``targets`` of ``scene`` (world frame in and out); ``timing``, if given, gets
        this call's seconds per stage (a per-call object, so concurrent calls don't mix).

        With the lane cache on and no Monte Carlo, the scene's lanes are encoded once per map
        content and only their per-target poses are computed per call.
        """
        call = self.prepare(scene, targets, num_modes, mc)
        preds = self.run_prepared([call], timing)[0]
        if timing is not None:
            timing.preprocess += call.preprocess_s
        return preds

    def prepare(self, scene: Scene, targets: list[str], num_modes: int | None = None,
                mc: bool = False) -> PreparedCall:
        """The pre-processing of ``predict``: each target's padded sample (and its cached lane
        shapes), with nothing run on the network yet.

        Raises:
            ValueError: ``num_modes`` outside 1..K, or a target not observed at ``t_now``.
        """
        k = self.num_modes if num_modes is None else num_modes
        if not 1 <= k <= self.num_modes:
            raise ValueError(f"num_modes must be in 1..{self.num_modes}, got {k}")
        t0 = time.perf_counter()
        cache = None if mc else self.lane_cache
        if not targets:
            return PreparedCall([], [], k, mc, None, 0.0)
        segments, shapes = cache.get(scene.lanes, self.profile, self.backend) if cache is not None \
            else (LaneSegments.of(scene.lanes, self.profile), None)
        samples = build_samples(scene, list(targets), self.profile, max_agents=self.max_neighbours,
                                segments=segments)
        lane_shapes = None if shapes is None else self._gather_shapes(samples, shapes)
        return PreparedCall(samples, list(targets), k, mc, lane_shapes, time.perf_counter() - t0)

    def run_prepared(self, calls: list[PreparedCall], timing: Timing | None = None
                     ) -> list[list[TargetPrediction]]:
        """One forward over the targets of every call (they must agree on ``mc`` and on the
        lane cache), split back per call. (Offline, 8 simulated highway frames in one ONNX
        forward took 1.3 ms per frame against 2.2 ms one by one; in the 2-core service,
        batching concurrent calls lost more to padding every scene to the largest and to
        thread hand-offs than it saved: the service batches only with ``--batch-wait-ms``.)"""
        rows = [s for c in calls for s in c.samples]
        if not rows:
            return [[] for _ in calls]
        if len({(c.mc, c.lane_shapes is None) for c in calls if c.samples}) > 1:
            raise ValueError("run_prepared: calls with and without mc (or the lane cache) cannot share a forward")
        first = next(c for c in calls if c.samples)
        t0 = time.perf_counter()
        batch = collate(rows)
        cached = first.lane_shapes is not None
        inputs, lane_shapes = trim_padding(batch_inputs(batch), np.concatenate(
            [c.lane_shapes for c in calls if c.samples]) if cached else None)
        t1 = time.perf_counter()
        out = self.backend.run_cached(inputs, lane_shapes) if lane_shapes is not None \
            else self.backend.run(inputs, first.mc)
        t2 = time.perf_counter()
        preds = self._to_world(batch, out, [t for c in calls for t in c.targets],
                               [c.num_modes for c in calls for _ in c.samples], first.mc)
        if timing is not None:  # preprocess: the batching part (``prepare`` is timed per call)
            timing.preprocess, timing.inference, timing.postprocess = t1 - t0, t2 - t1, time.perf_counter() - t2
        split, start = [], 0
        for c in calls:
            split.append(preds[start:start + len(c.samples)])
            start += len(c.samples)
        return split

    def _gather_shapes(self, samples, shapes: np.ndarray) -> np.ndarray:
        """``[B, L, D]`` cached shape features in each sample's lane order (zeros for padding)."""
        index = np.stack([s.lane_index for s in samples])  # [B, L]
        out = np.zeros(index.shape + (shapes.shape[1],), dtype=np.float32)
        valid = index >= 0
        if valid.any():
            out[valid] = shapes[index[valid]]
        return out

    def warmup(self, iterations: int = 3) -> None:
        """Run the backend on a synthetic scene so the first real call is not slow."""
        from model.scene import AgentTrack, Lane

        t = np.arange(0, self.profile.history_seconds + 1e-9, self.profile.dt)
        scene = Scene("warmup", [AgentTrack("w", "vehicle", t, 10 * t, 0 * t),
                                 AgentTrack("n", "vehicle", t, 10 * t + 20, 0 * t + 3.5)],
                      [Lane("l", np.array([[-50.0, 0.0], [150.0, 0.0]]))], ["w"], t_now=float(t[-1]))
        for _ in range(iterations):
            self.predict(scene, ["w"])
            self.predict(scene, ["w"], mc=True)

    def _to_world(self, batch: Batch, out: dict[str, np.ndarray], targets: list[str], ks: list[int],
                  mc: bool) -> list[TargetPrediction]:
        origin, theta = batch.origin.numpy(), batch.theta.numpy()
        loc_w = from_target_frame(out["loc"].astype(np.float64), origin, theta)  # [B, K, Tf, 2]
        c, s = np.abs(np.cos(theta))[:, None, None], np.abs(np.sin(theta))[:, None, None]
        s_al, s_ac = out["scale"][..., 0], out["scale"][..., 1]
        sx, sy = c * s_al + s * s_ac, s * s_al + c * s_ac
        preds = []
        for b, (tid, k) in enumerate(zip(targets, ks, strict=True)):
            order = np.argsort(-out["prob"][b], kind="stable")[:k]
            modes = [ModePrediction(float(out["prob"][b, m]), loc_w[b, m, :, 0], loc_w[b, m, :, 1],
                                    sx[b, m], sy[b, m], s_al[b, m], s_ac[b, m]) for m in order]
            preds.append(TargetPrediction(
                agent_id=tid, t=future_times(float(batch.t_now[b]), self.profile), modes=modes,
                tail_index=float(out["ti"][b]),
                tail_index_std=float(out["ti_std"][b]) if mc else None,
                tail_category=int(out["category"][b]),
                metrics={n: float(v) for n, v in zip(METRIC_NAMES, out["metrics"][b])}))
        return preds


def eligible_targets(scene: Scene, profile: Profile) -> list[str]:
    """Vehicles observed at ``t_now`` with the profile's whole history (the default targets)."""
    need = profile.history_seconds - 1e-6
    out = []
    for a in scene.agents:
        if a.type != "vehicle":
            continue
        seen = a.t[a.t <= scene.t_now + 1e-6]
        if seen.size and abs(seen[-1] - scene.t_now) < 1e-6 and scene.t_now - seen[0] >= need:
            out.append(a.id)
    return out


def load_predictor(path: str | Path, backend: str | None = None, mc_samples: int | None = None,
                   lane_cache: bool = True, ort_options: OrtOptions | None = None,
                   device: str = "cpu") -> Predictor:
    """A predictor on a checkpoint (``.pt``: torch backend) or an exported model (``.onnx``:
    onnx, ``.ts``: torchscript) on ``device`` (cpu or cuda). ``backend`` defaults to the file's
    kind and must match it.

    Raises:
        ValueError: an unknown suffix, backend or device; DeviceUnavailable: cuda is not here.
    """
    check_device(device)
    path = Path(path)
    kind = {".pt": "torch", ".onnx": "onnx", ".ts": "torchscript"}.get(path.suffix)
    if kind is None:
        raise ValueError(f"{path}: expected a .pt checkpoint, a .onnx or a .ts export")
    backend = backend or kind
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend != kind:
        raise ValueError(f"{path} runs on the {kind} backend, not {backend}"
                         + (" (export it first: saml export --format onnx|torchscript)" if kind == "torch" else ""))
    if kind == "torch":
        return Predictor.from_checkpoint(path, mc_samples, lane_cache, device)
    return Predictor.from_export(path, backend, mc_samples, lane_cache, ort_options, device)
