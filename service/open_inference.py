"""Open Inference Protocol (KServe v2) over REST, beside the v1 API and over the same data plane.

Routes: ``GET /v2/health/live``, ``/v2/health/ready``, ``/v2/models/saml``,
``/v2/models/saml/ready`` and ``POST /v2/models/saml/infer``. A request's named tensors are
turned into the v1 request they describe and forecast by ``DataPlane.predict``, so v1 and v2
give the same numbers for the same scene; the tensor layout is in ``docs/open_inference.md``.
Inputs may be JSON (``data`` lists, row-major) or the protocol's binary tensor extension
(``Inference-Header-Content-Length`` and ``parameters.binary_data_size``, what ``tritonclient``
sends by default); outputs are binary when the request asks for it (``binary_data`` of an
output, or ``binary_data_output`` of the request). Errors are ``{"error": "<message>"}`` (400
for bad input naming the tensor, 503 when not ready or overloaded).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response

from model.saml.tail_metrics import METRIC_NAMES
from service.dataplane import DataPlane, ServiceError
from service.schemas import FieldError, InvalidRequest, PayloadTooLarge, PredictRequest, PredictResponse

MODEL_NAME = "saml"
HEADER_LENGTH = "inference-header-content-length"
DTYPES: dict[str, np.dtype] = {"BOOL": np.dtype(bool), "INT8": np.dtype("<i1"), "INT16": np.dtype("<i2"),
                               "INT32": np.dtype("<i4"), "INT64": np.dtype("<i8"), "UINT8": np.dtype("<u1"),
                               "FP32": np.dtype("<f4"), "FP64": np.dtype("<f8")}
FLOAT_TYPES = ("FP32", "FP64")
INT_TYPES = ("INT8", "INT16", "INT32", "INT64", "UINT8")

# name -> (datatypes accepted, shape with -1 for any size, required); see docs/open_inference.md
INPUTS: dict[str, tuple[tuple[str, ...], list[int], bool]] = {
    "agent_xy": (FLOAT_TYPES, [-1, -1, 2], True),   # [A, T, 2] metres
    "agent_t": (FLOAT_TYPES, [-1, -1], True),       # [A, T] seconds
    "agent_mask": (("BOOL",), [-1, -1], False),     # [A, T] valid samples (default all)
    "agent_type": (("BYTES",), [-1], False),        # [A] vehicle | pedestrian | cyclist | unknown
    "lanes": (FLOAT_TYPES, [-1, -1, 2], False),     # [L, P, 2] metres
    "lane_mask": (("BOOL",), [-1, -1], False),      # [L, P]
    "target_index": (INT_TYPES, [-1], False),       # [N] rows of agent_xy to forecast (default: the v1 default)
}
REQUEST_TENSOR = "request"  # BYTES [1]: one v1 JSON request instead of the tensors above
REQUEST_TYPES = ("BYTES",)


def _bad(field: str, message: str) -> InvalidRequest:
    return InvalidRequest([FieldError(field, message)])


def _numeric(call: "InferCall", name: str) -> np.ndarray:
    """The numeric tensor ``name`` of a call (a BYTES tensor there is refused, naming it)."""
    value = call.inputs[name]
    if not isinstance(value, np.ndarray):
        raise _bad(f"inputs[{name}].datatype", "must be a numeric tensor, not BYTES")
    return value


# ---- decoding -----------------------------------------------------------------------------------
def _bytes_elements(raw: bytes, field: str) -> list[bytes]:
    """The protocol's BYTES serialisation: each element a 4-byte little-endian length, then it."""
    out, at = [], 0
    while at < len(raw):
        if at + 4 > len(raw):
            raise _bad(field, "truncated BYTES element length")
        n = int.from_bytes(raw[at:at + 4], "little")
        at += 4
        if at + n > len(raw):
            raise _bad(field, "truncated BYTES element")
        out.append(raw[at:at + n])
        at += n
    return out


