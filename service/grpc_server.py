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

Limits against hostile or broken clients: at most ``grpc_max_streams`` open streams on the server
and ``grpc_max_streams_per_peer`` per client address (past them a new stream is refused
RESOURCE_EXHAUSTED with ``retry-after``); ``grpc_max_concurrent_streams`` HTTP/2 streams per
connection; a stream that sends no frame for ``stream_idle_timeout_s`` after its last answer is
closed DEADLINE_EXCEEDED; at most ``STREAM_READ_AHEAD`` frames of a stream wait unread (then
HTTP/2 flow control holds the client back); keepalive pings, an idle-connection limit, a
handshake timeout and an optional connection age. Each call has the data plane's deadline (or
the client's, when shorter): past it DEADLINE_EXCEEDED. Sizes are counted on the decoded message
before it becomes the JSON model (``check_shape``). A client that goes away is logged once at
INFO and counted in ``saml_client_disconnects_total`` (status CANCELLED), not as an error; no
answer carries an exception's class or text.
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
import inspect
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
from service.dataplane import (DataPlane, DeadlineExceeded, ModelUnavailable, Overloaded, RequestShape, ServiceError,
                               check_shape, new_error_id)
from service.observability import Stopwatch
from service.open_inference_grpc import SERVICE_NAME as INFERENCE_SERVICE_NAME
from service.open_inference_grpc import add_inference_service
from service.security import OPEN_GRPC_SERVICES
from service.schemas import FieldError, FrameIn, InvalidRequest, PayloadTooLarge, PredictionOut, PredictRequest
from service.stream_batcher import StreamBatcher
from service.streaming import FrameAnswer, FrameErrorOut, FrameJob, StreamState, frame_shape, process_frame

log = logging.getLogger("saml.service.grpc")

SERVICE_NAME = pb.DESCRIPTOR.services_by_name["MotionForecaster"].full_name
TRANSPORT = "grpc"
CODE_OF_SERVICE_ERROR = {"unavailable": grpc.StatusCode.UNAVAILABLE,
                         "overloaded": grpc.StatusCode.RESOURCE_EXHAUSTED,
                         "internal": grpc.StatusCode.INTERNAL,
                         "deadline_exceeded": grpc.StatusCode.DEADLINE_EXCEEDED}
RETRYABLE = (Overloaded, ModelUnavailable, DeadlineExceeded)
STREAM_READ_AHEAD = 8  # frames of one stream read before earlier ones are answered (at least backlog + 2)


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


def parse_request(req: pb.PredictRequest, limits) -> PredictRequest:
    """The message as the v1 JSON model, its sizes counted first (147 000 agents are refused
    before one of them is converted)."""
    shape = RequestShape(len(req.agents), len(req.lanes), len(req.targets),
                         lambda: (len(a.t) for a in req.agents), lambda: (len(lane.points) for lane in req.lanes))
    errors = check_shape(shape, limits)
    if errors:
        raise InvalidRequest(errors)
    return PredictRequest.model_validate(request_dict(req))


def parse_frame(frame: pb.Frame, state: StreamState) -> FrameIn:
    """A frame as the JSON model, its sizes counted first (``StreamState.check`` does the rest)."""
    shape = frame_shape(len(frame.agents), len(frame.lanes), lambda: (len(lane.points) for lane in frame.lanes),
                        len(frame.targets))
    errors = check_shape(shape, state.limits, max_agents=state.max_agents, agents_what="agents in one frame")
    if errors:
        raise InvalidRequest(errors)
    return FrameIn.model_validate(frame_dict(frame))


def peer_address(peer: str) -> str:
    """``ipv4:127.0.0.1:5123`` -> ``127.0.0.1``, ``ipv6:[::1]:5123`` -> ``[::1]`` (the client's
    address without its port: one client's connections share it); others unchanged."""
    kind, _, rest = peer.partition(":")
    if kind in ("ipv4", "ipv6") and ":" in rest:
        return rest.rsplit(":", 1)[0]
    return peer


