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
``DeadlineExceeded``   503         DEADLINE_EXCEEDED
``PredictionFailed``   503         INTERNAL
=====================  ==========  ==================

All CPU work (parsing, validation, the network) runs in a bounded thread pool so the event loops
stay responsive; at most ``max_pending`` calls queue or run at once, the rest are refused. Each
call has a deadline (``request_timeout_s``, or a gRPC client's shorter one): past it the call is
answered at once, and its work is dropped where it has not started (a queued call never runs, a
running one stops at its next stage). A failure's exception class and text go to the log with an
error id; the client gets the id only.
The data plane only calls the ``Predictor`` (never the network), so backends and caches added
behind it need no change here.
"""

from __future__ import annotations

import asyncio
import contextvars
import logging
import secrets
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Literal, TypeVar

import numpy as np
from pydantic import ValidationError

from model.config import Profile
from model.inference.predictor import (OrtOptions, PreparedCall, Predictor, TargetPrediction, Timing, eligible_targets,
                                       load_predictor)
from model.scene import DEFAULT_SIZE, AgentTrack, Lane, Scene
from service.lanes import check_lane_budget, crop_lanes, crop_radius
from service.micro_batcher import MicroBatcher
from service.observability import ServiceMetrics
from model.saml.tail_metrics import METRIC_NAMES
from service.security import CURRENT_CLIENT, AccessPolicy
from service.tail_events import TailEvent, TailEventBuffer, top_metrics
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


class DeadlineExceeded(ServiceError):
    """The call did not finish within its deadline; its remaining work is dropped."""

    code = "deadline_exceeded"


def new_error_id() -> str:
    """A short id that ties a client's error answer to the server's log line."""
    return secrets.token_hex(4)


def internal_error(what: str) -> PredictionFailed:
    """A ``PredictionFailed`` for the client (no exception class or text), after logging the
    exception being handled with its id (call it in an ``except`` block)."""
    error_id = new_error_id()
    log.exception("%s (error id %s)", what, error_id)
    return PredictionFailed(f"{what} (error id {error_id}; see the server log)")


@dataclass(frozen=True)
class ForecastCall:
    """One validated scene to forecast (``DataPlane.run_many``)."""

    scene: Scene
    targets: list[str]
    num_modes: int | None
    mc: bool


def _prediction_failed(scene: Scene, targets: list[str]) -> PredictionFailed:
    """``internal_error`` for a failed forecast of ``scene`` (call it in an ``except`` block)."""
    return internal_error(f"prediction failed on scene {scene.scene_id!r} ({len(targets)} targets)")


# ---- deadlines ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Deadline:
    """A point in ``time.monotonic()`` time after which a call's work is dropped."""

    at: float
    budget_s: float

    @classmethod
    def after(cls, seconds: float) -> "Deadline":
        return cls(time.monotonic() + seconds, seconds)

    def remaining(self) -> float:
        return self.at - time.monotonic()

    def check(self, stage: str) -> None:
        """Raises ``DeadlineExceeded`` when the deadline has passed (called between stages)."""
        if self.remaining() <= 0:
            raise DeadlineExceeded(f"deadline of {self.budget_s:.3g} s exceeded {stage}; the call was dropped")


_DEADLINE: contextvars.ContextVar[Deadline | None] = contextvars.ContextVar("saml_deadline", default=None)


def check_deadline(stage: str) -> None:
    """``Deadline.check`` of the call running in this worker thread (none outside the pool)."""
    deadline = _DEADLINE.get()
    if deadline is not None:
        deadline.check(stage)


def _run_with_deadline(deadline: Deadline, fn: Callable[..., T], args: tuple) -> T:
    token = _DEADLINE.set(deadline)
    try:
        deadline.check("while queued")
        return fn(*args)
    finally:
        _DEADLINE.reset(token)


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
    max_total_history_points: int = 32768
    max_total_lane_points: int = 65536
    max_timestamp_s: float = 1e9
    lane_crop_radius_m: float = 200.0
    max_lane_length_m: float = 100_000.0
    max_lane_segments: int = 4096

    @classmethod
    def from_settings(cls, s: ServiceSettings) -> "Limits":
        return cls(max_agents=s.max_agents, max_lanes=s.max_lanes, max_lane_points=s.max_lane_points,
                   max_history_points=s.max_history_points, max_targets=s.max_targets,
                   max_coordinate=s.max_coordinate, max_id_length=s.max_id_length, max_speed=s.max_speed,
                   max_total_history_points=s.total_history_points(), max_total_lane_points=s.total_lane_points(),
                   max_timestamp_s=s.max_timestamp_s, lane_crop_radius_m=s.lane_crop_radius_m,
                   max_lane_length_m=s.max_lane_length_m, max_lane_segments=s.max_lane_segments)

    def max_json_commas(self) -> int:
        """Commas a valid compact-or-not JSON request within these limits can hold at most:
        between keys (<= 10 per agent, 2 per lane, 6 at the root), array elements (6 arrays of
        timestamps per agent, 2 numbers and a separator per lane point, targets) and inside id
        strings (every id at ``max_id_length``, the scene id at 256). A body with more is refused
        while it is read, before anything parses it."""
        ids = (self.max_agents + self.max_lanes + self.max_targets) * self.max_id_length + 256
        return (6 + 10 * self.max_agents + 6 * self.max_total_history_points + 2 * self.max_lanes
                + 2 * self.max_total_lane_points + self.max_targets + ids)


@dataclass
class PreparedRequest:
    """A validated request: the canonical scene and what to predict."""

    scene: Scene
    targets: list[str]
    num_modes: int | None
    mc: bool


# ---- validation that needs the limits or the profile ----------------------------------------
@dataclass(frozen=True)
class RequestShape:
    """How much a request (or stream frame) carries, counted before it is validated, so an
    oversize one costs a count, not a parse. The per-item lengths are callables: they are only
    read when the counts are within the limits (147 000 agents are refused without a loop)."""

    agents: int
    lanes: int
    targets: int = 0
    history_points: Callable[[], Iterable[int]] | None = None  # timestamps per agent
    lane_points: Callable[[], Iterable[int]] | None = None  # points per lane


def shape_of_request(req: PredictRequest) -> RequestShape:
    return RequestShape(len(req.agents), len(req.lanes), len(req.targets or ()),
                        lambda: (len(a.t) for a in req.agents), lambda: (len(lane.points) for lane in req.lanes))


def _check_lengths(lengths: Iterable[int], field: Callable[[int], str], what: str, per_item: int,
                   total_limit: int, total_setting: str) -> list[FieldError]:
    """Each length against ``per_item`` and their running total against ``total_limit`` (one
    error, naming the item at which the total ran past it)."""
    errors: list[FieldError] = []
    total = 0
    for i, n in enumerate(lengths):
        if n > per_item:
            errors.append(FieldError(field(i), f"{n} {what}; the limit is {per_item}"))
        total += n
        if total > total_limit:
            errors.append(FieldError(field(i), f"{total} {what} up to this one; the limit is {total_limit} per "
                                               f"request ({total_setting})"))
            break
    return errors


def check_shape(shape: RequestShape, limits: Limits, max_agents: int | None = None,
                agents_what: str = "agents") -> list[FieldError]:
    """Counts against ``limits`` (``max_agents`` overrides the agent limit, e.g. per stream)."""
    errors: list[FieldError] = []
    agent_limit = limits.max_agents if max_agents is None else max_agents
    if shape.agents > agent_limit:
        errors.append(FieldError("agents", f"{shape.agents} {agents_what}; the limit is {agent_limit}"))
    elif shape.history_points is not None:
        errors += _check_lengths(shape.history_points(), lambda i: f"agents[{i}].t", "timestamps",
                                 limits.max_history_points, limits.max_total_history_points,
                                 "max_total_history_points")
    if shape.lanes > limits.max_lanes:
        errors.append(FieldError("lanes", f"{shape.lanes} lanes; the limit is {limits.max_lanes}"))
    elif shape.lane_points is not None:
        errors += _check_lengths(shape.lane_points(), lambda i: f"lanes[{i}].points", "points",
                                 limits.max_lane_points, limits.max_total_lane_points, "max_total_lane_points")
    if shape.targets > limits.max_targets:
        errors.append(FieldError("targets", f"{shape.targets} targets; the limit is {limits.max_targets}"))
    return errors


def _first_out_of_range(values: list[float] | np.ndarray, limit: float) -> int | None:
    if isinstance(values, list) and all(-limit <= v <= limit for v in values):
        return None  # the usual answer, for a short list faster without numpy (a NaN fails the test)
    arr = np.abs(np.asarray(values, dtype=np.float64))
    bad = np.flatnonzero(arr > limit)
    return int(bad[0]) if bad.size else None


def check_id_length(field: str, value: str, limits: Limits) -> list[FieldError]:
    if len(value) > limits.max_id_length:
        return [FieldError(field, f"id is {len(value)} characters; the limit is {limits.max_id_length}")]
    return []


def check_lanes(lanes: list[LaneIn], limits: Limits) -> list[FieldError]:
    """Lane ids and coordinates against ``limits`` (the counts are ``check_shape``'s)."""
    errors: list[FieldError] = []
    bound = limits.max_coordinate
    for i, lane in enumerate(lanes):
        errors += check_id_length(f"lanes[{i}].id", lane.id, limits)
        if isinstance(lane.points, list) and all(-bound <= x <= bound and -bound <= y <= bound
                                                 for x, y in lane.points):
            continue  # the usual answer, as in _first_out_of_range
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
        errors += check_id_length(f"agents[{i}].id", agent_id, limits)
        if agent_id in first_index:
            errors.append(FieldError(f"agents[{i}].id", f"duplicate agent id {agent_id!r} "
                                                        f"(also agents[{first_index[agent_id]}].id)"))
        first_index.setdefault(agent_id, i)
    return errors


def check_timestamps(values: list[float], field: Callable[[int], str], limits: Limits) -> list[FieldError]:
    """|t| within ``max_timestamp_s`` (float64 keeps 0.1 us steps there; at 1e16 s it has 2 s,
    and every future time of a forecast would collapse onto a few values)."""
    j = _first_out_of_range(values, limits.max_timestamp_s)
    if j is None:
        return []
    return [FieldError(field(j), f"|t| = {abs(values[j]):.6g} s exceeds the timestamp limit "
                                 f"{limits.max_timestamp_s:.6g} s (max_timestamp_s)")]


def check_limits(req: PredictRequest, limits: Limits) -> list[FieldError]:
    """Counts, sizes, coordinates, speeds, timestamps and id uniqueness against ``limits``."""
    errors = check_shape(shape_of_request(req), limits)
    if errors:  # the loops below are bounded by the counts
        return errors
    errors += check_agent_ids([a.id for a in req.agents], limits)
    for i, a in enumerate(req.agents):
        errors += check_timestamps(a.t, lambda j: f"agents[{i}].t[{j}]", limits)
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
    return errors


def cropped_lanes(lanes: list[Lane], centres: np.ndarray, limits: Limits, profile: Profile,
                  field: str = "lanes") -> list[Lane]:
    """``lanes`` cut to the box around ``centres`` (the targets' positions), within the lane budget.

    Raises:
        InvalidRequest: the lanes left after cropping exceed ``max_lane_length_m`` or
            ``max_lane_segments`` (naming the lane where the total ran past it).
    """
    pieces = crop_lanes(lanes, centres, crop_radius(limits.lane_crop_radius_m, profile))
    errors = check_lane_budget(pieces, profile, limits.max_lane_length_m, limits.max_lane_segments, field)
    if errors:
        raise InvalidRequest(errors)
    return [p.lane for p in pieces]


def target_positions(scene: Scene, targets: list[str]) -> np.ndarray:
    """``[T, 2]`` last observed positions of ``targets`` (the origins of their frames)."""
    by_id = {a.id: a for a in scene.agents}
    return np.array([[by_id[t].x[-1], by_id[t].y[-1]] for t in targets], dtype=np.float64).reshape(-1, 2)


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
    scene.lanes = cropped_lanes(scene.lanes, target_positions(scene, targets), limits, profile)
    return PreparedRequest(scene, targets, req.num_modes, default_mc if req.mc is None else req.mc)


# ---- responses --------------------------------------------------------------------------------
def _is_finite(p: TargetPrediction) -> bool:
    arrays = [p.t] + [v for m in p.modes for v in (m.x, m.y, m.scale_x, m.scale_y, m.scale_along, m.scale_across)]
    scalars = [p.tail_index, *p.metrics.values(), *(m.probability for m in p.modes)]
    if p.tail_index_std is not None:
        scalars.append(p.tail_index_std)
    return bool(np.isfinite(np.concatenate([*arrays, np.asarray(scalars, dtype=np.float64)])).all())


def prediction_out(p: TargetPrediction) -> PredictionOut:
    """The response model of one forecast, built without re-validating the floats and lists made
    here (``model_construct``: the types are already the model's; ``_is_finite`` has run)."""
    modes = [ModeOut.model_construct(probability=m.probability, x=m.x.tolist(), y=m.y.tolist(),
                                     scale_x=m.scale_x.tolist(), scale_y=m.scale_y.tolist(),
                                     scale_along=m.scale_along.tolist(), scale_across=m.scale_across.tolist())
             for m in p.modes]
    # t_now + k dt in binary floating point: 5.800000000000001 -> 5.8 (nanosecond rounding)
    return PredictionOut.model_construct(agent_id=p.agent_id, t=np.round(p.t, 9).tolist(), modes=modes,
                                         tail_index=p.tail_index, tail_index_std=p.tail_index_std,
                                         tail_category=p.tail_category, metrics=dict(p.metrics))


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
        self.access = AccessPolicy.from_settings(settings)
        self.tail_events = TailEventBuffer(settings.tail_events_capacity, min_category=0)
        self.predictor: Predictor | None = None
        self.load_error: str | None = None
        self.warmed = False
        self.draining = False  # set on shutdown: not ready any more, in-flight calls still served
        # workers = 0: no pool, each call runs where it is awaited (the event loop's thread)
        self._executor = (ThreadPoolExecutor(settings.workers, thread_name_prefix="saml-infer")
                          if settings.workers > 0 else None)
        self._pending = 0  # calls submitted whose work has not ended (a timed-out running call counts)
        self._running = 0  # calls an inference thread is running now
        self._pending_lock = threading.Lock()
        self.batcher = (MicroBatcher(settings.batch_wait_ms / 1e3, settings.batch_max_targets, lambda: self._running)
                        if settings.batch_wait_ms > 0 and settings.workers > 1 else None)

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
            predictor = load_predictor(path, backend, self.settings.mc_samples, ort_options=ort,
                                       device=self.settings.device)
            predictor.limit_neighbours(self.settings.max_neighbours)
        except ModelLoadError as e:
            self.load_error = str(e)
            raise
        except Exception as e:  # noqa: BLE001 - any failure to load is reported the same way
            # the log gets the exception; /readyz and refused calls only say where to look
            self.load_error = f"cannot load model {path}: see the server log"
            raise ModelLoadError(f"cannot load model {path}: {type(e).__name__}: {e}") from e
        self.set_predictor(predictor)
        return predictor

    def set_predictor(self, predictor: Predictor) -> None:
        """Serve ``predictor``; its lane cache (if any) is bounded to ``lane_cache_bytes``."""
        if predictor.lane_cache is not None:
            predictor.lane_cache.max_bytes = self.settings.lane_cache_bytes
        self.predictor = predictor
        self.load_error = None
        info = self.model_info()
        categories = int(predictor.info.get("num_categories", 0))
        self.metrics.set_model(info.name, info.version, info.profile, info.backend, categories)
        self.tail_events.min_category = max(0, categories - self.settings.tail_events_top_categories)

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
            self.load_error = "model warm-up failed: see the server log"
            raise ModelLoadError(f"model warm-up failed: {type(e).__name__}: {e}") from e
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
        if self._executor is not None:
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
                            future_seconds=p.profile.future_seconds,
                            max_neighbours=p.max_neighbours or p.profile.max_agents,
                            card=dict(p.info.get("card") or {}),
                            metric_normalization=self._metric_normalization())

    def _metric_normalization(self) -> dict[str, list[Any]] | None:
        norm = self.require_predictor().info.get("metric_normalization")
        return {"names": list(METRIC_NAMES), **norm} if norm else None

    # ---- execution --------------------------------------------------------------------------
    def budget_s(self, timeout_s: float | None = None) -> float:
        """A call's seconds: ``request_timeout_s``, or the client's ``timeout_s`` when shorter."""
        return min(self.settings.request_timeout_s, timeout_s if timeout_s is not None else float("inf"))

    def admit(self) -> None:
        """Count one call or frame as pending (``release`` when its work ends).

        Raises:
            Overloaded: ``max_pending`` are already pending.
        """
        with self._pending_lock:
            if self._pending >= self.settings.max_pending:
                raise Overloaded(f"server busy: {self._pending} calls queued or running "
                                 f"(limit {self.settings.max_pending}); retry later")
            self._pending += 1

    def release(self, _: Future | None = None) -> None:
        with self._pending_lock:
            self._pending -= 1

    async def submit(self, fn: Callable[..., T], *args: object, timeout_s: float | None = None,
                     deadline: bool = True, admit: bool = True) -> T:
        """Run ``fn(*args)`` in the inference pool within a deadline (``request_timeout_s``, or
        ``timeout_s`` when shorter; ``deadline=False``: none, for the warm-up and for work whose
        parts keep deadlines of their own); refuse when ``max_pending`` calls are queued or running
        (``admit=False``: the caller admitted the work's parts itself). With ``workers = 0`` it runs here, blocking
        the event loop for its duration: on one core a pool thread only adds GIL and wake-up
        hand-offs (a running call still stops at its next ``check_deadline``).

        Raises:
            Overloaded: ``max_pending`` calls are already pending.
            DeadlineExceeded: the deadline passed; the work is dropped (never started when it was
                still queued; a running call stops at its next ``check_deadline``).
        """
        budget = self.budget_s(timeout_s)
        until = Deadline.after(budget if deadline else float("inf"))
        if admit:
            self.admit()
        if self._executor is None:
            try:
                return self._run_counted(until, fn, args)
            finally:
                if admit:
                    self.release()
        future = self._executor.submit(self._run_counted, until, fn, args)
        if admit:
            future.add_done_callback(self.release)  # when the work ends or is cancelled unstarted
        try:
            wait_s = max(until.remaining(), 0.0) if deadline else None
            return await asyncio.wait_for(asyncio.wrap_future(future), wait_s)
        except asyncio.TimeoutError:
            raise DeadlineExceeded(f"no answer within the deadline of {budget:.3g} s; the call was dropped, "
                                   f"retry later") from None

    def _run_counted(self, deadline: Deadline, fn: Callable[..., T], args: tuple) -> T:
        with self._pending_lock:
            self._running += 1
        try:
            return _run_with_deadline(deadline, fn, args)
        finally:
            with self._pending_lock:
                self._running -= 1

    async def predict(self, parse: Callable[[], PredictRequest], timeout_s: float | None = None) -> PredictResponse:
        """Parse (in the pool), validate, forecast and build the v1 response."""
        self.require_predictor()
        clock = time.perf_counter()
        resp, kept = await self.submit(self._predict_keeping_request, parse, timeout_s=timeout_s)
        if kept is not None:  # False: a tail event whose request is too large to keep
            self._record_tail_events(resp, kept or None, (time.perf_counter() - clock) * 1e3)
        return resp

    def _predict_keeping_request(self, parse: Callable[[], PredictRequest]
                                 ) -> tuple[PredictResponse, str | Literal[False] | None]:
        """``predict_sync`` plus, when a target is a tail event, its request as JSON text (``False``
        when too large to keep; None when no target is a tail event)."""
        req, resp = self._forecast(parse)
        if not any(self.tail_events.wants(p.tail_category) for p in resp.predictions):
            return resp, None
        text = req.model_dump_json(exclude_none=True)
        if len(text) > self.settings.tail_events_max_request_bytes:
            return resp, False
        return resp, text

    def _record_tail_events(self, resp: PredictResponse, request_json: str | None, latency_ms: float) -> None:
        norm = self.require_predictor().info.get("metric_normalization")
        for p in resp.predictions:
            if not self.tail_events.wants(p.tail_category):
                continue
            top = (top_metrics(p.metrics, norm["mean"], norm["std"], METRIC_NAMES) if norm else [])
            self.tail_events.add(TailEvent(
                time=time.time(), scene_id=resp.scene_id, agent_id=p.agent_id,
                tail_index=p.tail_index, tail_index_std=p.tail_index_std, tail_category=p.tail_category,
                top_metrics=top, latency_ms=round(latency_ms, 3), client=CURRENT_CLIENT.get(),
                request_json=request_json))

    def predict_sync(self, parse: Callable[[], PredictRequest]) -> PredictResponse:
        """``predict`` without the pool. Raises only ``InvalidRequest`` and ``ServiceError``."""
        return self._forecast(parse)[1]

    def _forecast(self, parse: Callable[[], PredictRequest]) -> tuple[PredictRequest, PredictResponse]:
        predictor = self.require_predictor()
        try:
            req = parse()
        except ValidationError as e:
            raise InvalidRequest(errors_from_validation(e)) from None
        check_deadline("after parsing")
        try:
            prepared = prepare(req, self.limits, predictor.profile, predictor.num_modes, self.settings.mc)
        except InvalidRequest:
            raise
        except Exception:  # noqa: BLE001 - a bug here must answer, not kill the worker
            raise internal_error(f"could not build the scene of request {req.scene_id!r}") from None
        check_deadline("before the forecast")
        preds = self.run(prepared.scene, prepared.targets, prepared.num_modes, prepared.mc)
        return req, PredictResponse(model=self.model_info(), scene_id=req.scene_id, predictions=preds)

    def run(self, scene: Scene, targets: list[str], num_modes: int | None, mc: bool) -> list[PredictionOut]:
        """The predictor on a validated scene (blocking), with metrics; never raises anything but
        ``ServiceError``."""
        predictor = self.require_predictor()
        if not targets:
            return []
        try:
            timing = Timing()
            if self.batcher is None:
                preds = predictor.predict(scene, targets, num_modes, mc, timing=timing)
            else:
                preds, shared = self.batcher.run(predictor, scene, targets, num_modes, mc, timing)
                self.metrics.batch_targets.observe(shared)
        except Exception:  # noqa: BLE001 - a predictor bug must not take the worker down
            raise _prediction_failed(scene, targets) from None
        self.metrics.observe_timing(self.model_info().backend, timing.preprocess, timing.inference, timing.postprocess)
        return self._outputs(scene, preds)

    def run_many(self, calls: list[ForecastCall]) -> list[list[PredictionOut] | ServiceError]:
        """``run`` over several validated scenes at once (blocking): one forward per group of
        calls that can share one (the same Monte Carlo flag and lane-cache use; ``run_prepared``
        pads a group to its largest scene). Each call gets its predictions or its own error,
        never an exception; one call alone is ``run``."""
        if len(calls) == 1:
            return [self._run_or_error(calls[0])]
        try:
            predictor = self.require_predictor()
        except ServiceError as e:
            return [e] * len(calls)
        results: list[list[PredictionOut] | ServiceError] = [[] for _ in calls]
        groups: dict[tuple[bool, bool], list[tuple[int, PreparedCall]]] = {}
        for i, c in enumerate(calls):
            if not c.targets:
                continue
            try:
                prepared = predictor.prepare(c.scene, c.targets, c.num_modes, c.mc)
            except Exception:  # noqa: BLE001 - a predictor bug fails its call only
                results[i] = _prediction_failed(c.scene, c.targets)
                continue
            groups.setdefault((prepared.mc, prepared.lane_shapes is None), []).append((i, prepared))
        backend = self.model_info().backend
        for group in groups.values():
            timing = Timing()
            try:
                outputs = predictor.run_prepared([prepared for _, prepared in group], timing)
            except Exception:  # noqa: BLE001 - every call of the forward gets the failure
                error = internal_error(f"prediction failed on {len(group)} scenes in one forward")
                for i, _ in group:
                    results[i] = error
                continue
            shared = sum(len(prepared.targets) for _, prepared in group)
            for (i, prepared), preds in zip(group, outputs, strict=True):
                self.metrics.batch_targets.observe(shared)
                self.metrics.observe_timing(backend, prepared.preprocess_s + timing.preprocess, timing.inference,
                                            timing.postprocess)
                try:
                    results[i] = self._outputs(calls[i].scene, preds)
                except ServiceError as e:
                    results[i] = e
        return results

    def _run_or_error(self, call: ForecastCall) -> list[PredictionOut] | ServiceError:
        try:
            return self.run(call.scene, call.targets, call.num_modes, call.mc)
        except ServiceError as e:
            return e

    def _outputs(self, scene: Scene, preds: list[TargetPrediction]) -> list[PredictionOut]:
        """The response models of a forecast, after its finiteness check and metrics.

        Raises:
            PredictionFailed: the model produced a non-finite value.
        """
        bad = [p.agent_id for p in preds if not _is_finite(p)]
        if bad:
            error_id = new_error_id()
            log.error("non-finite model output for scene %r, targets %s (error id %s)", scene.scene_id, bad, error_id)
            raise PredictionFailed(f"the model produced non-finite output for targets {bad} (error id {error_id})")
        for p in preds:
            self.metrics.observe_prediction(p.tail_index, p.tail_category)
        return [prediction_out(p) for p in preds]
