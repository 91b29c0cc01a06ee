"""The v1 JSON contract of ``POST /predict`` (SPEC §5) as pydantic models.

These models check everything a request can get wrong on its own: types, finite numbers,
non-empty, strictly increasing timestamps, arrays as long as ``t``, ``vx`` with ``vy``, known
agent types. Checks that need the server's limits or the model's profile (too many agents,
too-short target history, unknown target ids, ``num_modes`` range) are in ``service.dataplane``.
Both raise ``InvalidRequest``: a list of ``FieldError`` naming the field path (``agents[2].t``).

Requests reject unknown fields (a typo such as ``"heading_deg"`` is an error, not silently
ignored). Responses may gain fields; none is renamed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator

from model.scene import AGENT_TYPES

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
AgentType = Literal[AGENT_TYPES]  # type: ignore[valid-type]


# ---- errors ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class FieldError:
    """One problem with one field. ``field`` is a path such as ``agents[2].t[5]``."""

    field: str
    message: str


class InvalidRequest(ValueError):
    """A request that cannot be served as sent (REST 422, gRPC INVALID_ARGUMENT)."""

    def __init__(self, errors: list[FieldError]):
        if not errors:
            raise ValueError("InvalidRequest needs at least one FieldError")
        self.errors = errors
        super().__init__("; ".join(f"{e.field}: {e.message}" for e in errors))


class PayloadTooLarge(InvalidRequest):
    """A body over the size limit (REST 413, gRPC RESOURCE_EXHAUSTED)."""


class UnsupportedMediaType(InvalidRequest):
    """A body that is not declared ``application/json`` (REST 415)."""


# ---- counting a JSON body while it arrives ------------------------------------------------------
class JsonShapeCounter:
    """Counts, chunk by chunk as a ``POST /predict`` body arrives, what gives an oversize request
    away before anything parses it (parsing 147 000 agents took seconds before they were refused):

    - agents: ``"t":`` keys. A valid request has exactly one per agent and none elsewhere (its
      objects reject unknown keys, and no other object has a ``t``); a key can only be matched
      where a string ends, so a ``"t"`` inside an id does not count. (Duplicate keys in one
      object, which JSON parsers accept, would count twice.)
    - lanes: ``"points":`` keys, likewise.
    - commas: every value but the first of an array or object follows one, so their count
      bounds the values to parse (``Limits.max_json_commas`` is the most a valid request holds,
      ids full of commas included).

    ``feed`` returns the errors once a count is past its limit (the caller answers at once; the
    rest of the body is not read). The work is done on the chunks as they come: ~0.13 ms per
    64 KiB of a typical request's JSON (measured on a loaded 2-core machine).
    """

    _WS = rb"[ \t\r\n]{0,16}"
    KEYS = {"agents": re.compile(rb'"t"' + _WS + rb":"), "lanes": re.compile(rb'"points"' + _WS + rb":")}
    _TAIL = len(b'"points"') + 16  # a key split between two chunks is seen whole in tail + chunk

    def __init__(self, max_agents: int, max_lanes: int, max_commas: int) -> None:
        self.limits = {"agents": max_agents, "lanes": max_lanes}
        self.max_commas = max_commas
        self.counts = {"agents": 0, "lanes": 0}
        self.commas = 0
        self.errors: list[FieldError] = []
        self._tail = b""

    def feed(self, chunk: bytes) -> list[FieldError]:
        if self.errors:
            return self.errors
        data = self._tail + chunk
        for name, pattern in self.KEYS.items():
            self.counts[name] += sum(1 for m in pattern.finditer(data) if m.end() > len(self._tail))
            if self.counts[name] > self.limits[name]:
                self.errors.append(FieldError(name, f"more than {self.limits[name]} {name} (counted while the body "
                                                    f"was read); the limit is {self.limits[name]}"))
        self.commas += chunk.count(b",")
        if self.commas > self.max_commas:
            self.errors.append(FieldError("body", f"more than {self.max_commas} JSON values (commas counted while "
                                                  f"the body was read): more than a request within the limits can "
                                                  f"hold"))
        self._tail = data[-self._TAIL:]
        return self.errors


def field_path(loc: tuple[int | str, ...], root: str = "") -> str:
    """``("agents", 2, "t", 5)`` -> ``agents[2].t[5]``; an empty location is ``body``."""
    out = root
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "body"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def errors_from_validation(exc: ValidationError, root: str = "") -> list[FieldError]:
    """Pydantic's errors as ``FieldError``s, each naming its field and the offending value."""
    out = []
    for err in exc.errors(include_url=False):
        msg = err["msg"].removeprefix("Value error, ")
        value = err.get("input")
        if err["type"] in ("finite_number", "float_parsing", "int_parsing", "literal_error",
                           "string_type", "float_type", "int_type", "bool_parsing", "bool_type",
                           "greater_than", "greater_than_equal", "less_than_equal", "int_from_float"):
            msg = f"{msg} (got {_short(value)})"
        out.append(FieldError(field_path(tuple(err["loc"]), root), msg))
    return out