class StreamSlots:
    """Open ``StreamPredict`` streams, on the server and per client address (one event loop
    uses it, so no lock)."""

    def __init__(self, max_streams: int, max_per_peer: int) -> None:
        self.max_streams, self.max_per_peer = max_streams, max_per_peer
        self.open = 0
        self.per_peer: dict[str, int] = {}

    def acquire(self, peer: str) -> str | None:
        """Take a slot for ``peer``: None, or the limit that refuses it (``server_limit`` /
        ``peer_limit``)."""
        if self.open >= self.max_streams:
            return "server_limit"
        if self.per_peer.get(peer, 0) >= self.max_per_peer:
            return "peer_limit"
        self.open += 1
        self.per_peer[peer] = self.per_peer.get(peer, 0) + 1
        return None

    def release(self, peer: str) -> None:
        self.open -= 1
        left = self.per_peer[peer] - 1
        if left:
            self.per_peer[peer] = left
        else:
            del self.per_peer[peer]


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
        settings = dataplane.settings
        self.slots = StreamSlots(settings.grpc_max_streams, settings.grpc_max_streams_per_peer)
        self.stream_batcher = (StreamBatcher(dataplane, settings.stream_batch_max_frames)
                               if settings.stream_batch_max_frames > 1 else None)

    def _retry_metadata(self) -> tuple[tuple[str, str], ...]:
        return (("retry-after", str(self.dataplane.settings.retry_after_s)),)

    def _model_message(self) -> pb.ModelInfo | None:
        try:
            return pb.ModelInfo(**self.dataplane.model_info().model_dump())
        except ServiceError:
            return None

    def _finish(self, endpoint: str, code: grpc.StatusCode, clock: Stopwatch) -> None:
        self.metrics.observe_request(TRANSPORT, endpoint, code.name, clock.elapsed())
        if code == grpc.StatusCode.CANCELLED:
            self.metrics.client_disconnects.labels(TRANSPORT).inc()
        elif code != grpc.StatusCode.OK:
            self.metrics.errors.labels(TRANSPORT, code.name).inc()

    async def Predict(self, request: pb.PredictRequest | MalformedMessage,
                      context: grpc.aio.ServicerContext) -> pb.PredictResponse:
        clock = Stopwatch()
        code, message, errors, retry = grpc.StatusCode.OK, "", [], False
        limits = self.dataplane.limits
        peer = context.peer()  # read while the call is alive: after a cancel it is freed memory
        with self.metrics.track_in_flight(TRANSPORT):
            try:
                if isinstance(request, MalformedMessage):
                    raise InvalidRequest([request.field_error()])
                resp = await self.dataplane.predict(lambda: parse_request(request, limits),
                                                    timeout_s=context.time_remaining())
                model = pb.ModelInfo(**resp.model.model_dump())
                return pb.PredictResponse(model=model, scene_id=resp.scene_id or "",
                                          predictions=[prediction_message(p) for p in resp.predictions])
            except PayloadTooLarge as e:
                code, message, errors = grpc.StatusCode.RESOURCE_EXHAUSTED, str(e), e.errors
            except InvalidRequest as e:
                code, message, errors = grpc.StatusCode.INVALID_ARGUMENT, str(e), e.errors
            except ServiceError as e:
                code, message = CODE_OF_SERVICE_ERROR.get(e.code, grpc.StatusCode.INTERNAL), str(e)
                retry = isinstance(e, RETRYABLE)
            except asyncio.CancelledError:
                code = grpc.StatusCode.CANCELLED
                log.info("client %s went away during Predict", peer)
                raise
            except Exception:  # noqa: BLE001 - never let a bug take the server down
                error_id = new_error_id()
                log.exception("Predict failed (error id %s)", error_id)
                code, message = grpc.StatusCode.INTERNAL, f"internal error (error id {error_id}; see the server log)"
            finally:
                self._finish("Predict", code, clock)
        metadata = (_field_errors_metadata(errors) if errors else ()) + (self._retry_metadata() if retry else ())
        if metadata:
            context.set_trailing_metadata(metadata)
        await context.abort(code, clip(message, MAX_DETAILS_BYTES))
        raise AssertionError("unreachable")  # pragma: no cover - abort raises

    async def _refuse_stream(self, context: grpc.aio.ServicerContext, code: grpc.StatusCode, reason: str,
                             message: str) -> None:
        self.metrics.streams_ended.labels(reason).inc()
        if reason != "peer_limit":  # one client over its own quota is not a server failure
            self.metrics.errors.labels(TRANSPORT, code.name).inc()
        context.set_trailing_metadata(self._retry_metadata())
        await context.abort(code, message)

    async def StreamPredict(self, request_iterator: AsyncIterator[pb.Frame],
                            context: grpc.aio.ServicerContext) -> AsyncIterator[pb.FrameResult]:
        try:
            profile = self.dataplane.profile
        except ServiceError as e:
            await self._refuse_stream(context, grpc.StatusCode.UNAVAILABLE, "unavailable", str(e))
            return
        # The peer is read once, here: grpc core frees the peer string when a call is cancelled,
        # and context.peer() after that read freed memory (a SIGSEGV under load, grpc/grpc#29069).
        full_peer = context.peer()
        peer = peer_address(full_peer)
        refused = self.slots.acquire(peer)
        if refused is not None:
            limit = self.slots.max_streams if refused == "server_limit" else self.slots.max_per_peer
            where = "on the server" if refused == "server_limit" else f"from {peer}"
            await self._refuse_stream(context, grpc.StatusCode.RESOURCE_EXHAUSTED, refused,
                                      f"too many open streams {where} (limit {limit}); retry later")
            return
        try:
            async for result in self._stream(request_iterator, context, full_peer,
                                             StreamState(profile, self.dataplane.settings)):
                yield result
        finally:
            self.slots.release(peer)

    async def _stream(self, request_iterator: AsyncIterator[pb.Frame], context: grpc.aio.ServicerContext,
                      peer: str, state: StreamState) -> AsyncIterator[pb.FrameResult]:
        settings = self.dataplane.settings
        model = self._model_message()
        max_backlog = settings.stream_max_backlog
        tracked, frames, ended = 0, 0, "cancelled"  # cancelled: the handler was cancelled mid-stream
        # Frames are read as they arrive (the clock starts there), so a stream that sends faster
        # than it is answered has a visible backlog; past ``max_backlog`` the oldest are refused.
        backlog: asyncio.Queue = asyncio.Queue(max(STREAM_READ_AHEAD, (max_backlog or 0) + 2))
        reader = asyncio.create_task(_read_frames(request_iterator, backlog))
        self.metrics.active_streams.inc()
        try:
            while True:
                try:
                    item = await asyncio.wait_for(backlog.get(), settings.stream_idle_timeout_s)
                except asyncio.TimeoutError:
                    ended = "idle"
                    await context.abort(grpc.StatusCode.DEADLINE_EXCEEDED,
                                        f"no frame for {settings.stream_idle_timeout_s:.3g} s: the stream is closed "
                                        f"(stream_idle_timeout_s)")
                if item is _END_OF_STREAM:  # the client closed its side or cancelled (alike to grpc.aio here)
                    ended = "client_closed"
                    return
                frame, clock = item
                with self.metrics.track_in_flight(TRANSPORT):
                    if max_backlog is not None and backlog.qsize() > max_backlog:
                        answer = _shed(state, frame, backlog.qsize(), max_backlog)
                    else:
                        answer = await self._answer(state, frame, context.time_remaining())
                self.metrics.stream_agents.inc(answer.tracked_agents - tracked)
                tracked = answer.tracked_agents
                self.metrics.frames.labels(answer.outcome).inc()
                code = grpc.StatusCode[answer.error.code] if answer.error else grpc.StatusCode.OK
                self._finish("StreamPredict", code, clock)
                frames += 1
                yield frame_result_message(answer, model)
        finally:
            reader.cancel()
            self.metrics.active_streams.dec()
            self.metrics.stream_agents.dec(tracked)
            self._stream_ended(ended, peer, frames, tracked)

    def _stream_ended(self, reason: str, peer: str, frames: int, tracked: int) -> None:
        """One INFO line and one count per stream end; a client gone mid-frame is a disconnect
        (a stream cut by the shutdown is not)."""
        if reason == "cancelled" and self.dataplane.draining:
            reason = "shutdown"
        self.metrics.streams_ended.labels(reason).inc()
        if reason == "cancelled":
            self.metrics.client_disconnects.labels(TRANSPORT).inc()
        log.info("stream from %s ended (%s) after %d frames, %d agents tracked", peer, reason, frames, tracked)

    async def _answer(self, state: StreamState, frame: pb.Frame | MalformedMessage,
                      timeout_s: float | None) -> FrameAnswer:
        if isinstance(frame, MalformedMessage):  # its frame_id is unknown: answered as frame 0
            error = frame.field_error()
            return FrameAnswer(0, 0.0, tracked_agents=state.tracked_agents,
                               error=FrameErrorOut("INVALID_ARGUMENT", f"{error.field}: {error.message}", [error]))
        try:
            if self.stream_batcher is not None:
                job = FrameJob(state, lambda: parse_frame(frame, state), frame.frame_id, frame.timestamp)
                return await self.stream_batcher.answer(job, self.dataplane.budget_s(timeout_s))
            return await self.dataplane.submit(process_frame, state, lambda: parse_frame(frame, state),
                                               self.dataplane, frame.frame_id, frame.timestamp, timeout_s=timeout_s)
        except (Overloaded, DeadlineExceeded) as e:
            return FrameAnswer(frame.frame_id, frame.timestamp, tracked_agents=state.tracked_agents,
                               error=FrameErrorOut(CODE_OF_SERVICE_ERROR[e.code].name, str(e)))


