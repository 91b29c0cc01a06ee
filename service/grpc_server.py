"""gRPC adapter (``grpc.aio``): ``saml.v1.MotionForecaster`` (unary ``Predict`` and
bidirectional ``StreamPredict``), the ``grpc.health.v1`` health service and server reflection.

Messages are converted to the same pydantic models as the REST JSON and go through the same
data plane, so both transports validate and answer alike. Status codes: bad input
INVALID_ARGUMENT (the details name each field; trailing metadata ``saml-field-errors`` carries
them as JSON), model not ready UNAVAILABLE, overload RESOURCE_EXHAUSTED, predictor failure
INTERNAL. A bad stream frame is answered with ``FrameResult.error`` and the stream goes on; so is
a frame dropped because more than ``stream_max_backlog`` newer frames of its stream wait behind it
(RESOURCE_EXHAUSTED, unprocessed: latency stays bounded when a stream sends faster than it is
answered).
Bytes that do not decode as the message are bad input too (INVALID_ARGUMENT naming ``body``,
not grpc's UNKNOWN). A refused call (overload, not ready) carries the trailing metadata
``retry-after`` (seconds, as REST's header).

Trailers are HTTP/2 headers, and a gRPC client refuses a response whose headers exceed its
``grpc.max_metadata_size`` (default soft limit 8 KiB: above it at random, above 16 KiB always,
with RESOURCE_EXHAUSTED "received metadata size exceeds soft limit" in place of the status the
server sent). So the status message (percent-encoded on the wire) and ``saml-field-errors`` are
bounded (``MAX_DETAILS_BYTES``, ``MAX_FIELD_ERRORS_BYTES``): a request with many errors, or
with huge ids echoed in them, lists the first errors and a ``body`` entry counting the rest
(REST's 422 body lists them all).
"""

from __future__ import annotations

import asyncio
import json
import logging
from dataclasses import dataclass
from typing import Any, AsyncIterator, Callable

import grpc
from google.protobuf.message import DecodeError, Message
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection

from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.dataplane import DataPlane, ModelUnavailable, Overloaded, ServiceError
from service.observability import Stopwatch
from service.schemas import FieldError, FrameIn, InvalidRequest, PayloadTooLarge, PredictionOut, PredictRequest
from service.streaming import FrameAnswer, FrameErrorOut, StreamState, process_frame

log = logging.getLogger("saml.service.grpc")

SERVICE_NAME = pb.DESCRIPTOR.services_by_name["MotionForecaster"].full_name
TRANSPORT = "grpc"
CODE_OF_SERVICE_ERROR = {"unavailable": grpc.StatusCode.UNAVAILABLE,
                         "overloaded": grpc.StatusCode.RESOURCE_EXHAUSTED,
                         "internal": grpc.StatusCode.INTERNAL}


# ---- wire bytes -> messages ----------------------------------------------------------------------
@dataclass(frozen=True)
class MalformedMessage:
    """What ``lenient_parser`` yields for bytes that are not a valid message."""

    type_name: str
    error: str

    def field_error(self) -> FieldError:
        return FieldError("body", f"malformed {self.type_name} message: {self.error}")


def lenient_parser(message_cls: type[Message]) -> Callable[[bytes], Message | MalformedMessage]:
    """A request deserializer that never raises (grpc would answer UNKNOWN and end a stream)."""
    def parse(data: bytes) -> Message | MalformedMessage:
        try:
            return message_cls.FromString(data)
        except (DecodeError, RuntimeError) as e:  # RuntimeError: recursion limit of nested messages
            return MalformedMessage(message_cls.DESCRIPTOR.full_name, str(e))
    return parse


def add_forecaster(servicer: pb_grpc.MotionForecasterServicer, server: grpc.aio.Server) -> None:
    """``pb_grpc.add_MotionForecasterServicer_to_server`` with lenient request parsing."""
    handlers = {
        "Predict": grpc.unary_unary_rpc_method_handler(
            servicer.Predict, request_deserializer=lenient_parser(pb.PredictRequest),
            response_serializer=pb.PredictResponse.SerializeToString),
        "StreamPredict": grpc.stream_stream_rpc_method_handler(
            servicer.StreamPredict, request_deserializer=lenient_parser(pb.Frame),
            response_serializer=pb.FrameResult.SerializeToString),
    }
    server.add_generic_rpc_handlers((grpc.method_handlers_generic_handler(SERVICE_NAME, handlers),))
    server.add_registered_method_handlers(SERVICE_NAME, handlers)


# ---- messages <-> the v1 JSON models ----------------------------------------------------------
def _optional(msg: Any, name: str) -> Any:
    return getattr(msg, name) if msg.HasField(name) else None