# ---- request --------------------------------------------------------------------------------
class AgentIn(BaseModel):
    """One agent's history, columnar. ``vx``/``vy``/``heading`` are derived when absent."""

    model_config = ConfigDict(extra="forbid")

    id: str = Field(min_length=1, description="unique in the scene")
    type: AgentType = Field(description="vehicle, pedestrian, cyclist or unknown")
    t: list[FiniteFloat] = Field(description="seconds, strictly increasing")
    x: list[FiniteFloat] = Field(description="metres, as long as t")
    y: list[FiniteFloat] = Field(description="metres, as long as t")
    vx: list[FiniteFloat] | None = Field(None, description="m/s; give vx and vy together")
    vy: list[FiniteFloat] | None = Field(None, validate_default=True)
    heading: list[FiniteFloat] | None = Field(None, description="radians CCW from +x")
    length: FiniteFloat | None = Field(None, gt=0, le=100, description="metres; default by type")
    width: FiniteFloat | None = Field(None, gt=0, le=100)
    future: dict[str, list[FiniteFloat]] | None = Field(
        None, description="ground truth {t, x, y} for viewers (the /viz page draws it); ignored by the forecast")

    @field_validator("t")
    @classmethod
    def _times_increase(cls, t: list[float]) -> list[float]:
        if not t:
            raise ValueError("empty history: t needs at least one timestamp")
        for i in range(1, len(t)):
            if t[i] == t[i - 1]:
                raise ValueError(f"duplicate timestamp t[{i}] = t[{i - 1}] = {t[i]}")
            if t[i] < t[i - 1]:
                raise ValueError(f"timestamps must increase: t[{i}] = {t[i]} < t[{i - 1}] = {t[i - 1]}")
        return t

    @field_validator("x", "y", "vx", "vy", "heading")
    @classmethod
    def _as_long_as_t(cls, v: list[float] | None, info: ValidationInfo) -> list[float] | None:
        if info.field_name == "vy" and "vx" in info.data and (v is None) != (info.data["vx"] is None):
            raise ValueError("vx and vy must be given together (or both left out)")
        t = info.data.get("t")
        if v is not None and t is not None and len(v) != len(t):
            raise ValueError(f"has {len(v)} values, t has {len(t)}")
        return v


class LaneIn(BaseModel):
    """A lane centreline, ``[[x, y], ...]`` in driving direction."""

    model_config = ConfigDict(extra="forbid")

    id: str = Field(min_length=1)
    points: list[tuple[FiniteFloat, FiniteFloat]] = Field(min_length=2, description="[[x, y], ...] metres")


SPEC_REQUEST_EXAMPLE: dict[str, Any] = {
    "scene_id": "optional",
    "agents": [{"id": "17", "type": "vehicle", "t": [0.0, 0.2, 0.4], "x": [1.0, 4.1, 7.2],
                "y": [0.0, 0.0, 0.1], "vx": [15.5, 15.5, 15.4], "vy": [0, 0, 0.2],
                "heading": [0, 0, 0.01], "length": 4.5, "width": 1.8}],
    "lanes": [{"id": "a", "points": [[0.0, 0.0], [50.0, 0.0]]}],
    "targets": ["17"],
    "num_modes": 6,
}


def _highway_example() -> dict[str, Any]:
    t = [round(0.1 * i, 1) for i in range(31)]
    return {
        "scene_id": "example-highway",
        "agents": [
            {"id": "17", "type": "vehicle", "t": t, "x": [round(15.5 * s, 3) for s in t], "y": [0.0] * 31},
            {"id": "23", "type": "vehicle", "t": t, "x": [round(20 + 14.0 * s, 3) for s in t],
             "y": [3.5] * 31, "length": 4.8, "width": 1.9},
        ],
        "lanes": [{"id": "a", "points": [[-50.0, 0.0], [150.0, 0.0]]},
                  {"id": "b", "points": [[-50.0, 3.5], [150.0, 3.5]]}],
        "targets": ["17"],
        "num_modes": 6,
    }


HIGHWAY_REQUEST_EXAMPLE = _highway_example()


