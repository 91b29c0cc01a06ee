"""The one data plane: request in -> canonical ``Scene`` -> ``Predictor`` -> v1 response out.

REST and gRPC only adapt to it (the KServe/MLServer pattern): they hand it a callable that parses
their wire format into a ``PredictRequest`` and map its exceptions to status codes:

=====================  ==========  ==================
exception              REST        gRPC
=====================  ==========  ==================
``InvalidRequest``     422         INVALID_ARGUMENT
``PayloadTooLarge``    413         RESOURCE_EXHAUSTED
``Overloaded``         503         RESOURCE_EXHAUSTED
``ModelUnavailable``   503         UNAVAILABLE
``PredictionFailed``   503         INTERNAL
=====================  ==========  ==================

All CPU work (parsing, validation, the network) runs in a bounded thread pool so the event loops
stay responsive; at most ``max_pending`` calls queue or run at once, the rest are refused.
The data plane only calls the ``Predictor`` (never the network), so backends and caches added
behind it need no change here.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable, TypeVar

import numpy as np
from pydantic import ValidationError

from model.config import Profile
from model.export.predictor import OrtOptions, Predictor, TargetPrediction, Timing, eligible_targets, load_predictor
from model.scene import DEFAULT_SIZE, AgentTrack, Lane, Scene
from service.observability import ServiceMetrics
from service.schemas import (FieldError, InvalidRequest, LaneIn, ModelCardOut, ModelInfoOut, ModeOut,
                             PredictionOut, PredictRequest, PredictResponse, errors_from_validation)
from service.settings import ServiceSettings

log = logging.getLogger("saml.service")
T = TypeVar("T")

# Timestamps within this of each other count as the same instant (resample_track's tolerance).
TIME_TOLERANCE_S = 1e-3


class ServiceError(Exception):
    """A request the server cannot serve now, through no fault of the request."""

    code = "unavailable"


class ModelUnavailable(ServiceError):
    """The model is not loaded or not warmed up yet."""


class Overloaded(ServiceError):
    code = "overloaded"


class PredictionFailed(ServiceError):
    """The predictor raised or produced non-finite numbers (logged with the traceback)."""

    code = "internal"


class ModelLoadError(RuntimeError):
    """A missing or corrupt model file."""


@dataclass(frozen=True)
class Limits:
    """What one request may carry (from ``ServiceSettings``)."""

    max_agents: int = 256
    max_lanes: int = 512
    max_lane_points: int = 1000
    max_history_points: int = 400
    max_targets: int = 64
    max_coordinate: float = 1e7
    max_id_length: int = 128
    max_speed: float = 200.0

    @classmethod
    def from_settings(cls, s: ServiceSettings) -> "Limits":
        return cls(s.max_agents, s.max_lanes, s.max_lane_points, s.max_history_points, s.max_targets,
                   s.max_coordinate, s.max_id_length, s.max_speed)


@dataclass
class PreparedRequest:
    """A validated request: the canonical scene and what to predict."""

    scene: Scene
    targets: list[str]
    num_modes: int | None
    mc: bool


# ---- validation that needs the limits or the profile ----------------------------------------
def _first_out_of_range(values: list[float] | np.ndarray, limit: float) -> int | None:
    arr = np.abs(np.asarray(values, dtype=np.float64))
    bad = np.flatnonzero(arr > limit)
    return int(bad[0]) if bad.size else None


def check_lanes(lanes: list[LaneIn], limits: Limits) -> list[FieldError]:
    """Lane count, points per lane and coordinates against ``limits``."""
    errors: list[FieldError] = []
    if len(lanes) > limits.max_lanes:
        errors.append(FieldError("lanes", f"{len(lanes)} lanes; the limit is {limits.max_lanes}"))
    for i, lane in enumerate(lanes):
        if len(lane.points) > limits.max_lane_points:
            errors.append(FieldError(f"lanes[{i}].points", f"{len(lane.points)} points; the limit is "
                                                           f"{limits.max_lane_points}"))
        flat = np.asarray(lane.points, dtype=np.float64).reshape(-1)
        j = _first_out_of_range(flat, limits.max_coordinate)
        if j is not None:
            errors.append(FieldError(f"lanes[{i}].points[{j // 2}]",
                                     f"coordinate {flat[j]:.6g} m exceeds the limit "
                                     f"{limits.max_coordinate:.6g} m"))
    return errors


def check_agent_ids(ids: list[str], limits: Limits) -> list[FieldError]:
    """Id length and uniqueness of ``agents[i].id`` (REST/unary requests and stream frames)."""
    errors: list[FieldError] = []
    first_index: dict[str, int] = {}
    for i, agent_id in enumerate(ids):
        if len(agent_id) > limits.max_id_length:
            errors.append(FieldError(f"agents[{i}].id", f"id is {len(agent_id)} characters; the limit is "
                                                        f"{limits.max_id_length}"))
        if agent_id in first_index:
            errors.append(FieldError(f"agents[{i}].id", f"duplicate agent id {agent_id!r} "
                                                        f"(also agents[{first_index[agent_id]}].id)"))
        first_index.setdefault(agent_id, i)
    return errors


def check_limits(req: PredictRequest, limits: Limits) -> list[FieldError]:
    """Counts, sizes, coordinates and id uniqueness against ``limits``."""
    errors: list[FieldError] = []
    if len(req.agents) > limits.max_agents:
        errors.append(FieldError("agents", f"{len(req.agents)} agents; the limit is {limits.max_agents}"))
    errors += check_agent_ids([a.id for a in req.agents], limits)
    for i, a in enumerate(req.agents):
        if len(a.t) > limits.max_history_points:
            errors.append(FieldError(f"agents[{i}].t", f"{len(a.t)} timestamps; the limit is "
                                                       f"{limits.max_history_points}"))
        for name in ("x", "y"):
            j = _first_out_of_range(getattr(a, name), limits.max_coordinate)
            if j is not None:
                errors.append(FieldError(f"agents[{i}].{name}[{j}]",
                                         f"|{name}| = {abs(getattr(a, name)[j]):.6g} m exceeds the "
                                         f"coordinate limit {limits.max_coordinate:.6g} m"))
        for name in ("vx", "vy"):
            values = getattr(a, name)
            j = None if values is None else _first_out_of_range(values, limits.max_speed)
            if j is not None:
                errors.append(FieldError(f"agents[{i}].{name}[{j}]",
                                         f"|{name}| = {abs(values[j]):.6g} m/s exceeds the speed limit "
                                         f"{limits.max_speed:.6g} m/s"))
    errors += check_lanes(req.lanes, limits)
    if req.targets is not None and len(req.targets) > limits.max_targets:
        errors.append(FieldError("targets", f"{len(req.targets)} targets; the limit is {limits.max_targets}"))
    return errors


def history_error(agent_t: list[float], t_now: float, profile: Profile, what: str) -> str | None:
    """Why a target with timestamps ``agent_t`` cannot be forecast at ``t_now``, or None."""
    need = profile.history_seconds
    if agent_t[-1] < t_now - TIME_TOLERANCE_S:
        return (f"{what} is last observed at t={agent_t[-1]:.6g} s, before the scene's current time "
                f"{t_now:.6g} s (the latest timestamp of any agent)")
    have = agent_t[-1] - agent_t[0]
    if have < need - TIME_TOLERANCE_S:
        return (f"{what} has {have:.3f} s of history ({len(agent_t)} timestamps); the {profile.name} "
                f"profile needs {need:.3f} s ({profile.history_steps} steps of {profile.dt} s, "
                f"current frame included)")
    return None


def check_targets(req: PredictRequest, profile: Profile, max_modes: int) -> list[FieldError]:
    """Known, unique targets with the profile's whole history; ``num_modes`` in range."""
    errors: list[FieldError] = []
    if req.num_modes is not None and not 1 <= req.num_modes <= max_modes:
        errors.append(FieldError("num_modes", f"must be in 1..{max_modes} (the model's K), got {req.num_modes}"))
    if not req.targets:
        return errors
    index = {a.id: i for i, a in enumerate(req.agents)}  # ids are unique (check_limits)
    t_now = max(a.t[-1] for a in req.agents)
    seen: set[str] = set()
    for k, tid in enumerate(req.targets):
        if tid in seen:
            errors.append(FieldError(f"targets[{k}]", f"duplicate target id {tid!r}"))
            continue
        seen.add(tid)
        if tid not in index:
            errors.append(FieldError(f"targets[{k}]", f"unknown target id {tid!r}: no agent has this id"))
            continue
        i = index[tid]
        reason = history_error(req.agents[i].t, t_now, profile, f"target {tid!r}")
        if reason:
            errors.append(FieldError(f"agents[{i}].t", reason))
    return errors


