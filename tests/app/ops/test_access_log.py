"""One JSON line per request with request id, tenant, route template, status and duration;
never a key or the Authorization header."""

from __future__ import annotations

import json
import logging

import pytest
from fastapi.testclient import TestClient

from tests.app.conftest import bearer


def _lines(caplog: pytest.LogCaptureFixture) -> list[dict[str, object]]:
    return [
        json.loads(record.getMessage())
        for record in caplog.records
        if record.name == "planner.access"
    ]


def test_one_json_line_per_request(
    client: TestClient, api_keys: dict[str, dict[str, str]], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.DEBUG)
    created = client.post("/v1/cities", json={"name": "c"}, headers={"X-Request-ID": "abc-123"})
    assert created.headers["X-Request-ID"] == "abc-123"
    city_id = created.json()["id"]
    other = client.get(f"/v1/cities/{city_id}", headers=bearer(api_keys["other"]["operator"]))
    generated = other.headers["X-Request-ID"]
    assert len(generated) == 32
    evil = client.get("/healthz", headers={"X-Request-ID": 'a b" <script>' + "x" * 200})
    assert evil.headers["X-Request-ID"] != 'a b" <script>' + "x" * 200
    lines = _lines(caplog)
    assert len(lines) == 3
    first, second, third = lines
    assert first["request_id"] == "abc-123"
    assert first["route"] == "/v1/cities" and first["status"] == 201
    assert first["tenant"] == "default" and first["method"] == "POST"
    assert isinstance(first["duration_ms"], float)
    assert second == {**second, "route": "/v1/cities/{city_id}", "status": 404, "tenant": "other"}
    assert second["request_id"] == generated
    assert third["tenant"] is None and third["route"] == "/healthz"


def test_no_secret_is_ever_logged(
    client: TestClient, api_keys: dict[str, dict[str, str]], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.DEBUG)
    created = client.post("/v1/keys", json={"role": "operator", "tenant": "default"}).json()
    secrets = [created["key"], *[key for keys in api_keys.values() for key in keys.values()]]
    client.get("/v1/cities", headers=bearer(created["key"]))
    client.get("/v1/cities", headers=bearer("uavp_wrong-key-that-is-not-stored"))
    client.get("/v1/cities?api_key=" + created["key"])
    client.delete(f"/v1/keys/{created['id']}")
    client.get("/v1/cities", headers=bearer(created["key"]))
    client.get("/v1/keys")
    # the test's own HTTP client logs its URLs (httpx): only the server's records count
    server_records = [r for r in caplog.records if not r.name.startswith(("httpx", "httpcore"))]
    text = "\n".join(f"{r.name} {r.getMessage()} {r.exc_text or ''}" for r in server_records)
    assert _lines(caplog)
    for secret in [*secrets, "uavp_wrong-key-that-is-not-stored"]:
        assert secret not in text
        assert secret[6:] not in text
    assert "Bearer" not in text and "authorization" not in text.lower()
