from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Agent(_message.Message):
    __slots__ = ("id", "type", "t", "x", "y", "vx", "vy", "heading", "length", "width")
    ID_FIELD_NUMBER: _ClassVar[int]
    TYPE_FIELD_NUMBER: _ClassVar[int]
    T_FIELD_NUMBER: _ClassVar[int]
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    VX_FIELD_NUMBER: _ClassVar[int]
    VY_FIELD_NUMBER: _ClassVar[int]
    HEADING_FIELD_NUMBER: _ClassVar[int]
    LENGTH_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    id: str
    type: str
    t: _containers.RepeatedScalarFieldContainer[float]
    x: _containers.RepeatedScalarFieldContainer[float]
    y: _containers.RepeatedScalarFieldContainer[float]
    vx: _containers.RepeatedScalarFieldContainer[float]
    vy: _containers.RepeatedScalarFieldContainer[float]
    heading: _containers.RepeatedScalarFieldContainer[float]
    length: float
    width: float
    def __init__(self, id: _Optional[str] = ..., type: _Optional[str] = ..., t: _Optional[_Iterable[float]] = ..., x: _Optional[_Iterable[float]] = ..., y: _Optional[_Iterable[float]] = ..., vx: _Optional[_Iterable[float]] = ..., vy: _Optional[_Iterable[float]] = ..., heading: _Optional[_Iterable[float]] = ..., length: _Optional[float] = ..., width: _Optional[float] = ...) -> None: ...

class Point(_message.Message):
    __slots__ = ("x", "y")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ...) -> None: ...

class Lane(_message.Message):
    __slots__ = ("id", "points")
    ID_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    id: str
    points: _containers.RepeatedCompositeFieldContainer[Point]
    def __init__(self, id: _Optional[str] = ..., points: _Optional[_Iterable[_Union[Point, _Mapping]]] = ...) -> None: ...

class PredictRequest(_message.Message):
    __slots__ = ("scene_id", "agents", "lanes", "targets", "num_modes", "mc")
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    AGENTS_FIELD_NUMBER: _ClassVar[int]
    LANES_FIELD_NUMBER: _ClassVar[int]
    TARGETS_FIELD_NUMBER: _ClassVar[int]
    NUM_MODES_FIELD_NUMBER: _ClassVar[int]
    MC_FIELD_NUMBER: _ClassVar[int]
    scene_id: str
    agents: _containers.RepeatedCompositeFieldContainer[Agent]
    lanes: _containers.RepeatedCompositeFieldContainer[Lane]
    targets: _containers.RepeatedScalarFieldContainer[str]
    num_modes: int
    mc: bool
    def __init__(self, scene_id: _Optional[str] = ..., agents: _Optional[_Iterable[_Union[Agent, _Mapping]]] = ..., lanes: _Optional[_Iterable[_Union[Lane, _Mapping]]] = ..., targets: _Optional[_Iterable[str]] = ..., num_modes: _Optional[int] = ..., mc: _Optional[bool] = ...) -> None: ...

class ModelInfo(_message.Message):
    __slots__ = ("name", "version", "profile", "backend")
    NAME_FIELD_NUMBER: _ClassVar[int]
    VERSION_FIELD_NUMBER: _ClassVar[int]
    PROFILE_FIELD_NUMBER: _ClassVar[int]
    BACKEND_FIELD_NUMBER: _ClassVar[int]
    name: str
    version: str
    profile: str
    backend: str
    def __init__(self, name: _Optional[str] = ..., version: _Optional[str] = ..., profile: _Optional[str] = ..., backend: _Optional[str] = ...) -> None: ...

class Mode(_message.Message):
    __slots__ = ("probability", "x", "y", "scale_x", "scale_y", "scale_along", "scale_across")
    PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    SCALE_X_FIELD_NUMBER: _ClassVar[int]
    SCALE_Y_FIELD_NUMBER: _ClassVar[int]
    SCALE_ALONG_FIELD_NUMBER: _ClassVar[int]
    SCALE_ACROSS_FIELD_NUMBER: _ClassVar[int]
    probability: float
    x: _containers.RepeatedScalarFieldContainer[float]
    y: _containers.RepeatedScalarFieldContainer[float]
    scale_x: _containers.RepeatedScalarFieldContainer[float]
    scale_y: _containers.RepeatedScalarFieldContainer[float]
    scale_along: _containers.RepeatedScalarFieldContainer[float]
    scale_across: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, probability: _Optional[float] = ..., x: _Optional[_Iterable[float]] = ..., y: _Optional[_Iterable[float]] = ..., scale_x: _Optional[_Iterable[float]] = ..., scale_y: _Optional[_Iterable[float]] = ..., scale_along: _Optional[_Iterable[float]] = ..., scale_across: _Optional[_Iterable[float]] = ...) -> None: ...

class TargetPrediction(_message.Message):
    __slots__ = ("agent_id", "t", "modes", "tail_index", "tail_index_std", "tail_category", "metrics")
    class MetricsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    AGENT_ID_FIELD_NUMBER: _ClassVar[int]
    T_FIELD_NUMBER: _ClassVar[int]
    MODES_FIELD_NUMBER: _ClassVar[int]
    TAIL_INDEX_FIELD_NUMBER: _ClassVar[int]
    TAIL_INDEX_STD_FIELD_NUMBER: _ClassVar[int]
    TAIL_CATEGORY_FIELD_NUMBER: _ClassVar[int]
    METRICS_FIELD_NUMBER: _ClassVar[int]
    agent_id: str
    t: _containers.RepeatedScalarFieldContainer[float]
    modes: _containers.RepeatedCompositeFieldContainer[Mode]
    tail_index: float
    tail_index_std: float
    tail_category: int
    metrics: _containers.ScalarMap[str, float]
    def __init__(self, agent_id: _Optional[str] = ..., t: _Optional[_Iterable[float]] = ..., modes: _Optional[_Iterable[_Union[Mode, _Mapping]]] = ..., tail_index: _Optional[float] = ..., tail_index_std: _Optional[float] = ..., tail_category: _Optional[int] = ..., metrics: _Optional[_Mapping[str, float]] = ...) -> None: ...