def build_scene(req: PredictRequest) -> Scene:
    """The canonical scene of a (validated) request; ``t_now`` is its latest timestamp."""
    agents = []
    for a in req.agents:
        length, width = DEFAULT_SIZE[a.type]
        agents.append(AgentTrack(
            a.id, a.type, np.asarray(a.t), np.asarray(a.x), np.asarray(a.y),
            None if a.vx is None else np.asarray(a.vx), None if a.vy is None else np.asarray(a.vy),
            None if a.heading is None else np.asarray(a.heading),
            length if a.length is None else a.length, width if a.width is None else a.width))
    lanes = [Lane(lane.id, np.asarray(lane.points, dtype=np.float64)) for lane in req.lanes]
    t_now = max(float(a.t[-1]) for a in agents)
    return Scene(req.scene_id or "request", agents, lanes, list(req.targets or []), t_now, source="request")


def prepare(req: PredictRequest, limits: Limits, profile: Profile, max_modes: int,
            default_mc: bool) -> PreparedRequest:
    """Validate ``req`` against the limits and the profile and build its scene.

    Raises:
        InvalidRequest: naming every offending field.
    """
    errors = check_limits(req, limits)
    if errors:  # the target checks assume unique ids and sane sizes
        raise InvalidRequest(errors)
    errors = check_targets(req, profile, max_modes)
    if errors:
        raise InvalidRequest(errors)
    scene = build_scene(req)
    targets = list(req.targets) if req.targets else eligible_targets(scene, profile)
    scene.target_ids = targets
    return PreparedRequest(scene, targets, req.num_modes, default_mc if req.mc is None else req.mc)


