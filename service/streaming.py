"""Per-stream track state of ``StreamPredict``: one ring buffer of states per agent.

A stream sends one ``Frame`` (agent states at one timestamp) per sensor frame. Each agent's
buffer keeps the states of the last ``history_seconds + slack`` seconds of stream time (so its
length follows the client's rate: 3.8 s at 10 Hz is 39 states for the highway profile), capped
at ``stream_max_points_per_agent``. An agent not seen for ``stream_evict_after_s`` of stream
time is evicted; when a frame brings more agents than ``stream_max_agents`` allows, the least
recently seen agents absent from the frame go first. The Predictor resamples the buffers to the
profile's step, as it does for a unary request.

A frame that fails validation leaves the state as it was and is answered with an error; the
stream goes on. The stream's lanes (sent once, kept until a frame replaces them) are cropped
around each frame's targets as a request's are (``service.lanes``); a frame bringing lanes that
exceed the lane budget around the agents it would forecast is refused. Should targets later move
to where the kept lanes exceed the budget, that frame is answered INVALID_ARGUMENT naming the
lanes and the frame that sent them (its agent states are kept).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable, Iterable, NamedTuple

import numpy as np
from pydantic import ValidationError

from model.config import Profile
from model.scene import DEFAULT_SIZE, AgentTrack, Lane, Scene
from service.dataplane import (TIME_TOLERANCE_S, DataPlane, Deadline, ForecastCall, Limits, RequestShape, ServiceError,
                               check_agent_ids, check_deadline, check_lanes, check_shape, check_timestamps,
                               cropped_lanes, internal_error, target_positions)
from service.lanes import Box, crop_box, crop_radius
from service.schemas import (AgentStateIn, FieldError, FrameIn, InvalidRequest, PredictionOut,
                             errors_from_validation)
from service.settings import ServiceSettings

log = logging.getLogger("saml.service.streaming")

SKIP_INSUFFICIENT_HISTORY = "insufficient_history"
SKIP_NOT_IN_FRAME = "not_in_frame"
SKIP_UNKNOWN_AGENT = "unknown_agent"
INITIAL_TRACK_ROWS = 16  # a track buffer's first block; it doubles as the history grows


class State(NamedTuple):
    t: float
    x: float
    y: float
    vx: float | None
    vy: float | None
    heading: float | None


class TrackBuffer:
    """The recent states of one agent (oldest first), at most ``maxlen``.

    The states are rows ``(t, x, y, vx, vy, heading)`` of one float64 block (NaN where a value
    was not sent; a sent one is always finite), live between two cursors. At the block's end the
    live rows move to the front, into a block twice as large while more than half of it is live
    (at most ``[2 * maxlen, 6]``). So ``track`` is a column slice, not a Python loop over states;
    its ``AgentTrack`` is kept until the buffer changes.
    """

    def __init__(self, agent_id: str, agent_type: str, length: float, width: float, maxlen: int) -> None:
        self.id = agent_id
        self.type = agent_type
        self.length = length
        self.width = width
        self.maxlen = maxlen
        self._rows = np.empty((min(INITIAL_TRACK_ROWS, 2 * maxlen), len(State._fields)), dtype=np.float64)
        self._lo = self._hi = 0  # live rows: [lo, hi)
        self._track: AgentTrack | None = None

    def __len__(self) -> int:
        return self._hi - self._lo

    @property
    def last_seen(self) -> float:
        return float(self._rows[self._hi - 1, 0])

    @property
    def history_seconds(self) -> float:
        return float(self._rows[self._hi - 1, 0] - self._rows[self._lo, 0]) if len(self) else 0.0

    def append(self, state: State) -> None:
        if self._hi == len(self._rows):
            self._make_room()
        self._rows[self._hi] = [np.nan if v is None else v for v in state]
        self._hi += 1
        if len(self) > self.maxlen:
            self._lo += 1
        self._track = None

    def _make_room(self) -> None:
        n, size = len(self), len(self._rows)
        if 2 * n > size:  # never at 2 * maxlen: at most maxlen rows are live
            size = min(2 * size, 2 * self.maxlen)
        rows = self._rows if size == len(self._rows) else np.empty((size, self._rows.shape[1]), np.float64)
        rows[:n] = self._rows[self._lo:self._hi]
        self._rows, self._lo, self._hi = rows, 0, n

    def trim(self, t_min: float) -> None:
        """Drop states older than ``t_min``."""
        first = self._lo + int(np.searchsorted(self._rows[self._lo:self._hi, 0], t_min, side="left"))
        if first != self._lo:
            self._lo = first
            self._track = None

    def resize(self, length: float, width: float) -> None:
        if (length, width) != (self.length, self.width):
            self.length, self.width = length, width
            self._track = None

    def track(self) -> AgentTrack:
        """The buffer as an ``AgentTrack``; velocity and heading only when every state has them
        (else the Predictor derives them from the positions)."""
        if self._track is None:
            t, x, y, vx, vy, heading = self._rows[self._lo:self._hi].T.copy()
            sent_velocity = not (np.isnan(vx).any() or np.isnan(vy).any())
            self._track = AgentTrack(self.id, self.type, t, x, y, vx if sent_velocity else None,
                                     vy if sent_velocity else None,
                                     None if np.isnan(heading).any() else heading, self.length, self.width)
        return self._track


@dataclass
class SkippedTargetOut:
    agent_id: str
    reason: str
    history_seconds: float
    required_seconds: float
    message: str


@dataclass
class FrameErrorOut:
    code: str  # INVALID_ARGUMENT, UNAVAILABLE, RESOURCE_EXHAUSTED, INTERNAL
    message: str
    fields: list[FieldError] = field(default_factory=list)


@dataclass
class FrameAnswer:
    """What the server answers to one frame."""

    frame_id: int
    timestamp: float
    predictions: list[PredictionOut] = field(default_factory=list)
    skipped: list[SkippedTargetOut] = field(default_factory=list)
    tracked_agents: int = 0
    error: FrameErrorOut | None = None

    @property
    def outcome(self) -> str:
        """``rejected``, ``predicted`` or ``skipped`` (the frames counter's label)."""
        if self.error is not None:
            return "rejected"
        return "predicted" if self.predictions else "skipped"


GRPC_CODE_OF_SERVICE_ERROR = {"unavailable": "UNAVAILABLE", "overloaded": "RESOURCE_EXHAUSTED",
                              "internal": "INTERNAL", "deadline_exceeded": "DEADLINE_EXCEEDED"}


def frame_lanes(frame: FrameIn) -> list[Lane]:
    return [Lane(lane.id, np.asarray(lane.points, dtype=np.float64)) for lane in frame.lanes]


def frame_shape(agents: int, lanes: int, lane_points: Callable[[], Iterable[int]], targets: int) -> RequestShape:
    """A frame's counts (``check_shape``): agents, lanes and (lazily) their points, targets."""
    return RequestShape(agents, lanes, targets, lane_points=lane_points)


class StreamState:
    """Track buffers and static map of one stream."""

    def __init__(self, profile: Profile, settings: ServiceSettings) -> None:
        self.profile = profile
        self.limits = Limits.from_settings(settings)
        self.max_agents = settings.stream_max_agents
        self.evict_after_s = settings.stream_evict_after_s
        self.window_s = profile.history_seconds + settings.stream_history_slack_s
        self.max_points = settings.stream_max_points_per_agent
        self.tracks: dict[str, TrackBuffer] = {}
        self.lanes: list[Lane] = []
        self.lanes_frame_id: int | None = None  # the frame that sent ``lanes``
        self.lanes_version = 0  # +1 each time a frame sends lanes (frame ids need not be unique)
        self.crop_radius = crop_radius(self.limits.lane_crop_radius_m, profile)
        # the last cropped map and its key (lanes version, snapped box): the box only moves when a
        # target crosses a grid line, so most frames reuse it instead of clipping every lane again
        self._crop_key: tuple[int, Box] | None = None
        self._crop: list[Lane] = []
        self.last_timestamp: float | None = None
        self.last_frame_id: int | None = None

    @property
    def tracked_agents(self) -> int:
        return len(self.tracks)

    def max_buffer_length(self) -> int:
        return max((len(b) for b in self.tracks.values()), default=0)

    # ---- validation -------------------------------------------------------------------------
    def check(self, frame: FrameIn, max_modes: int) -> list[FieldError]:
        """What is wrong with ``frame`` given the stream so far (nothing is changed)."""
        errors: list[FieldError] = []
        if self.last_timestamp is not None and frame.timestamp <= self.last_timestamp:
            errors.append(FieldError("timestamp", f"must increase along the stream: {frame.timestamp:.6g} "
                                                  f"<= {self.last_timestamp:.6g} of frame {self.last_frame_id}"))
        errors += check_timestamps([frame.timestamp], lambda _: "timestamp", self.limits)
        shape = frame_shape(len(frame.agents), len(frame.lanes), lambda: (len(lane.points) for lane in frame.lanes),
                            len(frame.targets))
        errors += check_shape(shape, self.limits, max_agents=self.max_agents, agents_what="agents in one frame")
        if errors:
            return errors
        errors += check_agent_ids([a.id for a in frame.agents], self.limits)
        for i, a in enumerate(frame.agents):
            for name in ("x", "y"):
                v = getattr(a, name)
                if abs(v) > self.limits.max_coordinate:
                    errors.append(FieldError(f"agents[{i}].{name}", f"|{name}| = {abs(v):.6g} m exceeds "
                                                                    f"the coordinate limit "
                                                                    f"{self.limits.max_coordinate:.6g} m"))
            for name in ("vx", "vy"):
                v = getattr(a, name)
                if v is not None and abs(v) > self.limits.max_speed:
                    errors.append(FieldError(f"agents[{i}].{name}", f"|{name}| = {abs(v):.6g} m/s exceeds "
                                                                    f"the speed limit {self.limits.max_speed:.6g} m/s"))
        errors += check_lanes(frame.lanes, self.limits)
        if not errors:
            errors += self._lane_budget_errors(frame)
        if len(set(frame.targets)) != len(frame.targets):
            errors.append(FieldError("targets", "duplicate target ids"))
        if frame.num_modes is not None and not 1 <= frame.num_modes <= max_modes:
            errors.append(FieldError("num_modes", f"must be in 1..{max_modes} (the model's K), "
                                                  f"got {frame.num_modes}"))
        return errors

    def _lane_budget_errors(self, frame: FrameIn) -> list[FieldError]:
        """A frame's new lanes, cropped around the agents it would forecast, against the lane
        budget (a map that cannot be served is refused with its frame, the state unchanged)."""
        wanted = set(frame.targets)
        centres = [(a.x, a.y) for a in frame.agents if (a.id in wanted if wanted else a.type == "vehicle")]
        if not frame.lanes or not centres:
            return []
        try:
            cropped_lanes(frame_lanes(frame), np.asarray(centres), self.limits, self.profile)
        except InvalidRequest as e:
            return e.errors
        return []

    # ---- state update -----------------------------------------------------------------------
    def ingest(self, frame: FrameIn, max_modes: int) -> None:
        """Validate ``frame`` and add it to the buffers (evicting stale agents).

        Raises:
            InvalidRequest: the frame is rejected and the state is unchanged.
        """
        errors = self.check(frame, max_modes)
        if errors:
            raise InvalidRequest(errors)
        if frame.lanes:
            self.lanes = frame_lanes(frame)
            self.lanes_frame_id = frame.frame_id
            self.lanes_version += 1
        for a in frame.agents:
            self._buffer_for(a).append(State(frame.timestamp, a.x, a.y, a.vx, a.vy, a.heading))
        self.last_timestamp = frame.timestamp
        self.last_frame_id = frame.frame_id
        self._evict(frame)

    def _buffer_for(self, a: AgentStateIn) -> TrackBuffer:
        buf = self.tracks.get(a.id)
        length, width = DEFAULT_SIZE[a.type]
        length = length if a.length is None else a.length
        width = width if a.width is None else a.width
        if buf is None or buf.type != a.type:  # a re-classified agent starts a new track
            buf = TrackBuffer(a.id, a.type, length, width, self.max_points)
            self.tracks[a.id] = buf
        else:
            buf.resize(length, width)
        return buf

    def _evict(self, frame: FrameIn) -> None:
        now = frame.timestamp
        for agent_id in list(self.tracks):
            buf = self.tracks[agent_id]
            buf.trim(now - self.window_s)
            if not len(buf) or now - buf.last_seen > self.evict_after_s + TIME_TOLERANCE_S:
                del self.tracks[agent_id]
        if len(self.tracks) > self.max_agents:
            in_frame = {a.id for a in frame.agents}
            absent = sorted((b.last_seen, agent_id) for agent_id, b in self.tracks.items()
                            if agent_id not in in_frame)
            for _, agent_id in absent[:len(self.tracks) - self.max_agents]:
                del self.tracks[agent_id]

    # ---- what to predict --------------------------------------------------------------------
    def scene(self, frame: FrameIn) -> tuple[Scene, list[str], list[SkippedTargetOut]]:
        """The stream's scene at ``frame``'s time (its lanes cropped around the targets), the
        targets with enough history and the targets skipped (with the reason).

        Raises:
            InvalidRequest: the stream's lanes within reach of the targets exceed the lane budget.
        """
        need = self.profile.history_seconds
        in_frame = {a.id for a in frame.agents}
        candidates = frame.targets or [a.id for a in frame.agents if a.type == "vehicle"]
        targets, skipped = [], []
        for tid in candidates:
            buf = self.tracks.get(tid)
            if buf is None:
                skipped.append(SkippedTargetOut(tid, SKIP_UNKNOWN_AGENT, 0.0, need,
                                                f"agent {tid!r} is not tracked by this stream"))
            elif tid not in in_frame:
                skipped.append(SkippedTargetOut(tid, SKIP_NOT_IN_FRAME, buf.history_seconds, need,
                                                f"agent {tid!r} is not in frame {frame.frame_id}"))
            elif buf.history_seconds < need - TIME_TOLERANCE_S:
                skipped.append(SkippedTargetOut(
                    tid, SKIP_INSUFFICIENT_HISTORY, buf.history_seconds, need,
                    f"agent {tid!r} has {buf.history_seconds:.3f} s of history; the {self.profile.name} "
                    f"profile needs {need:.3f} s"))
            else:
                targets.append(tid)
        agents = [buf.track() for buf in self.tracks.values()]
        scene = Scene(f"stream/frame-{frame.frame_id}", agents, [], targets, t_now=frame.timestamp, source="stream")
        if targets:
            scene.lanes = self._cropped_lanes(target_positions(scene, targets))
        return scene, targets, skipped

    def _cropped_lanes(self, centres: np.ndarray) -> list[Lane]:
        """The stream's lanes cut to the snapped box around ``centres`` ``[T, 2]``, reused while
        neither the lanes nor the box change (the same list: the lane cache's key is unchanged).

        Raises:
            InvalidRequest: the lanes within reach exceed the lane budget (nothing is kept).
        """
        key = (self.lanes_version, crop_box(centres, self.crop_radius))
        if key != self._crop_key:
            self._crop = cropped_lanes(self.lanes, centres, self.limits, self.profile,
                                       field=f"lanes (of frame {self.lanes_frame_id})")
            self._crop_key = key
        return self._crop


@dataclass
class FrameJob:
    """One stream frame for ``process_frames``: its stream, how to parse it, and, where it waited
    apart from the call that runs it, its own deadline."""

    state: StreamState
    parse: Callable[[], FrameIn]
    frame_id: int
    timestamp: float
    deadline: Deadline | None = None

    def check_deadline(self, stage: str) -> None:
        if self.deadline is None:
            check_deadline(stage)  # the running call's
        else:
            self.deadline.check(stage)

    def error(self, code: str, message: str, fields: list[FieldError] | None = None) -> FrameAnswer:
        return FrameAnswer(self.frame_id, self.timestamp, tracked_agents=self.state.tracked_agents,
                           error=FrameErrorOut(code, message, fields or []))


def process_frame(state: StreamState, parse: Callable[[], FrameIn], dataplane: DataPlane,
                  frame_id: int, timestamp: float) -> FrameAnswer:
    """Parse, ingest and forecast one frame (blocking; runs in the inference pool).

    Never raises for bad input or predictor failures: they become ``FrameAnswer.error``.
    """
    return process_frames([FrameJob(state, parse, frame_id, timestamp)], dataplane)[0]


def process_frames(jobs: list[FrameJob], dataplane: DataPlane) -> list[FrameAnswer]:
    """Parse, ingest and forecast frames of different streams (blocking; runs in the inference
    pool), with one forward per group of their scenes that can share one
    (``DataPlane.run_many``): on one core, a forward's fixed cost is paid once per group instead
    of once per frame. Each frame is answered as ``process_frame`` would answer it alone.

    Never raises for bad input or predictor failures: they become ``FrameAnswer.error``.
    """
    answers: list[FrameAnswer | None] = [None] * len(jobs)
    planned: list[tuple[int, FrameIn, list[SkippedTargetOut]]] = []
    calls: list[ForecastCall] = []
    for i, job in enumerate(jobs):
        plan = _plan(job, dataplane)
        if isinstance(plan, FrameAnswer):
            answers[i] = plan
        else:
            frame, call, skipped = plan
            planned.append((i, frame, skipped))
            calls.append(call)
    results = _guarded(lambda: dataplane.run_many(calls), len(calls)) if calls else []
    for (i, frame, skipped), result in zip(planned, results, strict=True):
        job = jobs[i]
        if isinstance(result, ServiceError):
            answers[i] = job.error(GRPC_CODE_OF_SERVICE_ERROR.get(result.code, "INTERNAL"), str(result))
            continue
        for s in skipped:
            dataplane.metrics.skipped_targets.labels(s.reason).inc()
        answers[i] = FrameAnswer(frame.frame_id, frame.timestamp, result, skipped, job.state.tracked_agents)
    assert all(a is not None for a in answers)
    return answers  # type: ignore[return-value]


def _plan(job: FrameJob, dataplane: DataPlane) -> FrameAnswer | tuple[FrameIn, ForecastCall, list[SkippedTargetOut]]:
    """A frame up to its forecast: parsed, ingested, its scene and targets; or its answer when it
    ends before the forecast (invalid, late, or a failure)."""
    try:
        job.check_deadline("while queued")
        frame = job.parse()
    except (ValidationError, InvalidRequest) as e:
        fields = errors_from_validation(e) if isinstance(e, ValidationError) else e.errors
        return job.error("INVALID_ARGUMENT", _summary(fields), fields)
    except ServiceError as e:
        return job.error(GRPC_CODE_OF_SERVICE_ERROR.get(e.code, "INTERNAL"), str(e))
    try:
        job.check_deadline("after parsing")
        predictor = dataplane.require_predictor()
        job.state.ingest(frame, predictor.num_modes)
        scene, targets, skipped = job.state.scene(frame)
        job.check_deadline("before the forecast")
        mc = dataplane.settings.mc if frame.mc is None else frame.mc
        return frame, ForecastCall(scene, targets, frame.num_modes, mc), skipped
    except InvalidRequest as e:
        return job.error("INVALID_ARGUMENT", _summary(e.errors), e.errors)
    except ServiceError as e:
        return job.error(GRPC_CODE_OF_SERVICE_ERROR.get(e.code, "INTERNAL"), str(e))
    except Exception:  # noqa: BLE001 - a bug must answer the frame, not end the stream
        return job.error("INTERNAL", str(internal_error(f"stream frame {job.frame_id} failed")))


def _guarded(run: Callable[[], list[list[PredictionOut] | ServiceError]],
             calls: int) -> list[list[PredictionOut] | ServiceError]:
    """``run()``; a bug in it fails each call instead of the stream."""
    try:
        return run()
    except Exception:  # noqa: BLE001 - a bug must answer the frames, not end the streams
        error = internal_error(f"forecast of {calls} stream frames failed")
        return [error] * calls


def _summary(errors: list[FieldError]) -> str:
    return "invalid frame: " + "; ".join(f"{e.field}: {e.message}" for e in errors)