def _tensor(spec: dict[str, Any], binary: bytes | None, field: str) -> np.ndarray | list[str]:
    """One input tensor as a numpy array (BYTES: a list of str)."""
    datatype, shape = spec.get("datatype"), spec.get("shape")
    if not isinstance(shape, list) or not all(isinstance(d, int) and d >= 0 for d in shape):
        raise _bad(f"{field}.shape", "must be a list of non-negative integers")
    count = int(np.prod(shape)) if shape else 1
    if datatype == "BYTES":
        if binary is not None:
            items = _bytes_elements(binary, field)
        else:
            data = spec.get("data")
            items = [str(x).encode() for x in np.ravel(np.asarray(data, dtype=object))] if data is not None else []
        if len(items) != count:
            raise _bad(f"{field}.data", f"{len(items)} elements for shape {shape}")
        try:
            return [x.decode("utf-8") for x in items]
        except UnicodeDecodeError:
            raise _bad(f"{field}.data", "BYTES elements must be UTF-8") from None
    if datatype not in DTYPES:
        raise _bad(f"{field}.datatype", f"unsupported datatype {datatype!r}")
    dtype = DTYPES[datatype]
    if binary is not None:
        if len(binary) != count * dtype.itemsize:
            raise _bad(f"{field}.parameters.binary_data_size",
                       f"{len(binary)} bytes for shape {shape} of {datatype}")
        return np.frombuffer(binary, dtype=dtype).reshape(shape)
    data = spec.get("data")
    if data is None:
        raise _bad(f"{field}.data", "missing (give data or binary_data_size)")
    try:
        arr = np.asarray(data, dtype=dtype)
    except (TypeError, ValueError):
        raise _bad(f"{field}.data", f"not {datatype} values") from None
    if arr.size != count:
        raise _bad(f"{field}.data", f"{arr.size} values for shape {shape}")
    return arr.reshape(shape)


def requested_outputs(header: dict[str, Any]) -> dict[str, bool]:
    """The outputs a request asks for (all by default), in order, each with whether it is
    wanted as binary data."""
    default = bool((header.get("parameters") or {}).get("binary_data_output", False))
    wanted = header.get("outputs")
    if not wanted:
        return {name: default for name in OUTPUTS}
    out = {}
    for spec in wanted:
        name = spec.get("name") if isinstance(spec, dict) else None
        if name not in OUTPUTS:
            raise _bad("outputs", f"unknown output {name!r}; the model has {list(OUTPUTS)}")
        out[name] = bool((spec.get("parameters") or {}).get("binary_data", default))
    return out


@dataclass
class InferCall:
    """A parsed ``/infer`` call: its JSON header, named inputs and the outputs asked for (checked
    when the call is parsed, so an unknown output is a bad request like a bad input)."""

    header: dict[str, Any]
    inputs: dict[str, np.ndarray | list[str]]
    binary_output: dict[str, bool] = field(init=False)  # output name -> wanted as binary data

    def __post_init__(self) -> None:
        self.binary_output = requested_outputs(self.header)


def parse_infer_body(body: bytes, header_length: str | None) -> InferCall:
    """Split the JSON header from the binary tensors and decode every input."""
    if header_length is not None:
        try:
            n = int(header_length)
        except ValueError:
            raise _bad("inference-header-content-length", f"not an integer: {header_length!r}") from None
        if not 0 <= n <= len(body):
            raise _bad("inference-header-content-length", f"{n} is outside the body of {len(body)} bytes")
        head, rest = body[:n], body[n:]
    else:
        head, rest = body, b""
    try:
        header = json.loads(head)
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise _bad("body", f"not JSON: {e}") from None
    specs = header.get("inputs") if isinstance(header, dict) else None
    if not isinstance(specs, list) or not specs:
        raise _bad("inputs", "a non-empty list of tensors is required")
    tensors: list[tuple[dict[str, Any], bytes | None]] = []
    at = 0
    for i, spec in enumerate(specs):
        if not isinstance(spec, dict):
            raise _bad(f"inputs[{i}]", "must be an object")
        size = (spec.get("parameters") or {}).get("binary_data_size")
        binary = None
        if size is not None:
            if not isinstance(size, int) or size < 0 or at + size > len(rest):
                raise _bad(f"inputs[{spec.get('name')}].parameters.binary_data_size",
                           "outside the binary part of the body")
            binary, at = rest[at:at + size], at + size
        tensors.append((spec, binary))
    if at != len(rest):
        raise _bad("body", f"{len(rest) - at} binary bytes belong to no input")
    return InferCall(header, decode_inputs(tensors))