# ---- responses --------------------------------------------------------------------------------
def _is_finite(p: TargetPrediction) -> bool:
    arrays = [p.t] + [v for m in p.modes for v in (m.x, m.y, m.scale_x, m.scale_y, m.scale_along, m.scale_across)]
    scalars = [p.tail_index, *p.metrics.values(), *(m.probability for m in p.modes)]
    if p.tail_index_std is not None:
        scalars.append(p.tail_index_std)
    return bool(np.isfinite(scalars).all() and all(np.isfinite(a).all() for a in arrays))


def prediction_out(p: TargetPrediction) -> PredictionOut:
    modes = [ModeOut(probability=m.probability, x=m.x.tolist(), y=m.y.tolist(),
                     scale_x=m.scale_x.tolist(), scale_y=m.scale_y.tolist(),
                     scale_along=m.scale_along.tolist(), scale_across=m.scale_across.tolist())
             for m in p.modes]
    # t_now + k dt in binary floating point: 5.800000000000001 -> 5.8 (nanosecond rounding)
    return PredictionOut(agent_id=p.agent_id, t=np.round(p.t, 9).tolist(), modes=modes, tail_index=p.tail_index,
                         tail_index_std=p.tail_index_std, tail_category=p.tail_category,
                         metrics=dict(p.metrics))