_END_OF_STREAM = object()


async def _read_frames(frames: AsyncIterator[pb.Frame | MalformedMessage], backlog: asyncio.Queue) -> None:
    """Move each frame, with a clock started at its arrival, into ``backlog`` (waiting while it
    is full: the client is held back by flow control); then the end mark. Cancelled with the
    stream."""
    try:
        async for frame in frames:
            await backlog.put((frame, Stopwatch()))
    except asyncio.CancelledError:
        raise
    except Exception:  # noqa: BLE001 - a broken request stream ends the stream like its end
        log.info("stream request iterator failed", exc_info=True)
    await backlog.put(_END_OF_STREAM)


def _shed(state: StreamState, frame: pb.Frame | MalformedMessage, waiting: int, limit: int) -> FrameAnswer:
    """The answer to a frame dropped unprocessed because newer ones wait behind it."""
    frame_id, timestamp = (0, 0.0) if isinstance(frame, MalformedMessage) else (frame.frame_id, frame.timestamp)
    return FrameAnswer(frame_id, timestamp, tracked_agents=state.tracked_agents, error=FrameErrorOut(
        "RESOURCE_EXHAUSTED", f"stream is {waiting} frames behind (limit {limit}): frame dropped unprocessed, "
                              f"the stream goes on; send slower or retry later"))