def decode_inputs(tensors: list[tuple[dict[str, Any], bytes | None]]) -> dict[str, np.ndarray | list[str]]:
    """Named inputs from ``(spec, raw bytes or None)`` pairs; ``spec`` has ``name``, ``datatype``,
    ``shape`` and, without raw bytes, ``data`` (REST JSON and gRPC contents alike)."""
    inputs: dict[str, np.ndarray | list[str]] = {}
    for i, (spec, binary) in enumerate(tensors):
        name = spec.get("name")
        if name not in INPUTS and name != REQUEST_TENSOR:
            raise _bad(f"inputs[{i}].name", f"unknown input {name!r}; expected {list(INPUTS)} or {REQUEST_TENSOR!r}")
        if name in inputs:
            raise _bad(f"inputs[{name}]", "given twice")
        accepted = REQUEST_TYPES if name == REQUEST_TENSOR else INPUTS[name][0]
        if spec.get("datatype") not in accepted:
            raise _bad(f"inputs[{name}].datatype", f"must be one of {list(accepted)}, got {spec.get('datatype')!r}")
        inputs[name] = _tensor(spec, binary, f"inputs[{name}]")
    return inputs


def v1_request(call: InferCall) -> PredictRequest:
    """The v1 request the tensors describe (agents ``a0..``, lanes ``l0..``), validated."""
    parameters = call.header.get("parameters") or {}
    extra = {k: parameters[k] for k in ("num_modes", "mc") if k in parameters}
    if REQUEST_TENSOR in call.inputs:
        if len(call.inputs) != 1:
            raise _bad(f"inputs[{REQUEST_TENSOR}]", "give the v1 request alone, without other tensors")
        (text,) = call.inputs[REQUEST_TENSOR] or [""]
        return PredictRequest.model_validate_json(text)
    for name, (_, shape, required) in INPUTS.items():
        if required and name not in call.inputs:
            raise _bad(f"inputs[{name}]", "required")
        if name in call.inputs and np.ndim(call.inputs[name]) != len(shape):
            raise _bad(f"inputs[{name}].shape", f"must have {len(shape)} dimensions")
    xy, t = _numeric(call, "agent_xy"), _numeric(call, "agent_t")
    a, steps = t.shape
    if xy.shape != (a, steps, 2):
        raise _bad("inputs[agent_xy].shape", f"must be [A, T, 2] = [{a}, {steps}, 2] like agent_t [A, T]")
    mask = _numeric(call, "agent_mask") if "agent_mask" in call.inputs else np.ones((a, steps), bool)
    if mask.shape != (a, steps):
        raise _bad("inputs[agent_mask].shape", f"must be [{a}, {steps}] like agent_t")
    types = call.inputs.get("agent_type", ["vehicle"] * a)
    if len(types) != a:
        raise _bad("inputs[agent_type].shape", f"must be [{a}]")
    agents = [{"id": f"a{i}", "type": types[i], "t": t[i][mask[i]].tolist(),
               "x": xy[i, :, 0][mask[i]].tolist(), "y": xy[i, :, 1][mask[i]].tolist()} for i in range(a)]
    lanes = []
    if "lanes" in call.inputs:
        pts = _numeric(call, "lanes")
        if pts.shape[2] != 2:
            raise _bad("inputs[lanes].shape", "must be [L, P, 2]")
        lmask = _numeric(call, "lane_mask") if "lane_mask" in call.inputs else np.ones(pts.shape[:2], bool)
        if lmask.shape != pts.shape[:2]:
            raise _bad("inputs[lane_mask].shape", f"must be {list(pts.shape[:2])} like lanes")
        lanes = [{"id": f"l{j}", "points": pts[j][lmask[j]].tolist()} for j in range(pts.shape[0])]
    targets = None
    if "target_index" in call.inputs:
        idx = _numeric(call, "target_index")
        if ((idx < 0) | (idx >= a)).any():
            raise _bad("inputs[target_index].data", f"rows must be in 0 .. {a - 1}")
        targets = [f"a{int(i)}" for i in idx]
    return PredictRequest.model_validate({"scene_id": call.header.get("id"), "agents": agents, "lanes": lanes,
                                          "targets": targets, **extra})


