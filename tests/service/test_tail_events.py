"""The tail-event explorer's buffer and ``GET /v1/tail-events`` on the real server."""

from __future__ import annotations

import json
import threading
import tracemalloc

import pytest

from model.saml.tail_metrics import METRIC_NAMES
from service.tail_events import TailEvent, TailEventBuffer, top_metrics
from tests.service.conftest import make_settings, start_in_thread, stop_service
from tests.service.scenes import highway_request

TOKEN_A, TOKEN_B = "tail-token-a-1234", "tail-token-b-5678"


def _event(i: int, client: str | None = None) -> TailEvent:
    request = {"scene_id": f"s{i}", "agents": [{"id": "ego", "t": list(range(30))}]}
    return TailEvent(time=float(i), scene_id=f"s{i}", agent_id="ego", tail_index=float(i), tail_index_std=None,
                     tail_category=4, top_metrics=[], latency_ms=1.0, client=client,
                     request_json=json.dumps(request))


def test_the_buffer_stays_bounded_and_consistent_under_concurrent_writers():
    buf = TailEventBuffer(capacity=50, min_category=3)
    tracemalloc.start()
    base = tracemalloc.take_snapshot()

    def writer(offset: int) -> None:
        for i in range(2500):
            buf.add(_event(offset + i))

    threads = [threading.Thread(target=writer, args=(k * 10_000,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(base, "filename"))
    tracemalloc.stop()
    assert len(buf) == 50
    listing = buf.listing(None, auth=False)
    ids = [e["id"] for e in listing]
    assert ids == sorted(ids, reverse=True) and ids[0] == 10_000 and len(set(ids)) == 50
    assert grown < 50 * 8_000, f"{grown} bytes held for 50 events"  # each event is ~2 kB
    assert buf.wants(3) and buf.wants(4) and not buf.wants(2)
    assert not TailEventBuffer(0, 0).wants(4)


def test_top_metrics_rank_by_z_score_of_log1p():
    names = ("a", "b", "c", "d")
    top = top_metrics({"a": 0.0, "b": 9.0, "c": 1.0, "d": 3.0}, [0.0] * 4, [1.0, 1.0, 0.1, 10.0], names, k=3)
    assert [m["name"] for m in top] == ["c", "b", "d"]


def test_tail_events_match_what_predict_answered(tiny_checkpoint):
    svc = start_in_thread(make_settings(tiny_checkpoint, tail_events_capacity=5, tail_events_top_categories=5))
    try:
        answers = []
        for i in range(8):
            req = highway_request(targets=["ego"], scene_id=f"scene-{i}")
            answers.append((req, svc.http.post("/predict", json=req).json()))
        body = svc.http.get("/v1/tail-events").json()
        assert body["capacity"] == 5 and body["min_category"] == 0
        events = body["events"]
        assert [e["scene_id"] for e in events] == [f"scene-{i}" for i in (7, 6, 5, 4, 3)]
        for event, (req, resp) in zip(events, reversed(answers[3:])):
            pred = resp["predictions"][0]
            assert event["agent_id"] == pred["agent_id"] == "ego"
            assert event["tail_index"] == pred["tail_index"] and event["tail_category"] == pred["tail_category"]
            top = event["top_metrics"]
            assert len(top) == 3 and [m["z"] for m in top] == sorted((m["z"] for m in top), reverse=True)
            assert all(m["name"] in METRIC_NAMES and m["value"] == pred["metrics"][m["name"]] for m in top)
            assert event["latency_ms"] > 0
            assert event["has_request"] and "request" not in event
        one = svc.http.get(f"/v1/tail-events/{events[0]['id']}").json()
        assert one["request"]["scene_id"] == "scene-7" and len(one["request"]["agents"]) == 4
        assert svc.http.get("/v1/tail-events/99999").status_code == 404
    finally:
        stop_service(svc)


def test_with_tokens_a_client_sees_only_its_own_tail_events(tiny_checkpoint, tmp_path):
    tokens = tmp_path / "tokens"
    tokens.write_text(f"{TOKEN_A}\n{TOKEN_B}\n")
    svc = start_in_thread(make_settings(tiny_checkpoint, auth_token_file=tokens, tail_events_top_categories=5))
    try:
        a, b = ({"authorization": f"Bearer {t}"} for t in (TOKEN_A, TOKEN_B))
        assert svc.http.post("/predict", json=highway_request(scene_id="mine"), headers=a).status_code == 200
        mine = svc.http.get("/v1/tail-events", headers=a).json()["events"]
        assert [e["scene_id"] for e in mine] == ["mine"]
        assert svc.http.get("/v1/tail-events", headers=b).json()["events"] == []
        assert svc.http.get(f"/v1/tail-events/{mine[0]['id']}", headers=b).status_code == 404
        assert svc.http.get("/v1/tail-events").status_code == 401
    finally:
        stop_service(svc)


@pytest.mark.parametrize("capacity", [0])
def test_the_explorer_can_be_switched_off(tiny_checkpoint, capacity):
    svc = start_in_thread(make_settings(tiny_checkpoint, tail_events_capacity=capacity, tail_events_top_categories=5))
    try:
        assert svc.http.post("/predict", json=highway_request()).status_code == 200
        assert svc.http.get("/v1/tail-events").json()["events"] == []
    finally:
        stop_service(svc)