# ---- the server -----------------------------------------------------------------------------------
def _ms(seconds: float) -> int:
    return int(round(seconds * 1000))


def server_options(settings) -> list[tuple[str, int]]:
    """The grpc core channel arguments of the server (limits of the module docstring)."""
    options = [
        ("grpc.max_receive_message_length", settings.max_body_bytes),
        ("grpc.max_send_message_length", 64 * 1024 * 1024),
        # a taken port must fail, not be shared, unless the processes of --processes share it
        ("grpc.so_reuseport", 1 if settings.reuse_port else 0),
        ("grpc.max_concurrent_streams", settings.grpc_max_concurrent_streams),
        ("grpc.keepalive_time_ms", _ms(settings.grpc_keepalive_time_s)),
        ("grpc.keepalive_timeout_ms", _ms(settings.grpc_keepalive_timeout_s)),
        ("grpc.max_connection_idle_ms", _ms(settings.grpc_max_connection_idle_s)),
        ("grpc.server_handshake_timeout_ms", _ms(settings.http_header_timeout_s)),
    ]
    if settings.grpc_max_connection_age_s is not None:
        options += [("grpc.max_connection_age_ms", _ms(settings.grpc_max_connection_age_s)),
                    ("grpc.max_connection_age_grace_ms", _ms(settings.grpc_max_connection_age_grace_s))]
    return options