# ---- encoding -----------------------------------------------------------------------------------
def _outputs(resp: PredictResponse) -> dict[str, tuple[str, np.ndarray]]:
    preds = resp.predictions
    k = len(preds[0].modes) if preds else 0
    tf = len(preds[0].t) if preds else 0

    def modes(attr_x: str, attr_y: str) -> np.ndarray:
        return np.asarray([[np.stack([getattr(m, attr_x), getattr(m, attr_y)], -1) for m in p.modes] for p in preds],
                          np.float32).reshape(len(preds), k, tf, 2)

    std = [np.nan if p.tail_index_std is None else p.tail_index_std for p in preds]
    return {
        "target_index": ("INT32", np.asarray([int(p.agent_id[1:]) if p.agent_id[1:].isdigit() else -1
                                               for p in preds], np.int32)),
        "t": ("FP64", np.asarray([p.t for p in preds], np.float64).reshape(len(preds), tf)),
        "loc": ("FP32", modes("x", "y")),
        "scale": ("FP32", modes("scale_x", "scale_y")),
        "prob": ("FP32", np.asarray([[m.probability for m in p.modes] for p in preds], np.float32).reshape(len(preds), k)),
        "tail_index": ("FP32", np.asarray([p.tail_index for p in preds], np.float32)),
        "tail_index_std": ("FP32", np.asarray(std, np.float32)),
        "tail_metrics": ("FP32", np.asarray([[p.metrics[n] for n in METRIC_NAMES] for p in preds],
                                            np.float32).reshape(len(preds), len(METRIC_NAMES))),
    }


# name -> (datatype, shape as documented); the metadata route serves it
OUTPUTS: dict[str, tuple[str, list[int | str]]] = {
    "target_index": ("INT32", ["N"]), "t": ("FP64", ["N", "Tf"]), "loc": ("FP32", ["N", "K", "Tf", 2]),
    "scale": ("FP32", ["N", "K", "Tf", 2]), "prob": ("FP32", ["N", "K"]), "tail_index": ("FP32", ["N"]),
    "tail_index_std": ("FP32", ["N"]), "tail_metrics": ("FP32", ["N", len(METRIC_NAMES)]),
}


def output_tensors(call: InferCall, resp: PredictResponse) -> list[tuple[str, str, np.ndarray]]:
    """``(name, datatype, array)`` of the outputs ``call`` asks for (all by default), in order."""
    values = _outputs(resp)
    return [(name, *values[name]) for name in call.binary_output]


