"""REST adapter (FastAPI): ``POST /predict``, ``GET /healthz``, ``/readyz``, ``/metrics``,
``/v1/model``, the OpenAPI docs (``/docs``, ``/openapi.json``) and the Open Inference Protocol's
``/v2/...`` routes (``service.open_inference``).

The body of ``POST /predict`` is read here and handed, unparsed, to the data plane, which parses
it in the inference pool. Before that, in this order: the media type must be ``application/json``
(415; a browser can send ``text/plain``, form and multipart bodies cross-site without a
preflight); the size must be within ``max_body_bytes`` (413, ``Content-Length`` first, then the
streamed bytes); all bodies being held must fit ``max_buffered_body_bytes`` (503 + Retry-After);
the body must arrive within ``http_body_timeout_s`` (408); and its agents, lanes and values are
counted as it arrives (``JsonShapeCounter``): past the limits the answer is 422 naming the field
at once, with nothing parsed. An answer given before the body's end leaves the rest to the
connection, which discards it unparsed (``service.connections``). A client that goes away mid-body is logged
once at INFO and counted as 499 (``saml_client_disconnects_total``), not as an error. Error
answers never carry an exception's class or text (an unexpected one gets an error id that the log
line carries too).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any, AsyncIterator, Protocol, Sequence

from fastapi import FastAPI, Request
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse, Response
from starlette.requests import ClientDisconnect
from starlette.types import ASGIApp, Message, Receive, Scope, Send

import model as _model_pkg
from service.connections import CloseUnreadBodies
from service.dataplane import (DataPlane, DeadlineExceeded, ModelUnavailable, Overloaded, ServiceError,
                               new_error_id)
from service.observability import CONTENT_TYPE_LATEST, Stopwatch
from service.open_inference import add_open_inference_routes
from service.security import CURRENT_CLIENT
from service.viz import add_viz_routes
from service.schemas import (HIGHWAY_REQUEST_EXAMPLE, RESPONSE_EXAMPLE, SPEC_REQUEST_EXAMPLE, ErrorOut,
                             FieldError, InvalidRequest, JsonShapeCounter, ModelCardOut, PayloadTooLarge,
                             PredictRequest, PredictResponse, UnsupportedMediaType)

log = logging.getLogger("saml.service.rest")

ROUTES = ("/predict", "/healthz", "/readyz", "/metrics", "/v1/model", "/v1/tail-events", "/docs", "/openapi.json",
          "/v2/health/live", "/v2/health/ready", "/v2/models/saml", "/v2/models/saml/ready",
          "/v2/models/saml/infer")
PROBES = ("/healthz", "/readyz", "/v2/health/ready", "/v2/models/saml/ready")  # a 503 from a probe is an answer
TRANSPORT = "rest"
CLIENT_CLOSED = 499  # nginx's status for a client that closed the connection before the answer
RETRYABLE = (Overloaded, ModelUnavailable, DeadlineExceeded)


class ClientDisconnected(Exception):
    """The client went away before its request body was complete (answered 499, not an error)."""


class BodyTimeout(Exception):
    """The request body did not arrive within ``http_body_timeout_s`` (408)."""


def error_response(status: int, error: str, message: str, fields: Sequence[FieldError] = (),
                   headers: dict[str, str] | None = None) -> JSONResponse:
    body = ErrorOut(error=error, message=message,
                    detail=[{"field": f.field, "message": f.message} for f in fields])
    return JSONResponse(body.model_dump(), status_code=status, headers=headers)


def require_json(request: Request) -> None:
    """Raises ``UnsupportedMediaType`` unless ``Content-Type`` is ``application/json``
    (parameters such as ``charset=utf-8`` allowed)."""
    declared = request.headers.get("content-type", "")
    if declared.split(";", 1)[0].strip().lower() != "application/json":
        got = f", got {declared!r}" if declared else ", got none"
        raise UnsupportedMediaType([FieldError("content-type", f"must be application/json{got}")])


# ---- the body ---------------------------------------------------------------------------------
class BodyBudget:
    """Bytes of request bodies all connections hold together (being read, or waiting to be
    parsed); one event loop uses it, so no lock."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.held = 0

    def take(self, n: int) -> None:
        """Raises ``Overloaded`` when ``n`` more bytes would pass the limit."""
        if self.held + n > self.limit:
            raise Overloaded(f"server busy: {self.held} bytes of request bodies held, {n} more asked for "
                             f"(limit {self.limit}); retry later")
        self.held += n

    def give_back(self, n: int) -> None:
        self.held -= n


class BodyCounter(Protocol):
    """What a ``BodyReader`` feeds each chunk to: the limits the body is known to break so far
    (empty while none; ``errors`` keeps them)."""

    errors: list[FieldError]

    def feed(self, chunk: bytes) -> list[FieldError]: ...