class PredictResponse(_message.Message):
    __slots__ = ("model", "predictions", "scene_id")
    MODEL_FIELD_NUMBER: _ClassVar[int]
    PREDICTIONS_FIELD_NUMBER: _ClassVar[int]
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    model: ModelInfo
    predictions: _containers.RepeatedCompositeFieldContainer[TargetPrediction]
    scene_id: str
    def __init__(self, model: _Optional[_Union[ModelInfo, _Mapping]] = ..., predictions: _Optional[_Iterable[_Union[TargetPrediction, _Mapping]]] = ..., scene_id: _Optional[str] = ...) -> None: ...

class AgentState(_message.Message):
    __slots__ = ("id", "type", "x", "y", "vx", "vy", "heading", "length", "width")
    ID_FIELD_NUMBER: _ClassVar[int]
    TYPE_FIELD_NUMBER: _ClassVar[int]
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    VX_FIELD_NUMBER: _ClassVar[int]
    VY_FIELD_NUMBER: _ClassVar[int]
    HEADING_FIELD_NUMBER: _ClassVar[int]
    LENGTH_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    id: str
    type: str
    x: float
    y: float
    vx: float
    vy: float
    heading: float
    length: float
    width: float
    def __init__(self, id: _Optional[str] = ..., type: _Optional[str] = ..., x: _Optional[float] = ..., y: _Optional[float] = ..., vx: _Optional[float] = ..., vy: _Optional[float] = ..., heading: _Optional[float] = ..., length: _Optional[float] = ..., width: _Optional[float] = ...) -> None: ...

class Frame(_message.Message):
    __slots__ = ("frame_id", "timestamp", "agents", "lanes", "targets", "num_modes", "mc")
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    AGENTS_FIELD_NUMBER: _ClassVar[int]
    LANES_FIELD_NUMBER: _ClassVar[int]
    TARGETS_FIELD_NUMBER: _ClassVar[int]
    NUM_MODES_FIELD_NUMBER: _ClassVar[int]
    MC_FIELD_NUMBER: _ClassVar[int]
    frame_id: int
    timestamp: float
    agents: _containers.RepeatedCompositeFieldContainer[AgentState]
    lanes: _containers.RepeatedCompositeFieldContainer[Lane]
    targets: _containers.RepeatedScalarFieldContainer[str]
    num_modes: int
    mc: bool
    def __init__(self, frame_id: _Optional[int] = ..., timestamp: _Optional[float] = ..., agents: _Optional[_Iterable[_Union[AgentState, _Mapping]]] = ..., lanes: _Optional[_Iterable[_Union[Lane, _Mapping]]] = ..., targets: _Optional[_Iterable[str]] = ..., num_modes: _Optional[int] = ..., mc: _Optional[bool] = ...) -> None: ...

class SkippedTarget(_message.Message):
    __slots__ = ("agent_id", "reason", "history_seconds", "required_seconds", "message")
    AGENT_ID_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    HISTORY_SECONDS_FIELD_NUMBER: _ClassVar[int]
    REQUIRED_SECONDS_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    agent_id: str
    reason: str
    history_seconds: float
    required_seconds: float
    message: str
    def __init__(self, agent_id: _Optional[str] = ..., reason: _Optional[str] = ..., history_seconds: _Optional[float] = ..., required_seconds: _Optional[float] = ..., message: _Optional[str] = ...) -> None: ...

class FieldError(_message.Message):
    __slots__ = ("field", "message")
    FIELD_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    field: str
    message: str
    def __init__(self, field: _Optional[str] = ..., message: _Optional[str] = ...) -> None: ...

class FrameError(_message.Message):
    __slots__ = ("code", "message", "fields")
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    FIELDS_FIELD_NUMBER: _ClassVar[int]
    code: str
    message: str
    fields: _containers.RepeatedCompositeFieldContainer[FieldError]
    def __init__(self, code: _Optional[str] = ..., message: _Optional[str] = ..., fields: _Optional[_Iterable[_Union[FieldError, _Mapping]]] = ...) -> None: ...

class FrameResult(_message.Message):
    __slots__ = ("frame_id", "timestamp", "model", "predictions", "skipped", "tracked_agents", "error")
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    PREDICTIONS_FIELD_NUMBER: _ClassVar[int]
    SKIPPED_FIELD_NUMBER: _ClassVar[int]
    TRACKED_AGENTS_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    frame_id: int
    timestamp: float
    model: ModelInfo
    predictions: _containers.RepeatedCompositeFieldContainer[TargetPrediction]
    skipped: _containers.RepeatedCompositeFieldContainer[SkippedTarget]
    tracked_agents: int
    error: FrameError
    def __init__(self, frame_id: _Optional[int] = ..., timestamp: _Optional[float] = ..., model: _Optional[_Union[ModelInfo, _Mapping]] = ..., predictions: _Optional[_Iterable[_Union[TargetPrediction, _Mapping]]] = ..., skipped: _Optional[_Iterable[_Union[SkippedTarget, _Mapping]]] = ..., tracked_agents: _Optional[int] = ..., error: _Optional[_Union[FrameError, _Mapping]] = ...) -> None: ...