def infer_response(call: InferCall, resp: PredictResponse, version: str) -> tuple[bytes, dict[str, str]]:
    """The ``/infer`` answer body and its headers (binary outputs appended after the JSON)."""
    binary_of = call.binary_output
    outputs, blobs = [], []
    for name, datatype, arr in output_tensors(call, resp):
        entry: dict[str, Any] = {"name": name, "datatype": datatype, "shape": list(arr.shape)}
        if binary_of[name]:
            blob = np.ascontiguousarray(arr).tobytes()
            entry["parameters"] = {"binary_data_size": len(blob)}
            blobs.append(blob)
        else:
            entry["data"] = [None if isinstance(x, float) and x != x else x for x in arr.ravel().tolist()]
        outputs.append(entry)
    body: dict[str, Any] = {"model_name": MODEL_NAME, "model_version": version, "outputs": outputs}
    if call.header.get("id") is not None:
        body["id"] = call.header["id"]
    head = json.dumps(body, allow_nan=False).encode()
    if not blobs:
        return head, {"content-type": "application/json"}
    return head + b"".join(blobs), {"content-type": "application/octet-stream", HEADER_LENGTH: str(len(head))}


# ---- routes -------------------------------------------------------------------------------------
def model_metadata(dataplane: DataPlane) -> dict[str, Any]:
    card = dataplane.model_card()
    inputs = [{"name": n, "datatype": types[-1], "shape": shape} for n, (types, shape, _) in INPUTS.items()]
    k, tf = card.num_modes or -1, round(card.future_seconds / card.dt)
    dims = {"N": -1, "K": k, "Tf": tf}
    outputs = [{"name": n, "datatype": d, "shape": [dims.get(s, s) if isinstance(s, str) else s for s in shape]}
               for n, (d, shape) in OUTPUTS.items()]
    return {"name": MODEL_NAME, "versions": [card.version], "platform": f"saml_{card.backend}",
            "inputs": inputs, "outputs": outputs}


def add_open_inference_routes(app: FastAPI, dataplane: DataPlane,
                              read_body: Callable[[Request], Any]) -> None:
    """The v2 routes on ``app``; ``read_body(request)`` is the v1 adapter's bounded body reader
    (an async context manager yielding the bytes)."""

    def error(status: int, message: str) -> JSONResponse:
        return JSONResponse({"error": message}, status_code=status)

    @app.get("/v2/health/live", summary="Open Inference Protocol: server live")
    async def live() -> dict[str, bool]:
        return {"live": True}

    @app.get("/v2/health/ready", summary="Open Inference Protocol: server ready")
    async def ready() -> JSONResponse:
        return JSONResponse({"ready": dataplane.ready}, status_code=200 if dataplane.ready else 503)

    @app.get(f"/v2/models/{MODEL_NAME}/ready", summary="Open Inference Protocol: model ready")
    async def model_ready() -> JSONResponse:
        return JSONResponse({"name": MODEL_NAME, "ready": dataplane.ready},
                            status_code=200 if dataplane.ready else 503)

    @app.get(f"/v2/models/{MODEL_NAME}", summary="Open Inference Protocol: model metadata (tensor layout)")
    async def metadata() -> JSONResponse:
        if dataplane.predictor is None:
            return error(503, "the model is not loaded")
        return JSONResponse(model_metadata(dataplane))

    @app.post(f"/v2/models/{MODEL_NAME}/infer", summary="Open Inference Protocol: forecast named tensors")
    async def infer(request: Request) -> Response:
        header_length = request.headers.get(HEADER_LENGTH)
        holder: dict[str, InferCall] = {}

        def parse() -> PredictRequest:
            holder["call"] = parse_infer_body(body, header_length)
            return v1_request(holder["call"])

        try:
            async with read_body(request) as body:
                resp = await dataplane.predict(parse)
        except PayloadTooLarge as e:
            return error(413, str(e))
        except InvalidRequest as e:
            detail = "; ".join(f"{f.field}: {f.message}" for f in e.errors) or str(e)
            return error(400, detail)
        except ServiceError as e:
            return JSONResponse({"error": str(e)}, status_code=503,
                                headers={"Retry-After": str(dataplane.settings.retry_after_s)})
        content, headers = infer_response(holder["call"], resp, resp.model.version)
        return Response(content, headers=headers)