def _repeated_or_none(values: Any) -> list[float] | None:
    return list(values) if len(values) else None


def _lane_dict(lane: pb.Lane) -> dict[str, Any]:
    return {"id": lane.id, "points": [[p.x, p.y] for p in lane.points]}


def request_dict(req: pb.PredictRequest) -> dict[str, Any]:
    """A ``PredictRequest`` message as the v1 JSON (empty repeated fields are absent)."""
    return {
        "scene_id": req.scene_id or None,
        "agents": [{"id": a.id, "type": a.type, "t": list(a.t), "x": list(a.x), "y": list(a.y),
                    "vx": _repeated_or_none(a.vx), "vy": _repeated_or_none(a.vy),
                    "heading": _repeated_or_none(a.heading),
                    "length": _optional(a, "length"), "width": _optional(a, "width")} for a in req.agents],
        "lanes": [_lane_dict(lane) for lane in req.lanes],
        "targets": list(req.targets) or None,
        "num_modes": _optional(req, "num_modes"),
        "mc": _optional(req, "mc"),
    }


def frame_dict(frame: pb.Frame) -> dict[str, Any]:
    return {
        "frame_id": frame.frame_id, "timestamp": frame.timestamp,
        "agents": [{"id": a.id, "type": a.type, "x": a.x, "y": a.y, "vx": _optional(a, "vx"),
                    "vy": _optional(a, "vy"), "heading": _optional(a, "heading"),
                    "length": _optional(a, "length"), "width": _optional(a, "width")} for a in frame.agents],
        "lanes": [_lane_dict(lane) for lane in frame.lanes],
        "targets": list(frame.targets),
        "num_modes": _optional(frame, "num_modes"),
        "mc": _optional(frame, "mc"),
    }


def prediction_message(p: PredictionOut) -> pb.TargetPrediction:
    msg = pb.TargetPrediction(agent_id=p.agent_id, t=p.t, tail_index=p.tail_index,
                              tail_category=p.tail_category, metrics=p.metrics)
    if p.tail_index_std is not None:
        msg.tail_index_std = p.tail_index_std
    for m in p.modes:
        msg.modes.add(probability=m.probability, x=m.x, y=m.y, scale_x=m.scale_x, scale_y=m.scale_y,
                      scale_along=m.scale_along, scale_across=m.scale_across)
    return msg


def frame_result_message(answer: FrameAnswer, model: pb.ModelInfo | None) -> pb.FrameResult:
    msg = pb.FrameResult(frame_id=answer.frame_id, timestamp=answer.timestamp,
                         tracked_agents=answer.tracked_agents,
                         predictions=[prediction_message(p) for p in answer.predictions])
    if model is not None:
        msg.model.CopyFrom(model)
    for s in answer.skipped:
        msg.skipped.add(agent_id=s.agent_id, reason=s.reason, history_seconds=s.history_seconds,
                        required_seconds=s.required_seconds, message=s.message)
    if answer.error is not None:
        msg.error.code = answer.error.code
        msg.error.message = answer.error.message
        for f in answer.error.fields:
            msg.error.fields.add(field=f.field, message=f.message)
    return msg


# Trailer budget, far below the 8 KiB a default gRPC client accepts (see the module docstring).
MAX_DETAILS_BYTES = 1024  # grpc-message, percent-encoded
MAX_FIELD_ERRORS_BYTES = 4096  # saml-field-errors, JSON (ASCII)
MAX_FIELD_BYTES, MAX_MESSAGE_BYTES = 200, 400  # one entry's field path and message, JSON-escaped


def _json_size(text: str) -> int:
    return len(json.dumps(text))


def wire_size(text: str) -> int:
    """Bytes of ``text`` percent-encoded as grpc-message (0x20-0x7E but '%' as they are)."""
    return sum(1 if 0x20 <= b <= 0x7E and b != 0x25 else 3 for b in text.encode("utf-8", "surrogatepass"))


def clip(text: str, limit: int, size: Callable[[str], int] = wire_size) -> str:
    """``text``, or its longest prefix plus "..." with ``size(...) <= limit``."""
    if size(text) <= limit:
        return text
    lo, hi = 0, len(text)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if size(text[:mid] + "...") <= limit else (lo, mid - 1)
    return text[:lo] + "..."