def configure_threads(intra_op_threads: int) -> None:
    """One intra-op pool of ``intra_op_threads`` and a single inter-op thread for torch, so the
    inference workers do not oversubscribe the cores."""
    import torch

    torch.set_num_threads(intra_op_threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already set, or inter-op work already ran: keep what is there
        pass


# ---- the data plane -----------------------------------------------------------------------------
class DataPlane:
    """Owns the predictor, the inference thread pool and the prediction metrics."""

    def __init__(self, settings: ServiceSettings, metrics: ServiceMetrics) -> None:
        self.settings = settings
        self.metrics = metrics
        self.limits = Limits.from_settings(settings)
        self.predictor: Predictor | None = None
        self.load_error: str | None = None
        self.warmed = False
        self.draining = False  # set on shutdown: not ready any more, in-flight calls still served
        self._executor = ThreadPoolExecutor(settings.workers, thread_name_prefix="saml-infer")
        self._pending = 0
        self._pending_lock = threading.Lock()

    # ---- lifecycle --------------------------------------------------------------------------
    def load(self) -> Predictor:
        """Load the configured model (blocking).

        Raises:
            ModelLoadError: no model configured, file missing, corrupt or of the wrong kind.
        """
        path = self.settings.model_path()
        try:
            if path is None:
                raise ModelLoadError("no model configured: pass --checkpoint or --model "
                                     "(or set SAML_CHECKPOINT / SAML_MODEL)")
            if not path.is_file():
                raise ModelLoadError(f"model file not found: {path}")
            backend = self.settings.resolved_backend()
            ort = OrtOptions(intra_op_threads=self.settings.resolved_intra_op_threads()) if backend == "onnx" else None
            predictor = load_predictor(path, backend, self.settings.mc_samples, ort_options=ort)
        except ModelLoadError as e:
            self.load_error = str(e)
            raise
        except Exception as e:  # noqa: BLE001 - any failure to load is reported the same way
            self.load_error = f"cannot load model {path}: {type(e).__name__}: {e}"
            raise ModelLoadError(self.load_error) from e
        self.set_predictor(predictor)
        return predictor

    def set_predictor(self, predictor: Predictor) -> None:
        self.predictor = predictor
        self.load_error = None
        info = self.model_info()
        self.metrics.set_model(info.name, info.version, info.profile, info.backend)

    def warmup(self) -> None:
        """Run the predictor on a synthetic scene (blocking); the service is ready after it.

        Raises:
            ModelLoadError: the backend fails on the warm-up scene.
        """
        if self.predictor is None:
            raise ModelUnavailable(self.not_ready_reason())
        try:
            self.predictor.warmup(self.settings.warmup_iterations)
        except Exception as e:  # noqa: BLE001 - a backend failing at start is a load error
            self.load_error = f"model warm-up failed: {type(e).__name__}: {e}"
            raise ModelLoadError(self.load_error) from e
        self.warmed = True
        self.metrics.model_ready.set(1)

    @property
    def ready(self) -> bool:
        """Loaded, warmed up and not shutting down (what /readyz and gRPC health report)."""
        return self.predictor is not None and self.warmed and not self.draining

    def not_ready_reason(self) -> str:
        if self.draining:
            return "shutting down"
        if self.load_error:
            return self.load_error
        if self.predictor is None:
            return "model not loaded yet"
        return "" if self.warmed else "model loaded, warming up"

    def close(self) -> None:
        self.metrics.model_ready.set(0)
        self._executor.shutdown(wait=True, cancel_futures=False)

    # ---- model description ------------------------------------------------------------------
    def require_predictor(self) -> Predictor:
        if self.predictor is None or not self.warmed:
            raise ModelUnavailable(self.not_ready_reason() or "model not ready")
        return self.predictor

    @property
    def profile(self) -> Profile:
        return self.require_predictor().profile

    def model_info(self) -> ModelInfoOut:
        if self.predictor is None:
            raise ModelUnavailable(self.not_ready_reason())
        info = self.predictor.info
        return ModelInfoOut(name=str(info.get("name", "saml")), version=str(info.get("version", "unknown")),
                            profile=str(info.get("profile", self.predictor.profile.name)),
                            backend=str(info.get("backend", self.predictor.backend.name)))

    def model_card(self) -> ModelCardOut:
        info = self.model_info()
        p = self.predictor
        assert p is not None
        return ModelCardOut(**info.model_dump(), sha256=p.info.get("sha256"), num_modes=p.num_modes,
                            dt=p.profile.dt, history_seconds=p.profile.history_seconds,
                            future_seconds=p.profile.future_seconds, card=dict(p.info.get("card") or {}))

    # ---- execution --------------------------------------------------------------------------
    async def submit(self, fn: Callable[..., T], *args: object) -> T:
        """Run ``fn(*args)`` in the inference pool; refuse when ``max_pending`` calls are queued."""
        with self._pending_lock:
            if self._pending >= self.settings.max_pending:
                raise Overloaded(f"server busy: {self._pending} calls queued or running "
                                 f"(limit {self.settings.max_pending}); retry later")
            self._pending += 1
        try:
            return await asyncio.get_running_loop().run_in_executor(self._executor, fn, *args)
        finally:
            with self._pending_lock:
                self._pending -= 1

    async def predict(self, parse: Callable[[], PredictRequest]) -> PredictResponse:
        """Parse (in the pool), validate, forecast and build the v1 response."""
        self.require_predictor()
        return await self.submit(self.predict_sync, parse)

    def predict_sync(self, parse: Callable[[], PredictRequest]) -> PredictResponse:
        """``predict`` without the pool. Raises only ``InvalidRequest`` and ``ServiceError``."""
        predictor = self.require_predictor()
        try:
            req = parse()
        except ValidationError as e:
            raise InvalidRequest(errors_from_validation(e)) from None
        try:
            prepared = prepare(req, self.limits, predictor.profile, predictor.num_modes, self.settings.mc)
        except InvalidRequest:
            raise
        except Exception as e:  # noqa: BLE001 - a bug here must answer, not kill the worker
            log.exception("could not build the scene of request %r", req.scene_id)
            raise PredictionFailed(f"could not build the scene: {type(e).__name__}: {e}") from e
        preds = self.run(prepared.scene, prepared.targets, prepared.num_modes, prepared.mc)
        return PredictResponse(model=self.model_info(), scene_id=req.scene_id, predictions=preds)

    def run(self, scene: Scene, targets: list[str], num_modes: int | None, mc: bool) -> list[PredictionOut]:
        """The predictor on a validated scene (blocking), with metrics; never raises anything but
        ``ServiceError``."""
        predictor = self.require_predictor()
        if not targets:
            return []
        try:
            timing = Timing()
            preds = predictor.predict(scene, targets, num_modes, mc, timing=timing)
        except Exception as e:  # noqa: BLE001 - a predictor bug must not take the worker down
            log.exception("predictor failed on scene %r (%d targets)", scene.scene_id, len(targets))
            raise PredictionFailed(f"prediction failed: {type(e).__name__}: {e}") from e
        backend = self.model_info().backend
        self.metrics.observe_timing(backend, timing.preprocess, timing.inference, timing.postprocess)
        bad = [p.agent_id for p in preds if not _is_finite(p)]
        if bad:
            log.error("non-finite model output for scene %r, targets %s", scene.scene_id, bad)
            raise PredictionFailed(f"the model produced non-finite output for targets {bad}")
        for p in preds:
            self.metrics.observe_prediction(p.tail_index, p.tail_category)
        return [prediction_out(p) for p in preds]
