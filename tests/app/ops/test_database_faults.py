"""The database goes away and comes back: /readyz and every request answer 503 problem+json
with Retry-After, and the same app recovers without a restart."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError

from app.factory import create_app
from app.settings import Settings
from tests.app.conftest import _make_keys
from tests.app.faults import CuttableProxy
from tests.app.helpers import assert_problem


def _assert_unavailable(client: TestClient) -> None:
    ready = client.get("/readyz")
    assert_problem(ready, 503, "not_ready")
    assert ready.headers["Retry-After"]
    for method, path in [("GET", "/v1/cities"), ("POST", "/v1/vehicles"), ("GET", "/v1/keys")]:
        response = client.request(method, path, json={})
        assert_problem(response, 503, "database_unavailable")
        assert int(response.headers["Retry-After"]) > 0
    assert client.get("/healthz").status_code == 200


@pytest.mark.postgres
def test_postgres_cut_and_restored(postgres_settings: Settings) -> None:
    url = make_url(os.environ["PLANNER_TEST_POSTGRES_URL"])
    proxy = CuttableProxy((url.host or "127.0.0.1", url.port or 5432))
    proxy.restore()
    settings = postgres_settings.model_copy(
        update={"database_url": url.set(host="127.0.0.1", port=proxy.port).render_as_string(False)}
    )
    app = create_app(settings)
    try:
        with TestClient(app, raise_server_exceptions=False) as client:
            keys = _make_keys(app)
            client.headers["Authorization"] = f"Bearer {keys['default']['admin']}"
            assert client.post("/v1/cities", json={"name": "before"}).status_code == 201
            proxy.cut()
            _assert_unavailable(client)
            proxy.restore()
            assert client.get("/readyz").status_code == 200
            names = [c["name"] for c in client.get("/v1/cities").json()["items"]]
            assert names == ["before"]
            assert client.post("/v1/cities", json={"name": "after"}).status_code == 201
    finally:
        proxy.cut()
        _empty(postgres_settings)


def _empty(settings: Settings) -> None:
    from app.db.engine import build_engine
    from tests.app.conftest import _empty_tables

    engine = build_engine(settings)
    _empty_tables(engine)
    engine.dispose()


@pytest.fixture
def flaky_sqlite(sqlite_settings: Settings) -> Iterator[tuple[TestClient, list[bool]]]:
    """SQLite has no server to stop: every statement fails as a lost connection would while
    `down[0]` is set."""
    down = [False]
    app = create_app(sqlite_settings.model_copy())
    with TestClient(app, raise_server_exceptions=False) as client:
        keys = _make_keys(app)
        client.headers["Authorization"] = f"Bearer {keys['default']['admin']}"

        def fail(*_args: object, **_kwargs: object) -> None:
            if down[0]:
                raise OperationalError("SELECT", {}, Exception("disk I/O error"))

        event.listen(app.state.resources.engine, "before_cursor_execute", fail)
        yield client, down
        down[0] = False
        from tests.app.conftest import _empty_tables

        _empty_tables(app.state.resources.engine)


def test_sqlite_failing_and_recovering(flaky_sqlite: tuple[TestClient, list[bool]]) -> None:
    client, down = flaky_sqlite
    assert client.post("/v1/cities", json={"name": "before"}).status_code == 201
    down[0] = True
    _assert_unavailable(client)
    down[0] = False
    assert client.get("/readyz").status_code == 200
    assert len(client.get("/v1/cities").json()["items"]) == 1
