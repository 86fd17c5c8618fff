"""Issue 10.8: unknown HTTP methods without a key each added 18 series (5,000 requests: 9.7 MB
of /metrics). Only known methods and route templates are labels now."""

from __future__ import annotations

import random
import string

import pytest
from fastapi.testclient import TestClient

from app.factory import create_app
from app.settings import Settings


def _series(client: TestClient) -> set[str]:
    text = client.get("/metrics").text
    return {line.split(" ")[0] for line in text.splitlines() if line and not line.startswith("#")}


def _junk(client: TestClient, generator: random.Random, count: int) -> None:
    routes = ["/v1/cities", "/v1/cities/x", "/v1/keys", "/healthz", "/nowhere"]
    for _ in range(count):
        method = "".join(generator.choices(string.ascii_uppercase, k=generator.randint(3, 12)))
        path = generator.choice(routes)
        if generator.random() < 0.5:
            path = "/" + "".join(generator.choices(string.ascii_lowercase, k=12))
        client.request(method, path)


@pytest.mark.slow
def test_junk_requests_do_not_grow_metrics(sqlite_settings: Settings) -> None:
    """On one database only: requests without a key touch none, and 5,000 of them are the
    slowest test of the suite."""
    with TestClient(create_app(sqlite_settings.model_copy())) as client:
        _assert_bounded(client)


def _assert_bounded(client: TestClient) -> None:
    generator = random.Random(10)
    _junk(client, generator, 100)
    _series(client)  # the scrape's own series
    before = _series(client)
    _junk(client, generator, 5_000)
    after = _series(client)
    assert after == before, sorted(after - before)[:10]
    assert any('method="other"' in series for series in after)
    assert not any("nowhere" in series for series in after)
