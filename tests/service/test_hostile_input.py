"""No 500 from input: sizes, integers, text that cannot be stored, strict types, header limits, short echoes."""

from __future__ import annotations

import httpx
import pytest

from orchestrator.service.goals import IDEMPOTENCY_KEY_LENGTH
from orchestrator.store.schema import events
from tests.service.conftest import GOAL

API_ONLY = [{"workers.count": 0}]
BIG = 2**63


def _position(running) -> int:
    return running.client.get("/healthz").json()["log_position"]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_a_body_over_the_limit_is_413_at_once_and_nothing_is_written(running):
    before = _position(running)
    huge = b'{"robot": "' + b"x" * (10 << 20) + b'", "orders": []}'
    response = running.client.post("/goals", content=huge, headers={"content-type": "application/json"})
    assert response.status_code == 413 and len(response.content) < 200
    chunked = running.client.post(
        "/goals",
        content=iter([huge[i : i + 65536] for i in range(0, len(huge), 65536)]),
        headers={"content-type": "application/json"},
    )
    assert chunked.status_code == 413
    assert _position(running) == before


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
@pytest.mark.parametrize(
    "body",
    [
        b'{"robot": "\\ud800", "orders": [{"order_id": "o1", "component_type": "box", "destination": "dock"}]}',
        b'{"robot": "idmind\xff", "orders": []}',
        b'{"robot": "idmind", "orders": [{"order_id": "o1", "component_type": "box", "destination": "dock", '
        b'"quantity": NaN}]}',
        b'{"robot": "idmind", "orders": [{"order_id": "o1", "component_type": "box", "destination": "dock", '
        b'"quantity": 123456789012345678901234567890}]}',
    ],
    ids=["lone-surrogate", "invalid-utf8", "nan", "huge-integer"],
)
def test_undecodable_or_unstorable_json_is_422(running, body):
    before = _position(running)
    response = running.client.post("/goals", content=body, headers={"content-type": "application/json"})
    assert response.status_code == 422, response.text
    assert _position(running) == before


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
@pytest.mark.parametrize(
    ("order", "field"),
    [
        ({"quantity": True}, "quantity"),
        ({"quantity": "2"}, "quantity"),
        ({"quantity": 2.5}, "quantity"),
        ({"quantity": 10**6}, "quantity"),
        ({"destination": 7}, "destination"),
    ],
)
def test_strict_types_and_bounded_integers(running, order, field):
    goal = dict(GOAL, orders=[dict(GOAL["orders"][0], **order)])
    response = running.client.post("/goals", json=goal)
    assert response.status_code == 422
    assert ["body", "orders", 0, field] in [d["loc"] for d in response.json()["detail"]]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_an_error_echoes_only_an_excerpt_of_the_input(running):
    name = "r" * (1 << 19)
    response = running.client.post("/goals", json=dict(GOAL, robot=name))
    assert response.status_code == 422 and len(response.content) < 1000
    (problem,) = response.json()["detail"]
    assert problem["loc"] == ["body", "robot"] and len(problem["input"]) <= 80
    missing = running.client.get("/missions/" + "m" * 150)
    assert missing.status_code == 404 and len(missing.content) < 200
    too_long = running.client.get("/missions/" + "m" * 300)
    assert too_long.status_code == 422 and len(too_long.content) < 1000


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_positions_and_versions_past_64_bits_are_422(running):
    running.client.post("/goals", json=dict(GOAL, mission_id="big"))
    for params in ({"from_version": BIG}, {"limit": BIG}, {"from_version": -1}):
        assert running.client.get("/missions/big/events", params=params).status_code == 422, params
    assert running.client.get("/missions/big/events", params={"from_version": BIG - 1}).json() == []
    assert running.client.get("/events/stream", params={"from": BIG}).status_code == 422
    assert running.client.get("/missions", params={"offset": BIG}).status_code == 422
    for last in (str(BIG - 1), "9" * 30, "12a", "-3", "１２"):
        response = running.client.get("/events/stream", headers={"Last-Event-ID": last.encode()})
        assert response.status_code == 422, last
        assert response.json()["detail"][0]["loc"] == ["header", "last-event-id"]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_idempotency_key_fits_the_command_id_column(running):
    assert len("goal:") + IDEMPOTENCY_KEY_LENGTH <= events.c.command_id.type.length
    before = _position(running)
    for key in ("k" * (IDEMPOTENCY_KEY_LENGTH + 1), "with space", ""):
        response = running.client.post("/goals", json=GOAL, headers={"Idempotency-Key": key})
        assert response.status_code == 422, key
    assert _position(running) == before
    longest = running.client.post("/goals", json=GOAL, headers={"Idempotency-Key": "k" * IDEMPOTENCY_KEY_LENGTH})
    assert longest.status_code == 201
    again = running.client.post("/goals", json=GOAL, headers={"Idempotency-Key": "k" * IDEMPOTENCY_KEY_LENGTH})
    assert again.status_code == 200 and again.json()["mission_id"] == longest.json()["mission_id"]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_an_operator_answer_to_an_overlong_request_id_is_422_not_a_database_error(running):
    response = running.client.post("/operator/requests/" + "h" * 300, json={"action": "confirm"})
    assert response.status_code == 422
    answer = running.client.post("/operator/requests/h1", json={"action": "partial", "quantity": True})
    assert answer.status_code == 422