class BodyReader:
    """One request's body under the limits of the module docstring. Its bytes count against the
    ``BodyBudget`` until ``release`` (call it once the body is not needed any more)."""

    def __init__(self, request: Request, limit: int, timeout_s: float, budget: BodyBudget,
                 counter: BodyCounter) -> None:
        self.request, self.limit, self.timeout_s = request, limit, timeout_s
        self.budget, self.counter = budget, counter
        self.held = self.received = 0
        self.declared: int | None = None

    def release(self) -> None:
        self.budget.give_back(self.held)
        self.held = 0

    def _hold(self, n: int) -> None:
        self.budget.take(n)
        self.held += n

    def _declared_length(self) -> int | None:
        declared = self.request.headers.get("content-length")
        if declared is None:
            return None
        try:
            size = int(declared)
        except ValueError:
            raise InvalidRequest([FieldError("body", f"malformed Content-Length {declared!r}")]) from None
        if size > self.limit:
            raise PayloadTooLarge([FieldError("body", f"body of {size} bytes exceeds the limit of {self.limit} bytes")])
        return size

    async def read(self) -> bytes:
        """The whole body.

        Raises:
            PayloadTooLarge; InvalidRequest (a malformed length, or counts past the limits);
            Overloaded (the body budget); BodyTimeout; ClientDisconnected.
        """
        self.declared = self._declared_length()
        if self.declared:
            self._hold(self.declared)
        chunks: list[bytes] = []
        try:
            async with asyncio.timeout(self.timeout_s):
                async for chunk in self._chunks():
                    if self.counter.feed(chunk):  # past the limits: answered now, the rest discarded unread
                        raise InvalidRequest(self.counter.errors)
                    chunks.append(chunk)
        except TimeoutError:
            raise BodyTimeout(f"the body did not arrive within {self.timeout_s:.3g} s "
                              f"({self.received} bytes received)") from None
        return b"".join(chunks)

    async def _chunks(self) -> AsyncIterator[bytes]:
        try:
            async for chunk in self.request.stream():
                self.received += len(chunk)
                if self.received > self.limit:
                    raise PayloadTooLarge([FieldError("body", f"body exceeds the limit of {self.limit} bytes")])
                if self.declared is None:
                    self._hold(len(chunk))
                yield chunk
        except ClientDisconnect:
            declared = "?" if self.declared is None else self.declared
            raise ClientDisconnected(f"{self.received} of {declared} body bytes received") from None


class _Uncounted:
    """The body counter of bodies that are not v1 JSON (the Open Inference Protocol's tensors):
    only the byte limits apply."""

    errors: list[FieldError] = []

    def feed(self, chunk: bytes) -> list[FieldError]:
        return []


# ---- access -------------------------------------------------------------------------------------
class AccessMiddleware:
    """Bearer-token authentication and per-client rate limits (``service.security``) before any
    route runs: 401 + ``WWW-Authenticate: Bearer`` or 429 + ``Retry-After``, the body unread.
    The health probes (and ``/metrics`` unless closed) are always answered."""

    def __init__(self, app: ASGIApp, dataplane: DataPlane) -> None:
        self.app = app
        self.policy = dataplane.access
        self.metrics = dataplane.metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or self.policy.is_open_http(scope.get("path", "")):
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or ())
        authorization = headers.get(b"authorization", b"").decode("latin-1") or None
        client = scope.get("client")
        refusal = self.policy.check(authorization, client[0] if client else "?")
        if refusal is None:
            await self.app(scope, receive, send)
            return
        self.metrics.refused.labels(TRANSPORT, refusal.reason).inc()
        if refusal.reason == "unauthenticated":
            response = error_response(401, "unauthenticated", refusal.message,
                                      [FieldError("authorization", refusal.message)],
                                      {"WWW-Authenticate": "Bearer"})
        else:
            response = error_response(429, "rate_limited", refusal.message,
                                      headers={"Retry-After": str(refusal.retry_after_s)})
        await response(scope, receive, send)


# ---- metrics ------------------------------------------------------------------------------------
class MetricsMiddleware:
    """Request latency, in-flight and error metrics for every HTTP request (pure ASGI, so the
    measured time includes streaming the response). A 499 (the client went away) is counted in
    ``saml_client_disconnects_total``, not as an error."""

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
                self._count(endpoint, status["code"], clock.elapsed())

    def _count(self, endpoint: str, code: int, seconds: float) -> None:
        self.metrics.observe_request(TRANSPORT, endpoint, str(code), seconds)
        if code == CLIENT_CLOSED:
            self.metrics.client_disconnects.labels(TRANSPORT).inc()
        elif code >= 400 and endpoint not in PROBES:
            self.metrics.errors.labels(TRANSPORT, str(code)).inc()


