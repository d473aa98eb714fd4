"""Bound beyond loopback, the API answers only requests carrying the configured bearer token."""

from __future__ import annotations

import httpx
import pytest

from tests.service.conftest import GOAL


@pytest.mark.parametrize(
    "running", [{"http.host": "0.0.0.0", "http.token": "s3cret-token-0123456789", "workers.count": 0}], indirect=True
)
def test_bearer_token_is_required_when_not_on_loopback(running):
    assert running.daemon.config.http.host == "0.0.0.0"
    assert running.client.get("/missions").status_code == 401
    assert running.client.post("/goals", json=GOAL).status_code == 401
    wrong = running.client.get("/missions", headers={"Authorization": "Bearer nope"})
    assert wrong.status_code == 401 and wrong.headers["www-authenticate"] == "Bearer"
    assert running.client.get("/healthz").status_code == 200
    with httpx.Client(base_url=running.url, headers={"Authorization": "Bearer s3cret-token-0123456789"}) as authed:
        assert authed.post("/goals", json=GOAL).status_code == 201
        assert authed.get("/missions").status_code == 200
        assert authed.get("/metrics").status_code == 200


@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
def test_loopback_without_a_token_needs_no_header(running):
    assert running.daemon.config.http.host == "127.0.0.1"
    assert running.client.get("/missions").status_code == 200