class PredictRequest(BaseModel):
    """One scene: every agent's recent history, the map lanes, the targets to forecast."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [HIGHWAY_REQUEST_EXAMPLE]})

    scene_id: str | None = Field(None, max_length=256)
    agents: list[AgentIn] = Field(min_length=1)
    lanes: list[LaneIn] = Field(default_factory=list)
    targets: list[str] | None = Field(
        None, description="agent ids; absent or empty: every vehicle with the profile's whole history")
    num_modes: int | None = Field(None, description="1 .. the model's K; absent: K")
    mc: bool | None = Field(None, description="Monte-Carlo Tail-Index std; absent: the server's setting")


# ---- streaming frame (gRPC) -----------------------------------------------------------------
class AgentStateIn(BaseModel):
    """One agent's state in one frame of a stream."""

    model_config = ConfigDict(extra="forbid")

    id: str = Field(min_length=1)
    type: AgentType
    x: FiniteFloat
    y: FiniteFloat
    vx: FiniteFloat | None = None
    vy: FiniteFloat | None = Field(None, validate_default=True)
    heading: FiniteFloat | None = None
    length: FiniteFloat | None = Field(None, gt=0, le=100)
    width: FiniteFloat | None = Field(None, gt=0, le=100)

    @field_validator("vy")
    @classmethod
    def _vx_with_vy(cls, vy: float | None, info: ValidationInfo) -> float | None:
        if (vy is None) != (info.data.get("vx") is None) and "vx" in info.data:
            raise ValueError("vx and vy must be given together (or both left out)")
        return vy


class FrameIn(BaseModel):
    """One sensor frame of a stream."""

    model_config = ConfigDict(extra="forbid")

    frame_id: int = Field(ge=0)
    timestamp: FiniteFloat
    agents: list[AgentStateIn] = Field(default_factory=list)
    lanes: list[LaneIn] = Field(default_factory=list)
    targets: list[str] = Field(default_factory=list)
    num_modes: int | None = None
    mc: bool | None = None


# ---- response -------------------------------------------------------------------------------
class ModelInfoOut(BaseModel):
    name: str
    version: str
    profile: str
    backend: str


class ModeOut(BaseModel):
    probability: float
    x: list[float]
    y: list[float]
    scale_x: list[float] = Field(description="world-axis Laplace scale, metres")
    scale_y: list[float]
    scale_along: list[float] = Field(description="Laplace scale along the target's heading, metres")
    scale_across: list[float]


class PredictionOut(BaseModel):
    agent_id: str
    t: list[float] = Field(description="absolute future times, seconds")
    modes: list[ModeOut] = Field(description="sorted by descending probability")
    tail_index: float
    tail_index_std: float | None = Field(description="null unless Monte-Carlo sampling was asked for")
    tail_category: int
    metrics: dict[str, float] = Field(description="the 14 semantic tail metrics C_v ... R_ni")


RESPONSE_EXAMPLE: dict[str, Any] = {
    "model": {"name": "saml", "version": "0.1.0+abc1234", "profile": "highway", "backend": "onnx"},
    "scene_id": "example-highway",
    "predictions": [{
        "agent_id": "17", "t": [3.2, 3.4, "…"],
        "modes": [{"probability": 0.41, "x": [49.6, 52.7, "…"], "y": [0.0, 0.01, "…"],
                   "scale_x": [0.3, 0.5, "…"], "scale_y": [0.1, 0.2, "…"],
                   "scale_along": [0.3, 0.5, "…"], "scale_across": [0.1, 0.2, "…"]}],
        "tail_index": 0.73, "tail_index_std": 0.05, "tail_category": 3,
        "metrics": {"C_v": 0.4, "C_j": 1.1, "…": 0, "R_ni": 0.2}}],
}


class PredictResponse(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [RESPONSE_EXAMPLE]})

    model: ModelInfoOut
    scene_id: str | None = None
    predictions: list[PredictionOut]


class ModelCardOut(BaseModel):
    """``GET /v1/model``."""

    name: str
    version: str
    profile: str
    backend: str
    sha256: str | None = None
    num_modes: int | None = None
    dt: float = Field(description="model step, seconds")
    history_seconds: float = Field(description="history a target needs (current frame included)")
    future_seconds: float
    max_neighbours: int | None = Field(None, description="neighbours each target's forecast sees, nearest first "
                                                         "(saml serve --max-neighbours, else the profile's)")
    card: dict[str, Any] = Field(default_factory=dict, description="training data and validation metrics")
    metric_normalization: dict[str, list[Any]] | None = Field(
        None, description="{names, mean, std} of log1p of the 14 metrics on the training split (the Tail "
                          "Perceiver's input normalisation; /viz draws each metric against it)")


class ErrorOut(BaseModel):
    error: str = Field(description="invalid_argument, payload_too_large, unavailable, internal ...")
    message: str
    detail: list[dict[str, str]] = Field(default_factory=list, description="[{field, message}]")