def bounded_field_errors(errors: list[FieldError], budget: int = MAX_FIELD_ERRORS_BYTES) -> list[dict[str, str]]:
    """The entries of ``saml-field-errors``: each clipped, as many as fit in ``budget`` bytes of
    JSON, then one ``body`` entry counting those left out."""
    reserve = 256  # room for the entry counting the rest
    out: list[dict[str, str]] = []
    used = 2  # []
    for k, e in enumerate(errors):
        entry = {"field": clip(e.field, MAX_FIELD_BYTES, _json_size),
                 "message": clip(e.message, MAX_MESSAGE_BYTES, _json_size)}
        size = len(json.dumps(entry)) + 2  # ", "
        last = k == len(errors) - 1
        if used + size > budget - (0 if last else reserve):
            rest = len(errors) - k
            out.append({"field": "body", "message": f"{rest} more field error{'s' if rest > 1 else ''} not listed "
                                                    f"(gRPC trailers are size-limited); the next is at "
                                                    f"{clip(e.field, 60, _json_size)}"})
            break
        out.append(entry)
        used += size
    return out


def _field_errors_metadata(errors: list[FieldError]) -> tuple[tuple[str, str], ...]:
    return (("saml-field-errors", json.dumps(bounded_field_errors(errors))),)


# ---- the servicer -------------------------------------------------------------------------------
class MotionForecasterServicer(pb_grpc.MotionForecasterServicer):
    def __init__(self, dataplane: DataPlane) -> None:
        self.dataplane = dataplane
        self.metrics = dataplane.metrics

    def _retry_metadata(self) -> tuple[tuple[str, str], ...]:
        return (("retry-after", str(self.dataplane.settings.retry_after_s)),)

    def _model_message(self) -> pb.ModelInfo | None:
        try:
            return pb.ModelInfo(**self.dataplane.model_info().model_dump())
        except ServiceError:
            return None

    def _finish(self, endpoint: str, code: grpc.StatusCode, clock: Stopwatch) -> None:
        self.metrics.observe_request(TRANSPORT, endpoint, code.name, clock.elapsed())
        if code != grpc.StatusCode.OK:
            self.metrics.errors.labels(TRANSPORT, code.name).inc()

    async def Predict(self, request: pb.PredictRequest | MalformedMessage,
                      context: grpc.aio.ServicerContext) -> pb.PredictResponse:
        clock = Stopwatch()
        code, message, errors, retry = grpc.StatusCode.OK, "", [], False
        with self.metrics.track_in_flight(TRANSPORT):
            try:
                if isinstance(request, MalformedMessage):
                    raise InvalidRequest([request.field_error()])
                resp = await self.dataplane.predict(lambda: PredictRequest.model_validate(request_dict(request)))
                model = pb.ModelInfo(**resp.model.model_dump())
                return pb.PredictResponse(model=model, scene_id=resp.scene_id or "",
                                          predictions=[prediction_message(p) for p in resp.predictions])
            except PayloadTooLarge as e:
                code, message, errors = grpc.StatusCode.RESOURCE_EXHAUSTED, str(e), e.errors
            except InvalidRequest as e:
                code, message, errors = grpc.StatusCode.INVALID_ARGUMENT, str(e), e.errors
            except ServiceError as e:
                code, message = CODE_OF_SERVICE_ERROR.get(e.code, grpc.StatusCode.INTERNAL), str(e)
                retry = isinstance(e, (Overloaded, ModelUnavailable))
            except Exception as e:  # noqa: BLE001 - never let a bug take the server down
                log.exception("Predict failed")
                code, message = grpc.StatusCode.INTERNAL, f"internal error: {type(e).__name__}"
            finally:
                self._finish("Predict", code, clock)
        metadata = (_field_errors_metadata(errors) if errors else ()) + (self._retry_metadata() if retry else ())
        if metadata:
            context.set_trailing_metadata(metadata)
        await context.abort(code, clip(message, MAX_DETAILS_BYTES))
        raise AssertionError("unreachable")  # pragma: no cover - abort raises

    async def StreamPredict(self, request_iterator: AsyncIterator[pb.Frame],
                            context: grpc.aio.ServicerContext) -> AsyncIterator[pb.FrameResult]:
        try:
            profile = self.dataplane.profile
        except ServiceError as e:
            self.metrics.errors.labels(TRANSPORT, grpc.StatusCode.UNAVAILABLE.name).inc()
            context.set_trailing_metadata(self._retry_metadata())
            await context.abort(grpc.StatusCode.UNAVAILABLE, str(e))
            return
        state = StreamState(profile, self.dataplane.settings)
        model = self._model_message()
        max_backlog = self.dataplane.settings.stream_max_backlog
        tracked = 0
        # Frames are read as they arrive (the clock starts there), so a stream that sends faster
        # than it is answered has a visible backlog; past ``max_backlog`` the oldest are refused.
        backlog: asyncio.Queue = asyncio.Queue()
        reader = asyncio.create_task(_read_frames(request_iterator, backlog))
        self.metrics.active_streams.inc()
        try:
            while (item := await backlog.get()) is not _END_OF_STREAM:
                frame, clock = item
                with self.metrics.track_in_flight(TRANSPORT):
                    if max_backlog is not None and backlog.qsize() > max_backlog:
                        answer = _shed(state, frame, backlog.qsize(), max_backlog)
                    else:
                        answer = await self._answer(state, frame)
                self.metrics.stream_agents.inc(answer.tracked_agents - tracked)
                tracked = answer.tracked_agents
                self.metrics.frames.labels(answer.outcome).inc()
                code = grpc.StatusCode[answer.error.code] if answer.error else grpc.StatusCode.OK
                self._finish("StreamPredict", code, clock)
                yield frame_result_message(answer, model)
        finally:
            reader.cancel()
            self.metrics.active_streams.dec()
            self.metrics.stream_agents.dec(tracked)

    async def _answer(self, state: StreamState, frame: pb.Frame | MalformedMessage) -> FrameAnswer:
        if isinstance(frame, MalformedMessage):  # its frame_id is unknown: answered as frame 0
            error = frame.field_error()
            return FrameAnswer(0, 0.0, tracked_agents=state.tracked_agents,
                               error=FrameErrorOut("INVALID_ARGUMENT", f"{error.field}: {error.message}", [error]))
        try:
            return await self.dataplane.submit(process_frame, state, lambda: FrameIn.model_validate(frame_dict(frame)),
                                               self.dataplane, frame.frame_id, frame.timestamp)
        except Overloaded as e:
            return FrameAnswer(frame.frame_id, frame.timestamp, tracked_agents=state.tracked_agents,
                               error=FrameErrorOut("RESOURCE_EXHAUSTED", str(e)))