def _client(request: Request) -> str:
    return f"{request.client.host}:{request.client.port}" if request.client else "?"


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
    limits = dataplane.limits
    budget = BodyBudget(settings.max_buffered_body_bytes)
    body_limit = settings.max_body_bytes
    assert body_limit is not None  # the settings fill it in from the limits
    docs: dict[str, Any] = {} if settings.docs else {"docs_url": None, "redoc_url": None, "openapi_url": None}
    app = FastAPI(
        title="SAML motion forecasting", version=_model_pkg.__version__, **docs,
        description="Multimodal trajectory forecasts with the SAML Tail Index (v1 JSON contract). "
                    "Bad input gets 422 naming the field; a body that is not application/json 415; an "
                    "oversize body 413; a body that does not arrive in time 408; no valid bearer token (when "
                    "the server requires one) 401; a client over its rate limit 429; a model that is not "
                    "ready, an overloaded server, a call past its deadline or a failing model 503.")
    app.state.dataplane = dataplane
    app.state.body_budget = budget
    if dataplane.access.active:
        app.add_middleware(AccessMiddleware, dataplane=dataplane)
    app.add_middleware(CloseUnreadBodies)
    app.add_middleware(MetricsMiddleware, dataplane=dataplane)

    @app.exception_handler(UnsupportedMediaType)
    async def _media_type(_: Request, e: UnsupportedMediaType) -> JSONResponse:
        return error_response(415, "unsupported_media_type", str(e), e.errors)

    @app.exception_handler(PayloadTooLarge)
    async def _too_large(_: Request, e: PayloadTooLarge) -> JSONResponse:
        return error_response(413, "payload_too_large", str(e), e.errors)

    @app.exception_handler(InvalidRequest)
    async def _invalid(_: Request, e: InvalidRequest) -> JSONResponse:
        return error_response(422, "invalid_argument", str(e), e.errors)

    @app.exception_handler(BodyTimeout)
    async def _body_timeout(_: Request, e: BodyTimeout) -> JSONResponse:
        dataplane.metrics.connections_closed.labels("body_timeout").inc()
        return error_response(408, "request_timeout", str(e), [FieldError("body", str(e))], {"Connection": "close"})

    @app.exception_handler(ClientDisconnected)
    async def _client_gone(request: Request, e: ClientDisconnected) -> Response:
        log.info("client %s went away during the body of %s %s (%s)", _client(request), request.method,
                 request.url.path, e)
        return Response(status_code=CLIENT_CLOSED)

    @app.exception_handler(ServiceError)
    async def _unavailable(_: Request, e: ServiceError) -> JSONResponse:
        headers = {"Retry-After": str(settings.retry_after_s)} if isinstance(e, RETRYABLE) else None
        return error_response(503, e.code, str(e), headers=headers)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, e: Exception) -> JSONResponse:
        error_id = new_error_id()
        log.exception("unexpected error on %s %s (error id %s)", request.method, request.url.path, error_id)
        return error_response(503, "internal", f"internal error (error id {error_id}; see the server log)")

    @app.post("/predict", response_model=PredictResponse, openapi_extra=_predict_openapi(),
              summary="Forecast the targets of one scene",
              responses={200: {"content": {"application/json": {"example": RESPONSE_EXAMPLE}}},
                         408: {"model": ErrorOut, "description": "the body did not arrive in time"},
                         413: {"model": ErrorOut, "description": "body over the size limit"},
                         415: {"model": ErrorOut, "description": "Content-Type is not application/json"},
                         422: {"model": ErrorOut, "description": "invalid request; detail names each field"},
                         503: {"model": ErrorOut, "description": "not ready, overloaded, past the deadline "
                                                                 "or model failure"}})
    async def predict(request: Request) -> Response:
        require_json(request)
        counter = JsonShapeCounter(limits.max_agents, limits.max_lanes, limits.max_json_commas())
        reader = BodyReader(request, body_limit, settings.http_body_timeout_s, budget, counter)
        try:
            body = await reader.read()
            resp = await dataplane.predict(lambda: PredictRequest.model_validate_json(body))
        finally:
            reader.release()
        return Response(resp.model_dump_json(), media_type="application/json")

    @contextlib.asynccontextmanager
    async def read_tensor_body(request: Request) -> AsyncIterator[bytes]:
        reader = BodyReader(request, body_limit, settings.http_body_timeout_s, budget, _Uncounted())
        try:
            yield await reader.read()
        finally:
            reader.release()

    add_open_inference_routes(app, dataplane, read_tensor_body)
    if settings.viz:
        add_viz_routes(app, settings.grafana_url)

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

    @app.get("/v1/tail-events", summary="The last forecasts in the model's top Tail-Index categories",
             description="Newest first: time, scene and agent, Tail Index, category, the three metrics "
                         "furthest above their training mean, latency. With tokens, only the caller's own.")
    async def tail_events() -> dict[str, Any]:
        buf = dataplane.tail_events
        return {"capacity": buf.capacity, "min_category": buf.min_category,
                "events": buf.listing(CURRENT_CLIENT.get(), dataplane.access.tokens is not None)}

    @app.get("/v1/tail-events/{event_id}", summary="One tail event with its request (when kept)",
             responses={404: {"model": ErrorOut}})
    async def tail_event(event_id: int) -> JSONResponse:
        event = dataplane.tail_events.get(event_id, CURRENT_CLIENT.get(), dataplane.access.tokens is not None)
        if event is None:
            return error_response(404, "not_found", f"no tail event {event_id} (kept: the last "
                                                    f"{dataplane.tail_events.capacity})")
        return JSONResponse(event)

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
