"""gRPC adapter (``grpc.aio``): ``saml.v1.MotionForecaster`` (unary ``Predict`` and
bidirectional ``StreamPredict``), the ``grpc.health.v1`` health service and server reflection.

Messages are converted to the same pydantic models as the REST JSON and go through the same
data plane, so both transports validate and answer alike. Status codes: bad input
INVALID_ARGUMENT (the details name each field; trailing metadata ``saml-field-errors`` carries
them as JSON), model not ready UNAVAILABLE, overload RESOURCE_EXHAUSTED, predictor failure
INTERNAL. A bad stream frame is answered with ``FrameResult.error`` and the stream goes on.
"""

from __future__ import annotations

import json
import logging
from typing import Any, AsyncIterator

import grpc
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection

from service._proto import forecaster_pb2 as pb
from service._proto import forecaster_pb2_grpc as pb_grpc
from service.dataplane import DataPlane, Overloaded, ServiceError
from service.observability import Stopwatch
from service.schemas import FieldError, FrameIn, InvalidRequest, PayloadTooLarge, PredictionOut, PredictRequest
from service.streaming import FrameAnswer, FrameErrorOut, StreamState, process_frame

log = logging.getLogger("saml.service.grpc")

SERVICE_NAME = pb.DESCRIPTOR.services_by_name["MotionForecaster"].full_name
TRANSPORT = "grpc"
CODE_OF_SERVICE_ERROR = {"unavailable": grpc.StatusCode.UNAVAILABLE,
                         "overloaded": grpc.StatusCode.RESOURCE_EXHAUSTED,
                         "internal": grpc.StatusCode.INTERNAL}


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


def _field_errors_metadata(errors: list[FieldError]) -> tuple[tuple[str, str], ...]:
    payload = json.dumps([{"field": e.field, "message": e.message} for e in errors])
    return (("saml-field-errors", payload),)


# ---- the servicer -------------------------------------------------------------------------------
class MotionForecasterServicer(pb_grpc.MotionForecasterServicer):
    def __init__(self, dataplane: DataPlane) -> None:
        self.dataplane = dataplane
        self.metrics = dataplane.metrics

    def _model_message(self) -> pb.ModelInfo | None:
        try:
            return pb.ModelInfo(**self.dataplane.model_info().model_dump())
        except ServiceError:
            return None

    def _finish(self, endpoint: str, code: grpc.StatusCode, clock: Stopwatch) -> None:
        self.metrics.observe_request(TRANSPORT, endpoint, code.name, clock.elapsed())
        if code != grpc.StatusCode.OK:
            self.metrics.errors.labels(TRANSPORT, code.name).inc()

    async def Predict(self, request: pb.PredictRequest, context: grpc.aio.ServicerContext) -> pb.PredictResponse:
        clock = Stopwatch()
        code, message, errors = grpc.StatusCode.OK, "", []
        with self.metrics.track_in_flight(TRANSPORT):
            try:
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
            except Exception as e:  # noqa: BLE001 - never let a bug take the server down
                log.exception("Predict failed")
                code, message = grpc.StatusCode.INTERNAL, f"internal error: {type(e).__name__}"
            finally:
                self._finish("Predict", code, clock)
        if errors:
            context.set_trailing_metadata(_field_errors_metadata(errors))
        await context.abort(code, message)
        raise AssertionError("unreachable")  # pragma: no cover - abort raises

    async def StreamPredict(self, request_iterator: AsyncIterator[pb.Frame],
                            context: grpc.aio.ServicerContext) -> AsyncIterator[pb.FrameResult]:
        try:
            profile = self.dataplane.profile
        except ServiceError as e:
            self.metrics.errors.labels(TRANSPORT, grpc.StatusCode.UNAVAILABLE.name).inc()
            await context.abort(grpc.StatusCode.UNAVAILABLE, str(e))
            return
        state = StreamState(profile, self.dataplane.settings)
        model = self._model_message()
        tracked = 0
        self.metrics.active_streams.inc()
        try:
            async for frame in request_iterator:
                clock = Stopwatch()
                with self.metrics.track_in_flight(TRANSPORT):
                    answer = await self._answer(state, frame)
                self.metrics.stream_agents.inc(answer.tracked_agents - tracked)
                tracked = answer.tracked_agents
                self.metrics.frames.labels(answer.outcome).inc()
                code = grpc.StatusCode[answer.error.code] if answer.error else grpc.StatusCode.OK
                self._finish("StreamPredict", code, clock)
                yield frame_result_message(answer, model)
        finally:
            self.metrics.active_streams.dec()
            self.metrics.stream_agents.dec(tracked)

    async def _answer(self, state: StreamState, frame: pb.Frame) -> FrameAnswer:
        try:
            return await self.dataplane.submit(process_frame, state, lambda: FrameIn.model_validate(frame_dict(frame)),
                                               self.dataplane, frame.frame_id, frame.timestamp)
        except Overloaded as e:
            return FrameAnswer(frame.frame_id, frame.timestamp, tracked_agents=state.tracked_agents,
                               error=FrameErrorOut("RESOURCE_EXHAUSTED", str(e)))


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
        pb_grpc.add_MotionForecasterServicer_to_server(MotionForecasterServicer(dataplane), self.server)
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
