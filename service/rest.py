"""REST adapter (FastAPI): ``POST /predict``, ``GET /healthz``, ``/readyz``, ``/metrics``,
``/v1/model`` and the OpenAPI docs (``/docs``, ``/openapi.json``).

The body of ``POST /predict`` is read here with a size limit (``Content-Length`` first, then the
streamed bytes) and handed, unparsed, to the data plane, which parses it in the inference pool.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse, Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

import model as _model_pkg
from service.dataplane import DataPlane, ModelUnavailable, Overloaded, ServiceError
from service.observability import CONTENT_TYPE_LATEST, Stopwatch
from service.schemas import (HIGHWAY_REQUEST_EXAMPLE, RESPONSE_EXAMPLE, SPEC_REQUEST_EXAMPLE, ErrorOut,
                             FieldError, InvalidRequest, ModelCardOut, PayloadTooLarge, PredictRequest,
                             PredictResponse)

log = logging.getLogger("saml.service.rest")

ROUTES = ("/predict", "/healthz", "/readyz", "/metrics", "/v1/model", "/docs", "/openapi.json")
PROBES = ("/healthz", "/readyz")  # a 503 from a probe is an answer, not an error
TRANSPORT = "rest"


def error_response(status: int, error: str, message: str, fields: list[FieldError] = ()) -> JSONResponse:
    body = ErrorOut(error=error, message=message,
                    detail=[{"field": f.field, "message": f.message} for f in fields])
    return JSONResponse(body.model_dump(), status_code=status)


async def read_body(request: Request, limit: int) -> bytes:
    """The request body, refusing more than ``limit`` bytes before reading them all.

    Raises:
        PayloadTooLarge: ``Content-Length`` or the streamed size exceeds ``limit``.
        InvalidRequest: a malformed ``Content-Length``.
    """
    declared = request.headers.get("content-length")
    if declared is not None:
        try:
            size = int(declared)
        except ValueError:
            raise InvalidRequest([FieldError("body", f"malformed Content-Length {declared!r}")]) from None
        if size > limit:
            raise PayloadTooLarge([FieldError("body", f"body of {size} bytes exceeds the limit of {limit} bytes")])
    chunks, total = [], 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > limit:
            raise PayloadTooLarge([FieldError("body", f"body exceeds the limit of {limit} bytes")])
        chunks.append(chunk)
    return b"".join(chunks)


class MetricsMiddleware:
    """Request latency, in-flight and error metrics for every HTTP request (pure ASGI, so the
    measured time includes streaming the response)."""

    def __init__(self, app: ASGIApp, dataplane: DataPlane) -> None:
        self.app = app
        self.metrics = dataplane.metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = scope.get("path", "")
        endpoint = path if path in ROUTES else "other"
        status = {"code": 500}

        async def send_with_status(message: Message) -> None:
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
            await send(message)

        clock = Stopwatch()
        with self.metrics.track_in_flight(TRANSPORT):
            try:
                await self.app(scope, receive, send_with_status)
            finally:
                code = str(status["code"])
                self.metrics.observe_request(TRANSPORT, endpoint, code, clock.elapsed())
                if status["code"] >= 400 and endpoint not in PROBES:
                    self.metrics.errors.labels(TRANSPORT, code).inc()


def _predict_openapi() -> dict[str, Any]:
    return {"requestBody": {"required": True, "content": {"application/json": {
        "schema": {"$ref": "#/components/schemas/PredictRequest"},
        "examples": {
            "highway": {"summary": "Two vehicles, 3 s at 10 Hz, two lanes (valid for the highway profile)",
                        "value": HIGHWAY_REQUEST_EXAMPLE},
            "spec": {"summary": "The SPEC §5 example (0.4 s of history: a highway model answers 422)",
                     "value": SPEC_REQUEST_EXAMPLE},
        }}}}}


def create_app(dataplane: DataPlane) -> FastAPI:
    """The REST app over ``dataplane`` (one app per data plane; metrics live in its registry)."""
    settings = dataplane.settings
    app = FastAPI(
        title="SAML motion forecasting", version=_model_pkg.__version__,
        description="Multimodal trajectory forecasts with the SAML Tail Index (v1 JSON contract). "
                    "Bad input gets 422 naming the field; an oversize body 413; a model that is not "
                    "ready, an overloaded server or a failing model 503.")
    app.state.dataplane = dataplane
    app.add_middleware(MetricsMiddleware, dataplane=dataplane)

    @app.exception_handler(PayloadTooLarge)
    async def _too_large(_: Request, e: PayloadTooLarge) -> JSONResponse:
        return error_response(413, "payload_too_large", str(e), e.errors)

    @app.exception_handler(InvalidRequest)
    async def _invalid(_: Request, e: InvalidRequest) -> JSONResponse:
        return error_response(422, "invalid_argument", str(e), e.errors)

    @app.exception_handler(ServiceError)
    async def _unavailable(_: Request, e: ServiceError) -> JSONResponse:
        retry = isinstance(e, (Overloaded, ModelUnavailable))
        headers = {"Retry-After": str(settings.retry_after_s)} if retry else None
        resp = error_response(503, e.code, str(e))
        if headers:
            resp.headers.update(headers)
        return resp

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, e: Exception) -> JSONResponse:
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        return error_response(503, "internal", f"internal error: {type(e).__name__}")

    @app.post("/predict", response_model=PredictResponse, openapi_extra=_predict_openapi(),
              summary="Forecast the targets of one scene",
              responses={200: {"content": {"application/json": {"example": RESPONSE_EXAMPLE}}},
                         413: {"model": ErrorOut, "description": "body over the size limit"},
                         422: {"model": ErrorOut, "description": "invalid request; detail names each field"},
                         503: {"model": ErrorOut, "description": "not ready, overloaded or model failure"}})
    async def predict(request: Request) -> Response:
        body = await read_body(request, settings.max_body_bytes)
        resp = await dataplane.predict(lambda: PredictRequest.model_validate_json(body))
        return Response(resp.model_dump_json(), media_type="application/json")

    @app.get("/healthz", summary="Liveness: the process serves HTTP")
    async def healthz() -> dict[str, str]:
        return {"status": "alive"}

    @app.get("/readyz", summary="Readiness: model loaded and warmed up",
             responses={503: {"description": "not ready (the reason is in the body)"}})
    async def readyz() -> JSONResponse:
        if dataplane.ready:
            return JSONResponse({"ready": True})
        return JSONResponse({"ready": False, "reason": dataplane.not_ready_reason()}, status_code=503)

    @app.get("/metrics", summary="Prometheus metrics (text format)")
    async def metrics() -> Response:
        return Response(dataplane.metrics.exposition(), media_type=CONTENT_TYPE_LATEST)

    @app.get("/v1/model", response_model=ModelCardOut, summary="The served model and its card",
             responses={503: {"model": ErrorOut}})
    async def model_card() -> ModelCardOut:
        return dataplane.model_card()

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(title=app.title, version=app.version, description=app.description,
                                 routes=app.routes)
            request_schema = PredictRequest.model_json_schema(ref_template="#/components/schemas/{model}")
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            components.update(request_schema.pop("$defs", {}))
            components["PredictRequest"] = request_schema
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