@pytest.mark.parametrize(
    "running", [{"workers.count": 0, "http.cors_origins": "https://console.example"}], indirect=True
)
def test_cors_allow_list_on_the_api(running):
    allowed = running.client.options(
        "/goals", headers={"Origin": "https://console.example", "Access-Control-Request-Method": "POST"}
    )
    assert allowed.status_code == 200 and allowed.headers["access-control-allow-origin"] == "https://console.example"
    listed = running.client.get("/missions", headers={"Origin": "https://console.example"})
    assert listed.headers["access-control-allow-origin"] == "https://console.example"
    other = running.client.get("/missions", headers={"Origin": "https://other.example"})
    assert "access-control-allow-origin" not in other.headers


def test_weak_tokens_are_refused_at_start_up():
    from orchestrator.errors import ConfigurationError
    from orchestrator.service.config import load_config

    for token, message in (("   ", "letters, digits"), ("short", "too short"), ("has space in it ok", "letters")):
        with pytest.raises(ConfigurationError, match=message):
            load_config(environ={}, overrides={"http.token": token}).check()
    assert load_config(environ={}, overrides={"http.token": "A" * 16, "http.host": "0.0.0.0"}).check()


def test_the_openapi_document_declares_every_status_and_body(running):
    document = httpx.get(f"{running.url}/openapi.json", timeout=30).json()
    goals = document["paths"]["/goals"]["post"]["responses"]
    assert {"200", "201", "409", "413", "422"} <= goals.keys()
    assert goals["201"]["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/GoalAcceptedOut"}
    assert "text/event-stream" in document["paths"]["/events/stream"]["get"]["responses"]["200"]["content"]
    sparql = document["paths"]["/sparql"]
    assert {"get", "post"} <= sparql.keys()
    assert {"200", "400", "403", "406", "503"} <= sparql["get"]["responses"].keys()
    assert "text/turtle" in sparql["get"]["responses"]["200"]["content"]
    robot = document["components"]["schemas"]["GoalIn"]["properties"]["robot"]
    # Optional (the fleet chooses when it is left out); when given, one of the world's robots.
    (named,) = [b for b in robot["anyOf"] if b.get("type") == "string"]
    assert named["enum"] == ["idmind"] and {"type": "null"} in robot["anyOf"]
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            for status, response in operation["responses"].items():
                if status.startswith("2") and path not in ("/metrics",):
                    assert any(c.get("schema") for c in response.get("content", {}).values()), (path, method, status)