class AccessInterceptor(grpc.aio.ServerInterceptor):
    """Bearer-token authentication (metadata ``authorization: Bearer <token>``) and per-client
    rate limits (``service.security``) before a call reaches its servicer: ``UNAUTHENTICATED``
    or ``RESOURCE_EXHAUSTED`` with a ``retry-after`` trailer. The health service stays open. The
    check runs inside the wrapped handler because only the call's context knows its peer."""

    def __init__(self, dataplane: DataPlane) -> None:
        self.policy = dataplane.access
        self.metrics = dataplane.metrics

    async def intercept_service(self, continuation, handler_call_details):
        handler = await continuation(handler_call_details)
        if handler is None or handler_call_details.method.startswith(OPEN_GRPC_SERVICES):
            return handler
        if handler.unary_unary is not None:
            return handler._replace(unary_unary=self._guard_unary(handler.unary_unary))
        if handler.stream_stream is not None:
            return handler._replace(stream_stream=self._guard_stream(handler.stream_stream))
        return handler  # no such method in this service today

    async def _refuse(self, context: grpc.aio.ServicerContext) -> None:
        """Abort the call if the policy refuses it (returns when it is allowed)."""
        metadata = dict(context.invocation_metadata() or ())
        refusal = self.policy.check(metadata.get("authorization"), peer_address(context.peer()))
        if refusal is None:
            return
        unauthenticated = refusal.reason == "unauthenticated"
        code = grpc.StatusCode.UNAUTHENTICATED if unauthenticated else grpc.StatusCode.RESOURCE_EXHAUSTED
        self.metrics.refused.labels(TRANSPORT, refusal.reason).inc()
        self.metrics.errors.labels(TRANSPORT, code.name).inc()
        trailer = () if unauthenticated else (("retry-after", str(refusal.retry_after_s)),)
        await context.abort(code, refusal.message, trailing_metadata=trailer)

    def _guard_unary(self, behaviour):
        async def guarded(request, context):
            await self._refuse(context)
            return await behaviour(request, context)
        return guarded

    def _guard_stream(self, behaviour):
        if inspect.isasyncgenfunction(behaviour):
            async def guarded_generator(request_iterator, context):
                await self._refuse(context)
                async for answer in behaviour(request_iterator, context):
                    yield answer
            return guarded_generator

        async def guarded(request_iterator, context):
            await self._refuse(context)
            return await behaviour(request_iterator, context)
        return guarded


def server_credentials(settings) -> grpc.ServerCredentials:
    """TLS credentials from ``tls_cert``/``tls_key``; with ``tls_client_ca`` every client must
    present a certificate signed by it (mutual TLS)."""
    ca = settings.tls_client_ca.read_bytes() if settings.tls_client_ca is not None else None
    return grpc.ssl_server_credentials([(settings.tls_key.read_bytes(), settings.tls_cert.read_bytes())],
                                       root_certificates=ca, require_client_auth=ca is not None)


class GrpcService:
    """The ``grpc.aio`` server with the forecaster, health and reflection services."""

    def __init__(self, dataplane: DataPlane) -> None:
        self.dataplane = dataplane
        settings = dataplane.settings
        interceptors = [AccessInterceptor(dataplane)] if dataplane.access.active else []
        self.server = grpc.aio.server(options=server_options(settings), interceptors=interceptors)
        add_forecaster(MotionForecasterServicer(dataplane), self.server)
        add_inference_service(dataplane, self.server)
        self.health = health.aio.HealthServicer()
        health_pb2_grpc.add_HealthServicer_to_server(self.health, self.server)
        reflection.enable_server_reflection(
            (SERVICE_NAME, INFERENCE_SERVICE_NAME, health.SERVICE_NAME, reflection.SERVICE_NAME), self.server)
        self.port: int | None = None

    async def start(self, host: str, port: int) -> int:
        """Bind and start (health NOT_SERVING until ``set_serving``); returns the bound port."""
        await self.set_serving(False)
        try:
            settings = self.dataplane.settings
            if settings.tls_cert is not None:
                self.port = self.server.add_secure_port(f"{host}:{port}", server_credentials(settings))
            else:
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
