"""Open Inference Protocol over gRPC: ``inference.GRPCInferenceService``
(``proto/inference/grpc_predict_v2.proto``), a thin adapter of ``service.open_inference``:
the same tensors, the same v1 request behind them, the same data plane. Inputs come as typed
``contents`` or as ``raw_input_contents``; outputs are always ``raw_output_contents`` (what
Triton answers and ``tritonclient.grpc`` reads). Bad tensors are ``INVALID_ARGUMENT`` naming the
tensor; a model not ready, an overloaded server or a call past its deadline ``UNAVAILABLE``.
"""

from __future__ import annotations

from typing import Any

import grpc

import model as _model_pkg
from service._proto import grpc_predict_v2_pb2 as v2
from service._proto import grpc_predict_v2_pb2_grpc as v2_grpc
from service.dataplane import DataPlane, ServiceError
from service.observability import Stopwatch
from service.open_inference import (MODEL_NAME, InferCall, decode_inputs, model_metadata, output_tensors,
                                    v1_request)
from service.schemas import FieldError, InvalidRequest, PredictRequest

SERVICE_NAME = "inference.GRPCInferenceService"
TRANSPORT = "grpc"
# typed contents field of each datatype
CONTENTS = {"BOOL": "bool_contents", "INT8": "int_contents", "INT16": "int_contents", "INT32": "int_contents",
            "INT64": "int64_contents", "UINT8": "uint_contents", "FP32": "fp32_contents", "FP64": "fp64_contents",
            "BYTES": "bytes_contents"}


def _parameter(p: v2.InferParameter) -> Any:
    choice = p.WhichOneof("parameter_choice")
    return getattr(p, choice) if choice else None


def _length_prefixed(items) -> bytes:
    return b"".join(len(b).to_bytes(4, "little") + b for b in items)


def infer_call(req: v2.ModelInferRequest) -> InferCall:
    """The request as the REST adapter's ``InferCall`` (header dict + decoded inputs)."""
    header: dict[str, Any] = {"id": req.id or None,
                              "parameters": {k: _parameter(v) for k, v in req.parameters.items()},
                              "outputs": [{"name": o.name} for o in req.outputs]}
    raw = list(req.raw_input_contents)
    if raw and len(raw) != len(req.inputs):
        raise InvalidRequest([FieldError("raw_input_contents", f"{len(raw)} entries for {len(req.inputs)} inputs")])
    tensors = []
    for i, t in enumerate(req.inputs):
        spec: dict[str, Any] = {"name": t.name, "datatype": t.datatype, "shape": list(t.shape)}
        binary = raw[i] if raw else None
        field = CONTENTS.get(t.datatype)
        if binary is None and field is not None:
            values = list(getattr(t.contents, field))
            if t.datatype == "BYTES":
                binary = _length_prefixed(values)
            else:
                spec["data"] = values
        tensors.append((spec, binary))
    return InferCall(header, decode_inputs(tensors))


class InferenceServicer(v2_grpc.GRPCInferenceServiceServicer):
    def __init__(self, dataplane: DataPlane) -> None:
        self.dataplane = dataplane
        self.metrics = dataplane.metrics

    async def ServerLive(self, request, context) -> v2.ServerLiveResponse:
        return v2.ServerLiveResponse(live=True)

    async def ServerReady(self, request, context) -> v2.ServerReadyResponse:
        return v2.ServerReadyResponse(ready=self.dataplane.ready)

    async def ModelReady(self, request, context) -> v2.ModelReadyResponse:
        return v2.ModelReadyResponse(ready=request.name == MODEL_NAME and self.dataplane.ready)

    async def ServerMetadata(self, request, context) -> v2.ServerMetadataResponse:
        return v2.ServerMetadataResponse(name="saml", version=_model_pkg.__version__, extensions=[])

    async def ModelMetadata(self, request, context) -> v2.ModelMetadataResponse:
        refusal = self._model_refusal(request.name)
        if refusal:
            await context.abort(*refusal)
        meta = model_metadata(self.dataplane)
        tensor = v2.ModelMetadataResponse.TensorMetadata
        return v2.ModelMetadataResponse(
            name=meta["name"], versions=meta["versions"], platform=meta["platform"],
            inputs=[tensor(name=t["name"], datatype=t["datatype"], shape=t["shape"]) for t in meta["inputs"]],
            outputs=[tensor(name=t["name"], datatype=t["datatype"], shape=t["shape"]) for t in meta["outputs"]])

    async def ModelInfer(self, request: v2.ModelInferRequest, context) -> v2.ModelInferResponse:
        clock = Stopwatch()
        code = grpc.StatusCode.OK
        try:
            refusal = self._model_refusal(request.model_name)
            if refusal:
                code = refusal[0]
                await context.abort(*refusal)
            holder: dict[str, InferCall] = {}

            def parse() -> PredictRequest:
                holder["call"] = infer_call(request)
                return v1_request(holder["call"])

            try:
                resp = await self.dataplane.predict(parse, timeout_s=context.time_remaining())
            except InvalidRequest as e:
                code = grpc.StatusCode.INVALID_ARGUMENT
                await context.abort(code, "; ".join(f"{f.field}: {f.message}" for f in e.errors) or str(e))
            except ServiceError as e:
                code = grpc.StatusCode.UNAVAILABLE
                await context.abort(code, str(e))
            out = v2.ModelInferResponse(model_name=MODEL_NAME, model_version=resp.model.version,
                                        id=request.id)
            for name, datatype, arr in output_tensors(holder["call"], resp):
                out.outputs.add(name=name, datatype=datatype, shape=list(arr.shape))
                out.raw_output_contents.append(arr.tobytes())
            return out
        finally:
            self.metrics.observe_request(TRANSPORT, "ModelInfer", code.name, clock.elapsed())
            if code != grpc.StatusCode.OK:
                self.metrics.errors.labels(TRANSPORT, code.name).inc()

    def _model_refusal(self, name: str) -> tuple[grpc.StatusCode, str] | None:
        if name != MODEL_NAME:
            return grpc.StatusCode.NOT_FOUND, f"unknown model {name!r}; this server serves {MODEL_NAME!r}"
        if self.dataplane.predictor is None:
            return grpc.StatusCode.UNAVAILABLE, "the model is not loaded"
        return None


def add_inference_service(dataplane: DataPlane, server: grpc.aio.Server) -> None:
    v2_grpc.add_GRPCInferenceServiceServicer_to_server(InferenceServicer(dataplane), server)