_END_OF_STREAM = object()


async def _read_frames(frames: AsyncIterator[pb.Frame | MalformedMessage], backlog: asyncio.Queue) -> None:
    """Move each frame, with a clock started at its arrival, into ``backlog``; then the end mark."""
    try:
        async for frame in frames:
            backlog.put_nowait((frame, Stopwatch()))
    finally:
        backlog.put_nowait(_END_OF_STREAM)


def _shed(state: StreamState, frame: pb.Frame | MalformedMessage, waiting: int, limit: int) -> FrameAnswer:
    """The answer to a frame dropped unprocessed because newer ones wait behind it."""
    frame_id, timestamp = (0, 0.0) if isinstance(frame, MalformedMessage) else (frame.frame_id, frame.timestamp)
    return FrameAnswer(frame_id, timestamp, tracked_agents=state.tracked_agents, error=FrameErrorOut(
        "RESOURCE_EXHAUSTED", f"stream is {waiting} frames behind (limit {limit}): frame dropped unprocessed, "
                              f"the stream goes on; send slower or retry later"))


# ---- the server -----------------------------------------------------------------------------------
class GrpcService:
    """The ``grpc.aio`` server with the forecaster, health and reflection services."""

    def __init__(self, dataplane: DataPlane) -> None:
        self.dataplane = dataplane
        settings = dataplane.settings
        self.server = grpc.aio.server(options=[
            ("grpc.max_receive_message_length", settings.max_body_bytes),
            ("grpc.max_send_message_length", 64 * 1024 * 1024),
            ("grpc.so_reuseport", 0),  # a taken port must fail, not be shared
        ])
        add_forecaster(MotionForecasterServicer(dataplane), self.server)
        self.health = health.aio.HealthServicer()
        health_pb2_grpc.add_HealthServicer_to_server(self.health, self.server)
        reflection.enable_server_reflection(
            (SERVICE_NAME, health.SERVICE_NAME, reflection.SERVICE_NAME), self.server)
        self.port: int | None = None

    async def start(self, host: str, port: int) -> int:
        """Bind and start (health NOT_SERVING until ``set_serving``); returns the bound port."""
        await self.set_serving(False)
        try:
            self.port = self.server.add_insecure_port(f"{host}:{port}")
        except RuntimeError as e:
            raise OSError(f"cannot bind the gRPC port {host}:{port}: {e}") from e
        if self.port == 0:
            raise OSError(f"cannot bind the gRPC port {host}:{port}")
        await self.server.start()
        return self.port

    async def set_serving(self, serving: bool) -> None:
        status = health_pb2.HealthCheckResponse.SERVING if serving else health_pb2.HealthCheckResponse.NOT_SERVING
        for name in ("", SERVICE_NAME):
            await self.health.set(name, status)

    async def stop(self, grace: float) -> None:
        """Health NOT_SERVING, refuse new calls, let in-flight calls finish within ``grace`` s."""
        await self.health.enter_graceful_shutdown()
        await self.server.stop(grace)
