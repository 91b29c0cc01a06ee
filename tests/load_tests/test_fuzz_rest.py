"""Property-based fuzzing of ``POST /predict`` through the real FastAPI app and data plane (the
tiny model, in process over ``httpx.ASGITransport``; server exceptions are raised into the test,
not hidden as 5xx).

Properties: a valid request is answered 200 with one well-formed forecast per target; whatever
else is sent is answered 413 or 422 naming the fields, never a 5xx; the workers survive (the
service still answers afterwards, nothing is left pending). 1 500 cases by default
(``SAML_FUZZ_EXAMPLES=20000`` for a longer run)."""

from __future__ import annotations

import asyncio
import json
import math

import httpx
import pytest
from hypothesis import HealthCheck, given, settings

from load_tests.server_metrics import MetricsSnapshot
from service.dataplane import DataPlane
from service.observability import ServiceMetrics
from service.rest import create_app
from tests.load_tests.strategies import (
    HISTORY_S,
    NUM_MODES,
    corrupted_requests,
    encode,
    examples,
    raw_bodies,
    valid_requests,
)
from tests.service.conftest import make_settings

FUZZ = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                  HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
JSON = {"content-type": "application/json"}


class AppClient:
    """Synchronous calls into the ASGI app on one event loop (kept for the whole module)."""

    def __init__(self, app) -> None:
        self.loop = asyncio.new_event_loop()
        self.client = httpx.AsyncClient(transport=httpx.ASGITransport(app=app, raise_app_exceptions=True),
                                        base_url="http://saml.test")

    def post(self, path: str, **kwargs) -> httpx.Response:
        return self.loop.run_until_complete(self.client.post(path, **kwargs))

    def get(self, path: str) -> httpx.Response:
        return self.loop.run_until_complete(self.client.get(path))

    def close(self) -> None:
        self.loop.run_until_complete(self.client.aclose())
        self.loop.close()


@pytest.fixture(scope="module")
def app_client(tiny_checkpoint):
    dp = DataPlane(make_settings(tiny_checkpoint), ServiceMetrics())
    dp.load()
    dp.warmup()
    client = AppClient(create_app(dp))
    yield client, dp
    client.close()
    dp.close()


def expected_targets(req: dict) -> list[str]:
    if req.get("targets"):
        return list(req["targets"])
    t_now = max(a["t"][-1] for a in req["agents"])
    return [a["id"] for a in req["agents"] if a["type"] == "vehicle" and abs(a["t"][-1] - t_now) < 1e-6
            and t_now - a["t"][0] >= HISTORY_S - 1e-6]


def assert_named_fields(r) -> None:
    body = r.json()
    assert body["error"] in ("invalid_argument", "payload_too_large"), body
    assert body["detail"] and all(isinstance(d["field"], str) and d["field"] and d["message"] for d in body["detail"])


@settings(max_examples=examples(300), **FUZZ)
@given(req=valid_requests())
def test_valid_requests_are_forecast(app_client, req):
    client, _ = app_client
    r = client.post("/predict", content=encode(req), headers=JSON)
    assert r.status_code == 200, r.text
    preds = r.json()["predictions"]
    assert [p["agent_id"] for p in preds] == expected_targets(req)
    t_now = max(a["t"][-1] for a in req["agents"])
    for p in preds:
        assert len(p["modes"]) == req.get("num_modes", NUM_MODES)
        probs = [m["probability"] for m in p["modes"]]
        assert probs == sorted(probs, reverse=True) and 0 < sum(probs) <= 1 + 1e-6
        assert p["t"][0] == pytest.approx(t_now + 0.2, abs=1e-6) and len(p["t"]) == 25
        numbers = [p["tail_index"], *p["metrics"].values()] + [v for m in p["modes"] for v in m["x"] + m["scale_x"]]
        assert all(math.isfinite(v) for v in numbers)


@settings(max_examples=examples(900), **FUZZ)
@given(req=corrupted_requests())
def test_corrupted_requests_get_a_4xx_naming_the_field(app_client, req):
    client, _ = app_client
    r = client.post("/predict", content=encode(req), headers=JSON)
    assert r.status_code in (200, 413, 422), r.text
    if r.status_code != 200:
        assert_named_fields(r)


@settings(max_examples=examples(300), **FUZZ)
@given(body=raw_bodies())
def test_raw_bodies_get_a_4xx(app_client, body):
    client, _ = app_client
    r = client.post("/predict", content=body, headers=JSON)
    assert r.status_code in (413, 422), r.text
    assert_named_fields(r)


@pytest.mark.parametrize("body, status, field", [
    (b"[" * 200_000 + b"]" * 200_000, 413, "body"),  # 400 KB: over the 256 KiB limit
    (b"[" * 100_000 + b"]" * 100_000, 422, "body"),  # deep, under the limit
    (encode({"agents": [{"id": "x", "type": "vehicle", "t": [0.0] * 70_000, "x": [0.0], "y": [0.0]}]}), 413, "body"),
    (b'{"agents": [{"id": "\\ud800", "type": "vehicle", "t": [0], "x": [0], "y": [0]}]}', 422, "body"),
])
def test_extreme_bodies(app_client, body, status, field):
    client, _ = app_client
    r = client.post("/predict", content=body, headers=JSON)
    assert r.status_code == status, r.text[:300]
    assert r.json()["detail"][0]["field"] == field


def test_no_5xx_and_the_workers_still_serve(app_client):
    """Runs after the fuzz tests of this module: the data plane is idle and healthy."""
    client, dp = app_client
    req = {"agents": [{"id": "ego", "type": "vehicle", "t": [0.1 * k for k in range(31)],
                       "x": [2.0 * k for k in range(31)], "y": [0.0] * 31}], "targets": ["ego"]}
    assert client.post("/predict", content=json.dumps(req), headers=JSON).status_code == 200
    assert dp._pending == 0
    snap = MetricsSnapshot.parse(client.get("/metrics").text)
    codes = {dict(lab)["code"]: v for (name, lab), v in snap.samples.items() if name == "saml_errors_total"}
    assert codes and not any(code.startswith("5") and count > 0 for code, count in codes.items()), codes
    assert snap.value("saml_requests_in_flight", transport="rest") == 1.0  # this scrape


def test_an_absurd_speed_is_422_naming_the_field(app_client):
    """Found by the fuzz: 1e300 m/s passed validation and overflowed the network's float32 input
    (non-finite output, a 503); the speed limit (``max_speed``) now names the field."""
    client, _ = app_client
    req = {"agents": [{"id": "ego", "type": "vehicle", "t": [0.1 * k for k in range(31)],
                       "x": [2.0 * k for k in range(31)], "y": [0.0] * 31,
                       "vx": [20.0] * 30 + [1e300], "vy": [0.0] * 31}], "targets": ["ego"]}
    r = client.post("/predict", content=json.dumps(req), headers=JSON)
    assert r.status_code == 422
    assert r.json()["detail"] == [{"field": "agents[0].vx[30]",
                                   "message": "|vx| = 1e+300 m/s exceeds the speed limit 200 m/s"}]
