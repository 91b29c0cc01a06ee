"""The v1 JSON models on their own: field paths and the checks that need no server."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from service.schemas import (AgentIn, FrameIn, InvalidRequest, PredictRequest, errors_from_validation,
                             field_path)
from tests.service.scenes import highway_request, modified


def errors(payload: dict) -> dict[str, str]:
    with pytest.raises(ValidationError) as info:
        PredictRequest.model_validate(payload)
    return {e.field: e.message for e in errors_from_validation(info.value)}


def test_field_path_formats_indices_and_names():
    assert field_path(("agents", 2, "t", 5)) == "agents[2].t[5]"
    assert field_path(("lanes", 0, "points", 3, 1)) == "lanes[0].points[3][1]"
    assert field_path(()) == "body"
    assert field_path(("x",), root="agents[1]") == "agents[1].x"


def test_valid_request_round_trips():
    req = PredictRequest.model_validate(highway_request())
    assert [a.id for a in req.agents] == ["ego", "n0", "n1", "n2"]
    assert req.targets == ["ego"] and req.num_modes == 6 and req.mc is None
    assert req.agents[0].vx is not None and req.agents[1].vx is None


@pytest.mark.parametrize("field, value, path, needle", [
    ("t", [0.0, 0.1, 0.1, 0.3], "agents[0].t", "duplicate timestamp t[2]"),
    ("t", [0.0, 0.2, 0.1, 0.3], "agents[0].t", "t[2] = 0.1 < t[1] = 0.2"),
    ("t", [], "agents[0].t", "empty history"),
    ("type", "truck", "agents[0].type", "'vehicle', 'pedestrian', 'cyclist' or 'unknown'"),
    ("length", -1.0, "agents[0].length", "greater than 0"),
])
def test_agent_field_errors_name_the_field(field, value, path, needle):
    req = highway_request()
    agent = req["agents"][0]
    agent[field] = value
    if field == "t":  # keep the other columns as long as t so only t is wrong
        for col in ("x", "y", "vx", "vy", "heading"):
            agent[col] = [0.0] * len(value)
    found = errors(req)
    assert path in found, found
    assert needle in found[path]


def test_columns_must_be_as_long_as_t():
    req = modified(highway_request(), ("agents", 1, "y"), [0.0] * 5)
    assert errors(req) == {"agents[1].y": "has 5 values, t has 31"}


def test_vx_needs_vy():
    req = highway_request()
    del req["agents"][0]["vy"]
    assert errors(req) == {"agents[0].vy": "vx and vy must be given together (or both left out)"}


def test_non_finite_numbers_are_rejected_with_their_index():
    req = modified(highway_request(), ("agents", 2, "x", 4), float("nan"))
    assert errors(req) == {"agents[2].x[4]": "Input should be a finite number (got nan)"}
    req = modified(highway_request(), ("lanes", 1, "points", 0), [float("inf"), 0.0])
    assert errors(req) == {"lanes[1].points[0][0]": "Input should be a finite number (got inf)"}


def test_unknown_fields_and_short_lanes_are_rejected():
    req = modified(highway_request(), ("agents", 0, "heading_deg"), [0.0])
    assert "agents[0].heading_deg" in errors(req)
    req = modified(highway_request(), ("lanes", 0, "points"), [[0.0, 0.0]])
    assert "lanes[0].points" in errors(req)


def test_agents_required_and_non_empty():
    assert "agents" in errors({"targets": ["a"]})
    assert "agents" in errors({"agents": []})


def test_invalid_json_names_the_body():
    with pytest.raises(ValidationError) as info:
        PredictRequest.model_validate_json(b'{"agents": [')
    assert [e.field for e in errors_from_validation(info.value)] == ["body"]


def test_frame_model_checks_states():
    with pytest.raises(ValidationError) as info:
        FrameIn.model_validate({"frame_id": 1, "timestamp": 0.1,
                                "agents": [{"id": "a", "type": "vehicle", "x": float("nan"), "y": 0.0}]})
    assert [e.field for e in errors_from_validation(info.value)] == ["agents[0].x"]
    with pytest.raises(ValidationError):
        FrameIn.model_validate({"frame_id": -1, "timestamp": 0.0})


def test_invalid_request_needs_errors():
    with pytest.raises(ValueError):
        InvalidRequest([])
    assert AgentIn.model_fields["t"].is_required()
